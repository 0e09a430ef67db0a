"""Stability of an equilibrium state from its tangent K_ff (report Chapter 8,
§8.2 and §8.4: failure as a limit point or a bifurcation).

* sign(det K_ff) from a SuperLU factorisation Pr K Pc = L U: the signs of U's
  diagonal and the parities of the two permutations;
* the eigenvalue of the symmetric part (K + Kᵀ)/2 nearest zero (shift-invert
  Lanczos): its sign change is the loss of uniqueness (Hill's criterion);
* the critical mode ψ (left null vector of K_ff by inverse iteration on the
  same LU) and the load's projection on it, |ψ·g|/(‖ψ‖‖g‖): a limit point
  when it is not small (the load does work on the mode), a bifurcation when
  it is (≈ 0: a new branch splits off at the same load).

The monitors work with every linear solver: they use the run's SuperLU
factors of the current tangent when it holds them (``splu``), else they
factor the last tangent once with SuperLU (once per converged step, not per
Newton iteration: PARDISO's and the Krylov solvers' factors do not give
sign(det K) or Kᵀ solves here).
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe.linear_solve import SingularTangent, _SuperLU, det_sign

__all__ = ["BIFURCATION_THRESHOLD", "det_sign", "state_stability"]

#: |ψ·g|/(‖ψ‖‖g‖) below this at a sign change of det K_ff: bifurcation
#: (the load is orthogonal to the critical mode), above: limit point.  A
#: smooth load direction of a mesh of n elements projects on a generic
#: unit vector by O(1/√n) ≈ 0.06 for n = 256, so 1e-2 separates "by
#: symmetry zero" from "generic".
BIFURCATION_THRESHOLD = 1e-2


def _inverse_iteration(solve, n, iterations=4, seed=0):
    x = np.random.default_rng(seed).standard_normal(n)
    x /= np.linalg.norm(x)
    for _ in range(iterations):
        y = solve(x)
        ny = np.linalg.norm(y)
        if not np.isfinite(ny) or ny == 0.0:
            break
        x = y / ny
    return x


def state_stability(K, g, factor=None, eig=True, K0_scale=1.0):
    """Stability record of the state whose tangent is K (free-free block):
    det_sign, eig_min (the eigenvalue of (K+Kᵀ)/2 nearest zero relative to
    ``K0_scale``; None when not computed or not converged) and mode_load
    |ψ·g|/(‖ψ‖‖g‖).  ``factor``: a direct solver holding a SuperLU
    factorisation of K (``det_sign()``, ``solve_t(b)``), if one is at hand;
    else K is factored here (SuperLU, minimum degree)."""
    if factor is None:
        factor = _SuperLU("MMD_AT_PLUS_A")
        try:
            factor.factor(K)
        except SingularTangent:                    # exactly singular
            return dict(det_sign=0, eig_min=None, mode_load=None)
    out = dict(det_sign=int(factor.det_sign()), eig_min=None, mode_load=None)
    psi = _inverse_iteration(factor.solve_t, g.size)
    out["mode_load"] = float(abs(psi @ g) / max(np.linalg.norm(g), 1e-300))
    if eig:
        import scipy.sparse.linalg as spla   # third-party, lazy, as in fe.linear_solve
        Ks = 0.5 * (K + K.T).tocsc()
        try:
            val = spla.eigsh(Ks, k=1, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-6)[0]
            out["eig_min"] = float(val / K0_scale)
        except (RuntimeError, spla.ArpackNoConvergence):
            out["eig_min"] = None
    return out
