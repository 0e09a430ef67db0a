"""Self-consistent random packing (Chapter 6): phase fractions, G*, K*, bounds."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from skfem_granular import QUARTZ_TABLE3, Material
from skfem_granular.packings import regular_arrays as A
from skfem_granular.packings import self_consistent as scm
from skfem_granular.materials import KPA_PER_KGF_CM2, PSI_PER_KGF_CM2

QP = A.psi_material(QUARTZ_TABLE3)


# --------------------------------------------------------------- Shahinpoor density
@pytest.mark.parametrize("lam", [-25.0, -3.0, 0.0, 1e-9, 3.1, 40.0])
def test_density_normalised_and_transformed(lam):
    one_e = quad(lambda e: scm.void_ratio_density(e, lam), scm.E_MIN, scm.E_MAX)[0]
    one_n = quad(lambda n: scm.porosity_density(n, lam), scm.N_MIN, scm.N_MAX)[0]
    mean_n = quad(lambda n: n * scm.porosity_density(n, lam), scm.N_MIN, scm.N_MAX)[0]
    # adaptive quadrature of smooth densities: 1e-8 is far above its error
    assert one_e == pytest.approx(1.0, abs=1e-8)
    assert one_n == pytest.approx(1.0, abs=1e-8)
    assert scm.mean_porosity(lam) == pytest.approx(mean_n, abs=1e-8)


@pytest.mark.parametrize("lam", [-8.0, 0.5, 3.7, 12.0])
def test_mean_void_ratio_is_eq54(lam):
    a, b = scm.E_MIN, scm.E_MAX
    eq54 = 1 / lam + (a * math.exp(-lam * a) - b * math.exp(-lam * b)) / (math.exp(-lam * a) - math.exp(-lam * b))
    assert scm.mean_void_ratio(lam) == pytest.approx(eq54, rel=1e-12)
    assert scm.solve_lambda(scm.mean_void_ratio(lam), "void_ratio") == pytest.approx(lam, rel=1e-8)


def test_phase_fractions_against_report():
    # Report §6.2, n̄ = 0.35: (0.1934, 0.5921, 0.2143).  The discretisation rule is
    # not stated; ours (λ from the mean porosity, cuts at void-ratio midpoints
    # between the phases) reproduces bcc to 1e-4 and sc/fcc within 0.0055, so the
    # tolerance is 0.006 (0.002 for bcc).  A rule with λ from ē = 0.54 misses sc
    # by 0.02 and fails this test.
    c = scm.phase_fractions(0.35)
    assert sum(c) == pytest.approx(1.0, abs=1e-12)
    assert_allclose(c, (0.1934, 0.5921, 0.2143), atol=0.006)
    assert c[1] == pytest.approx(0.5921, abs=0.002)


def test_phase_fractions_limits_and_monotone():
    assert_allclose(scm.phase_fractions(scm.N_MIN), (0, 0, 1), atol=1e-12)
    assert_allclose(scm.phase_fractions(scm.N_MAX), (1, 0, 0), atol=1e-12)
    assert_allclose(scm.phase_fractions(0.2595), (0, 0, 1), atol=1e-12)   # Table 1 rounding
    ns = np.linspace(0.27, 0.47, 9)
    c = np.array([scm.phase_fractions(n) for n in ns])
    assert np.all(np.diff(c[:, 0]) > 0) and np.all(np.diff(c[:, 2]) < 0)


# ------------------------------------------------------------- self-consistent
def test_sc_equations_satisfied_and_stress_average():
    r = scm.self_consistent(0.54, 10.0, QP)
    c = np.array(r["fractions"])
    Ki, Gi, K, G, a, b = r["phase_K"], r["phase_G"], r["K"], r["G"], r["alpha"], r["beta"]
    assert np.sum(c / (1 + b * (Gi / G - 1))) == pytest.approx(1.0, abs=1e-10)      # Eq. 57
    assert np.sum(c / (1 + a * (Ki / K - 1))) == pytest.approx(1.0, abs=1e-10)      # Eq. 58
    assert r["nu"] == pytest.approx((3 * K - 2 * G) / (6 * K + 2 * G), abs=1e-10)   # Eq. 61
    sig = r["phase_pressure"]
    assert_allclose(sig, 10.0 * (Ki / K) / (1 + a * (Ki / K - 1)), rtol=1e-10)      # Eq. 55
    assert np.dot(c, sig) == pytest.approx(10.0, rel=1e-10)         # Σ c_i σ_i = σ0
    # phase moduli are those of the arrays (ν_s = 0, G_s kept) at their own pressure
    m0 = Material.from_G(QP.G, 0.0, QP.friction)
    for i, kind in enumerate(scm.PHASES):
        assert Ki[i] == pytest.approx(A.isotropic_moduli(kind, sig[i], m0)[0], rel=1e-10)


def test_single_phase_limits():
    m0 = Material.from_G(QP.G, 0.0, QP.friction)
    for e, kind in ((scm.E_MIN, "fcc"), (scm.E_MAX, "sc")):
        G, K = scm.effective_moduli(e, 5.0, QP)
        Kp, Gp = A.isotropic_moduli(kind, 5.0, m0)
        assert G == pytest.approx(Gp, rel=1e-9) and K == pytest.approx(Kp, rel=1e-9)


def test_cube_root_scaling_and_units():
    G1, K1 = scm.effective_moduli(0.58, 1.0, QP)
    G8, K8 = scm.effective_moduli(0.58, 8.0, QP)
    assert G8 == pytest.approx(2 * G1, rel=1e-10) and K8 == pytest.approx(2 * K1, rel=1e-10)
    # same physics in kgf/cm²: G*(σ0) converts like a stress
    Gk, _ = scm.effective_moduli(0.58, 1.0 / PSI_PER_KGF_CM2, QUARTZ_TABLE3)
    assert Gk * PSI_PER_KGF_CM2 == pytest.approx(G1, rel=1e-9)


def test_estimate_between_voigt_and_reuss_everywhere():
    es = np.linspace(scm.E_MIN, scm.E_MAX, 13)
    s0 = np.logspace(-2, 3, 6)                          # 0.01 … 1000 psi
    for e in es:
        r = scm.self_consistent(e, s0, QP)
        for q in ("G", "K"):
            v, lo, hi = r[q], r[f"reuss_{q}"], r[f"voigt_{q}"]
            assert np.all(np.isfinite(v)) and np.all(v > 0)
            assert np.all(lo <= v * (1 + 1e-10)) and np.all(v <= hi * (1 + 1e-10))


def test_stiffer_when_denser():
    G = [scm.effective_moduli(e, 10.0, QP)[0] for e in (0.46, 0.54, 0.58)]
    assert G[0] > G[1] > G[2]


def test_volumetric_strain_is_integral_of_compliance():
    s0 = 20.0
    integral = quad(lambda s: 1.0 / scm.effective_moduli(0.54, s, QP)[1], 0, s0)[0]
    assert scm.volumetric_strain(0.54, s0, QP) == pytest.approx(integral, rel=1e-6)


# ------------------------------------------------------------- Hardin–Richart
def test_hardin_richart_units():
    g_psi = scm.hardin_richart_G(0.54, PSI_PER_KGF_CM2, "psi")
    g_kgf = scm.hardin_richart_G(0.54, 1.0, "kgf/cm²")
    assert g_kgf * PSI_PER_KGF_CM2 == pytest.approx(g_psi, rel=1e-12)
    g_kpa = scm.hardin_richart_G(0.54, KPA_PER_KGF_CM2, "kPa")
    assert g_kpa == pytest.approx(g_kgf * KPA_PER_KGF_CM2, rel=1e-12)
    # G ∝ σ0^{0.5}
    assert scm.hardin_richart_G(0.54, 40.0, "psi") == pytest.approx(2 * scm.hardin_richart_G(0.54, 10.0, "psi"))


def test_model_stiffer_than_uncycled_sand_as_reported():
    # §6.3: the model is "up to 3.5 times stiffer" than virgin sand (Hardin–Black /
    # Hardin–Richart).  In the range of practical interest (5–15 psi, §5.1) the
    # ratio must be of that order: we accept 2.5–4.5 at 10 psi for the three e.
    from skfem_granular.figures.arrays import model_to_correlation_ratio
    for e in (0.46, 0.54, 0.58):
        assert 2.5 < model_to_correlation_ratio(e, 10.0) < 4.5


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("call,match", [
    (lambda: scm.effective_moduli(0.30, 1.0), r"void_ratio must lie in \[e_fcc, e_sc\]"),
    (lambda: scm.effective_moduli(0.95, 1.0), r"void_ratio must lie in \[e_fcc, e_sc\]"),
    (lambda: scm.effective_moduli(0.54, 0.0), "sigma0 must be finite and > 0"),
    (lambda: scm.effective_moduli(0.54, [1.0, -2.0]), "sigma0"),
    (lambda: scm.phase_fractions(0.5), r"porosity must lie in \[n_fcc, n_sc\]"),
    (lambda: scm.solve_lambda(0.5, "density"), "variable"),
    (lambda: scm.hardin_richart_G(0.54, 1.0, "bar"), "stress_unit"),
    (lambda: scm.hardin_richart_G(2.5, 1.0, "psi"), "void_ratio"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_figures_written(tmp_path):
    from skfem_granular.figures.arrays import write_array_figures, write_scm_figures
    paths = write_array_figures(tmp_path / "a")
    p2, info = write_scm_figures(tmp_path / "b", verbose=False)
    for p in paths + p2:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert len(paths) == 4 and len(p2) == 4
    assert set(info["ratio"]) == {0.46, 0.54, 0.58}
