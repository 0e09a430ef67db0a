"""The principal axes of a plane load path and what is measured along them
(report Chapter 8).

Conventions: compression positive for principal stresses and strains;
α = angle between the major principal stress σ1 and the vertical (y) axis,
degrees, σ1's direction d1 = (sin α, cos α), d2 ⟂ d1; τ = (σ1 − σ2)/2,
γ = ε1 − ε2 with εi = di·ε·di of the area-averaged strain.  FE quantities
(Voigt (xx, yy, xy), engineering shear) are tension positive.
"""
from __future__ import annotations

import numpy as np

__all__ = ["directions", "principal_to_fe", "principal_strains", "gamma_weights", "strain_vector",
           "first_slip_prediction"]


def directions(alpha_deg):
    """(d1, d2): σ1's direction at α from the vertical and its normal."""
    a = np.deg2rad(alpha_deg)
    d1 = np.array([np.sin(a), np.cos(a)])
    d2 = np.array([np.cos(a), -np.sin(a)])
    return d1, d2


def principal_to_fe(sigma1, sigma2, alpha_deg):
    """FE stress (σxx, σyy, σxy), tension positive, of compressive principal
    stresses σ1 (along d1, at α from vertical) and σ2."""
    d1, d2 = directions(alpha_deg)
    S = sigma1 * np.outer(d1, d1) + sigma2 * np.outer(d2, d2)
    return -np.array([S[0, 0], S[1, 1], S[0, 1]])


def principal_strains(em, alpha_deg):
    """(ε1, ε2), compression positive, along d1, d2 of the FE mean strain
    (εxx, εyy, γxy)."""
    E = np.array([[em[0], em[2] / 2], [em[2] / 2, em[1]]])
    d1, d2 = directions(alpha_deg)
    return -(d1 @ E @ d1), -(d2 @ E @ d2)


def gamma_weights(alpha_deg):
    """w with γ = ε1 − ε2 = w·(εxx, εyy, γxy) (FE strain, tension positive;
    ε1, ε2 compression positive along d1 = (sin α, cos α), d2 ⟂ d1)."""
    d1, d2 = directions(alpha_deg)
    w1 = np.array([d1[0] ** 2, d1[1] ** 2, d1[0] * d1[1]])
    w2 = np.array([d2[0] ** 2, d2[1] ** 2, d2[0] * d2[1]])
    return w2 - w1


def strain_vector(solver, w):
    """c with cᵀu = w·(area average of the FE strain): c = ∫ Bᵀw dx / A,
    the internal force of the uniform 'stress' w divided by the area."""
    asm = solver.asm
    sig = np.broadcast_to(np.asarray(w, dtype=float)[:, None, None], (len(w),) + asm.dx.shape)
    return asm.force(np.ascontiguousarray(sig)) / asm.area


def first_slip_prediction(beta, alpha, f):
    """Uniform-stress estimate of the first slip, τ/σ0 = min over elements of
    f/(|sin θ| + f|cos θ|), θ = 2(β − φ1), φ1 = 90° − α the angle of σ1 from x."""
    th = np.deg2rad(2.0 * (np.asarray(beta, dtype=float) - (90.0 - alpha)))
    r = f / (np.abs(np.sin(th)) + f * np.abs(np.cos(th)))
    return float(np.min(r))
