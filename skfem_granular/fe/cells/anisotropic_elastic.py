"""Anisotropic linear elasticity with a given tangent at every quadrature
point: a cell of the cell protocol (:mod:`skfem_granular.fe.cells.protocol`)
for media of rotated arrays in their elastic (small-strain) range, e.g. the
"oriented cubic" check of a 3-D medium with the incremental stiffness of the
sc array (report Eqs. 18–21) rotated into every element
(:func:`oriented_stiffness`).

FE conventions: tension positive, Voigt order and engineering shear of
:mod:`skfem_granular.fe.voigt`; units kgf/cm².
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe import voigt
from skfem_granular.fe.cells.linear_elastic import ElasticCell

__all__ = ["AnisotropicElasticCell", "oriented_stiffness"]


def oriented_stiffness(D_axes, Q):
    """Per-element tangent (n_v, n_v, n_el) of the stiffness ``D_axes``
    (n_v, n_v, in the array axes) rotated by each element's Q (n_el, d, d)
    (rows: the array axes in global components): Tεᵀ D_axes Tε."""
    return np.moveaxis(voigt.rotate_stiffness(D_axes, Q), 0, -1)


class AnisotropicElasticCell(ElasticCell):
    """σ = D ε with a fixed, symmetric positive definite D per point.

    Parameters
    ----------
    D : (n_v, n_v), (n_v, n_v, n_el) or (n_v, n_v, n_el, n_qp) tangent
        (kgf/cm², engineering shear), broadcast to every point.
    n_el, n_qp : elements and quadrature points per element.

    :meth:`set_isotropic` (σ0 > 0, compression positive) commits σ = −σ0 I
    (3-D; 2-D: −σ0 in the plane) with ε = D⁻¹σ, which must be the same at
    every point (true for rotated cubic stiffnesses, whose response to an
    isotropic stress is isotropic, ε = −σ0/(3K) I; otherwise the uniform
    stress is not the state of a displacement field and ValueError is
    raised).
    """

    def __init__(self, D, n_el, n_qp):
        D = np.asarray(D, dtype=float)
        if D.ndim < 2 or D.shape[0] != D.shape[1] or D.shape[0] not in (3, 6):
            raise ValueError(f"D must be (n_v, n_v[, n_el[, n_qp]]) with n_v = 3 (2-D) or 6 (3-D), "
                             f"got shape {D.shape}")
        self.n_voigt = D.shape[0]
        self.dim = voigt.dim_of(self.n_voigt)
        self.n_el = int(n_el)
        self.n_qp = int(n_qp)
        if self.n_el < 1 or self.n_qp < 1:
            raise ValueError(f"n_el and n_qp must be >= 1, got {n_el!r}, {n_qp!r}")
        if D.ndim > 4:
            raise ValueError(f"D must have at most 4 axes (n_v, n_v, n_el, n_qp), got shape {D.shape}")
        extra = D.shape[2:] + (1,) * (4 - D.ndim)
        try:
            D = np.broadcast_to(D.reshape(D.shape[:2] + extra),
                                (self.n_voigt, self.n_voigt, self.n_el, self.n_qp))
        except ValueError:
            raise ValueError(f"D of shape {D.shape} does not broadcast to (n_v, n_v, n_el, n_qp) = "
                             f"({self.n_voigt}, {self.n_voigt}, {self.n_el}, {self.n_qp})") from None
        if not np.all(np.isfinite(D)):
            raise ValueError("D must be finite")
        Dp = np.moveaxis(D, (0, 1), (-2, -1))
        scale = np.abs(Dp).max()
        if np.abs(Dp - np.swapaxes(Dp, -1, -2)).max() > 1e-12 * scale:
            raise ValueError("D must be symmetric (to 1e-12 of its largest entry) at every point")
        if np.linalg.eigvalsh(Dp).min() <= 0:
            raise ValueError("D must be positive definite at every point")
        self.D = np.ascontiguousarray(D)
        z = np.zeros((self.n_voigt, self.n_el, self.n_qp))
        self.committed = (z, z.copy())
        self.trial = None
        self.initial_strain = 0.0

    def set_isotropic(self, sigma0):
        """Commit the isotropic state at σ0 > 0 (kgf/cm², compression); returns
        its FE strain (n_v, n_el, n_qp)."""
        sigma0 = float(sigma0)
        if not (sigma0 > 0 and np.isfinite(sigma0)):
            raise ValueError(f"sigma0 must be > 0 (kgf/cm², compression), got {sigma0!r}")
        stress = np.broadcast_to((-sigma0 * voigt.kronecker(self.dim))[:, None, None],
                                 (self.n_voigt, self.n_el, self.n_qp)).copy()
        Dp = np.moveaxis(self.D, (0, 1), (-2, -1))
        strain = np.moveaxis(np.linalg.solve(Dp, np.moveaxis(stress, 0, -1)[..., None])[..., 0], -1, 0)
        ref = strain[:, :1, :1]
        if np.abs(strain - ref).max() > 1e-10 * np.abs(ref).max():
            raise ValueError("set_isotropic needs the same strain D⁻¹σ at every point (a rotated cubic "
                             "stiffness); this D gives a non-uniform strain under an isotropic stress")
        strain = np.broadcast_to(ref, strain.shape).copy()
        self.committed = (strain, stress)
        self.trial = None
        self.initial_strain = float(ref[0, 0, 0])
        return strain.copy()

