"""Regular cubic arrays of equal elastic rough spheres (report Chapter 5, Apps. A–B).

Incremental (very small strain) stiffness of the simple cubic (sc), body-centred
cubic (bcc) and face-centred cubic (fcc) arrays, their Poisson's ratio, threshold
strain, obliquity at failure and (sc) wave velocities.

Conventions
-----------
* Voigt order (11, 22, 33, 12, 13, 23); the strain vector holds *engineering*
  shear strains γ_ij = 2ε_ij, so the shear diagonal of :func:`stiffness` is the
  array's shear modulus G_array = dσ_ij/dγ_ij.  The report's Eqs. 19, 21 and 34
  are written against the tensor shear strain ε_ij (their S_1212 = 2·G_array).
* Compression positive.  ``stress`` is σ0 (isotropic) or the principal stresses
  (σ11, σ22, σ33) along the array's axes, in the unit of ``material.E``; the
  matrices come back in that unit.
* Contact laws for two equal spheres of radius R (§4.1; docs/conventions.md):
  a³ = 3(1−ν)NR/(8G), normal stiffness k_n = 2Ga/(1−ν), elastic tangential
  stiffness k_t = 4Ga/(2−ν) (Mindlin, also used on load reversal, report App. A.3
  footnote).  Every result below is independent of R.

Derivations (first principles) used where the report's OCR is misprinted or
approximate are stated in each docstring and checked in ``tests/test_arrays.py``.
"""
from __future__ import annotations

import math

import numpy as np

from skfem_granular.materials import QUARTZ_TABLE3, kgf_cm2_to_psi

KINDS = ("sc", "bcc", "fcc")

#: Porosity and void ratio of the arrays (report Table 1).
POROSITY = {"sc": 1.0 - math.pi / 6.0, "bcc": 1.0 - math.sqrt(3.0) * math.pi / 8.0,
            "fcc": 1.0 - math.pi / (3.0 * math.sqrt(2.0))}
VOID_RATIO = {k: n / (1.0 - n) for k, n in POROSITY.items()}
#: Coordination number (contacts per sphere), Table 1.
COORDINATION = {"sc": 6, "bcc": 8, "fcc": 12}

#: Density of quartz, g/cm³.
QUARTZ_DENSITY_G_CM3 = 2.65
#: 1 kgf/cm² in dyn/cm² (= 98 066.5 Pa).
DYN_CM2_PER_KGF_CM2 = 980665.0
#: Pascal per unit of the stress-unit labels a Material may carry.
PA_PER_STRESS_UNIT = {"kgf/cm²": 98066.5, "kgf/cm2": 98066.5, "psi": 6894.757293168,
                      "kPa": 1000.0, "Pa": 1.0, "MPa": 1.0e6}


# ----------------------------------------------------------------------------- input
def check_kind(kind, allowed=KINDS, name="kind"):
    """Return ``kind`` if it is one of ``allowed``, else raise ValueError."""
    if kind not in allowed:
        raise ValueError(f"{name} must be one of {list(allowed)}, got {kind!r}")
    return kind


def _positive(name, x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number > 0, got {x!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be finite and > 0 (compression positive), got {x!r}")
    return v


def principal_stresses(stress, name="stress"):
    """σ0 or (σ11, σ22, σ33) → array of the three principal stresses, all > 0."""
    a = np.asarray(stress, dtype=float)
    if a.ndim == 0:
        a = np.full(3, float(a))
    if a.shape != (3,):
        raise ValueError(f"{name} must be a scalar σ0 or three principal stresses "
                         f"(σ11, σ22, σ33), got shape {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ValueError(f"{name} components must be finite and > 0 (compression "
                         f"positive; a tensile array has no contact), got {a.tolist()}")
    return a


def _isotropic_value(kind, s):
    if not np.allclose(s, s[0], rtol=1e-12, atol=0.0):
        raise ValueError(f"stress for kind={kind!r} must be isotropic (scalar σ0 or three "
                         f"equal values): the report gives no closed form otherwise, got "
                         f"{s.tolist()}")
    return float(s[0])


# ----------------------------------------------------------------------------- sc
def sc_moduli(stress, material=QUARTZ_TABLE3):
    """Normal moduli D_i and shear moduli G_ij of the sc array (Eqs. 19–21, 22–23).

    Derivation (report §5.1, equilibrium and kinematics of the one-sphere cell):
    N_i = 4R²σ_ii, T_ij = 4R²σ_ij, ε_ii = α_i/(2R), γ_ij = (δ_ij + δ_ji)/(2R), so

    * D_i = dσ_ii/dε_ii = k_n(N_i)·2R/(4R²)
      = (3/2)^{1/3} (1−ν)^{−2/3} (σ_ii G²)^{1/3}            (Eqs. 19, 20, 22);
    * 1/G_ij = dγ_ij/dσ_ij = 2R [1/k_t(N_i) + 1/k_t(N_j)] (the two contacts are in
      series), G_ij = 2 (3/2)^{1/3} (1−ν)^{1/3} G^{2/3} /
      [(2−ν)(σ_ii^{−1/3} + σ_jj^{−1/3})].

    The printed Eq. 21 has 4 instead of 2 (it is written against ε_ij, like the
    S_1212 of Eq. 19) and σ11 where σ_ii is meant; Eq. 23 is this G_ij with
    G = E/(2(1+ν)), coefficient [3(1−ν)]^{1/3}/((2−ν)(1+ν)^{2/3}) (docs/conventions.md, misprints).

    Returns (D, Gm): D shape (3,), Gm shape (3, 3) with Gm[i, j] = G_ij (diagonal
    set to nan).
    """
    s = principal_stresses(stress)
    nu, G = material.nu, material.G
    D = (1.5 ** (1 / 3)) * (1 - nu) ** (-2 / 3) * np.cbrt(s * G * G)
    inv = s ** (-1.0 / 3.0)
    Gm = (2.0 * 1.5 ** (1 / 3) * (1 - nu) ** (1 / 3) * G ** (2 / 3)
          / ((2 - nu) * (inv[:, None] + inv[None, :])))
    np.fill_diagonal(Gm, np.nan)
    return D, Gm


def _sc_stiffness(s, material):
    D, Gm = sc_moduli(s, material)
    return np.diag([D[0], D[1], D[2], Gm[0, 1], Gm[0, 2], Gm[1, 2]])


# ----------------------------------------------------------------------------- bcc
def bcc_contact_forces(stress, R=1.0):
    """Normal N and tangential T force per contact of a bcc array (kgf if R in cm).

    Equilibrium of the one-sphere (Bravais) cell, volume per sphere
    V_p = 32R³/(3√3), σ = (1/(2V_p)) Σ_c f_c ⊗ 2R n_c over the 8 contacts along
    n = (±1, ±1, ±1)/√3.  For principal stresses along the cube axes the three
    mirror symmetries make all eight contacts equivalent and the problem
    determinate: f = (4R²/3)(s1σ11, s2σ22, s3σ33), hence

    N = 4R²σ_m/√3 (σ_m the mean stress; isotropic N0 = 4R²σ0/√3 as in B34), and
    T = (4R²/3)·|σ − σ_m I| (Frobenius norm of the deviator's diagonal).
    Triaxial σ22 = σ0 + σa: N = N0(1 + σa/(3σ0)) (A46), dT/dN = √2 (B12).
    """
    s = principal_stresses(stress)
    sm = s.mean()
    N = 4.0 * R * R * sm / math.sqrt(3.0)
    T = 4.0 * R * R / 3.0 * math.sqrt(float(np.sum((s - sm) ** 2)))
    return N, T


def bcc_compliance_terms(sigma_m, material):
    """(C1111, C1122, C_shear) of the bcc array at mean stress σ_m.

    Normal terms, report Eqs. 25–26 / A21, A23 with the prefactors of Appendix A
    (the printed Eqs. 25–26 drop the 1/3):
      C1111 = 2/(3√3) X [(1−ν)^{2/3} + (2−ν)/(1−ν)^{1/3}],
      C1122 = 1/(3√3) X [2(1−ν)^{2/3} − (2−ν)/(1−ν)^{1/3}],
      X = (4√3 G² σ_m)^{−1/3}.
    These follow exactly from the contact compliances C_n = 1/k_n (A18),
    C_t = 1/k_t (A19): C1111 = 2R(C_n + 2C_t)/(3√3), C1122 = 2R(C_n − C_t)/(3√3).

    Shear (engineering, dγ_12/dσ_12): derived here, not taken from Eq. 27.
    The bcc lattice has one sphere per primitive cell and, for the states above,
    all contacts have the same k_n, k_t; the affine displacement field with no
    sphere rotation then satisfies force and moment equilibrium of every sphere
    (Σ_c n×(εn) ∝ ε_kj e_ijk = 0 because Σ nn = (8/3)I), so it is the exact
    solution and G_array = √3(2k_n + k_t)/(12R).  The report (Eq. 27, A17, A25)
    instead distributes the face loads statically among the octants, giving
    dγ/dσ = 4R(2C_n + C_t)/(3√3) (series, a Reuss-type combination), printed as
    C1212 = (4/(3√3))X[(1−ν)^{2/3} + (2−ν)/(4(1−ν)^{1/3})] against ε_12
    (Eq. 27 prints 4/√3; A25 has 4/(3√3)); the two coincide for ν = 0 (k_t = k_n) and differ by 0.15 % for
    ν = 0.15.  Cross-anisotropic loading (Eqs. 28–30, A59–A61) is this result with
    σ0 replaced by σ_m = σ0 + σa/3.
    """
    nu, G = material.nu, material.G
    X = (4.0 * math.sqrt(3.0) * G * G * sigma_m) ** (-1.0 / 3.0)
    RCn = (1 - nu) ** (2 / 3) * X                     # R·C_n, Eq. A18
    RCt = (2 - nu) / (2.0 * (1 - nu) ** (1 / 3)) * X  # R·C_t, Eq. A19
    c11 = 2.0 / (3.0 * math.sqrt(3.0)) * (RCn + 2.0 * RCt)
    c12 = 2.0 / (3.0 * math.sqrt(3.0)) * (RCn - RCt)
    g = math.sqrt(3.0) / 12.0 * (2.0 / RCn + 1.0 / RCt)
    return c11, c12, 1.0 / g


def bcc_shear_compliance_report(sigma0, material=QUARTZ_TABLE3):
    """The report's bcc shear compliance (Eq. 27 / A25), engineering dγ/dσ.

    (8/(3√3)) X [(1−ν)^{2/3} + (2−ν)/(4(1−ν)^{1/3})], X = (4√3G²σ0)^{−1/3}: the
    static octant-load assumption of Appendix A; kept for comparison only.
    """
    nu, G = material.nu, material.G
    X = (4.0 * math.sqrt(3.0) * G * G * _positive("sigma0", sigma0)) ** (-1.0 / 3.0)
    return 8.0 / (3.0 * math.sqrt(3.0)) * X * ((1 - nu) ** (2 / 3)
                                               + (2 - nu) / (4.0 * (1 - nu) ** (1 / 3)))


def _bcc_compliance(s, material):
    N, T = bcc_contact_forces(s)
    if T > material.friction * N * (1.0 + 1e-12):
        raise ValueError(f"stress {s.tolist()} exceeds the bcc sliding limit T/N = "
                         f"{T / N:.4g} > f = {material.friction} (Eq. B31): the array "
                         f"has failed")
    c11, c12, cs = bcc_compliance_terms(float(s.mean()), material)
    C = np.zeros((6, 6))
    C[:3, :3] = c12
    C[[0, 1, 2], [0, 1, 2]] = c11
    C[[3, 4, 5], [3, 4, 5]] = cs
    return C


# ----------------------------------------------------------------------------- fcc
def fcc_moduli(sigma0, material=QUARTZ_TABLE3):
    """(S1111, S1122, G_array) of the fcc array under isotropic σ0 (Eqs. 32–34).

    B = [3G²σ0/(2(1−ν)²)]^{1/3}; S1111 = B(4−3ν)/(2−ν), S1122 = Bν/(2(2−ν)),
    engineering G_array = B(4−3ν)/(2(2−ν)).  The printed Eq. 34 (B(4−3ν)/(2−ν))
    is against ε_12, i.e. 2·G_array, as Eq. 19 for the sc array.
    Check (tests): the lattice sum over the 12 contacts n = (±1, ±1, 0)/√2…,
    V_p = 4√2R³, N = √2R²σ0, S = (4R²/(2V_p)) Σ [k_n nnnn + k_t(δ nn − nnnn)]
    gives S1111 = (k_n + k_t)/(√2R), S1122 = (k_n − k_t)/(2√2R),
    G = (k_n + k_t)/(2√2R) = the above (affine motion is exact: all contacts equal).
    """
    nu, G = material.nu, material.G
    B = (3.0 * G * G * sigma0 / (2.0 * (1 - nu) ** 2)) ** (1.0 / 3.0)
    return B * (4 - 3 * nu) / (2 - nu), B * nu / (2 * (2 - nu)), B * (4 - 3 * nu) / (2 * (2 - nu))


def _fcc_stiffness(s, material):
    s11, s12, g = fcc_moduli(_isotropic_value("fcc", s), material)
    S = np.zeros((6, 6))
    S[:3, :3] = s12
    S[[0, 1, 2], [0, 1, 2]] = s11
    S[[3, 4, 5], [3, 4, 5]] = g
    return S


# ----------------------------------------------------------------------------- API
def stiffness(kind, stress, material=QUARTZ_TABLE3):
    """Incremental 6×6 Voigt stiffness dσ = S dε of a regular array.

    kind : "sc" (any principal stresses, Eqs. 18–21), "bcc" (any principal
        stresses inside the sliding limit; depends only on the mean stress,
        Eqs. 24–30, A18–A62), "fcc" (isotropic only, Eqs. 31–35).
    stress : σ0 or (σ11, σ22, σ33) along the array axes, > 0, unit of material.E.
    Returns S in the unit of material.E, with engineering shear strains.
    """
    check_kind(kind)
    s = principal_stresses(stress)
    if kind == "sc":
        return _sc_stiffness(s, material)
    if kind == "bcc":
        return np.linalg.inv(_bcc_compliance(s, material))
    return _fcc_stiffness(s, material)


def compliance(kind, stress, material=QUARTZ_TABLE3):
    """Incremental 6×6 Voigt compliance dε = C dσ (engineering shear strains).

    sc: reciprocals of the diagonal (report §5.1); bcc: closed form of
    :func:`bcc_compliance_terms` (Eqs. 24–30); fcc: inverse of Eqs. 31–34.
    """
    check_kind(kind)
    s = principal_stresses(stress)
    if kind == "bcc":
        return _bcc_compliance(s, material)
    return np.linalg.inv(stiffness(kind, s, material))


def isotropic_moduli(kind, sigma0, material=QUARTZ_TABLE3):
    """(K, G) of an array under isotropic σ0: K = (S11 + 2S12)/3 (exact for cubic
    symmetry) and G = (S11 − S12 + 3S44)/5, the Voigt average over orientations
    (exact when the array is isotropic, i.e. ν_s = 0)."""
    S = stiffness(kind, _positive("sigma0", sigma0), material)
    return (S[0, 0] + 2 * S[0, 1]) / 3.0, (S[0, 0] - S[0, 1] + 3 * S[3, 3]) / 5.0


def poisson_ratio(kind, nu_s, material=QUARTZ_TABLE3):
    """Poisson's ratio ν = −dε22/dε11 of an array in uniaxial stress increment dσ11
    after isotropic loading, as a function of the spheres' ν_s (Fig. 32).

    From the compliance matrices: sc 0; bcc (r − 1)/(1 + 2r) with r = k_n/k_t =
    (2−ν_s)/(2(1−ν_s)) (A34); fcc ν_s/(8 − 5ν_s).  Independent of σ0 and G.
    Vectorised over ``nu_s``.
    """
    check_kind(kind)
    nus = np.asarray(nu_s, dtype=float)
    if np.any(~np.isfinite(nus)) or np.any(nus < -1.0) or np.any(nus >= 0.5):
        raise ValueError(f"nu_s must lie in [-1, 0.5), got {nu_s!r}")
    out = np.empty(nus.shape)
    for idx, v in np.ndenumerate(nus):
        C = compliance(kind, 1.0, material.with_(nu=float(v)))
        out[idx] = -C[1, 0] / C[0, 0] + 0.0
    return out if out.ndim else float(out)


# ------------------------------------------------------------------- failure / strain
def sc_shear_strain(tau, sigma0, material=QUARTZ_TABLE3):
    """Shear strain γ of the sc array in pure shear τ at constant σ0 (Eq. B2).

    γ = (δ_12 + δ_21)/(2R) = δ/R with Mindlin's δ = 3(2−ν)fN/(8Ga)[1 − (1 −
    T/(fN))^{2/3}], N = 4R²σ0, T = 4R²τ:
    γ = 3(2−ν)f/(1−ν)^{1/3} (σ0²/(12G²))^{1/3} [1 − (1 − τ/(fσ0))^{2/3}].
    Valid for 0 ≤ τ ≤ fσ0 (failure at τ* = fσ0, Eq. B3).  Vectorised over τ.
    """
    s0 = _positive("sigma0", sigma0)
    nu, G, f = material.nu, material.G, material.friction
    t = np.asarray(tau, dtype=float)
    if np.any(t < 0) or np.any(t > f * s0 * (1 + 1e-12)):
        raise ValueError(f"tau must lie in [0, f·sigma0] = [0, {f * s0:g}], got {tau!r}")
    x = np.clip(1.0 - t / (f * s0), 0.0, None)
    return 3 * (2 - nu) * f / (1 - nu) ** (1 / 3) * (s0 * s0 / (12 * G * G)) ** (1 / 3) * (1 - x ** (2 / 3))


def bcc_triaxial_strain(sigma_a, sigma0, material=QUARTZ_TABLE3):
    """Axial strain ε22 of the bcc array as σ22 rises from σ0 to σ0 + σa (σ11 = σ33 = σ0).

    First-principles form of Eqs. B20–B30 (digest: B16 and B28 disagree, B26's
    "8" is β).  Per contact (all 8 equivalent): N = N0(1 + σa/(3σ0)),
    T = N0(√2/3)σa/σ0, so dT/dN = β = √2 > f.  Mindlin–Deresiewicz for N and T
    rising together with β > f: stick radius c with f·[N(a) − N(c)] = T, i.e.
    N(c) = N0[1 + σa/(3σ0) − √2σa/(3fσ0)], and the relative tangential
    displacement δ = (2−ν)f(a² − c²)/((1−ν)R) (identical to B26 with 8 → β);
    approach α − α0 = 2(a² − a0²)/R (Hertz).  The affine kinematics of the cell
    (the symmetry forbids sphere rotations) give ε22 = α/(2R) + δ/(√2R): the
    contact's tangent direction (−1, 2, −1)/√6 has component 2/√6 on x2, the same
    projection the report uses for the forces (A3).  Hence, with
    (a0/R)² = (1−ν)^{2/3}(3σ0²/(4G²))^{1/3} = √3(1−ν)^{2/3}(σ0²/(4√3G²))^{1/3},

    ε22 = (a0/R)² { [r^{2/3} − 1] + (2−ν)f/(√2(1−ν)) [r^{2/3} − q^{2/3}] },
    r = 1 + σa/(3σ0), q = max(0, r − √2σa/(3fσ0)).

    The report's B29–B30 carry 3√2/4 instead of √3/√2 (= 1.2247) on the tangential
    term.  Valid for 0 ≤ σa ≤ σa_f = 3fσ0/(√2 − f) (B39 corrected); vectorised
    over σa.
    """
    s0 = _positive("sigma0", sigma0)
    nu, G, f = material.nu, material.G, material.friction
    sa = np.asarray(sigma_a, dtype=float)
    saf = math.inf if f >= math.sqrt(2) else 3 * f * s0 / (math.sqrt(2) - f)
    if np.any(sa < 0) or np.any(sa > saf * (1 + 1e-12)):
        raise ValueError(f"sigma_a must lie in [0, 3f·sigma0/(√2−f)] = [0, {saf:g}], got {sigma_a!r}")
    a0R2 = (1 - nu) ** (2 / 3) * (3 * s0 * s0 / (4 * G * G)) ** (1 / 3)
    r = 1 + sa / (3 * s0)
    q = np.clip(r - math.sqrt(2) * sa / (3 * f * s0), 0.0, None) if f > 0 else np.zeros_like(r)
    return a0R2 * ((r ** (2 / 3) - 1) + (2 - nu) * f / (math.sqrt(2) * (1 - nu)) * (r ** (2 / 3) - q ** (2 / 3)))


def threshold_strain(kind, sigma0, material=QUARTZ_TABLE3):
    """Threshold (failure) strain of an array, as a fraction (not percent).

    sc: shear strain at τ = fσ0 in pure shear (Eq. B4)
        γ_t = 3(2−ν)f/(1−ν)^{1/3} (σ0²/(12G²))^{1/3};
        Table 3 quartz: 4.51e-5·σ0^{2/3} (σ0 in psi) = the report's
        4.5e-3 % (Eq. B5; §5.1 says "inch/inch", a misprint for percent).
    bcc: axial strain ε22 at triaxial failure, :func:`bcc_triaxial_strain` at
        σa_f = 3fσ0/(√2 − f) (where the stick radius vanishes):
        ε22f = (a0/R)²{[r^{2/3} − 1] + (2−ν)f r^{2/3}/(√2(1−ν))}, r = √2/(√2 − f);
        Table 3 quartz: 3.93e-5·σ0^{2/3} (psi), against the printed 3.438e-3 %
        (Eq. B42), which does not follow from B30/B41 either (see the report
        notes in the module tests).
    fcc: not available (Brauns & Leussink's B49 holds only in the 8-contact
        range and is not re-derived here) → ValueError.
    sigma0 in the unit of material.E; vectorised over sigma0.
    """
    check_kind(kind, ("sc", "bcc"))
    s0 = np.asarray(sigma0, dtype=float)
    if np.any(~np.isfinite(s0)) or np.any(s0 <= 0):
        raise ValueError(f"sigma0 must be finite and > 0, got {sigma0!r}")
    nu, G, f = material.nu, material.G, material.friction
    if kind == "sc":
        return 3 * (2 - nu) * f / (1 - nu) ** (1 / 3) * (s0 * s0 / (12 * G * G)) ** (1 / 3)
    if f >= math.sqrt(2):
        return np.full(s0.shape, math.inf) if s0.ndim else math.inf
    r = math.sqrt(2) / (math.sqrt(2) - f)
    a0R2 = (1 - nu) ** (2 / 3) * (3 * s0 * s0 / (4 * G * G)) ** (1 / 3)
    return a0R2 * ((r ** (2 / 3) - 1) + (2 - nu) * f / (math.sqrt(2) * (1 - nu)) * r ** (2 / 3))


def failure_obliquity(kind, friction):
    """Obliquity σ_major/σ0 at failure in triaxial compression vs f (Fig. 33).

    sc: loaded along a face diagonal [110] (report §5.5, Deresiewicz 1959): in the
        array axes σ11 = σ22 = (σ1 + σ0)/2, σ12 = (σ1 − σ0)/2, sliding when
        σ12/σ11 = f → (1 + f)/(1 − f) (derived here).
    bcc: T/N = √2σa/(3σ0 + σa) = f → 1 + 3f/(√2 − f) (B39–B40; the printed B39
        "3f/(2 − f)" is a misprint).
    fcc: 2(1 + f)/(1 − f) (B50, Brauns & Leussink 1970).
    Returns inf where the array never slides (f ≥ 1, or f ≥ √2 for bcc).
    Vectorised over ``friction``.
    """
    check_kind(kind)
    f = np.asarray(friction, dtype=float)
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ValueError(f"friction must be finite and >= 0, got {friction!r}")
    with np.errstate(divide="ignore", invalid="ignore"):
        if kind == "sc":
            out = np.where(f < 1, (1 + f) / (1 - f), np.inf)
        elif kind == "bcc":
            out = np.where(f < math.sqrt(2), 1 + 3 * f / (math.sqrt(2) - f), np.inf)
        else:
            out = np.where(f < 1, 2 * (1 + f) / (1 - f), np.inf)
    return out if out.ndim else float(out)


def mohr_coulomb_obliquity(friction):
    """(1 + sin φ)/(1 − sin φ) with tan φ = f (§5.5), vectorised."""
    f = np.asarray(friction, dtype=float)
    s = np.sin(np.arctan(f))
    return (1 + s) / (1 - s)


# ------------------------------------------------------------------------ waves (sc)
def stress_unit_in_pa(material):
    """Pascal per unit of ``material.stress_unit`` (kgf/cm², psi, kPa, Pa, MPa)."""
    try:
        return PA_PER_STRESS_UNIT[material.stress_unit]
    except KeyError:
        raise ValueError(f"material.stress_unit must be one of {list(PA_PER_STRESS_UNIT)}, "
                         f"got {material.stress_unit!r}") from None


def sc_wave_velocities(stress, material=QUARTZ_TABLE3, density=QUARTZ_DENSITY_G_CM3,
                       unit="m/s"):
    """P- and S-wave velocities of the sc array along its axes (Eqs. 22–23).

    V_p,i = (D_i/ρ)^{1/2} (propagation along i; D_i depends on σ_ii only) and
    V_s,ij = (G_ij/ρ)^{1/2} (propagation i, polarisation j; symmetric; depends on
    σ_ii and σ_jj only).  ρ = ρ_s(1 − n_sc) = ρ_s·π/6 is the array's bulk density,
    ``density`` = ρ_s of the spheres in g/cm³ (quartz 2.65).  The moduli are
    converted to dyn/cm² from material.stress_unit (1 kgf/cm² = 980 665 dyn/cm²),
    so V = sqrt(M[dyn/cm²]/ρ[g/cm³]) in cm/s; ``unit`` "m/s" (default) or "cm/s".
    (Check against §5.5: bcc-like moduli give V_s ≈ 1 800 ft/s at 30 psi with
    this bulk density, not with ρ_s.)

    Returns (vp, vs): vp shape (3,), vs shape (3, 3) (diagonal nan).
    """
    if unit not in ("m/s", "cm/s"):
        raise ValueError(f"unit must be 'm/s' or 'cm/s', got {unit!r}")
    rho_s = _positive("density", density)
    D, Gm = sc_moduli(stress, material)
    to_dyn = stress_unit_in_pa(material) * 10.0           # 1 Pa = 10 dyn/cm²
    rho = rho_s * (1.0 - POROSITY["sc"])
    scale = 1.0 if unit == "cm/s" else 0.01
    return np.sqrt(D * to_dyn / rho) * scale, np.sqrt(Gm * to_dyn / rho) * scale


def normalized_gmax(K, exponent=0.5):
    """Normalised Ĝ(K) = 2K^{m/2}/(1 + K^m) of Fig. 30 (§5.1).

    From G_max = M σ_i^m σ_j^m/(σ_i^m + σ_j^m) (Eq. 23 with m = 1/3; the report's
    empirical modification m = 0.5, the default), K = σ_v/σ_h, normalised by
    its value N σ_v^{m/2} σ_h^{m/2} with N = M/2; Ĝ(1) = 1.  Vectorised over K > 0.
    """
    k = np.asarray(K, dtype=float)
    if np.any(~np.isfinite(k)) or np.any(k <= 0):
        raise ValueError(f"K must be finite and > 0, got {K!r}")
    return 2 * k ** (exponent / 2) / (1 + k ** exponent)


def psi_material(material=QUARTZ_TABLE3):
    """Helper: the same material with E expressed in psi (stress_unit 'psi')."""
    if material.stress_unit == "psi":
        return material
    if material.stress_unit not in ("kgf/cm²", "kgf/cm2"):
        raise ValueError(f"cannot convert stress unit {material.stress_unit!r} to psi")
    return material.with_(E=kgf_cm2_to_psi(material.E), stress_unit="psi")


__all__ = [
    "KINDS", "POROSITY", "VOID_RATIO", "COORDINATION", "QUARTZ_DENSITY_G_CM3",
    "DYN_CM2_PER_KGF_CM2", "stiffness", "compliance", "isotropic_moduli", "sc_moduli",
    "fcc_moduli", "bcc_contact_forces", "bcc_compliance_terms",
    "bcc_shear_compliance_report", "poisson_ratio", "threshold_strain",
    "sc_shear_strain", "bcc_triaxial_strain", "failure_obliquity",
    "mohr_coulomb_obliquity", "sc_wave_velocities", "normalized_gmax",
    "psi_material",
]
