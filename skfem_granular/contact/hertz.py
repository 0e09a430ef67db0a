"""Hertz normal contact of two identical elastic spheres (report §4.1, Appendix C).

The package's one home of Hertz: the contact laws, the element and the
arrays call these functions.  :mod:`.closed_forms` re-derives the same
formulas on purpose, as an independent reference the tests compare with.

Units: force kgf, length cm, moduli kgf/cm² (any consistent set works).

For two spheres of radius R, shear modulus G and Poisson's ratio ν:

* contact radius        a³ = 3(1−ν) N R / (8G)          (Eq. 16 corrected; docs/conventions.md)
* normal force          N  = 4G/(3(1−ν)) · √(R/2) · α^{3/2}   (Appendix C, NORMAD)
* normal stiffness      dN/dα = 2Ga/(1−ν)
* tangential stiffness  H0 = 4Ga/(2−ν)                  (Eq. 16, Appendix C EMOD)

α is the approach of the two centres.  N is never tensile: α ≤ 0 gives N = 0
(the contact is open).  Every function is vectorised and complex-step safe in
its main argument (used to differentiate the contact laws exactly).
"""
from __future__ import annotations

import numpy as np


def _re(x):
    return np.real(x)


def hertz_k(material, radius):
    """Coefficient k of N = k α^{3/2}: k = 4G/(3(1−ν)) √(R/2)."""
    return 4.0 * material.G / (3.0 * (1.0 - material.nu)) * np.sqrt(radius / 2.0)


def force(alpha, material, radius):
    """Normal force N(α) = k α^{3/2} for α > 0, else 0 (kgf)."""
    alpha = np.asarray(alpha)
    k = hertz_k(material, radius)
    pos = _re(alpha) > 0.0
    safe = np.where(pos, alpha, 1.0)
    return np.where(pos, k * safe * np.sqrt(safe), 0.0 * alpha)


def stiffness(alpha, material, radius):
    """Normal stiffness dN/dα = (3/2) k α^{1/2} = 2Ga/(1−ν) (kgf/cm)."""
    alpha = np.asarray(alpha)
    k = hertz_k(material, radius)
    pos = _re(alpha) > 0.0
    safe = np.where(pos, alpha, 1.0)
    return np.where(pos, 1.5 * k * np.sqrt(safe), 0.0 * alpha)


def approach(N, material, radius):
    """Approach α(N) = (N/k)^{2/3} for N > 0, else 0 (cm)."""
    N = np.asarray(N)
    k = hertz_k(material, radius)
    pos = _re(N) > 0.0
    safe = np.where(pos, N, 1.0)
    return np.where(pos, (safe / k) ** (2.0 / 3.0), 0.0 * N)


def contact_radius(N, material, radius):
    """a = (3(1−ν) N R / (8G))^{1/3} (cm); 0 for N ≤ 0."""
    N = np.asarray(N)
    pos = _re(N) > 0.0
    safe = np.where(pos, N, 1.0)
    B = 3.0 * (1.0 - material.nu) * radius / (8.0 * material.G)
    return np.where(pos, (B * safe) ** (1.0 / 3.0), 0.0 * N)


def tangential_stiffness(N, material, radius):
    """Initial tangential stiffness H0 = 4Ga/(2−ν) (kgf/cm); 0 for N ≤ 0."""
    return 4.0 * material.G * contact_radius(N, material, radius) / (2.0 - material.nu)


def tangential_compliance_average(N0, N1, material, radius):
    """Mean of 1/H0 over a straight leg N0 → N1: (1/ΔN)∫ dN / H0(N).

    H0 ∝ N^{1/3}, so the integral is closed form: (3/2)(N1^{2/3} − N0^{2/3})/ΔN
    times the constant.  Used so that an elastic oblique leg (|dT| < f dN,
    no slip) is integrated exactly whatever the substep.  Falls back to
    1/H0(N1) when ΔN is tiny.  Requires N1 > 0.
    """
    N0 = np.asarray(N0)
    N1 = np.asarray(N1)
    c = (2.0 - material.nu) / (4.0 * material.G) * (8.0 * material.G / (3.0 * (1.0 - material.nu) * radius)) ** (1.0 / 3.0)
    # 1/H0(N) = c N^{-1/3}
    n0 = np.where(_re(N0) > 0.0, N0, 0.0 * N0)
    dN = N1 - n0
    small = np.abs(_re(dN)) <= 1e-6 * np.abs(_re(N1))
    dN_safe = np.where(small, 1.0, dN)
    exact = c * 1.5 * (N1 ** (2.0 / 3.0) - n0 ** (2.0 / 3.0) + 0.0 * dN) / dN_safe
    # series for small dN around the midpoint: mean of N^{-1/3} ≈ Nm^{-1/3}(1 + (2/9)(dN/2Nm)²·...)
    Nm = 0.5 * (n0 + N1)
    r = dN / (2.0 * Nm)
    series = c * Nm ** (-1.0 / 3.0) * (1.0 + (2.0 / 27.0) * r * r)
    return np.where(small, series, exact)
