"""Failure criteria of a frictional material at constant mean stress, as
functions of the intermediate-stress parameter b = (σ2 − σ3)/(σ1 − σ3) (the
references of the 3-D pure-shear b-sweep, :mod:`skfem_granular.loading.pure_shear_3d`;
the principal stresses at constant p of :func:`skfem_granular.loading.axes3d.lode_stresses`,
report Ch. 2, Eqs. 3–5, and the Coulomb friction of the contacts, Eq. 9).

* Mohr–Coulomb: sin φ = (σ1 − σ3)/(σ1 + σ3) is the same for every b, so
  σ1/σ3 = (1 + sin φ)/(1 − sin φ); with σ1 + σ3 = 2σ0 + 2τ(1 − 2b)/3 at
  constant p = σ0,

      τ_f(b) = σ0 sin φ / (1 − sin φ (1 − 2b)/3)

  (a hexagon in the π-plane; τ_f/σ0 = sin φ/(1 − sin φ/3) at b = 0,
  sin φ at b = 1/2, sin φ/(1 + sin φ/3) at b = 1).
* Matsuoka–Nakai: I1 I2 / I3 = k (the stress invariants of the principal
  stresses), k fixed by triaxial compression at φ (σ1/σ3 = R, σ2 = σ3):
  k = (R + 2)(2R + 1)/R.  At b = 1 (σ1 = σ2 = R σ3) I1 I2/I3 is the same
  function of R, so the curve passes through both the compression and the
  extension corners of the Mohr–Coulomb hexagon and lies outside it in
  between.  With σi = σ0 + τ ai (Σ ai = 0) the criterion is the cubic
  −k e3 x³ + (3 − k) e2 x² + (9 − k) = 0 in x = τ/σ0 (e2 = Σ_{i<j} ai aj,
  e3 = a1 a2 a3), solved here by bisection on (0, x₀) where σ3 reaches 0.

Stress kgf/cm², compression positive; φ in degrees where named ``phi``.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["principal_stresses", "mohr_coulomb_tau", "matsuoka_nakai_constant", "matsuoka_nakai_tau", "sin_phi_of", "phi_of",
           "pi_plane", "pi_plane_curve"]


def _b(b):
    b = np.asarray(b, dtype=float)
    if np.any(~np.isfinite(b)) or np.any((b < 0.0) | (b > 1.0)):
        raise ValueError(f"b must be in [0, 1], got {b.tolist()!r}")
    return b


def _sin_phi(phi_deg):
    s = math.sin(math.radians(float(phi_deg)))
    if not 0.0 < s < 1.0:
        raise ValueError(f"phi must be in (0, 90) degrees, got {phi_deg!r}")
    return s


def _lode_coefficients(b):
    """(a1, a2, a3): σi = σ0 + τ ai at constant p (Σ ai = 0)."""
    return (2.0 * (2.0 - b) / 3.0, 2.0 * (2.0 * b - 1.0) / 3.0, -2.0 * (1.0 + b) / 3.0)


def principal_stresses(sigma0, tau, b):
    """(σ1, σ2, σ3) arrays at the mean stress σ0 (kgf/cm²) for arrays of τ =
    (σ1 − σ3)/2 and b: :func:`~skfem_granular.loading.axes3d.lode_stresses`
    over arrays."""
    b = _b(b)
    tau = np.asarray(tau, dtype=float)
    return np.stack([float(sigma0) + tau * a for a in _lode_coefficients(b)])


def mohr_coulomb_tau(phi_deg, b, sigma0=1.0):
    """τ_f = (σ1 − σ3)/2 at failure (kgf/cm²) of Mohr–Coulomb at the friction
    angle φ (degrees) for each b at constant mean stress σ0 (module
    docstring); an array of b's shape."""
    s = _sin_phi(phi_deg)
    b = _b(b)
    return float(sigma0) * s / (1.0 - s * (1.0 - 2.0 * b) / 3.0)


def matsuoka_nakai_constant(phi_deg):
    """k = I1 I2 / I3 of triaxial compression at φ (degrees): σ1/σ3 = R =
    (1 + sin φ)/(1 − sin φ), k = (R + 2)(2R + 1)/R."""
    s = _sin_phi(phi_deg)
    R = (1.0 + s) / (1.0 - s)
    return (R + 2.0) * (2.0 * R + 1.0) / R


def matsuoka_nakai_tau(phi_deg, b, sigma0=1.0, iterations=80):
    """τ_f (kgf/cm²) of Matsuoka–Nakai through triaxial compression at φ
    (degrees), for each b at constant mean stress σ0: the root in (0, x₀σ0)
    of I1 I2 − k I3 = 0 (σ3 = 0 at x₀ = 3/(2(1 + b)), where I1 I2/I3 → ∞;
    the ratio rises monotonically from 9 at τ = 0), by bisection over all b
    at once."""
    k = matsuoka_nakai_constant(phi_deg)
    b = _b(b)
    a1, a2, a3 = _lode_coefficients(b)
    e2 = a1 * a2 + a2 * a3 + a3 * a1
    e3 = a1 * a2 * a3

    def g(x):                                   # (I1 I2 − k I3)/σ0³ at τ = xσ0
        return (9.0 - k) + (3.0 - k) * e2 * x * x - k * e3 * x ** 3

    lo = np.zeros_like(b)
    hi = 1.5 / (1.0 + b)
    for _ in range(int(iterations)):
        mid = 0.5 * (lo + hi)
        neg = g(mid) < 0.0
        lo = np.where(neg, mid, lo)
        hi = np.where(neg, hi, mid)
    return float(sigma0) * 0.5 * (lo + hi)


def sin_phi_of(sigma1, sigma3):
    """The mobilised sin φ = (σ1 − σ3)/(σ1 + σ3) (compression positive)."""
    s1, s3 = np.asarray(sigma1, dtype=float), np.asarray(sigma3, dtype=float)
    return (s1 - s3) / (s1 + s3)


def phi_of(sigma1, sigma3):
    """The mobilised friction angle φ = asin((σ1 − σ3)/(σ1 + σ3)), degrees."""
    return np.degrees(np.arcsin(np.clip(sin_phi_of(sigma1, sigma3), -1.0, 1.0)))


def pi_plane(sigma1, sigma2, sigma3):
    """(x, y) of principal stresses in the π-plane (kgf/cm²; the deviator
    projected on the plane normal to (1, 1, 1)): y = (2σ1 − σ2 − σ3)/√6
    along the projection of the σ1 axis (up), x = (σ2 − σ3)/√2 (the σ2 axis
    lower right, σ3 lower left); the radius is √(2 J2)."""
    s1, s2, s3 = (np.asarray(v, dtype=float) for v in (sigma1, sigma2, sigma3))
    return (s2 - s3) / math.sqrt(2.0), (2.0 * s1 - s2 - s3) / math.sqrt(6.0)


def pi_plane_curve(tau_of_b, sigma0=1.0, n=61):
    """The closed π-plane curve (x, y) of an isotropic criterion given by
    τ_f(b) at constant p = σ0: the sector σ1 ≥ σ2 ≥ σ3 (b from 0 to 1) and
    its images under the six permutations of the principal axes, ordered by
    the polar angle and closed."""
    b = np.linspace(0.0, 1.0, int(n))
    s = principal_stresses(float(sigma0), tau_of_b(b), b)
    pts = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        x, y = pi_plane(s[perm[0]], s[perm[1]], s[perm[2]])
        pts.append(np.column_stack([x, y]))
    p = np.concatenate(pts)
    order = np.argsort(np.arctan2(p[:, 1], p[:, 0]))
    p = p[order]
    p = np.vstack([p, p[:1]])
    return p[:, 0], p[:, 1]
