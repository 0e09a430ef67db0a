"""Regular cubic arrays: first-principles cross-checks and the report's numbers."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from skfem_granular import QUARTZ_TABLE3
from skfem_granular.packings import regular_arrays as A
from skfem_granular.contact import closed_forms as cf, hertz

Q = QUARTZ_TABLE3
QP = A.psi_material(Q)                       # Table 3 quartz with E in psi
NU0 = Q.with_(nu=0.0)


# ------------------------------------------------------------ contact laws
# The package's homes: Hertz in contact/hertz.py, Mindlin's δ(T) in
# contact/closed_forms.py; arrays.py writes its closed forms independently.
def hertz_alpha(N, R, m):
    """Hertz approach α(N) (Appendix C, NORMAD inverted)."""
    return float(hertz.approach(N, m, R))


def mindlin_delta(T, N, R, m):
    """Eq. B1 (odd in T)."""
    return float(cf.mindlin_loading(T, N, m, R))


def fd_sc_stiffness(s, R, m):
    """sc stiffness from finite differences of the contact laws + §5.1 kinematics."""
    S = np.zeros((6, 6))
    N = 4 * R * R * np.asarray(s)
    for i in range(3):                                   # dσ_ii → dε_ii = dα_i/(2R)
        h = 1e-6 * N[i]
        dalpha = (hertz_alpha(N[i] + h, R, m) - hertz_alpha(N[i] - h, R, m)) / (2 * h)
        S[i, i] = (2 * R) / (4 * R * R * dalpha)        # dσ/dε = (dN/4R²)/(dα/2R)
    for v, (i, j) in zip((3, 4, 5), ((0, 1), (0, 2), (1, 2))):
        # dσ_ij: both contacts carry T = 4R²σ_ij, γ = (δ_ij + δ_ji)/(2R)
        h = 1e-7 * min(N[i], N[j])
        dd = sum((mindlin_delta(h, Nk, R, m) - mindlin_delta(-h, Nk, R, m)) / (2 * h)
                 for Nk in (N[i], N[j]))
        S[v, v] = (2 * R) / (4 * R * R * dd)
    return S


@pytest.mark.parametrize("R", [1e-3, 0.05, 10.0])
@pytest.mark.parametrize("stress", [0.7, (0.5, 1.3, 2.9), (10.0, 0.2, 3.0)])
def test_sc_matches_finite_differenced_contact_laws(R, stress):
    # Central differences with relative step 1e-6/1e-7 on smooth power laws:
    # truncation ~1e-12 and round-off ~1e-9, so rtol 1e-6 is a safe margin.
    s = np.broadcast_to(np.asarray(stress, float), (3,))
    assert_allclose(A.stiffness("sc", stress, Q), fd_sc_stiffness(s, R, Q), rtol=1e-6, atol=0)


# ------------------------------------------------------- lattice sums (bcc, fcc)
def lattice_normals(kind):
    if kind == "bcc":
        return np.array([(a, b, c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) / math.sqrt(3)
    n = []
    for i, j in ((0, 1), (0, 2), (1, 2)):
        for a in (-1, 1):
            for b in (-1, 1):
                v = np.zeros(3)
                v[i], v[j] = a, b
                n.append(v / math.sqrt(2))
    return np.array(n)


VOIGT = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


def lattice_stiffness(kind, sigma0, R, m):
    """Affine lattice sum S = (1/(2V_p)) Σ_c l⊗K_c⊗l, l = 2Rn, K = k_n nn + k_t(I − nn),
    with N from σ = (1/(2V_p)) Σ N n⊗2Rn (isotropic)."""
    n = lattice_normals(kind)
    Vp = 32 * R ** 3 / (3 * math.sqrt(3)) if kind == "bcc" else 4 * math.sqrt(2) * R ** 3
    N = sigma0 * Vp / (R * len(n) / 3)                  # Σ nn = (Z/3) I
    a = (3 * (1 - m.nu) * N * R / (8 * m.G)) ** (1 / 3)
    kn, kt = 2 * m.G * a / (1 - m.nu), 4 * m.G * a / (2 - m.nu)
    C4 = np.zeros((3, 3, 3, 3))
    for v in n:
        K = kn * np.outer(v, v) + kt * (np.eye(3) - np.outer(v, v))
        C4 += np.einsum("ik,j,l->ijkl", K, v, v) * (4 * R * R) / (2 * Vp)
    S = np.zeros((6, 6))
    for p, (i, j) in enumerate(VOIGT):
        for q, (k, l) in enumerate(VOIGT):
            # engineering shear strain: ε_kl = ε_lk = γ/2
            S[p, q] = C4[i, j, k, l] if k == l else 0.5 * (C4[i, j, k, l] + C4[i, j, l, k])
    return S


@pytest.mark.parametrize("kind", ["bcc", "fcc"])
@pytest.mark.parametrize("nu", [0.0, 0.15, 0.45])
@pytest.mark.parametrize("R", [0.01, 3.0])
def test_bcc_fcc_match_lattice_sum(kind, nu, R):
    m = Q.with_(nu=nu)
    # only floating-point round-off separates the two: rtol 1e-10
    assert_allclose(A.stiffness(kind, 2.5, m), lattice_stiffness(kind, 2.5, R, m),
                    rtol=1e-10, atol=1e-9 * A.stiffness(kind, 2.5, m)[0, 0])


def test_bcc_normal_compliance_equals_report_appendix_A():
    # A21, A23 typed from the report (prefactors 2/(3√3), 1/(3√3)); exact.
    nu, G, s0 = Q.nu, Q.G, 1.7
    X = (4 * math.sqrt(3) * G ** 2 * s0) ** (-1 / 3)
    c11 = 2 / (3 * math.sqrt(3)) * X * ((1 - nu) ** (2 / 3) + (2 - nu) / (1 - nu) ** (1 / 3))
    c12 = 1 / (3 * math.sqrt(3)) * X * (2 * (1 - nu) ** (2 / 3) - (2 - nu) / (1 - nu) ** (1 / 3))
    C = A.compliance("bcc", s0, Q)
    assert_allclose([C[0, 0], C[0, 1]], [c11, c12], rtol=1e-12)
    assert_allclose(C, np.linalg.inv(A.stiffness("bcc", s0, Q)), rtol=1e-9, atol=1e-20)


def test_bcc_shear_compliance_close_to_report_static_value():
    # The report's A25 (static octant loads) is a series bound of the exact
    # (affine) value: equal at ν = 0, within 0.2 % at ν = 0.15, never below it.
    ex = A.compliance("bcc", 1.0, Q)[3, 3]
    rep = A.bcc_shear_compliance_report(1.0, Q)
    assert 0 < rep / ex - 1 < 2e-3
    assert_allclose(A.compliance("bcc", 1.0, NU0)[3, 3], A.bcc_shear_compliance_report(1.0, NU0), rtol=1e-12)


# ---------------------------------------------------------- symmetry, isotropy, scaling
@pytest.mark.parametrize("kind,stress", [("sc", 1.0), ("sc", (1, 2, 3)), ("bcc", 1.0),
                                         ("bcc", (1.2, 1.0, 0.9)), ("fcc", 1.0)])
def test_matrices_symmetric_positive_definite(kind, stress):
    S = A.stiffness(kind, stress, Q)
    assert S.shape == (6, 6)
    assert_allclose(S, S.T, rtol=0, atol=1e-12 * S.max())
    assert np.all(np.linalg.eigvalsh(S) > 0)
    assert_allclose(A.compliance(kind, stress, Q) @ S, np.eye(6), atol=1e-10)


@pytest.mark.parametrize("kind", A.KINDS)
def test_isotropic_iff_nu_zero(kind):
    # Cubic symmetry: isotropic iff S11 − S12 = 2·S44 (engineering shear, S44 = G).
    S = A.stiffness(kind, 1.0, NU0)
    assert_allclose(S[0, 0] - S[0, 1], 2 * S[3, 3], rtol=1e-12)
    assert abs(S[0, 1]) < 1e-12 * S[0, 0]                    # ν_array = 0 (§5.5)
    S = A.stiffness(kind, 1.0, Q)
    assert abs((S[0, 0] - S[0, 1]) / (2 * S[3, 3]) - 1) > 0.01    # ν_s = 0.15: anisotropic


@pytest.mark.parametrize("kind", A.KINDS)
def test_moduli_scale_as_cube_root_of_stress(kind):
    assert_allclose(A.stiffness(kind, 8.0, Q), 2.0 * A.stiffness(kind, 1.0, Q), rtol=1e-12)


def test_sc_eq19_and_nu0_moduli():
    # Eq. 19: S1111 = (3/2)^{1/3}(1−ν)^{-2/3}(σ0G²)^{1/3}; its shear S1212 is 2·G_array.
    nu, G = Q.nu, Q.G
    S = A.stiffness("sc", 2.0, Q)
    assert_allclose(S[0, 0], 1.5 ** (1 / 3) * (1 - nu) ** (-2 / 3) * (2 * G * G) ** (1 / 3), rtol=1e-12)
    assert_allclose(2 * S[3, 3], 1.5 ** (1 / 3) * 2 * (1 - nu) ** (1 / 3) / (2 - nu) * (2 * G * G) ** (1 / 3), rtol=1e-12)
    # A32 (bcc, ν = 0): G = (√3/4)(4√3 G²σ0)^{1/3}; Eq. 35 (fcc, ν = 0): S11 = 2(3G²σ0/2)^{1/3}
    assert_allclose(A.stiffness("bcc", 2.0, NU0)[3, 3],
                    math.sqrt(3) / 4 * (4 * math.sqrt(3) * NU0.G ** 2 * 2.0) ** (1 / 3), rtol=1e-12)
    assert_allclose(A.stiffness("fcc", 2.0, NU0)[0, 0], 2 * (1.5 * NU0.G ** 2 * 2.0) ** (1 / 3), rtol=1e-12)


def test_shear_modulus_grows_with_coordination_number():
    # Fig. 35: G_max essentially proportional to the coordination number
    G = [A.stiffness(k, 1.0, NU0)[3, 3] / A.COORDINATION[k] for k in A.KINDS]
    assert max(G) / min(G) < 1.2


def test_bcc_anisotropic_depends_on_mean_stress_only_and_fails():
    s0, sa = 1.0, 0.9
    assert_allclose(A.stiffness("bcc", (s0, s0 + sa, s0), Q), A.stiffness("bcc", s0 + sa / 3, Q), rtol=1e-12)
    N, T = A.bcc_contact_forces((s0, s0 + sa, s0), R=1.0)
    assert_allclose(T / N, math.sqrt(2) * sa / (3 * s0 + sa), rtol=1e-12)   # dT/dN = √2 (B12)
    with pytest.raises(ValueError, match="sliding"):
        A.stiffness("bcc", (s0, 3.0 * s0, s0), Q)


# -------------------------------------------------------------- waves, Fig. 30
def test_sc_wave_moduli_eqs_22_23_and_units():
    E, nu = Q.E, Q.nu
    s = np.array([0.8, 1.6, 3.2])
    vp, vs = A.sc_wave_velocities(s, Q, unit="cm/s")
    rho = 2.65 * math.pi / 6
    D = vp ** 2 * rho / 980665.0                                   # back to kgf/cm²
    assert_allclose(D, 3 ** (1 / 3) / 2 * E ** (2 / 3) * s ** (1 / 3) / (1 - nu ** 2) ** (2 / 3), rtol=1e-12)
    Gm = vs ** 2 * rho / 980665.0
    coef = (3 * (1 - nu)) ** (1 / 3) / ((2 - nu) * (1 + nu) ** (2 / 3)) * E ** (2 / 3)
    assert_allclose(Gm[0, 1], coef * (s[0] * s[1]) ** (1 / 3) / (s[0] ** (1 / 3) + s[1] ** (1 / 3)), rtol=1e-12)
    # V_p along i depends only on σ_ii; V_s(i,j) not on σ_kk; m/s = cm/s / 100
    vp2, vs2 = A.sc_wave_velocities((0.8, 9.0, 0.1), Q, unit="cm/s")
    assert vp2[0] == pytest.approx(vp[0], rel=1e-12)
    vp3, vs3 = A.sc_wave_velocities((0.8, 1.6, 50.0), Q)
    assert vs3[0, 1] == pytest.approx(vs[0, 1] / 100, rel=1e-12)
    assert_allclose(vs, vs.T, equal_nan=True)


def test_wave_velocity_magnitude_against_section_5_5():
    # §5.5 / Fig. 36a: bcc (e = 0.47), σ0 = 30 psi → V_s ≈ 1 800 ft/s (read off a
    # plot; 10 % tolerance).  Uses the array's bulk density ρ_s(1 − n).
    G = A.stiffness("bcc", 30.0, QP)[3, 3] * 6894.757
    vs = math.sqrt(G / (2650 * (1 - A.POROSITY["bcc"]))) / 0.3048
    assert vs == pytest.approx(1800, rel=0.10)


def test_normalized_gmax_fig30():
    K = np.array([0.25, 0.5, 2.0, 4.0])
    assert A.normalized_gmax(1.0) == pytest.approx(1.0)
    assert_allclose(A.normalized_gmax(K), A.normalized_gmax(1 / K), rtol=1e-12)
    assert np.all(A.normalized_gmax(K) < 1)
    # from Eq. 23 with m = 1/3 directly
    sv, sh = 4.0, 1.0
    g = (sv * sh) ** (1 / 3) / (sv ** (1 / 3) + sh ** (1 / 3)) / (0.5 * (sv * sh) ** (1 / 6))
    assert A.normalized_gmax(4.0, 1 / 3) == pytest.approx(g, rel=1e-12)


# --------------------------------------------------------- Poisson, obliquity
def test_poisson_ratio_fig32():
    nus = np.linspace(0, 0.49, 8)
    assert_allclose(A.poisson_ratio("sc", nus), 0.0, atol=1e-15)
    for k in ("bcc", "fcc"):
        v = A.poisson_ratio(k, nus)
        assert v[0] == pytest.approx(0.0, abs=1e-14)
        assert np.all(np.diff(v) > 0)
    # §5.5: "for 0 ≤ ν_s ≤ 0.5 values up to ν = 0.13 are computed" (2 digits)
    top = max(A.poisson_ratio(k, 0.4999) for k in A.KINDS)
    assert 0.12 <= top <= 0.135


def test_obliquity_from_contact_equilibrium():
    f = 0.5
    # bcc: at the predicted failure stress the contact ratio T/N equals f (B31)
    s22 = A.failure_obliquity("bcc", f)
    N, T = A.bcc_contact_forces((1.0, s22, 1.0))
    assert T / N == pytest.approx(f, rel=1e-12)
    # sc along [110]: rotate diag(σ1, σ0, σ0) by 45° about x3 → σ12/σ11 = f at failure
    s1 = A.failure_obliquity("sc", f)
    c = math.cos(math.pi / 4)
    Rm = np.array([[c, -c, 0], [c, c, 0], [0, 0, 1]])
    sig = Rm.T @ np.diag([s1, 1.0, 1.0]) @ Rm
    assert abs(sig[0, 1]) / sig[0, 0] == pytest.approx(f, rel=1e-12)
    # B50 and the corrected B39–B40 at f = 0.5; frictionless limits
    assert A.failure_obliquity("fcc", f) == pytest.approx(6.0)
    assert A.failure_obliquity("bcc", 0.0) == 1.0 and A.failure_obliquity("fcc", 0.0) == 2.0
    assert A.mohr_coulomb_obliquity(f) == pytest.approx((1 + 1 / math.sqrt(5)) / (1 - 1 / math.sqrt(5)))


# ------------------------------------------------------------ threshold strains
def test_sc_threshold_strain_report_B5():
    s = np.array([1.0, 10.0, 100.0])
    gt = A.threshold_strain("sc", s, QP)
    # B5: 4.5e-3·σ0^{2/3} % (2 significant digits → 1.2 %); §5.2 quotes 4.53e-3 (0.5 %)
    assert_allclose(100 * gt / s ** (2 / 3), 4.5e-3, rtol=0.012)
    assert_allclose(100 * gt / s ** (2 / 3), 4.53e-3, rtol=0.005)
    # equals B2 at τ = fσ0, and B2 ~ linear with the array's G at small τ
    assert A.sc_shear_strain(0.5 * 10.0, 10.0, QP) == pytest.approx(gt[1], rel=1e-12)
    tau = 1e-6
    assert A.sc_shear_strain(tau, 10.0, QP) == pytest.approx(tau / A.stiffness("sc", 10.0, QP)[3, 3], rel=1e-5)


def test_bcc_triaxial_strain_integrates_mindlin_deresiewicz():
    # Integrate the report's B24 (with θ = f/β, β = √2) numerically and the Hertz
    # compliance (B17) and combine with the cell kinematics ε22 = α/(2R) + δ/(√2R).
    m, s0, R = QP, 10.0, 0.1
    nu, G, f = m.nu, m.G, m.friction
    beta = math.sqrt(2)
    theta = f / beta
    N0 = 4 * R * R * s0 / math.sqrt(3)
    a0 = (3 * (1 - nu) * N0 * R / (8 * G)) ** (1 / 3)
    Ct0 = (2 - nu) / (4 * G * a0)
    T0 = f * N0
    for sa in (0.3 * s0, 1.0 * s0, 3 * f * s0 / (math.sqrt(2) - f)):
        T = N0 * math.sqrt(2) / 3 * sa / s0
        ddT = lambda t: Ct0 * theta * (1 + theta * t / T0) ** (-1 / 3) + \
            Ct0 * (1 - theta) * max(1 + (theta - 1) * t / T0, 0.0) ** (-1 / 3)
        delta = quad(ddT, 0, T, limit=200)[0]
        Nend = N0 * (1 + sa / (3 * s0))
        alpha = hertz_alpha(Nend, R, m) - hertz_alpha(N0, R, m)
        eps = alpha / (2 * R) + delta / (math.sqrt(2) * R)
        # quad of an integrable endpoint singularity at failure: rtol 1e-6
        assert A.bcc_triaxial_strain(sa, s0, m) == pytest.approx(eps, rel=1e-6)
    assert A.threshold_strain("bcc", s0, m) == pytest.approx(eps, rel=1e-6)


def test_bcc_threshold_strain_order_of_report_B42():
    # The printed B42 constant 3.438e-3 % does not follow from B41 (see
    # arrays.threshold_strain); the first-principles value is 3.93e-3 %.  Both
    # lie below the sc value (report §5.2: "slightly lower values").  Check the
    # ratio to the printed constant stays within the 15 % this discrepancy spans.
    s = np.array([1.0, 30.0])
    v = 100 * A.threshold_strain("bcc", s, QP) / s ** (2 / 3)
    assert np.all(v < 100 * A.threshold_strain("sc", 1.0, QP))
    assert_allclose(v / 3.438e-3, 1.0, rtol=0.15)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("call,match", [
    (lambda: A.stiffness("hcp", 1.0), "kind must be one of"),
    (lambda: A.compliance("ct", 1.0), "kind must be one of"),
    (lambda: A.stiffness("sc", 0.0), "> 0"),
    (lambda: A.stiffness("sc", (1.0, -1.0, 1.0)), "> 0"),
    (lambda: A.stiffness("sc", (1.0, 2.0)), "three principal"),
    (lambda: A.stiffness("fcc", (1.0, 2.0, 1.0)), "isotropic"),
    (lambda: A.threshold_strain("fcc", 1.0), r"kind must be one of \['sc', 'bcc'\]"),
    (lambda: A.threshold_strain("sc", -1.0), "sigma0"),
    (lambda: A.sc_shear_strain(0.6, 1.0), "tau must lie"),
    (lambda: A.poisson_ratio("sc", 0.5), "nu_s"),
    (lambda: A.sc_wave_velocities(1.0, unit="ft/s"), "unit"),
    (lambda: A.normalized_gmax(0.0), "K must"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
