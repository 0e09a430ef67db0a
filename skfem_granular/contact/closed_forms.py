r"""Closed-form solutions for two identical elastic rough spheres in contact.

Reference solutions (Hertz 1882; Cattaneo 1938; Mindlin 1949; Mindlin &
Deresiewicz 1953, "Elastic spheres in contact under varying oblique forces",
J. Appl. Mech. 20, 327-344) used as references by tests and benchmarks of the
incremental contact law of Petrakis & Dobry (1987), §4.1-4.1.2, Eqs. 9-17 and
Appendix B Eq. B1.  Units: force kgf, length cm, stress kgf/cm² (any coherent
set works).  All functions are vectorised with numpy broadcasting.

Notation
--------
Two identical spheres, radius ``R``, shear modulus ``G``, Poisson ratio ``ν``,
friction coefficient ``f``.  ``N`` is the normal force, ``T`` the tangential
force, ``α`` the normal approach of the centres, ``δ`` the tangential
displacement of one centre relative to the other (the total relative
displacement, as in Eq. B1), ``a`` the contact radius.

Hertz:  a³ = 3(1−ν)NR/(8G),  dN/dα = 2Ga/(1−ν),
        N = 4G/(3(1−ν))·√(R/2)·α^{3/2},  H0 = dT/dδ|elastic = 4Ga/(2−ν)
        (re-derived below as an independent reference for contact/hertz.py,
        the package's home of Hertz; the misprinted Eq. 16 and its
        correction: docs/conventions.md).

Method of dimensionality reduction (MDR; Popov & Heß 2015)
----------------------------------------------------------
Every formula below for varying ``N`` was derived with the MDR, which is exact
for the Mindlin-Deresiewicz problem of a paraboloid (axisymmetric, partial-slip
annuli, slip direction parallel to T) for arbitrary (N, T) histories.  The 3-D
contact is replaced by a row of independent springs on a line ``x`` with

* effective radius ``R* = R/2`` (two spheres of radius R), 1-D profile
  ``g(x) = x²/R*``, contact half-width ``a = √(R* α)``;
* normal stiffness per length ``E* dx``, 1/E* = 2(1−ν²)/E  ⇒  E* = G/(1−ν);
* tangential stiffness per length ``G* dx``, 1/G* = 2(2−ν)/(4G)  ⇒
  G* = 2G/(2−ν);
* normal line load p(x) = E*(α − x²/R*), friction limit Φ(x) = f p(x);
* tangential line load q(x) = G* u(x), |q| ≤ Φ; springs that come into
  contact start with u = 0; springs that leave contact lose their load.

Check: N = 2∫p = (4/3)E* a³/R* = 4G/(3(1−ν))√(R/2) α^{3/2};
dN/dα = 2E*a = 2Ga/(1−ν); H0 = 2G*a = 4Ga/(2−ν); a³ = 3NR*/(4E*) =
3(1−ν)NR/(8G).  At constant N the slip annulus c < x < a gives
T = fN(1 − c³/a³), δ = fE*(a² − c²)/(G*R*), i.e. Eq. B1.

Because the increments of Φ(x) (f E* dα) and of a sticking q(x) (G* dδ) are
uniform in x, every result can be written with the single function

    ψ(X) = K X^{2/3},   K = (fE*/(G*R*)) (3R*/(4E*))^{2/3}
                          = 3(2−ν)f/(8G) · (8G/(3(1−ν)R))^{1/3}   (:func:`psi`)

where ψ(N) = 3(2−ν)fN/(8Ga) is the Mindlin displacement at gross slip and
ψ(X) for X < N is the same quantity for a circle of "Hertz force" X (the radius
of a stick circle c corresponds to X = N·c³/a³).  In particular

    Mindlin loading (Eq. B1):  δ = ψ(N) − ψ(N − T/f),
    elastic (no new slip):     dδ = dT/H0(N)  ⇔  δ − δ0 = (k/f)[ψ(N) − ψ(N0)]
                               along dT/dN = k,
    (f E*/G*)·α = ψ(N), i.e.   δ = k (E*/G*) Δα = k (2−ν)/(2(1−ν)) Δα.

Yield-cone structure (Mindlin & Deresiewicz 1953; report Eqs. 9-10, Fig. 14):
for a straight force increment from a Mindlin state the response is decided by
the signs of d(N − T/f) and d(N + T/f):

* both ≥ 0 (dN ≥ |dT|/f): no slip anywhere, dδ = dT/H0(N);
* d(N − T/f) < 0 ≤ d(N + T/f) (dT > f|dN|): the forward slip annulus grows,
  δ = ψ(N) − ψ(N − T/f), the Mindlin curve of the *current* N;
* d(N + T/f) < 0 ≤ d(N − T/f) (dT < −f|dN|): a reverse slip annulus grows
  from the edge (Masing/MD unloading generalised to varying N);
* both < 0 (dN < −|dT|/f): the contact shrinks, the forward annulus keeps
  slipping, δ = sign(T)[ψ(N) − ψ(N − |T|/f)].

Assumptions (all functions): Mindlin-Deresiewicz framework — identical
isotropic spheres, Hertzian normal problem independent of T (no coupling
through the Dundurs constant, which is zero for identical materials), Coulomb
friction with coefficient f, the tangential force keeps a fixed line of
action (slip direction parallel to T, no torsion), quasi-static loading.
Displacements beyond gross sliding (|T| > f N, or the analogous limit of a
branch) are returned as ``nan``.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "effective_moduli",
    "contact_radius",
    "hertz_approach",
    "hertz_force",
    "normal_stiffness",
    "tangential_stiffness_H0",
    "psi",
    "mindlin_loading",
    "mindlin_loading_force",
    "mindlin_tangent_stiffness",
    "md_unloading",
    "md_reloading",
    "md_energy_per_cycle",
    "md_energy_small_amplitude",
    "oblique_loading",
    "md_leg_regime",
    "md_leg",
    "oblique_oscillation",
]


# ---------------------------------------------------------------------------
# Elastic constants and Hertz, re-derived here from the MDR on purpose: an
# independent reference for the package's home of Hertz, contact/hertz.py
# (tests/test_contact.py compares the two).  Use hertz.py elsewhere.
# ---------------------------------------------------------------------------

def effective_moduli(material, R):
    """MDR constants for two identical spheres: ``(E_star, G_star, R_star)``.

    E* = E/(2(1−ν²)) = G/(1−ν);  G* = 2G/(2−ν);  R* = R/2.
    """
    G, nu = material.G, material.nu
    return G / (1.0 - nu), 2.0 * G / (2.0 - nu), 0.5 * float(R)


def contact_radius(N, material, R):
    """Hertz contact radius a = [3(1−ν)NR/(8G)]^{1/3} (cm) for N ≥ 0 (kgf)."""
    N = np.asarray(N, dtype=float)
    return np.cbrt(3.0 * (1.0 - material.nu) * N * R / (8.0 * material.G))


def hertz_approach(N, material, R):
    """Normal approach of the centres α (cm) under N: α = a²/R* = 2a²/R."""
    a = contact_radius(N, material, R)
    return 2.0 * a * a / R


def hertz_force(alpha, material, R):
    """Hertz force N = 4G/(3(1−ν))·√(R/2)·α^{3/2}; zero for α ≤ 0."""
    alpha = np.clip(np.asarray(alpha, dtype=float), 0.0, None)
    return 4.0 * material.G / (3.0 * (1.0 - material.nu)) * np.sqrt(R / 2.0) * alpha ** 1.5


def normal_stiffness(N, material, R):
    """Tangent normal stiffness dN/dα = 2Ga/(1−ν) (kgf/cm)."""
    return 2.0 * material.G * contact_radius(N, material, R) / (1.0 - material.nu)


def tangential_stiffness_H0(N, material, R):
    """Initial (elastic) tangential stiffness H0 = 4Ga/(2−ν) (kgf/cm)."""
    return 4.0 * material.G * contact_radius(N, material, R) / (2.0 - material.nu)


def psi(X, material, R):
    """ψ(X) = 3(2−ν) f X / (8 G a(X)), a(X) the Hertz radius of force X.

    ψ(N) is the Mindlin displacement at gross slip, 3(2−ν)fN/(8Ga); every
    closed form of this module is a combination of ψ evaluated at "Hertz
    forces" of stick circles.  ψ ∝ X^{2/3}; ψ(X) = f (E*/G*) α(X).
    Negative X (beyond gross slip) gives ``nan``.
    """
    X = np.asarray(X, dtype=float)
    f, G, nu = material.friction, material.G, material.nu
    K = 3.0 * (2.0 - nu) * f / (8.0 * G) * (8.0 * G / (3.0 * (1.0 - nu) * R)) ** (1.0 / 3.0)
    with np.errstate(invalid="ignore"):
        out = K * np.cbrt(X) ** 2
    return np.where(X >= 0.0, out, np.nan)


def _tol(N, material):
    # round-off allowance on N − |T|/f at gross slip
    return 1e-12 * np.abs(N)


def _psi_clamped(X, N, material, R):
    """ψ(X) with tiny negative X (round-off at gross slip) set to 0."""
    X = np.asarray(X, dtype=float)
    X = np.where((X < 0.0) & (X > -_tol(N, material)), 0.0, X)
    return psi(X, material, R)


# ---------------------------------------------------------------------------
# Constant N: Mindlin loading and Mindlin-Deresiewicz (Masing) loops
# ---------------------------------------------------------------------------

def mindlin_loading(T, N, material, R):
    r"""Mindlin (1949) / Eq. B1: δ for T rising monotonically from 0 at constant N.

    δ = 3(2−ν)fN/(8Ga)·[1 − (1 − T/(fN))^{2/3}] = ψ(N) − ψ(N − T/f).

    The package's one home of Mindlin's δ(T): the verification figure
    (:mod:`skfem_granular.contact.figure`), the sc array's dynamic properties
    (:mod:`skfem_granular.dynamic`) and the benchmarks call it.
    Odd in T (T < 0: loading in the −x direction from the virgin state).
    Assumes the state before T was applied is pure Hertz (normal loading
    only).  Returns ``nan`` for |T| > fN (gross sliding).
    """
    T = np.asarray(T, dtype=float)
    N = np.asarray(N, dtype=float)
    f = material.friction
    At = np.abs(T)
    d = psi(N, material, R) - _psi_clamped(N - At / f, N, material, R)
    return np.sign(T) * d


def mindlin_loading_force(delta, N, material, R):
    """Inverse of :func:`mindlin_loading`: T = fN[1 − (1 − δ/δ_gs)^{3/2}].

    δ_gs = 3(2−ν)fN/(8Ga).  Displacement driven: for |δ| ≥ δ_gs the contact
    slides and T = ±fN.  Odd in δ.
    """
    delta = np.asarray(delta, dtype=float)
    N = np.asarray(N, dtype=float)
    f = material.friction
    dgs = psi(N, material, R)
    r = np.clip(1.0 - np.abs(delta) / dgs, 0.0, None)
    return np.sign(delta) * f * N * (1.0 - r ** 1.5)


def mindlin_tangent_stiffness(T, N, material, R):
    """dT/dδ on the Mindlin loading curve: H0 (1 − |T|/(fN))^{1/3} (report's H)."""
    T = np.asarray(T, dtype=float)
    r = np.clip(1.0 - np.abs(T) / (material.friction * np.asarray(N, float)), 0.0, None)
    return tangential_stiffness_H0(N, material, R) * np.cbrt(r)


def md_unloading(T, Tstar, N, material, R):
    r"""Mindlin-Deresiewicz unloading branch at constant N after loading to T*.

    Path: normal loading to N, T monotonically 0 → T* (> 0, Eq. B1), then T
    decreasing T* → T ≥ −T*.  Masing rule (exact here, MD 1953 §4):

        δ = δ* − 2 δ_L((T* − T)/2)
          = 2ψ(N − (T* − T)/(2f)) − ψ(N) − ψ(N − T*/f),

    δ* = δ_L(T*), δ_L = :func:`mindlin_loading`.  Also valid for any later
    unloading from +T* of the steady loop ±T* (the state at +T* is the same).
    """
    T = np.asarray(T, dtype=float)
    return mindlin_loading(Tstar, N, material, R) - 2.0 * mindlin_loading(
        (Tstar - T) / 2.0, N, material, R)


def md_reloading(T, Tstar, N, material, R):
    r"""Reloading branch −T* → T* at constant N of the Mindlin-Deresiewicz loop.

    δ = −δ* + 2 δ_L((T* + T)/2) (Masing), valid after the first unloading
    from T* to −T* (:func:`md_unloading`) and on every later cycle ±T*.
    """
    T = np.asarray(T, dtype=float)
    return -mindlin_loading(Tstar, N, material, R) + 2.0 * mindlin_loading(
        (Tstar + T) / 2.0, N, material, R)


def md_energy_per_cycle(Tstar, N, material, R):
    r"""Frictional energy dissipated per full cycle ±T* at constant N (kgf·cm).

    ΔW = ∮ T dδ = 4T*δ_L(T*) − 8∫_0^{T*} δ_L(s) ds, which with Eq. B1 gives

        ΔW = 9(2−ν) f² N² / (5 G a) · {1 − (1 − τ)^{5/3} − (5τ/6)[1 + (1 − τ)^{2/3}]},

    τ = T*/(fN).  In Johnson's (1985, eq. 7.59) notation ΔW = 9f²N²/(10 a k)
    {…} with 1/k = (2−ν₁)/G₁ + (2−ν₂)/G₂ = 2(2−ν)/G for two identical spheres
    (Mindlin & Deresiewicz 1953).
    """
    Tstar = np.asarray(Tstar, dtype=float)
    N = np.asarray(N, dtype=float)
    f, G, nu = material.friction, material.G, material.nu
    a = contact_radius(N, material, R)
    tau = np.abs(Tstar) / (f * N)
    one = np.clip(1.0 - tau, 0.0, None)
    br = 1.0 - one ** (5.0 / 3.0) - (5.0 * tau / 6.0) * (1.0 + one ** (2.0 / 3.0))
    # the bracket is O(τ³) (= 5τ³/162 + …): use its Taylor series for small τ
    # to avoid cancellation (40 terms: truncation < 1e-40 for τ < 0.1)
    br = np.where(tau < 0.1, _energy_bracket_series(np.minimum(tau, 0.1)), br)
    return np.where(tau <= 1.0, 9.0 * (2.0 - nu) * f ** 2 * N ** 2 / (5.0 * G * a) * br, np.nan)


def _binom_series(p, nterms):
    """Coefficients c_n of (1 − τ)^p = Σ c_n τ^n."""
    c = [1.0]
    for n in range(1, nterms):
        c.append(c[-1] * (p - n + 1) / n * -1.0)
    return np.array(c)


def _energy_bracket_series(tau, nterms=40):
    c5 = _binom_series(5.0 / 3.0, nterms)
    c2 = _binom_series(2.0 / 3.0, nterms)
    # 1 − (1−τ)^{5/3} − (5τ/6)(1 + (1−τ)^{2/3}) = Σ_n β_n τ^n
    beta = -c5.copy()
    beta[0] += 1.0
    beta[1:] -= (5.0 / 6.0) * c2[:-1]
    beta[1] -= 5.0 / 6.0
    beta[:3] = 0.0          # exact cancellation of the τ⁰, τ¹, τ² terms
    return np.polynomial.polynomial.polyval(tau, beta)


def md_energy_small_amplitude(Tstar, N, material, R):
    """Leading term of :func:`md_energy_per_cycle` for T* ≪ fN.

    ΔW ≈ (2−ν) T*³ / (18 G a f N)   (= (4/27) ψ(N) fN τ³, τ = T*/(fN)).
    Relative error of the full formula vs this term is O(τ).
    """
    Tstar = np.asarray(Tstar, dtype=float)
    N = np.asarray(N, dtype=float)
    a = contact_radius(N, material, R)
    return (2.0 - material.nu) * np.abs(Tstar) ** 3 / (
        18.0 * material.G * a * material.friction * N)


# ---------------------------------------------------------------------------
# Varying N (Mindlin & Deresiewicz 1953), derived with the MDR
# ---------------------------------------------------------------------------

def oblique_loading(N, c, material, R, N0=0.0):
    r"""Oblique force of constant direction from the Hertz state (N0, T=0).

    Path: normal loading to N0 (≥ 0), then N increases (N ≥ N0) with
    T = c (N − N0), c constant.

    * |c| ≤ f: no slip anywhere (MD 1953: "dT/dN < f, no energy
      dissipated"); dδ = dT/H0(N), i.e.
      δ = (c/f)[ψ(N) − ψ(N0)] = c (2−ν)/(2(1−ν)) (α(N) − α(N0)).
    * |c| > f: the Mindlin-Deresiewicz result, slip annulus growing from the
      edge: δ = sign(c)[ψ(N) − ψ(N − |T|/f)], the constant-N Mindlin curve of
      the current N; gross slip when |T| = fN (N = |c|N0/(|c| − f)); beyond
      that ``nan``.  For N0 = 0 and |c| > f the spheres slide at once (nan).
    """
    N = np.asarray(N, dtype=float)
    f = material.friction
    c = float(c)
    T = c * (N - N0)
    if abs(c) <= f:
        return (c / f) * (psi(N, material, R) - psi(N0, material, R))
    out = mindlin_loading(T, N, material, R)
    if N0 == 0.0:
        out = np.where(N > 0, np.nan, 0.0) * np.ones_like(out)
    return out


def md_leg_regime(N0, T0, N1, T1, f):
    """Regime of a straight force increment (N0,T0) → (N1,T1) (see module doc).

    Returns one of ``"elastic"``, ``"forward"``, ``"reverse"``, ``"shrink"``
    with "forward" meaning slip in the direction of sign(T0) (sign(ΔT) if
    T0 = 0).
    """
    dN, dT = N1 - N0, T1 - T0
    s = np.sign(T0) if T0 != 0 else (np.sign(dT) if dT != 0 else 1.0)
    dT = s * dT
    u = dN - dT / f      # d(N − T/f)
    v = dN + dT / f      # d(N + T/f)
    scale = 1e-14 * (abs(N0) + abs(N1) + (abs(T0) + abs(T1)) / f)
    u = 0.0 if abs(u) <= scale else u
    v = 0.0 if abs(v) <= scale else v
    if u >= 0 and v >= 0:
        return "elastic"
    if u < 0 <= v:
        return "forward"
    if v < 0 <= u:
        return "reverse"
    return "shrink"


def md_leg(N0, T0, N1, T1, material, R, s=None, n=101):
    r"""δ along a straight force leg starting from a Mindlin state.

    Start state: normal loading 0 → N0 at T = 0, then T monotonically
    0 → T0 at constant N0 (|T0| < fN0; T0 = 0 is the pure Hertz state).
    Its displacement is δ0 = :func:`mindlin_loading` (T0, N0).  Then the
    forces move on the straight line to (N1, T1) (N1 > 0, dT/dN = k constant,
    ΔN = 0 allowed).  Evaluated at fractions ``s`` ∈ [0, 1] of the leg
    (default ``linspace(0, 1, n)``).  Returns ``(N, T, delta)`` arrays.

    Closed forms (MDR-exact; Mindlin & Deresiewicz 1953; written for T0 ≥ 0,
    T0 < 0 follows by symmetry T → −T, δ → −δ):

    * **elastic**, dN ≥ |dT|/f (ΔN > 0 and |k| ≤ f): no new slip (MD 1953),
      dδ = dT/H0(N):  δ = δ0 + (k/f)[ψ(N) − ψ(N0)]
      = δ0 + k (2−ν)/(2(1−ν)) (α − α0).
    * **forward**, dT > f|dN| (k > f with ΔN > 0, or k < −f with ΔN < 0 —
      T increasing faster than f|N|; includes ΔN = 0 loading): the stick
      radius c ∝ (N − T/f)^{1/3} shrinks and δ = ψ(N) − ψ(N − T/f), the
      Mindlin curve of the current N (MD 1953 Fig. 7 type result).
    * **shrink**, dN < −|dT|/f: the contact shrinks, the forward slip
      annulus keeps slipping and no reverse slip occurs; δ = sign(T)[ψ(N) −
      ψ(N − |T|/f)] (through T = 0 the state becomes pure Hertz again).
    * **reverse**, dT < −f|dN| (includes ΔN = 0 unloading): a reverse slip
      annulus b < x < a grows from the edge.  With the "Hertz force" of the
      reverse stick circle N_b = [N + T/f + (N0 − T0/f)]/2:

          δ = 2ψ(N_b) − ψ(N) − ψ(N0 − T0/f)         while N_b ≥ N0 − T0/f,
          δ = −[ψ(N) − ψ(N + T/f)]                   afterwards

      (the reverse annulus has swallowed the old forward annulus; the state is
      then the Mindlin state of −T).  For ΔN = 0 this is the Masing branch
      :func:`md_unloading`.

    ``nan`` beyond gross slip.  The end state is again a Mindlin state (so
    legs can be chained) after "forward", "shrink" and the second part of
    "reverse"; after "elastic" or the first part of "reverse" it is not.
    """
    f = material.friction
    N0, T0, N1, T1 = float(N0), float(T0), float(N1), float(T1)
    if not (N0 > 0 and N1 > 0):
        raise ValueError("md_leg needs N0 > 0 and N1 > 0")
    if abs(T0) > f * N0:
        raise ValueError("start point beyond gross slip |T0| > f N0")
    s = np.linspace(0.0, 1.0, n) if s is None else np.asarray(s, dtype=float)
    N = N0 + s * (N1 - N0)
    T = T0 + s * (T1 - T0)
    sg = np.sign(T0) if T0 != 0 else (np.sign(T1 - T0) if T1 != T0 else 1.0)
    t0, t = sg * T0, sg * T           # mirrored so that t0 ≥ 0
    regime = md_leg_regime(N0, T0, N1, T1, f)
    P = lambda X, NN=N: _psi_clamped(X, NN, material, R)  # noqa: E731
    d0 = psi(N0, material, R) - P(N0 - t0 / f, N0)
    if regime == "elastic":
        if N1 == N0:
            d = np.full_like(N, d0)
        else:
            k = (sg * T1 - t0) / (N1 - N0)   # mirrored dT/dN
            d = d0 + (k / f) * (psi(N, material, R) - psi(N0, material, R))
    elif regime in ("forward", "shrink"):
        d = np.sign(t) * (psi(N, material, R) - P(N - np.abs(t) / f))
        d = np.where(t == 0, 0.0, d)
    else:  # reverse
        Nc0 = N0 - t0 / f
        Nb = 0.5 * (N + t / f + Nc0)
        first = d0 + 2.0 * P(Nb) - psi(N, material, R) - psi(N0, material, R)
        # d0 − ψ(N0) = −ψ(Nc0)
        second = -(psi(N, material, R) - P(N + t / f))
        d = np.where(Nb >= Nc0, first, second)
    return N, T, sg * d


def oblique_oscillation(N0, Tamp, slope, material, R, n_legs=5, n=101,
                        N_decreasing=True):
    r"""Oscillating oblique force with |dT/dN| = slope < f (report §4.1.2 case 2).

    Path (MD 1953, "oscillating oblique force, dT/dN < f"; report Fig. 18):
    normal loading to N0 at T = 0, then the force point moves on the fixed
    line through (N0, 0) with |dT/dN| = ``slope`` between the end points

        P+ = (N0 − σ Tamp/slope, +Tamp),   P− = (N0 + σ Tamp/slope, −Tamp),

    σ = +1 if ``N_decreasing`` (the report's wording: "T increases to 0.3 while
    N decreases"), σ = −1 otherwise.  Leg 0 goes (N0,0) → P+, then legs
    alternate P+ → P− → P+ …  (``n_legs`` legs in all, ``n`` points each).

    Closed forms (MDR; assumes slope < f and N > 0 on the whole line):

    * σ = +1: leg 0 has dN < −|dT|/f ("shrink" regime) so
      δ = ψ(N) − ψ(N − T/f) (slip at the edge; the Mindlin curve of the
      current N).  From P+ on, every leg is elastic (no slip): the increasing-N
      leg by the general dN ≥ |dT|/f result, the decreasing-N leg because the
      elastic trial state stays inside |q| ≤ Φ until the force is back at P+.
      δ = δ(P+) + (k/f)[ψ(N) − ψ(N+)], k = dT/dN = −slope.
    * σ = −1: leg 0 is elastic, δ = (slope/f)[ψ(N) − ψ(N0)]; leg 1 retraces it
      down to (N0, 0) (state pure Hertz again) and continues with dN < 0:
      δ = −[ψ(N) − ψ(N − |T|/f)]; from P− on all legs are elastic on
      δ = δ(P−) + (slope/f)[ψ(N) − ψ(N−)].

    In both cases the δ-T path retraces after the first cycle: no loop, zero
    dissipation per subsequent cycle (MD 1953; the report's observation).
    Returns ``(N, T, delta, leg)`` arrays (``leg`` = leg index of each point).
    """
    f = material.friction
    if not (0 < slope < f):
        raise ValueError("oblique_oscillation covers 0 < slope < f only")
    sig = 1.0 if N_decreasing else -1.0
    Np, Tp = N0 - sig * Tamp / slope, Tamp
    Nm, Tm = N0 + sig * Tamp / slope, -Tamp
    if min(Np, Nm) <= 0:
        raise ValueError("the oscillation reaches N <= 0")
    k = -sig * slope                       # dT/dN on the line
    ps = lambda X: psi(X, material, R)     # noqa: E731
    s = np.linspace(0.0, 1.0, n)
    Ns, Ts, Ds, L = [], [], [], []
    for leg in range(n_legs):
        if leg == 0:
            A, B = (N0, 0.0), (Np, Tp)
        elif leg % 2 == 1:
            A, B = (Np, Tp), (Nm, Tm)
        else:
            A, B = (Nm, Tm), (Np, Tp)
        N = A[0] + s * (B[0] - A[0])
        T = A[1] + s * (B[1] - A[1])
        if sig > 0:
            if leg == 0:
                d = mindlin_loading(T, N, material, R)
            else:
                dP = mindlin_loading(Tp, Np, material, R)
                d = dP + (k / f) * (ps(N) - ps(Np))
        else:
            if leg == 0:
                d = (slope / f) * (ps(N) - ps(N0))
            elif leg == 1:
                d = np.where(T >= 0, (slope / f) * (ps(N) - ps(N0)),
                             mindlin_loading(T, N, material, R))
            else:
                dM = mindlin_loading(Tm, Nm, material, R)
                d = dM + (slope / f) * (ps(N) - ps(Nm))
        Ns.append(N); Ts.append(T); Ds.append(d); L.append(np.full(n, leg))
    return (np.concatenate(Ns), np.concatenate(Ts), np.concatenate(Ds),
            np.concatenate(L))
