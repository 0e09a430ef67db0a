r"""Dynamic properties: G/G_max and damping ratio against shear strain.

Reference curves beside which the aggregate's results are plotted (report
§9.2, Fig. 68):

* :func:`seed_idriss_sand` — Seed & Idriss (1970) range for sand, taken from
  pystrata's digitised curves when pystrata is installed, else from the copy in
  ``skfem_granular/data/published_curves.toml`` (the same numbers, source
  cited there).  The returned dict says which (``'source'``).
* :func:`darendeli` — the Darendeli (2001) modified-hyperbolic model, closed
  form, implemented here (no pystrata needed); checked against pystrata's
  ``DarendeliSoilType`` by the tests when pystrata is importable.
* :func:`sc_array_pure_shear` — the simple cubic (sc) array alone in pure shear
  along its axes at constant mean stress (Dobry et al. 1982; report Figs. 28,
  29, 68), closed form from Mindlin (1949) and Mindlin & Deresiewicz (1953).
* :func:`monotonic_secant` — the monotonic secant τ/γ over G_max of a
  pure-shear run (the report's Fig. 68a measure).

The figures beside these references are drawn by
:mod:`skfem_granular.figures.dynamic`.

Conventions: shear strain γ is the *engineering* strain, given and returned as
a fraction (not percent) by every function; damping ratios are fractions
(0.05 = 5 %), except on the plot's axis, which is labelled in percent.
Stresses of the sc-array functions are in the material's unit (kgf/cm² for
the presets); :func:`darendeli` takes the mean
effective stress in kPa (1 kgf/cm² = 98.0665 kPa, 1 atm = 101.325 kPa).

pystrata is an *optional* extra: ``pip install pystrata pandas`` (pystrata
0.5.4 imports pandas without declaring it).
"""
from __future__ import annotations

import importlib
import importlib.util
import math
from pathlib import Path

import numpy as np

from skfem_granular.materials import QUARTZ_1964
from skfem_granular.contact import closed_forms as cf

try:  # Python ≥ 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover
    import tomli as _toml

__all__ = [
    "KPA_PER_ATM",
    "DARENDELI_COEFFS",
    "darendeli",
    "darendeli_reference_strain",
    "seed_idriss_sand",
    "sc_array_constants",
    "sc_array_pure_shear",
    "sc_array_loop",
    "sc_array_curve",
    "monotonic_secant",
]

#: 1 atm in kPa (exact, = scipy.constants.atm / 1000).
KPA_PER_ATM = 101.325

# ---------------------------------------------------------------------------
# Darendeli (2001)
# ---------------------------------------------------------------------------

#: Coefficients φ1…φ12 of Darendeli (2001), "Development of a new family of
#: normalized modulus reduction and material damping curves", PhD dissertation,
#: Univ. of Texas at Austin, Table 8.7 ("all credible tests"; the model itself in
#: §9.2–9.3).  Values as implemented by A. Kottke in Strata
#: (source/DarendeliNonlinearProperty.cpp) and pystrata 0.5.4
#: (site.DarendeliSoilType).  φ12 is −0.00566 there; some other codes quote
#: the rounded −0.0057 (b changes by 1.6e-4 relative at N = 10).
DARENDELI_COEFFS = {
    "phi1": 0.0352, "phi2": 0.0010, "phi3": 0.3246, "phi4": 0.3483,
    "phi5": 0.9190,
    "phi6": 0.8005, "phi7": 0.0129, "phi8": -0.1069, "phi9": -0.2889,
    "phi10": 0.2919,
    "phi11": 0.6329, "phi12": -0.00566,
}


def darendeli_reference_strain(mean_stress_kpa, pi=0.0, ocr=1.0, coeffs=None):
    """Darendeli's reference strain γ_r (fraction): (φ1 + φ2·PI·OCR^φ3)·(σ'_m/p_a)^φ4 %."""
    c = DARENDELI_COEFFS if coeffs is None else {**DARENDELI_COEFFS, **coeffs}
    sig = float(mean_stress_kpa) / KPA_PER_ATM
    return (c["phi1"] + c["phi2"] * pi * ocr ** c["phi3"]) * sig ** c["phi4"] / 100.0


def darendeli(strain, mean_stress_kpa, pi=0.0, ocr=1.0, freq=1.0, n_cycles=10,
              coeffs=None, nondecreasing=False):
    r"""Darendeli (2001) modulus reduction and damping, closed form.

    Parameters
    ----------
    strain : array_like
        Shear strain amplitude γ, fraction (1e-4 = 0.01 %), ≥ 0.
    mean_stress_kpa : float
        Mean effective stress σ'_m in kPa (> 0); normalised by p_a = 101.325 kPa.
    pi, ocr, freq, n_cycles : float
        Plasticity index (%), overconsolidation ratio, loading frequency (Hz),
        number of loading cycles N.  Sand: PI = 0, OCR = 1.
    coeffs : dict, optional
        Overrides of :data:`DARENDELI_COEFFS`.
    nondecreasing : bool
        Apply pystrata's ``np.maximum.accumulate`` to the Masing part of D
        along ``strain`` (which must then be 1-D and ascending), as
        ``pystrata.site.ModifiedHyperbolicSoilType`` does.

    Returns
    -------
    (G_ratio, damping) : tuple of ndarray
        G/G_max and the damping ratio D as a fraction.

    Model (Darendeli 2001, §9.2–9.3; coefficients Table 8.7):

    * γ_r = (φ1 + φ2 PI OCR^φ3) (σ'_m/p_a)^φ4  [%], a = φ5;
      G/G_max = 1 / (1 + (γ/γ_r)^a).
    * D_min = (φ6 + φ7 PI OCR^φ8) (σ'_m/p_a)^φ9 (1 + φ10 ln f)  [%].
    * Masing damping of the hyperbolic (a = 1) curve [%]:
      D_M,a=1 = (100/π)[4 (γ − γ_r ln((γ+γ_r)/γ_r)) / (γ²/(γ+γ_r)) − 2];
      D_M = c1 D_M,a=1 + c2 D_M,a=1² + c3 D_M,a=1³ with
      c1 = −1.1143a² + 1.8618a + 0.2523, c2 = 0.0805a² − 0.0710a − 0.0095,
      c3 = −0.0005a² + 0.0002a + 0.0003.
    * b = φ11 + φ12 ln N;  D = D_min + b (G/G_max)^0.1 D_M  [%], returned /100.

    By default, unlike pystrata, no ``maximum.accumulate`` is applied to D: the
    formula peaks at large strain (PI = 0: γ ≈ 1.2 % at 25 kPa, 1.9 % at
    100 kPa, 2.4 % at 200 kPa) and decreases slightly beyond; below the peak the
    two agree exactly.  The small-strain
    limit of the Masing bracket is evaluated with ``log1p`` and its series to
    avoid cancellation: D → D_min, G/G_max → 1 as γ → 0.
    """
    c = DARENDELI_COEFFS if coeffs is None else {**DARENDELI_COEFFS, **coeffs}
    g = np.asarray(strain, dtype=float)
    if np.any(g < 0) or not np.all(np.isfinite(g)):
        raise ValueError("strain must be finite and >= 0 (fraction)")
    if not mean_stress_kpa > 0:
        raise ValueError("mean_stress_kpa must be > 0")
    sig = float(mean_stress_kpa) / KPA_PER_ATM
    gr = darendeli_reference_strain(mean_stress_kpa, pi, ocr, c)      # fraction
    a = c["phi5"]
    x = g / gr
    G_ratio = 1.0 / (1.0 + x ** a)

    d_min = (c["phi6"] + c["phi7"] * pi * ocr ** c["phi8"]) * sig ** c["phi9"] * (
        1.0 + c["phi10"] * math.log(freq))                               # percent
    # 4(x − ln(1+x))(1+x)/x² − 2, homogeneous in (γ, γ_r)
    with np.errstate(divide="ignore", invalid="ignore"):
        br = 4.0 * (x - np.log1p(x)) * (1.0 + x) / (x * x) - 2.0
    # series for small x (from ln(1+x)): Σ_{n≥1} 4(−1)^{n+1} xⁿ/((n+1)(n+2))
    # = 2x/3 − x²/3 + x³/5 − 2x⁴/15 + …; 8 terms: truncation < x⁹ < 1e-27
    small = x < 1e-3
    xs = np.where(small, x, 0.0)
    br_series = sum(4.0 * (-1.0) ** (n + 1) * xs ** n / ((n + 1) * (n + 2))
                    for n in range(1, 9))
    br = np.where(small, br_series, br)
    dm1 = 100.0 / np.pi * br
    c1 = -1.1143 * a ** 2 + 1.8618 * a + 0.2523
    c2 = 0.0805 * a ** 2 - 0.0710 * a - 0.0095
    c3 = -0.0005 * a ** 2 + 0.0002 * a + 0.0003
    dm = c1 * dm1 + c2 * dm1 ** 2 + c3 * dm1 ** 3
    b = c["phi11"] + c["phi12"] * math.log(n_cycles)
    d_mas = b * G_ratio ** 0.1 * dm
    if nondecreasing:
        if d_mas.ndim != 1 or np.any(np.diff(g) < 0):
            raise ValueError("nondecreasing=True needs a 1-D ascending strain array")
        d_mas = np.maximum.accumulate(d_mas)
    damping = (d_min + d_mas) / 100.0
    return G_ratio, damping


# ---------------------------------------------------------------------------
# Seed & Idriss (1970) sand range
# ---------------------------------------------------------------------------

_SI_NAMES = {
    "mean": "Seed & Idriss, Sand Mean",
    "upper": "Seed & Idriss, Sand Upper",
    "lower": "Seed & Idriss, Sand Lower",
}
_SI_REFERENCE = ("Seed, H.B. & Idriss, I.M. (1970), Soil moduli and damping factors for "
                 "dynamic response analyses, Report EERC 70-10, UC Berkeley")
_LOCAL_DATA = Path(__file__).resolve().parents[1] / "data" / "published_curves.toml"


def _pystrata_curves():
    """(models-by-name, source string) from pystrata, or None if not installed.

    First through pystrata's own API (NonlinearProperty.from_published); if the
    package is installed but does not import (pystrata 0.5.4 needs pandas,
    undeclared), its data file is read directly.
    """
    try:
        from importlib.metadata import version
        ver = version("pystrata")
    except Exception:
        ver = "?"
    try:
        site = importlib.import_module("pystrata.site")
        out = {}
        for key, name in _SI_NAMES.items():
            entry = {}
            for param in ("mod_reduc", "damping"):
                try:
                    p = site.NonlinearProperty.from_published(name, param)
                except KeyError:
                    continue
                entry[param] = {"strains": np.asarray(p.strains, float),
                                "values": np.asarray(p.values, float)}
            out[name] = entry
        return out, (f"pystrata {ver}: pystrata.site.NonlinearProperty.from_published"
                     f"({', '.join(repr(n) for n in _SI_NAMES.values())}, ...)")
    except Exception:
        pass
    try:
        spec = importlib.util.find_spec("pystrata")
    except Exception:
        spec = None
    if spec is None or not spec.submodule_search_locations:
        return None
    fpath = Path(list(spec.submodule_search_locations)[0]) / "data" / "published_curves.toml"
    if not fpath.exists():
        return None
    return _read_toml(fpath), f"pystrata {ver} data file {fpath} (pystrata not importable)"


def _read_toml(fpath):
    with open(fpath, "rb") as fp:
        models = _toml.load(fp)["models"]
    out = {}
    for m in models:
        if m["name"] in _SI_NAMES.values():
            out[m["name"]] = {k: {"strains": np.asarray(v["strains"], float),
                                  "values": np.asarray(v["values"], float)}
                              for k, v in m.items() if k in ("mod_reduc", "damping")}
    return out


def seed_idriss_sand(prefer_pystrata=True):
    """Seed & Idriss (1970) G/G_max and damping curves for sand.

    Returns a dict with

    * ``'strain'``: shear strain, fraction (1e-6 … 1e-2);
    * ``'G_ratio_mean'``, ``'G_ratio_upper'``, ``'G_ratio_lower'``;
    * ``'damping_mean'``, ``'damping_lower'``, ``'damping_upper'`` (fractions);
      a bound that the source does not give is ``None`` — pystrata (and hence
      the local copy) gives the mean of both, the *upper* G/G_max bound and the
      *lower* damping bound only;
    * ``'source'``: where the numbers came from — pystrata's API, pystrata's
      data file, or ``skfem_granular/data/published_curves.toml`` (a verbatim
      copy of pystrata 0.5.4's numbers); ``'reference'``: the publication.

    With ``prefer_pystrata=False`` the local copy is used even if pystrata is
    installed (tests compare the two).
    """
    got = _pystrata_curves() if prefer_pystrata else None
    if got is None:
        models = _read_toml(_LOCAL_DATA)
        source = ("skfem_granular/data/published_curves.toml (verbatim copy of "
                  "pystrata 0.5.4 data/published_curves.toml; pystrata not installed)")
    else:
        models, source = got
    out = {"strain": None, "source": source, "reference": _SI_REFERENCE}
    for key, name in _SI_NAMES.items():
        m = models.get(name, {})
        for param, label in (("mod_reduc", "G_ratio"), ("damping", "damping")):
            if param in m:
                s, v = m[param]["strains"], m[param]["values"]
                if out["strain"] is None:
                    out["strain"] = s
                elif not np.allclose(s, out["strain"], rtol=1e-12, atol=0):
                    v = np.interp(np.log(out["strain"]), np.log(s), v)
                out[f"{label}_{key}"] = v
            else:
                out[f"{label}_{key}"] = None
    return out


# ---------------------------------------------------------------------------
# The sc array alone in pure shear (Dobry et al. 1982)
# ---------------------------------------------------------------------------

def sc_array_constants(sigma0, material=QUARTZ_1964, R=1.0):
    r"""Small-strain modulus and threshold of the sc array in pure shear.

    Isotropic stress σ0 on the sc array: each contact carries N = 4R²σ0.  A
    shear stress τ = σ12 loads contacts A (axis 1) and B (axis 2) in series with
    the same T = 4R²τ; γ12 = (δ_A + δ_B)/(2R) = δ(T)/R (engineering strain).

    Returns dict with ``N`` (force), ``G_max`` = H0/(4R) = G a/((2−ν)R)
    (stress unit; the report's Eq. 21 S_ijij = 2 G_max, tensor strain),
    ``gamma_t`` = ψ(N)/R = 3(2−ν) f N/(8 G a R) (gross slip at both contacts,
    τ_t = f σ0; for Table 3 quartz γ_t = 4.5e-3 σ0^{2/3} % with σ0 in psi,
    Eq. B5), ``tau_t`` = f σ0.  G_max ∝ σ0^{1/3}, γ_t ∝ σ0^{2/3}, both
    independent of R.
    """
    N = 4.0 * R * R * float(sigma0)
    H0 = float(cf.tangential_stiffness_H0(N, material, R))
    return {
        "N": N,
        "G_max": H0 / (4.0 * R),
        "gamma_t": float(cf.mindlin_loading(material.friction * N, N, material, R)) / R,
        "tau_t": material.friction * float(sigma0),
    }


def _tau_of_gamma(gamma, N, material, R):
    """Invert γ = δ_Mindlin(T)/R for T on the monotonic curve (brentq), with
    Mindlin's δ(T) from its one home, :func:`closed_forms.mindlin_loading`."""
    fN = material.friction * N
    target = gamma * R
    fun = lambda T: float(cf.mindlin_loading(T, N, material, R)) - target  # noqa: E731
    from scipy.optimize import brentq       # here: scipy.optimize costs 0.2-0.4 s to import
    return brentq(fun, 0.0, fN, xtol=fN * 1e-16, rtol=4.0 * np.finfo(float).eps,
                  maxiter=500)


def sc_array_pure_shear(gamma_amplitudes, sigma0, material=QUARTZ_1964, R=1.0,
                        full=False):
    r"""G_sec/G_max and damping of the sc array in cyclic pure shear, closed form.

    The sc array alone, under isotropic stress σ0 held constant, sheared
    cyclically along its axes (σ12 = ±τ_c) — Dobry et al. (1982), the sc curve
    of the report's Fig. 68 (§5, Figs. 28–29; Appendix B).

    For each amplitude γ_c (fraction):

    * τ_c from γ_c on the monotonic (virgin) Mindlin curve: γ_c = δ(T_c)/R,
      T_c = 4R²τ_c, δ = ψ(N)[1 − (1 − T/(fN))^{2/3}] (Eq. B1), inverted with
      scipy ``brentq`` (the tips of the steady Masing loop lie on that curve);
    * G_sec/G_max = (τ_c/γ_c)/G_max = (2/3) t / [1 − (1 − t)^{2/3}],
      t = T_c/(fN) — a function of γ_c/γ_t only, γ_t ∝ σ0^{2/3};
    * λ = ΔW/(2π τ_c γ_c), ΔW the area of the τ–γ loop per unit volume:
      two contacts in series each dissipate the Mindlin–Deresiewicz energy
      ΔW_c(T_c) (:func:`cf.md_energy_per_cycle`) per cycle, and the cell of the
      array has volume 8R³, so ΔW = 2ΔW_c/(8R³).  Equivalently, with
      τ = T/(4R²) and γ = 2δ/(2R), ∮τ dγ = 2∮T dδ/(8R³) (checked by the
      tests against the numerically integrated loop of :func:`sc_array_loop`).
      λ = ΔW_c/(2π T_c δ_c) → t/(9π) as γ_c → 0; λ(γ_t) = 0.8/(2π) ≈ 0.127.

    γ_c = 0 gives (1, 0); γ_c > γ_t (gross sliding: the array fails in pure
    shear at τ = fσ0) gives ``nan``.

    Parameters
    ----------
    gamma_amplitudes : array_like
        Cyclic shear strain amplitudes γ_c, fraction, ≥ 0.
    sigma0 : float
        Isotropic (mean) stress, unit of ``material.E`` (kgf/cm² for the presets).
    material : Material
        Sphere material (default QUARTZ_1964, ν = 0.15; Dobry et al. 1982 used
        ν = 0.31, Lambe & Whitman 1969).
    R : float
        Sphere radius (cm); the result does not depend on it.
    full : bool
        If True return a dict with also ``tau_c``, ``G_sec``, ``G_max``,
        ``gamma_t``, ``delta_W`` (per unit volume).

    Returns
    -------
    (G_ratio, damping) arrays shaped like ``gamma_amplitudes`` (or the dict).
    """
    g = np.asarray(gamma_amplitudes, dtype=float)
    if np.any(g < 0) or not np.all(np.isfinite(g)):
        raise ValueError("gamma_amplitudes must be finite and >= 0 (fraction)")
    if not sigma0 > 0:
        raise ValueError("sigma0 must be > 0")
    k = sc_array_constants(sigma0, material, R)
    N, Gmax, gt = k["N"], k["G_max"], k["gamma_t"]
    fN = material.friction * N
    flat = g.ravel()
    T = np.full(flat.shape, np.nan)
    for i, gi in enumerate(flat):
        if gi == 0.0:
            T[i] = 0.0
        elif gi <= gt * (1.0 + 1e-12):
            T[i] = fN if gi >= gt else _tau_of_gamma(gi, N, material, R)
    T = T.reshape(g.shape)
    tau = T / (4.0 * R * R)
    t = T / fN
    with np.errstate(divide="ignore", invalid="ignore"):
        dW = 2.0 * cf.md_energy_per_cycle(T, N, material, R) / (8.0 * R ** 3)
        G_sec = np.where(g > 0, tau / g, Gmax)
        lam = np.where(g > 0, dW / (2.0 * np.pi * tau * g), 0.0)
        # G_sec/G_max = T/(H0 δ) = (2/3) t / [1 − (1 − t)^{2/3}], H0 ψ(N) = 3fN/2,
        # evaluated from t (exact at the tips, free of the γ round-off)
        G_ratio = np.where(t > 0, (2.0 / 3.0) * t / (-np.expm1((2.0 / 3.0) * np.log1p(-t))),
                           1.0)     # nan T (gross sliding) propagates
    lam = np.where(np.isnan(T), np.nan, lam)
    G_ratio = np.where(np.isnan(T), np.nan, G_ratio)
    if full:
        return {"G_ratio": G_ratio, "damping": lam, "tau_c": tau, "G_sec": G_sec,
                "G_max": Gmax, "gamma_t": gt, "delta_W": dW}
    return G_ratio, lam


def sc_array_loop(gamma_c, sigma0, material=QUARTZ_1964, R=1.0, n=201):
    r"""Steady Masing loop of the sc array in pure shear at amplitude γ_c.

    Returns ``(gamma, tau)``: the unloading branch τ_c → −τ_c followed by the
    reloading branch −τ_c → τ_c (closed; 2n points), γ = 2δ/(2R) with δ from
    :func:`cf.md_unloading` / :func:`cf.md_reloading` at N = 4R²σ0.  The
    loop runs clockwise in the (γ, τ) plane (unloading is the lower-right
    branch), so ∮τ dγ > 0 is its area, ΔW per unit volume (Fig. 69).
    """
    d = sc_array_pure_shear(np.array([gamma_c]), sigma0, material, R, full=True)
    tc = float(d["tau_c"][0])
    N = 4.0 * R * R * float(sigma0)
    Tc = 4.0 * R * R * tc
    Td = np.linspace(Tc, -Tc, n)
    Tu = np.linspace(-Tc, Tc, n)
    g_d = 2.0 * cf.md_unloading(Td, Tc, N, material, R) / (2.0 * R)
    g_u = 2.0 * cf.md_reloading(Tu, Tc, N, material, R) / (2.0 * R)
    return np.concatenate([g_d, g_u]), np.concatenate([Td, Tu]) / (4.0 * R * R)


def sc_array_curve(sigma0, material=QUARTZ_1964, R=1.0, n=80, gamma_min_ratio=1e-4):
    """(gamma, G_ratio, damping) of the sc array from γ_t·gamma_min_ratio to γ_t (log grid)."""
    gt = sc_array_constants(sigma0, material, R)["gamma_t"]
    gam = gt * np.logspace(np.log10(gamma_min_ratio), 0.0, n)
    gam[-1] = gt
    Gr, lam = sc_array_pure_shear(gam, sigma0, material, R)
    return gam, Gr, lam


# ---------------------------------------------------------------------------
# Measures of a run
# ---------------------------------------------------------------------------

def monotonic_secant(tau, gamma, G_max):
    """The report's Fig. 68a measure: the secant τ/γ of a monotonic
    (pure-shear) run over G_max of the same run, at each γ > 0.

    tau, gamma : the run's history (kgf/cm², fraction); G_max (kgf/cm²).
    Returns ``(gamma, G_ratio)`` for the points with γ > 0."""
    tau = np.asarray(tau, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    if tau.shape != gamma.shape:
        raise ValueError(f"tau and gamma differ in shape: {tau.shape} vs {gamma.shape}")
    if G_max is None or not float(G_max) > 0:
        raise ValueError(f"G_max must be > 0, got {G_max!r}")
    ok = gamma > 0
    return gamma[ok], tau[ok] / gamma[ok] / float(G_max)
