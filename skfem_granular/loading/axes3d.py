"""The principal axes of a 3-D load path and what is measured along them
(the 3-D counterpart of :mod:`skfem_granular.loading.axes`; report Ch. 2,
Eqs. 3–5, and §5.1).

Conventions: compression positive for principal stresses and strains; z is
the vertical (the axis of a triaxial test), x and y the lateral axes.  α is
the angle of the major principal stress σ1 from z, tilted in the x–z plane
(as α tilts σ1 from the vertical y in 2-D):

    d1 = (sin α, 0, cos α),   d2 = (0, 1, 0),   d3 = (cos α, 0, −sin α),

σ1 along d1, the intermediate σ2 along y, the minor σ3 along d3.  τ =
(σ1 − σ3)/2 and γ = ε1 − ε3 with εi = di·ε·di of the volume-averaged
strain, as τ and γ of a 2-D path.  The intermediate stress is set by
b = (σ2 − σ3)/(σ1 − σ3) ∈ [0, 1] (b = 0: triaxial compression, b = 1:
triaxial extension, b = 1/2: σ2 = p, the 3-D pure shear); at constant mean
stress p = σ0 (:func:`lode_stresses`)

    σ1 = σ0 + 2τ(2 − b)/3,   σ2 = σ0 + 2τ(2b − 1)/3,   σ3 = σ0 − 2τ(1 + b)/3,

and the Lode angle of the stress θ = atan(√3 (2b − 1)/3) (θ = −30° at
b = 0, 0 at b = 1/2, +30° at b = 1).  FE quantities (Voigt (xx, yy, zz, yz,
xz, xy), engineering shear strain) are tension positive.  Units kgf/cm².
"""
from __future__ import annotations

import math

import numpy as np

from skfem_granular.fe import voigt

__all__ = ["directions_3d", "principal_to_fe_3d", "principal_strains_3d", "gamma_weights_3d", "lode_stresses",
           "lode_angle"]


def directions_3d(alpha_deg):
    """(d1, d2, d3): σ1's direction at α from z in the x–z plane, y, and
    d3 = d1 × d2 … up to sign, the third axis (module docstring)."""
    a = math.radians(float(alpha_deg))
    d1 = np.array([math.sin(a), 0.0, math.cos(a)])
    d2 = np.array([0.0, 1.0, 0.0])
    d3 = np.array([math.cos(a), 0.0, -math.sin(a)])
    return d1, d2, d3


def principal_to_fe_3d(sigma1, sigma2, sigma3, alpha_deg):
    """FE stress (6,) (Voigt xx, yy, zz, yz, xz, xy; tension positive) of the
    compressive principal stresses σ1 (along d1, at α from z), σ2 (along y)
    and σ3 (along d3), kgf/cm²."""
    d = directions_3d(alpha_deg)
    S = sum(s * np.outer(di, di) for s, di in zip((sigma1, sigma2, sigma3), d))
    return -voigt.stress_to_voigt(S) + 0.0


def _strain_weights(di):
    """w with di·ε·di = w·(FE strain in Voigt form, engineering shear)."""
    x, y, z = di
    return np.array([x * x, y * y, z * z, y * z, x * z, x * y])


def principal_strains_3d(em, alpha_deg):
    """(ε1, ε2, ε3), compression positive, along d1, d2, d3 of the FE mean
    strain (Voigt, engineering shear, tension positive)."""
    em = np.asarray(em, dtype=float)
    return tuple(-float(_strain_weights(di) @ em) for di in directions_3d(alpha_deg))


def gamma_weights_3d(alpha_deg):
    """w with γ = ε1 − ε3 = w·(FE mean strain) (ε1, ε3 compression positive
    along d1, d3; FE strain tension positive, engineering shear)."""
    d1, _, d3 = directions_3d(alpha_deg)
    return _strain_weights(d3) - _strain_weights(d1)


def lode_stresses(sigma0, tau, b):
    """(σ1, σ2, σ3) at the mean stress σ0 with τ = (σ1 − σ3)/2 and
    b = (σ2 − σ3)/(σ1 − σ3) (compression positive, kgf/cm²)."""
    b = float(b)
    if not 0.0 <= b <= 1.0:
        raise ValueError(f"b must be in [0, 1], got {b!r}")
    s = 2.0 * float(tau)
    return (sigma0 + s * (2.0 - b) / 3.0, sigma0 + s * (2.0 * b - 1.0) / 3.0, sigma0 - s * (1.0 + b) / 3.0)


def lode_angle(b):
    """The Lode angle θ (degrees) of a stress with intermediate-stress
    parameter b: tan θ = (2b − 1)/√3 (−30° at b = 0, +30° at b = 1)."""
    return math.degrees(math.atan((2.0 * float(b) - 1.0) / math.sqrt(3.0)))
