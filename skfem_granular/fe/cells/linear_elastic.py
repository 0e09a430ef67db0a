"""Isotropic linear elasticity at every quadrature point: the reference cell
of the cell protocol (:mod:`skfem_granular.fe.cells.protocol`), for patch
tests and for elastic inclusions in a mixed medium.

FE conventions: tension positive, Voigt order and engineering shear of
:mod:`skfem_granular.fe.voigt`; units kgf/cm².
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe import voigt
from skfem_granular.fe.cells.protocol import empty_history


def isotropic_stiffness(E, nu, dim):
    """Elastic D (n_v, n_v, …) of Young's modulus E and Poisson's ratio ν
    (scalars or arrays broadcast together: the trailing axes of D).

    dim = 3: the full isotropic law; dim = 2: plane strain (ε_zz = 0),
    D = [[λ + 2μ, λ, 0], [λ, λ + 2μ, 0], [0, 0, μ]] with λ = Eν/((1 + ν)(1 − 2ν)),
    μ = E/(2(1 + ν)) (D acts on engineering shear, so the shear entry is μ)."""
    E = np.asarray(E, dtype=float)
    nu = np.asarray(nu, dtype=float)
    if np.any(E <= 0) or np.any(nu <= -1) or np.any(nu >= 0.5):
        raise ValueError(f"need E > 0 and -1 < nu < 0.5, got E={E!r}, nu={nu!r}")
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    lam, mu = np.broadcast_arrays(lam, mu)
    nv = voigt.n_voigt(dim)
    sh = voigt.shear_mask(dim)
    D = np.zeros((nv, nv) + lam.shape)
    for a in range(nv):
        if sh[a]:
            D[a, a] = mu
        else:
            for b in range(nv):
                if not sh[b]:
                    D[a, b] = lam + (2 * mu if a == b else 0.0)
    return D


class ElasticCell:
    """The protocol of a cell with a fixed tangent D (n_v, n_v, n_el, n_qp)
    per point, σ = D ε (no history): :meth:`integrate`, :meth:`commit`,
    :meth:`revert`, :meth:`fields`, :meth:`history`.  Subclasses set
    ``D``, ``n_voigt``, ``n_el``, ``n_qp``, ``dim``, ``committed`` and
    ``trial`` and their own :meth:`set_isotropic`."""

    def integrate(self, strain):
        """σ = D ε and D for the total FE strain (n_v, n_el, n_qp)."""
        strain = np.asarray(strain, dtype=float)
        want = (self.n_voigt, self.n_el, self.n_qp)
        if strain.shape != want:
            raise ValueError(f"strain must have shape {want}, got {strain.shape}")
        stress = np.einsum("abeq,beq->aeq", self.D, strain)
        self.trial = (strain.copy(), stress)
        return stress.copy(), self.D.copy()

    def commit(self):
        if self.trial is None:
            raise RuntimeError("commit() without a trial state: call integrate() first")
        self.committed, self.trial = self.trial, None

    def revert(self):
        self.trial = None

    def fields(self, which="committed"):
        """strain, stress (n_v, n_el, n_qp) of the committed (or trial) state."""
        st = self.committed if which == "committed" else self.trial
        if st is None:
            raise RuntimeError(f"no {which} state (integrate first)")
        return dict(strain=st[0].copy(), stress=st[1].copy())

    def history(self, which="committed"):
        """No bounded history: zeros."""
        return empty_history()


class LinearElasticCell(ElasticCell):
    """Isotropic linear elastic cell (plane strain in 2-D).

    Parameters
    ----------
    E, nu : Young's modulus (kgf/cm²) and Poisson's ratio; scalars or arrays
        broadcastable to (n_el, n_qp) (e.g. ``E[:, None]`` per element).
    n_el, n_qp : elements and quadrature points per element.
    dim : 2 (plane strain) or 3.

    The natural state (zero strain and stress) is committed on construction.
    :meth:`set_isotropic` (σ0 > 0, compression positive) commits the state of
    the isotropic stress −σ0 in the plane of the model:

    * 3-D: σ = −σ0 I, ε = −σ0/(3K) in every normal component,
      K = E/(3(1 − 2ν));
    * 2-D: σxx = σyy = −σ0 with ε_zz = 0 (plane strain; σ_zz = −2νσ0 follows),
      ε = −σ0/(2(λ + μ)) = −σ0 (1 + ν)(1 − 2ν)/E in εxx and εyy.

    ``initial_strain`` is that normal strain (a float for scalar E, ν; the
    mean over the points otherwise).
    """

    def __init__(self, E, nu, n_el, n_qp, dim):
        self.dim = int(dim)
        self.n_voigt = voigt.n_voigt(self.dim)
        if self.dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        self.n_el = int(n_el)
        self.n_qp = int(n_qp)
        sh = (self.n_el, self.n_qp)
        self.E = np.broadcast_to(np.asarray(E, dtype=float), sh)
        self.nu = np.broadcast_to(np.asarray(nu, dtype=float), sh)
        self.D = isotropic_stiffness(self.E, self.nu, self.dim)       # (n_v, n_v, n_el, n_qp)
        z = np.zeros((self.n_voigt,) + sh)
        self.committed = (z, z.copy())
        self.trial = None
        self.initial_strain = 0.0

    def _normal_strain(self, sigma0):
        E, nu = self.E, self.nu
        if self.dim == 3:
            return -sigma0 * (1 - 2 * nu) / E                  # −σ0/(3K)
        return -sigma0 * (1 + nu) * (1 - 2 * nu) / E           # −σ0/(2(λ + μ))

    def set_isotropic(self, sigma0):
        """Commit the isotropic state at σ0 > 0 (see the class); returns its
        FE strain (n_v, n_el, n_qp)."""
        sigma0 = float(sigma0)
        if not (sigma0 > 0 and np.isfinite(sigma0)):
            raise ValueError(f"sigma0 must be > 0 (kgf/cm², compression), got {sigma0!r}")
        e = self._normal_strain(sigma0)
        strain = np.zeros((self.n_voigt, self.n_el, self.n_qp))
        strain[~voigt.shear_mask(self.dim)] = e
        stress = np.einsum("abeq,beq->aeq", self.D, strain)
        self.committed = (strain, stress)
        self.trial = None
        e = np.asarray(e)
        self.initial_strain = float(e.flat[0]) if np.all(e == e.flat[0]) else float(np.mean(e))
        return strain.copy()

