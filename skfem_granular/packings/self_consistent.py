"""Random packing of equal spheres as a three-phase self-consistent medium (Chapter 6).

The packing is a random mixture of zones of sc, bcc and fcc arrays (spheres with
ν_s = 0, so each zone is isotropic).  The volume fractions come from Shahinpoor's
void-ratio density (Eqs. 53–54) transformed to porosity and cut into three
segments (Fig. 40); G* and K* follow from the Hill–Budiansky self-consistent
scheme with spherical inclusions and the zone pressures of Eqs. 55–56
(Eqs. 57–61).  Stresses and moduli are in the unit of ``material.E``.
"""
from __future__ import annotations

import math

import numpy as np

from skfem_granular.packings import regular_arrays as arrays
from skfem_granular.materials import QUARTZ_TABLE3, Material, kgf_cm2_to_psi, KPA_PER_KGF_CM2

PHASES = ("sc", "bcc", "fcc")
#: Porosities the report assigns to the three phases (§6.2).
PHASE_POROSITY = {"sc": 0.48, "bcc": 0.32, "fcc": 0.26}
#: Limits of the void-ratio density: the fcc and sc arrays (Table 1).
E_MIN = arrays.VOID_RATIO["fcc"]      # 0.3504
E_MAX = arrays.VOID_RATIO["sc"]       # 0.9099
N_MIN = arrays.POROSITY["fcc"]        # 0.2595
N_MAX = arrays.POROSITY["sc"]         # 0.4764

#: Inputs up to 1e-4 outside the exact limits (the report prints 0.3504, 0.9098,
#: 0.2595, 0.4764) are accepted and clamped to the limit.
_TOL_LIMIT = 1e-4
_X_LIM = 600.0          # |λΔ| beyond which the density is a point mass at a limit


# ------------------------------------------------------------------ input checks
def check_void_ratio(e, name="void_ratio"):
    """Void ratio within [e_fcc, e_sc] = [0.3505, 0.9099]."""
    try:
        v = float(e)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number in [{E_MIN:.4f}, {E_MAX:.4f}], got {e!r}") from None
    if not (E_MIN - _TOL_LIMIT <= v <= E_MAX + _TOL_LIMIT):
        raise ValueError(f"{name} must lie in [e_fcc, e_sc] = [{E_MIN:.4f}, {E_MAX:.4f}], got {e!r}")
    return min(max(v, E_MIN), E_MAX)


def check_porosity(n, name="porosity"):
    """Porosity within [n_fcc, n_sc] = [0.2595, 0.4764]."""
    try:
        v = float(n)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number in [{N_MIN:.4f}, {N_MAX:.4f}], got {n!r}") from None
    if not (N_MIN - _TOL_LIMIT <= v <= N_MAX + _TOL_LIMIT):
        raise ValueError(f"{name} must lie in [n_fcc, n_sc] = [{N_MIN:.4f}, {N_MAX:.4f}], got {n!r}")
    return min(max(v, N_MIN), N_MAX)


def _check_sigma0(sigma0):
    s = np.asarray(sigma0, dtype=float)
    if s.size == 0 or np.any(~np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"sigma0 must be finite and > 0, got {sigma0!r}")
    return s


# --------------------------------------------------------- Shahinpoor density
def void_ratio_density(e, lam, e_min=E_MIN, e_max=E_MAX):
    """Shahinpoor's p(e) = λ exp(−λe)/[exp(−λe_min) − exp(−λe_max)] (Eq. 53).

    Written in the overflow-free form λ exp(−λ(e − e_min))/(−expm1(−λΔ)), with the
    uniform density 1/Δ at λ = 0.  Zero outside [e_min, e_max].  Vectorised over e.
    """
    e = np.asarray(e, dtype=float)
    d = e_max - e_min
    inside = (e >= e_min) & (e <= e_max)
    if abs(lam * d) < 1e-12:
        p = np.full(e.shape, 1.0 / d)
    elif lam > 0:
        p = lam * np.exp(-lam * (e - e_min)) / (-np.expm1(-lam * d))
    else:
        p = lam * np.exp(-lam * (e - e_max)) / np.expm1(lam * d)
    return np.where(inside, p, 0.0)


def porosity_density(n, lam):
    """p(n) = |de/dn| p(e) with e = n/(1 − n), de/dn = 1/(1 − n)² (§6.2)."""
    n = np.asarray(n, dtype=float)
    return void_ratio_density(n / (1.0 - n), lam) / (1.0 - n) ** 2


def _mean_unit(x):
    """Mean of u ∈ [0, 1] under density ∝ exp(−x u): 1/x − 1/(e^x − 1)."""
    if abs(x) < 1e-6:
        return 0.5 - x / 12.0
    if x < 0:
        return 1.0 - _mean_unit(-x)
    return 1.0 / x - 1.0 / math.expm1(x)


def mean_void_ratio(lam):
    """ē of Eq. 54 as a function of λ (stable form)."""
    d = E_MAX - E_MIN
    return E_MIN + d * _mean_unit(lam * d)


def mean_porosity(lam):
    """Mean of p(n), ∫ n p(n) dn = ∫ e/(1+e) p(e) de (adaptive quadrature).

    Integrated over u = (e − e_min)/Δ with the overflow-free weight
    x e^{−xu}/(1 − e^{−x}) (x = λΔ; mirrored for x < 0), with a break point at
    the decay length 1/|x| so that strongly skewed densities are resolved.
    """
    from scipy.integrate import quad   # scipy.integrate/optimize: 0.3 s to import, only here
    d = E_MAX - E_MIN
    x = lam * d
    n_of = lambda u: (E_MIN + d * u) / (1.0 + E_MIN + d * u)
    if abs(x) < 1e-9:
        return quad(n_of, 0.0, 1.0, epsabs=1e-13, epsrel=1e-12)[0]
    ax = abs(x)
    z = -math.expm1(-ax)
    if x > 0:
        w = lambda u: ax * math.exp(-ax * u) / z
        pts = [min(1.0 / ax, 0.5)]
    else:
        w = lambda u: ax * math.exp(-ax * (1.0 - u)) / z
        pts = [max(1.0 - 1.0 / ax, 0.5)]
    return quad(lambda u: w(u) * n_of(u), 0.0, 1.0, points=pts, limit=200,
                epsabs=1e-13, epsrel=1e-12)[0]


def solve_lambda(mean, variable="porosity"):
    """λ of Eq. 53 such that the mean porosity (default) or mean void ratio equals ``mean``.

    The mean is monotone decreasing in λ; brentq on x = λΔ ∈ [−600, 600].  Returns
    ±inf at (or beyond the resolution of) the limits e_fcc / e_sc.
    """
    from scipy.optimize import brentq
    d = E_MAX - E_MIN
    if variable == "porosity":
        m = check_porosity(mean, "mean porosity")
        fun = lambda x: mean_porosity(x / d) - m
    elif variable == "void_ratio":
        m = check_void_ratio(mean, "mean void ratio")
        fun = lambda x: mean_void_ratio(x / d) - m
    else:
        raise ValueError(f"variable must be 'porosity' or 'void_ratio', got {variable!r}")
    lo, hi = fun(-_X_LIM), fun(_X_LIM)
    if lo <= 0:
        return -math.inf
    if hi >= 0:
        return math.inf
    return brentq(fun, -_X_LIM, _X_LIM, xtol=1e-12, rtol=1e-14) / d


def _cdf_e(e, lam):
    d = E_MAX - E_MIN
    x = lam * d
    u = np.clip((np.asarray(e, dtype=float) - E_MIN) / d, 0.0, 1.0)
    if math.isinf(x):
        return np.where(u >= 1.0, 1.0, 0.0) if x < 0 else np.where(u > 0.0, 1.0, 0.0)
    if abs(x) < 1e-9:
        return u
    if x > 0:
        return np.expm1(-x * u) / math.expm1(-x)
    return 1.0 - np.expm1(x * (1.0 - u)) / math.expm1(x)


#: Segment boundaries (void ratio): midpoints of the phases' void ratios
#: n/(1−n) for n = 0.26, 0.32, 0.48, i.e. e = 0.4110 and 0.6968.
_E_PHASE = {k: n / (1.0 - n) for k, n in PHASE_POROSITY.items()}
SEGMENT_BOUNDS_E = (0.5 * (_E_PHASE["fcc"] + _E_PHASE["bcc"]),
                    0.5 * (_E_PHASE["bcc"] + _E_PHASE["sc"]))


def phase_fractions(porosity):
    """Volume fractions (c_sc, c_bcc, c_fcc) of a packing of macroscopic porosity n̄.

    Rule (the report does not state it; Fig. 40): λ of Shahinpoor's density
    (Eq. 53, on [e_fcc, e_sc] = [0.3505, 0.9099]) is chosen so that the mean of
    the porosity density p(n) equals n̄ (§6.2: "the mean of the porosity
    distribution coincides with the macroscopic porosity"); p(n) is then cut into
    three segments at the midpoints, in void ratio, between the phases'
    e = n/(1−n) for n = 0.48, 0.32, 0.26 (boundaries e = 0.4110, 0.6968, i.e.
    n = 0.2912, 0.4107), and c_i is the probability of each segment.

    For n̄ = 0.35 this gives (0.1988, 0.5922, 0.2090) against the report's
    (0.1934, 0.5921, 0.2143): bcc to 1e-4, sc and fcc within 0.0055.  No simple
    rule tried (λ from ē = 0.54 or from n̄; cuts at midpoints in n or e; limits
    0.2595/0.4764 or 0.26/0.48) reproduces all three to three decimals; the
    printed set has Σc_i n_i = 0.338 rather than 0.35, and the exact cut points
    for it (with this λ) would be e = 0.4126 and 0.7011.
    """
    n = check_porosity(porosity)
    lam = solve_lambda(n, "porosity")
    F1, F2 = _cdf_e(np.array(SEGMENT_BOUNDS_E), lam)
    return float(1.0 - F2), float(F2 - F1), float(F1)


# ------------------------------------------------------------ self-consistent
def _phase_coefficients(material, nu_s):
    """k_i, g_i: phase K and G at pressure σ0 divided by M0 = (σ0 G_s²)^{1/3}."""
    m = Material.from_G(material.G, nu_s, material.friction, name=material.name,
                        stress_unit=material.stress_unit)
    M0 = (material.G ** 2) ** (1.0 / 3.0)          # σ0 = 1
    k, g = [], []
    for kind in PHASES:
        K, G = arrays.isotropic_moduli(kind, 1.0, m)
        k.append(K / M0)
        g.append(G / M0)
    return np.array(k), np.array(g)


def _alpha(nu):
    return (1 + nu) / (3 * (1 - nu))                    # Eq. 59


def _beta(nu):
    return 2 * (4 - 5 * nu) / (15 * (1 - nu))           # Eq. 60


def _phase_s(u, alpha, k):
    """s_i = (σ_i/σ0)^{1/3} from Eq. 56 with K_i = k_i s_i (scaled):
    α k s³ + u(1−α)s² − k = 0, the unique root in (0, α^{−1/3}]."""
    from scipy.optimize import brentq
    out = np.empty_like(k)
    for i, ki in enumerate(k):
        f = lambda s: alpha * ki * s ** 3 + u * (1 - alpha) * s * s - ki
        out[i] = brentq(f, 0.0, alpha ** (-1.0 / 3.0) * (1 + 1e-12), xtol=1e-15, rtol=1e-14)
    return out


def _solve_scaled(c, k, g, tol=1e-13):
    """Scaled SC solution (u = K*/M0, v = G*/M0, s_i, ν*) for fractions c."""
    from scipy.optimize import brentq
    mask = c > 0
    c, k, g = c[mask], k[mask], g[mask]

    def inner(nu):
        a, b = _alpha(nu), _beta(nu)
        # bulk: Σ c_i u s_i²/k_i = 1 (Eq. 58 ⇔ Σ c_i σ_i = σ0), increasing in u
        F = lambda u: float(np.dot(c, u * _phase_s(u, a, k) ** 2 / k)) - 1.0
        lo, hi = 0.5 * k.min(), 2.0 * k.max()
        while F(lo) > 0:
            lo *= 0.5
        while F(hi) < 0:
            hi *= 2.0
        u = brentq(F, lo, hi, xtol=1e-15, rtol=tol)
        s = _phase_s(u, a, k)
        gi = g * s
        # shear: Σ c_i/(1 + β(G_i/G* − 1)) = 1 (Eq. 57), root in [min G_i, max G_i]
        H = lambda v: float(np.sum(c / (1 + b * (gi / v - 1)))) - 1.0
        if gi.max() - gi.min() <= 1e-14 * gi.max():
            v = float(gi[0])
        else:
            v = brentq(H, gi.min(), gi.max(), xtol=1e-15, rtol=tol)
        return u, v, s

    def phi(nu):
        u, v, _ = inner(nu)
        return (3 * u - 2 * v) / (6 * u + 2 * v) - nu        # Eq. 61

    nu = brentq(phi, -0.9, 0.49, xtol=1e-14, rtol=tol)
    u, v, s = inner(nu)
    s_full = np.full(mask.shape, np.nan)
    s_full[mask] = s
    return u, v, s_full, nu


def self_consistent(void_ratio, sigma0, material=QUARTZ_TABLE3, nu_s=0.0):
    """Full self-consistent solution (Eqs. 55–61) for one void ratio.

    The packing's macroscopic porosity is n̄ = e/(1+e) and its phase fractions
    come from :func:`phase_fractions`.  Phase moduli K_i(σ_i), G_i(σ_i) are the
    incremental moduli of the arrays (Eqs. 18–19 sc, 24–27 bcc, 31–35 fcc — the
    report's "Eqs. 10, 16 and 23" is a misprint) at the phase pressure σ_i of
    Eq. 55, σ_i = σ0 (K_i/K*)/(1 + α*(K_i/K* − 1)), with ν_s = ``nu_s`` (report:
    0) and the spheres' shear modulus G_s = material.G kept (Table 3 quartz:
    4.783e6 psi).  Using tangent or secant moduli in Eq. 55 gives the same σ_i,
    as both are proportional to σ^{1/3} with one common factor.

    Because every phase modulus is ∝ (σ G_s²)^{1/3}, the system is solved once in
    the scaled unknowns u = K*/M0, v = G*/M0, s_i = (σ_i/σ0)^{1/3},
    M0 = (σ0 G_s²)^{1/3}, and scaled back: G*, K* ∝ σ0^{1/3} exactly.  Each
    scalar equation is monotone with a bracketed root (brentq): the phase cubic
    in s_i, the bulk equation in u, the shear equation in v ∈ [min G_i, max G_i],
    and the outer fixed point ν* = (3K* − 2G*)/(6K* + 2G*) on [−0.9, 0.49].

    Returns a dict with G, K, nu, alpha, beta (scalars or arrays like sigma0),
    fractions (c_sc, c_bcc, c_fcc), phase_pressure (…, 3), phase_K, phase_G,
    and the Voigt/Reuss bounds computed with the same phase moduli.
    """
    e = check_void_ratio(void_ratio)
    s0 = _check_sigma0(sigma0)
    c = np.array(phase_fractions(e / (1.0 + e)))
    k, g = _phase_coefficients(material, nu_s)
    u, v, s, nu = _solve_scaled(c, k, g)
    M0 = np.cbrt(s0 * material.G ** 2)
    sN = np.nan_to_num(s, nan=1.0)
    Ki = (k * sN)[None, :] * M0.reshape(-1, 1)
    Gi = (g * sN)[None, :] * M0.reshape(-1, 1)
    shape = s0.shape
    out = dict(
        G=v * M0, K=u * M0, nu=nu, alpha=_alpha(nu), beta=_beta(nu),
        fractions=tuple(c), phase_pressure=(s0.reshape(-1, 1) * s[None, :] ** 3).reshape(shape + (3,)),
        phase_K=Ki.reshape(shape + (3,)), phase_G=Gi.reshape(shape + (3,)),
        voigt_G=(Gi @ c).reshape(shape), reuss_G=(1.0 / ((1.0 / Gi) @ c)).reshape(shape),
        voigt_K=(Ki @ c).reshape(shape), reuss_K=(1.0 / ((1.0 / Ki) @ c)).reshape(shape),
    )
    return out


def effective_moduli(void_ratio, sigma0, material=QUARTZ_TABLE3, nu_s=0.0):
    """(G*, K*) of the random packing by the self-consistent method (Eqs. 55–61).

    void_ratio in [e_fcc, e_sc] = [0.3505, 0.9099]; sigma0 > 0 (scalar or array)
    in the unit of material.E; moduli returned in that unit.  See
    :func:`self_consistent` for the method.
    """
    r = self_consistent(void_ratio, sigma0, material, nu_s)
    return r["G"], r["K"]


def bounds(void_ratio, sigma0, material=QUARTZ_TABLE3, nu_s=0.0):
    """Voigt and Reuss bounds {voigt_G, reuss_G, voigt_K, reuss_K} of the packing,
    with the phase moduli at the self-consistent phase pressures (the moduli the
    estimate itself uses, so Hill's bracketing theorem applies)."""
    r = self_consistent(void_ratio, sigma0, material, nu_s)
    return {k: r[k] for k in ("voigt_G", "reuss_G", "voigt_K", "reuss_K")}


def volumetric_strain(void_ratio, sigma0, material=QUARTZ_TABLE3, nu_s=0.0):
    """Volumetric strain of isotropic compression from 0 to σ0 (Fig. 44).

    ε_v = ∫ dσ/K*(σ) = (3/2) σ0/K*(σ0), since K* ∝ σ^{1/3}.  (The report writes
    ε_v = σ0/K*, which uses the tangent K* as a secant modulus; that is 2/3 of
    this integral.)
    """
    _, K = effective_moduli(void_ratio, sigma0, material, nu_s)
    return 1.5 * _check_sigma0(sigma0) / K


# ---------------------------------------------------------- Hardin–Richart
_STRESS_TO_PSI = {"psi": 1.0, "kgf/cm²": kgf_cm2_to_psi(1.0), "kgf/cm2": kgf_cm2_to_psi(1.0),
                  "kPa": kgf_cm2_to_psi(1.0) / KPA_PER_KGF_CM2}


def hardin_richart_G(void_ratio, sigma0, stress_unit="kgf/cm²"):
    """Hardin & Richart (1963) G_max of round-grained sand (Eq. 1).

    G = 2630 (2.17 − e)²/(1 + e) · σ0^{0.5} with G and σ0 in psi.  ``sigma0`` is
    given, and G returned, in ``stress_unit`` ("psi", "kgf/cm²" or "kPa"):
    σ0 is converted to psi, Eq. 1 applied, G converted back.  Vectorised.
    """
    try:
        to_psi = _STRESS_TO_PSI[stress_unit]
    except KeyError:
        raise ValueError(f"stress_unit must be one of {list(_STRESS_TO_PSI)}, got {stress_unit!r}") from None
    e = np.asarray(void_ratio, dtype=float)
    if np.any(~np.isfinite(e)) or np.any(e <= 0) or np.any(e >= 2.17):
        raise ValueError(f"void_ratio must lie in (0, 2.17), got {void_ratio!r}")
    s_psi = _check_sigma0(sigma0) * to_psi
    G_psi = 2630.0 * (2.17 - e) ** 2 / (1.0 + e) * np.sqrt(s_psi)
    return G_psi / to_psi


__all__ = [
    "PHASES", "PHASE_POROSITY", "E_MIN", "E_MAX", "N_MIN", "N_MAX", "SEGMENT_BOUNDS_E",
    "void_ratio_density", "porosity_density", "mean_void_ratio", "mean_porosity",
    "solve_lambda", "phase_fractions", "self_consistent", "effective_moduli", "bounds",
    "volumetric_strain", "hardin_richart_G",
]
