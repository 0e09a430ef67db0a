"""The Newton correction K du = −r by smoothed-aggregation algebraic multigrid
(pyamg) preconditioning BiCGSTAB: the iterative solver of large 3-D
tangents (``linear_solver = "amg"``, docs/linear_solve.md).

The hierarchy is built on the symmetric part (K + Kᵀ)/2 of a tangent with the
rigid-body modes of the free DOFs as near-null space (d translations and
d(d − 1)/2 rotations from the DOF coordinates: 3 modes in 2-D, 6 in 3-D) and
is *reused* for the tangents of later Newton iterations and load steps: the
Krylov method runs on the current, possibly non-symmetric consistent tangent
(the Mindlin partial-slip tangent of Chapter 3, eqs. 3.9–3.12 of the report,
is not symmetric) and only the preconditioner is old.  It is rebuilt on the
current tangent when

* a solve would need more iterations per decade of residual reduction than
  ``rebuild_factor`` (2) × the rate measured right after the last build (the
  rate, not the count, because Newton's forcing term changes the tolerance
  from one iteration to the next): BiCGSTAB on an old hierarchy is stopped
  at that bound, or
* BiCGSTAB breaks down.

A fresh hierarchy gets ``maxiter`` (100) iterations; 20–32 reach 1e-8 on
the hex20 and quad8 elastic tangents of 10³–10⁵ DOFs measured.

If a fresh hierarchy still fails (an indefinite or near-singular tangent near
a limit load), that one tangent is solved directly (SuperLU on the nested-
dissection ordering), counted in ``stats["direct_fallbacks"]``; a singular
tangent then raises :class:`SingularTangent` as the direct solvers do.

Those factors are then **kept as the preconditioner of the following
tangents**: once a direct factorisation exists (a fallback's, or the
stability monitor's of a converged tangent), each solve first runs
BiCGSTAB preconditioned by that LU, at most ``lu_maxiter`` (30) iterations;
then the old hierarchy within its rate bound (no rebuild); only if both
fail is the current tangent factored, and its factors replace the old ones.
Near a limit load the tangent has soft modes a smoothed-aggregation
hierarchy of the rigid-body near-null space does not capture (contacts
near their Coulomb cap: a Mindlin tangential stiffness → 0 as |T| → fN,
eqs. 3.9–3.12), and consecutive Newton tangents differ by ~1 %: on four
consecutive near-failure tangents of a random 16³ box (56 349 DOFs) the
LU of the first one brings BiCGSTAB to 1e-8 in 3–6 iterations (1–1.7 s)
where a fresh factorisation costs 24 s and the hierarchy does not
converge (docs/cost3d.md).  At most one LU is held: the old one is dropped
before a new factorisation.

The Newton solves keep no LU, hence no sign(det K).  When the stability
monitors of strain and arc-length control ask for the factors of the
converged tangent (:meth:`AMGSolver.factor_of_current`), that tangent is
factored once by ``splu-nd`` (nested dissection: on 3-D meshes above 10⁴
DOFs 1.8–4.6× faster and 1.6× smaller than the minimum-degree SuperLU the
monitors would use otherwise),
so det K keeps its exact sign, at the price of one direct factorisation per
converged step under those controls; stress control asks for none.
Units: whatever K and r carry (kgf/cm, kgf in the FE model).
"""
from __future__ import annotations

import numpy as np

# scipy.sparse.linalg is imported where it is used, as in fe.linear_solve (the
# commands without a finite-element run need not pay its import)


def rigid_body_modes(coords, components):
    """The rigid-body displacements of the DOFs as columns (n, 3) in 2-D or
    (n, 6) in 3-D: the d translations e_k, then the rotations ω × x about
    z (2-D: the only one), x and y, evaluated at the DOF coordinates.

    coords (d, n): the coordinates (cm) of the n DOFs; components (n,): the
    displacement component 0 … d−1 each DOF carries.  Rows of fixed DOFs are
    simply absent (the modes of the free DOFs)."""
    X = np.asarray(coords, dtype=float)
    c = np.asarray(components)
    if X.ndim != 2 or X.shape[0] not in (2, 3):
        raise ValueError(f"coords must have shape (d, n) with d = 2 or 3, got {X.shape}")
    d, n = X.shape
    if c.shape != (n,) or np.any((c < 0) | (c >= d)):
        raise ValueError(f"components must be {n} integers in 0 … {d - 1}, got shape {c.shape}")
    rotations = [(0, 1)] if d == 2 else [(0, 1), (1, 2), (2, 0)]     # about z, x, y
    B = np.zeros((n, d + len(rotations)))
    for k in range(d):
        B[c == k, k] = 1.0
    for m, (i, j) in enumerate(rotations):
        # rotation in the (i, j) plane: u_i = −x_j, u_j = x_i
        B[c == i, d + m] = -X[j, c == i]
        B[c == j, d + m] = X[i, c == j]
    return B


def v_cycle_preconditioner(ml):
    """The preconditioner M ≈ K⁻¹ of one V-cycle of the hierarchy ``ml`` from
    a zero initial guess: bit for bit ``ml.aspreconditioner(cycle="V")``,
    without the two fine-level residual norms pyamg's ``solve`` computes
    around the cycle (‖b − A·0‖ before it and ‖b − A x‖ after it, for a
    stopping test that one cycle never uses): 2 of the ~7 fine-level
    matrix-vector products of a preconditioner application.  Falls back to
    ``aspreconditioner`` where the hierarchy has one level or the pyamg
    version has no ``_MultilevelSolver__solve`` (the V-cycle itself)."""
    import scipy.sparse.linalg as spla          # third-party, lazy: see the imports above
    cycle = getattr(ml, "_MultilevelSolver__solve", None)
    if cycle is None or len(ml.levels) < 2:
        return ml.aspreconditioner(cycle="V")
    A = ml.levels[0].A

    def matvec(b):
        b = np.ravel(np.asarray(b, dtype=np.result_type(b, A.dtype)))
        x = np.zeros_like(b)
        cycle(0, x, b, "V", 1)
        return x

    return spla.LinearOperator(A.shape, matvec, dtype=A.dtype)


class AMGSolver:
    """Smoothed-aggregation AMG (pyamg) on (K + Kᵀ)/2 preconditioning
    BiCGSTAB on K, the hierarchy reused across Newton iterations and steps.

    ``coords`` (d, n), ``components`` (n,): the free DOFs' coordinates and
    displacement components (for :func:`rigid_body_modes`).  ``maxiter``:
    BiCGSTAB iterations per column before the solve counts as failed;
    ``rebuild_factor``: the rebuild bound on iterations per decade relative
    to the rate right after a build (module docstring).  ``direct``: a
    callable returning a fresh direct solver (``factor``/``solve``) for the
    fallback.  ``lu_maxiter``: BiCGSTAB iterations per column on the LU of
    an earlier tangent before that preconditioner counts as failed.
    ``stats`` counts ``amg_setups``, ``krylov_iterations`` (all BiCGSTAB
    iterations), ``direct_fallbacks``, ``monitor_factorizations`` and
    ``lu_preconditioned_solves`` (columns solved on an earlier tangent's LU)."""

    name = "amg"

    def __init__(self, coords, components, direct, maxiter=100, rebuild_factor=2.0, lu_maxiter=30):
        try:
            import pyamg
        except ImportError:                               # a core dependency: only a broken install
            raise ValueError("linear_solver 'amg' needs pyamg: pip install pyamg") from None
        if coords is None or components is None:
            raise ValueError("linear_solver 'amg' needs the DOF coordinates and components (the Solver passes them)")
        if not (isinstance(maxiter, (int, np.integer)) and maxiter >= 1):
            raise ValueError(f"amg maxiter must be an integer >= 1, got {maxiter!r}")
        if not (isinstance(lu_maxiter, (int, np.integer)) and lu_maxiter >= 1):
            raise ValueError(f"amg lu_maxiter must be an integer >= 1, got {lu_maxiter!r}")
        if not (np.isfinite(rebuild_factor) and rebuild_factor > 1.0):
            raise ValueError(f"amg rebuild_factor must be a number > 1, got {rebuild_factor!r}")
        self._pyamg = pyamg
        self.B = rigid_body_modes(coords, components)
        self._new_direct = direct
        self.maxiter = int(maxiter)
        self.lu_maxiter = int(lu_maxiter)
        self.rebuild_factor = float(rebuild_factor)
        self._ml = None                  # the hierarchy
        self._M = None                   # its V-cycle as a preconditioner
        self._rate = None                # iterations per decade right after the build
        self._A = None
        self._direct = None              # the fallback's factors, of the current tangent only
        self._lu = None                  # the factors of an earlier tangent: the preconditioner of this one
        self.stats = dict(amg_setups=0, krylov_iterations=0, direct_fallbacks=0, monitor_factorizations=0,
                          lu_preconditioned_solves=0)

    # ------------------------------------------------------------------ setup
    def _build(self, A):
        if A.shape[0] != self.B.shape[0]:
            raise ValueError(f"tangent has {A.shape[0]} rows, the solver was set up for {self.B.shape[0]} DOFs")
        S = (0.5 * (A + A.T)).tocsr()
        self._ml = self._pyamg.smoothed_aggregation_solver(S, B=self.B, strength="symmetric")
        self._M = v_cycle_preconditioner(self._ml)
        self._rate = None
        self.stats["amg_setups"] += 1

    def factor(self, A):
        """Take the tangent A for the next solves (no work: the hierarchy of
        an earlier tangent is kept until a solve asks for a rebuild)."""
        self._A = A.tocsr()
        if self._direct is not None:                      # the last factors precondition the next tangents
            self._lu = self._direct
        self._direct = None
        if self._ml is None:
            self._build(self._A)

    # ------------------------------------------------------------------ solve
    def _bicgstab(self, b, rtol, maxiter, M=None):
        import scipy.sparse.linalg as spla      # third-party, lazy: see the imports above
        A = self._A
        M = self._M if M is None else M
        count = [0]

        def cb(_):
            count[0] += 1

        # b scaled to unit norm: scipy's breakdown tests are absolute (ρ < eps²),
        # and the last Newton corrections have ‖b‖ at round-off of ‖f‖
        bn = np.linalg.norm(b)
        with np.errstate(all="ignore"):
            x, info = spla.bicgstab(A, b / bn, rtol=rtol, atol=0.0, maxiter=maxiter, M=M, callback=cb)
        x *= bn
        self.stats["krylov_iterations"] += count[0]
        ok = (info == 0 and np.all(np.isfinite(x))
              and np.linalg.norm(A @ x - b) <= rtol * bn * (1 + 1e-6))
        return (x if ok else None), count[0]

    def _rate_of(self, its, rtol):
        return its / max(-np.log10(rtol), 1.0)

    def _old_hierarchy_cap(self, rtol):
        """The iterations an old hierarchy gets: ``rebuild_factor`` × its rate per decade."""
        return min(self.maxiter, int(np.ceil(self.rebuild_factor * self._rate * max(-np.log10(rtol), 1.0))))

    def _lu_preconditioner(self):
        import scipy.sparse.linalg as spla      # third-party, lazy: see the imports above
        return spla.LinearOperator(self._A.shape, matvec=self._lu.solve, dtype=float)

    def _column(self, b, rtol):
        if not np.any(b):
            return np.zeros_like(b)
        if self._lu is not None:                          # near a limit load: the earlier LU, then
            x, _ = self._bicgstab(b, rtol, self.lu_maxiter, self._lu_preconditioner())
            if x is not None:
                self.stats["lu_preconditioned_solves"] += 1
                return x
            if self._rate is None:                        # no measured rate: no bound for the hierarchy
                return None
            x, _ = self._bicgstab(b, rtol, self._old_hierarchy_cap(rtol))   # the old hierarchy, no rebuild
            return x                                      # None: factor this tangent
        fresh = self._rate is None
        # an old hierarchy gets the iterations its bound allows, no more
        cap = self.maxiter if fresh else self._old_hierarchy_cap(rtol)
        x, its = self._bicgstab(b, rtol, cap)
        if x is not None:
            if fresh:
                self._rate = max(self._rate_of(its, rtol), 1.0)
            return x
        if not fresh:                                     # an old hierarchy: rebuild on this tangent
            self._build(self._A)
            x, its = self._bicgstab(b, rtol, self.maxiter)
            if x is not None:
                self._rate = max(self._rate_of(its, rtol), 1.0)
                return x
        return None

    def _fallback(self, b):
        from_direct = self._direct
        if from_direct is None:
            self._lu = None                               # hold one LU at a time
            from_direct = self._new_direct()
            from_direct.factor(self._A)                   # SingularTangent propagates
            self._direct = from_direct
            self.stats["direct_fallbacks"] += 1
        return from_direct.solve(b)

    def factor_of_current(self):
        """The direct (``splu-nd``) factors of the current tangent, with
        ``det_sign()`` and ``solve_t(b)``: those of a fallback, else factored
        now (once per tangent, counted in ``monitor_factorizations``); None
        when the tangent is singular (the monitor then reports det K = 0)."""
        if self._direct is None and self._A is not None:
            self._lu = None                               # hold one LU at a time
            d = self._new_direct()
            try:
                d.factor(self._A)
            except RuntimeError:              # linear_solve.SingularTangent (a RuntimeError)
                return None
            self._direct = d
            self.stats["monitor_factorizations"] += 1
        return self._direct

    def solve(self, b, rtol=1e-10):
        """x with ‖K x − b‖ ≤ rtol ‖b‖ for every column of b ((n,) or (n, k)),
        K the tangent of the last :meth:`factor`."""
        if not (0.0 < rtol < 1.0):
            raise ValueError(f"rtol must be in (0, 1), got {rtol!r}")
        b = np.asarray(b, dtype=float)
        if self._direct is not None:
            return self._direct.solve(b)
        cols = b.reshape(b.shape[0], -1)
        xs = []
        for j in range(cols.shape[1]):
            x = self._column(np.ascontiguousarray(cols[:, j]), rtol)
            if x is None:
                return self._fallback(b)
            xs.append(x)
        return xs[0] if b.ndim == 1 else np.column_stack(xs)


__all__ = ["AMGSolver", "rigid_body_modes", "v_cycle_preconditioner"]
