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
import scipy.sparse.linalg as spla

__all__ = ["BIFURCATION_THRESHOLD", "det_sign", "state_stability"]

#: |ψ·g|/(‖ψ‖‖g‖) below this at a sign change of det K_ff: bifurcation
#: (the load is orthogonal to the critical mode), above: limit point.  A
#: smooth load direction of a mesh of n elements projects on a generic
#: unit vector by O(1/√n) ≈ 0.06 for n = 256, so 1e-2 separates "by
#: symmetry zero" from "generic".
BIFURCATION_THRESHOLD = 1e-2


def _parity(perm):
    """+1/−1: the parity of a permutation (cycle decomposition, O(n))."""
    perm = np.asarray(perm)
    seen = np.zeros(perm.size, dtype=bool)
    transpositions = 0
    for i in range(perm.size):
        if seen[i]:
            continue
        j, length = i, 0
        while not seen[j]:
            seen[j] = True
            j = perm[j]
            length += 1
        transpositions += length - 1
    return -1 if transpositions % 2 else 1


def det_sign(lu):
    """sign(det A) of a SuperLU factorisation Pr A Pc = L U (L unit lower):
    sign(∏ diag U) · parity(Pr) · parity(Pc); 0 if a pivot is zero."""
    d = lu.U.diagonal()
    if np.any(d == 0):
        return 0
    s = -1 if np.count_nonzero(d < 0) % 2 else 1
    return s * _parity(lu.perm_r) * _parity(lu.perm_c)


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


def state_stability(K, g, lu=None, eig=True, K0_scale=1.0):
    """Stability record of the state whose tangent is K (free-free block):
    det_sign, eig_min (the eigenvalue of (K+Kᵀ)/2 nearest zero relative to
    ``K0_scale``; None when not computed or not converged) and mode_load
    |ψ·g|/(‖ψ‖‖g‖).  ``lu``: a SuperLU factorisation of K if one is at hand."""
    if lu is None:
        try:
            lu = spla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A")
        except RuntimeError:                      # exactly singular
            return dict(det_sign=0, eig_min=None, mode_load=None)
    out = dict(det_sign=int(det_sign(lu)), eig_min=None, mode_load=None)
    psi = _inverse_iteration(lambda b: lu.solve(np.asarray(b, dtype=float), trans="T"), g.size)
    out["mode_load"] = float(abs(psi @ g) / max(np.linalg.norm(g), 1e-300))
    if eig:
        Ks = 0.5 * (K + K.T).tocsc()
        try:
            val = spla.eigsh(Ks, k=1, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-6)[0]
            out["eig_min"] = float(val / K0_scale)
        except (RuntimeError, spla.ArpackNoConvergence):
            out["eig_min"] = None
    return out
