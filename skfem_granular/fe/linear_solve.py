"""The linear solve of the Newton correction K du = -r on the free DOFs: direct (SuperLU,
SuperLU on a nested-dissection ordering, PARDISO), Krylov methods and smoothed-aggregation
AMG + BiCGSTAB (:mod:`skfem_granular.fe.amg_solve`), chosen by name (docs/linear_solve.md).

Every direct solver offers ``factor(A)``, ``solve(b)`` (b (n,) or (n, k)); the SuperLU
ones also ``solve_t(b)`` (with Aᵀ) and ``det_sign()`` (sign of det A), which the
stability monitors use (:mod:`skfem_granular.fe.stability`).
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe.amg_solve import AMGSolver
from skfem_granular.key_types import LINEAR_SOLVERS  # noqa: F401  (the names and what each does)

# scipy.sparse(.linalg) is imported in the functions that use it: 0.3-0.45 s
# of every start (with scikit-fem, fe.assembly) that the commands without a
# finite-element run (--help, arrays, scm, schema, contact) need not pay.


#: A direct solve whose relative residual ‖A x − b‖/‖b‖ exceeds this met a
#: tangent singular to rounding (a backward-stable LU leaves ~ε·cond(A):
#: 1e-6 is cond ≈ 1e10); counted, not raised (LinearSolver._checked).
DIRECT_RTOL = 1e-6


class SingularTangent(RuntimeError):
    """The factorisation met a zero pivot (or PARDISO had to perturb one)."""


# --------------------------------------------------------------------------- #
# linear solvers of the Newton correction K du = −r on the free DOFs
# --------------------------------------------------------------------------- #
# Measured choices (docs/linear_solve.md, benchmarks/linear_solve_scale.py):
# below AUTO_ND_DOFS free DOFs SuperLU's own minimum-degree ordering is as
# fast as anything (≤ 0.3 s a factorisation); above it SuperLU on a nested-
# dissection ordering with diagonal preference is 1.4–2× faster on regular
# tangents and 30–65× faster on the near-singular tangents of a failing step,
# where MMD's threshold pivoting leaves the diagonal and the fill grows five-
# fold (128 s and 3.5 GB for one factorisation of 99k DOFs).  PARDISO (the
# optional extra) is no faster than that and is used only when asked for.
AUTO_ND_DOFS = 10_000
# 3-D (hex20 boxes, benchmarks/linear_solve_3d.py): above AUTO_AMG_DOFS_3D
# free DOFs AMG + BiCGSTAB (setup + one solve) is faster than one splu-nd
# factorisation + solve, and its memory grows linearly instead of ~n^(4/3).
AUTO_AMG_DOFS_3D = 10_000




_MKL_LOADS = []                 # [True] once MKL's runtime has loaded in this process


def pardiso_available():
    """True when pypardiso imports and MKL's runtime loads (the latter
    checked once per process)."""
    try:
        import pypardiso
    except ImportError:
        return False
    if not _MKL_LOADS:
        try:
            pypardiso.PyPardisoSolver()
        except Exception:       # OSError/ImportError: mkl_rt not found
            return False
        _MKL_LOADS.append(True)
    return True


class _SuperLU:
    """Direct solve by ``scipy.sparse.linalg.splu``."""

    def __init__(self, permc_spec="MMD_AT_PLUS_A"):
        self.permc_spec = permc_spec
        self.name = "splu" if permc_spec == "MMD_AT_PLUS_A" else "splu-" + permc_spec.lower()
        self._lu = None

    def factor(self, A):
        import scipy.sparse.linalg as spla      # third-party, lazy: see the imports above
        try:
            self._lu = spla.splu(A.tocsc(), permc_spec=self.permc_spec)
        except RuntimeError as exc:           # "Factor is exactly singular"
            self._lu = None
            raise SingularTangent(str(exc)) from None

    def solve(self, b):
        return self._lu.solve(b)

    def solve_t(self, b):
        return self._lu.solve(np.asarray(b, dtype=float), trans="T")

    def det_sign(self):
        return det_sign(self._lu)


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


# ------------------------------------------------------ nested dissection
def node_graph(A, dof_node):
    """The node graph (CSR, no diagonal, symmetric) of A's sparsity, the
    DOFs grouped into nodes by ``dof_node`` (DOF → node index)."""
    import scipy.sparse as sp      # third-party, lazy: see the imports above
    m = int(dof_node.max()) + 1
    C = A.tocoo()
    G = sp.csr_matrix((np.ones(C.nnz, np.int8), (dof_node[C.row], dof_node[C.col])), shape=(m, m))
    G = (G + G.T).tocsr()
    G.setdiag(0)
    G.eliminate_zeros()
    G.sort_indices()
    return G


def geometric_nested_dissection(G, xy, leaf=64):
    """A fill-reducing node ordering by nested dissection with coordinate
    bisection: a part is split across its longer extent at the mesh line
    nearest the median coordinate (that line's nodes are the separator when
    no edge crosses it), else at the median with the left half's boundary
    nodes as separator; the order is part, part, separator, recursively,
    down to ``leaf`` nodes.  G: node graph; xy (d, n): node coordinates."""
    n = G.shape[0]
    out = np.empty(n, dtype=np.int64)
    side = np.zeros(n, dtype=np.int8)
    stack = [(np.arange(n), n)]
    while stack:
        idx, end = stack.pop()
        if idx.size <= leaf:
            out[end - idx.size:end] = idx
            continue
        p = xy[:, idx]
        x = p[int(np.argmax(np.ptp(p, axis=1)))]
        c = np.median(x)
        c0 = x[np.argmin(np.abs(x - c))]
        tol = 1e-9 * max(1.0, abs(c0))
        lo, hi, on = x < c0 - tol, x > c0 + tol, np.abs(x - c0) <= tol
        S = None
        if lo.any() and hi.any():
            side[idx[hi]] = 1
            if not side[G[idx[lo]].indices].any():        # the line separates
                S, A_, B_ = idx[on], idx[lo], idx[hi]
            side[idx[hi]] = 0
        if S is None:                                     # the boundary of the left half
            left = x < c
            if left.all() or not left.any():
                out[end - idx.size:end] = idx
                continue
            L = idx[left]
            side[idx[~left]] = 1
            sub = G[L]
            rows = np.repeat(np.arange(L.size), np.diff(sub.indptr))
            sep = np.zeros(L.size, bool)
            sep[rows[side[sub.indices] == 1]] = True
            side[idx[~left]] = 0
            S, A_, B_ = L[sep], L[~sep], idx[~left]
        out[end - S.size:end] = S
        e = end - S.size
        stack.append((B_, e))
        stack.append((A_, e - B_.size))
    return out


class _NestedDissectionSuperLU:
    """Direct solve by SuperLU of P A Pᵀ.

    P: a geometric nested dissection of the node graph (the DOFs of one node
    kept together), from the DOF coordinates ``coords`` (d, n), computed
    once per sparsity pattern together with the gather map A.data → the CSC
    data of P A Pᵀ, so a factorisation is one gather plus ``splu``.  SuperLU
    runs with the natural column order, symmetric mode and a diagonal pivot
    threshold of 0.01: it keeps P and prefers diagonal pivots, so the fill
    stays that of the symmetric ordering on the non-symmetric tangents of
    sliding contacts too.  det(P A Pᵀ) = det A; Aᵀx = b is solved as
    x[p] = LUᵀ⁻¹ b[p]."""

    name = "splu-nd"

    def __init__(self, coords, thresh=0.01):
        if coords is None:
            raise ValueError("linear_solver 'splu-nd' needs the DOF coordinates (the Solver passes them)")
        self.coords = np.asarray(coords, dtype=float)
        self.thresh = float(thresh)
        self._pattern = None
        self._lu = None

    def _order(self, A):
        _, dof_node = np.unique(np.round(self.coords.T, 12), axis=0, return_inverse=True)
        dof_node = dof_node.ravel()
        G = node_graph(A, dof_node)
        xy = np.zeros((self.coords.shape[0], G.shape[0]))
        xy[:, dof_node] = self.coords
        node_perm = geometric_nested_dissection(G, xy)
        rank = np.empty_like(node_perm)
        rank[node_perm] = np.arange(node_perm.size)
        return np.argsort(rank[dof_node], kind="stable")

    def factor(self, A):
        import scipy.sparse as sp      # third-party, lazy: see the imports above
        import scipy.sparse.linalg as spla      # third-party, lazy: see the imports above
        A = A.tocsr()
        p = self._pattern
        if p is None or not (np.array_equal(p[0], A.indptr) and np.array_equal(p[1], A.indices)):
            perm = self._order(A)
            T = sp.csr_matrix((np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), shape=A.shape)
            T = T[perm][:, perm].tocsc()
            T.sort_indices()
            self._perm, self._map, self._csc = perm, T.data.astype(np.int64) - 1, (T.indices, T.indptr)
            self._pattern = (A.indptr.copy(), A.indices.copy())
        Ap = sp.csc_matrix((A.data[self._map], *self._csc), shape=A.shape)
        try:
            self._lu = spla.splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=self.thresh,
                                 options=dict(SymmetricMode=True))
        except RuntimeError as exc:                       # "Factor is exactly singular"
            self._lu = None
            raise SingularTangent(str(exc)) from None

    def _permuted(self, b, trans):
        b = np.asarray(b, dtype=float)
        x = np.empty_like(b)
        x[self._perm] = self._lu.solve(np.ascontiguousarray(b[self._perm]), trans=trans)
        return x

    def solve(self, b):
        return self._permuted(b, "N")

    def solve_t(self, b):
        return self._permuted(b, "T")

    def det_sign(self):
        return det_sign(self._lu)


class _Pardiso:
    """Direct solve by MKL PARDISO (real non-symmetric, mtype 11) through
    pypardiso's wrapper; the fill-reducing ordering and symbolic
    factorisation (phase 11) run once per sparsity pattern, each Newton
    iteration only factors numerically (phase 22) and solves (phase 33).
    A perturbed pivot (``iparm[14]`` > 0) counts as a singular tangent, as
    an exact zero pivot does for SuperLU."""

    name = "pardiso"

    def __init__(self):
        import pypardiso
        self._errors = (pypardiso.pardiso_wrapper.PyPardisoError,)
        self._s = pypardiso.PyPardisoSolver(mtype=11)
        self._pattern = None
        self._A = None

    def _call(self, phase, A, b):
        self._s.set_phase(phase)
        try:
            return self._s._call_pardiso(A, b)
        except self._errors as exc:
            raise SingularTangent(f"PARDISO: {exc}") from None

    def factor(self, A):
        if A.format != "csr" or not A.has_sorted_indices:
            A = A.tocsr()
            A.sort_indices()
        z = np.zeros(A.shape[0])
        if not self._same_pattern(A):
            self._A = None
            self._call(11, A, z)
            self._pattern = (A.indptr, A.indices)
        self._A = None
        self._call(22, A, z)
        if self._s.get_iparm(14) > 0:
            raise SingularTangent(f"PARDISO perturbed {self._s.get_iparm(14)} pivots")
        self._A = A

    def _same_pattern(self, A):
        p = self._pattern
        if p is None:
            return False
        return np.array_equal(p[0], A.indptr) and np.array_equal(p[1], A.indices)

    def solve(self, b):
        return self._call(33, self._A, np.ascontiguousarray(b, dtype=float))

    def __del__(self):
        try:
            self._s.free_memory(everything=True)
        except Exception:
            pass


def _direct(name, coords=None):
    if name == "splu":
        return _SuperLU("MMD_AT_PLUS_A")
    if name == "splu-nd":
        return _NestedDissectionSuperLU(coords)
    if name == "splu-colamd":
        return _SuperLU("COLAMD")
    if name == "pardiso":
        return _Pardiso()
    raise AssertionError(name)


def _auto(n, coords, components):
    """What ``"auto"`` resolves to for n free DOFs (class docstring)."""
    if n is None or n <= AUTO_ND_DOFS or coords is None:
        return "splu"
    if np.shape(coords)[0] == 3 and components is not None and n > AUTO_AMG_DOFS_3D:
        return "amg"
    return "splu-nd"


class LinearSolver:
    """K x = b on the free DOFs: the one linear-solve stack of every control
    (stress, strain, arc length) and every dimension.

    ``name`` is one of :data:`LINEAR_SOLVERS`.  :meth:`factor` takes the
    current tangent; :meth:`solve` then solves for one right-hand side or
    several (columns of an (n, k) array: the bordered system of strain and
    arc-length control needs K⁻¹(−r) and K⁻¹g).  Direct methods factor
    every tangent.  The Krylov methods keep the factors of an earlier
    tangent as a preconditioner for the current consistent tangent and solve
    to the relative residual ``rtol`` the caller gives (Newton passes a
    forcing term that keeps its convergence quadratic); they refactor when
    the Krylov solve needs more than ``krylov_maxiter`` iterations or stops
    short.  ``stats`` counts factorisations, solves and Krylov iterations.

    Stability monitors (:mod:`skfem_granular.fe.stability`) need sign(det K)
    and solves with Kᵀ of the *current* tangent: :meth:`factor_of_current`
    returns the direct solver holding a SuperLU factorisation of it
    (``splu``, ``splu-colamd``, ``splu-nd``, and Krylov right after a
    refactorisation), else None; the monitors then factor the tangent
    themselves (once per converged step, not per iteration).

    ``"amg"`` (:class:`~skfem_granular.fe.amg_solve.AMGSolver`): smoothed-
    aggregation AMG on (K + Kᵀ)/2 with the rigid-body modes, BiCGSTAB on K to
    ``rtol``, the hierarchy reused across iterations and steps and rebuilt
    when the iteration rate grows or a solve fails (then, if a fresh
    hierarchy fails too, that tangent is factored by ``splu-nd``, and those
    factors precondition BiCGSTAB on the following tangents).  Its
    solves keep no LU of the current tangent: :meth:`factor_of_current` factors the current
    tangent by ``splu-nd`` when a stability monitor asks (exact det K sign,
    one factorisation per converged step of strain / arc-length control).

    ``"auto"``: ``splu`` up to :data:`AUTO_ND_DOFS` free DOFs; above, in
    2-D ``splu-nd``, in 3-D ``splu-nd`` up to :data:`AUTO_AMG_DOFS_3D` and
    ``amg`` above (both when the Solver passed coordinates and components).

    ``coords`` (d, n): the coordinates of the n DOFs, for the nested-
    dissection ordering of ``splu-nd`` and the rigid-body modes of ``amg``;
    ``components`` (n,): the displacement component of each DOF (``amg``).
    The Solver passes both.
    """

    def __init__(self, name="auto", n=None, krylov_maxiter=10, coords=None, components=None):
        if name not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {', '.join(map(repr, LINEAR_SOLVERS))}, "
                             f"got {name!r}")
        if not (isinstance(krylov_maxiter, (int, np.integer)) and krylov_maxiter >= 1):
            raise ValueError(f"krylov_maxiter must be an integer >= 1, got {krylov_maxiter!r}")
        self.requested = name
        self.krylov = name in ("gmres", "bicgstab")
        self.krylov_maxiter = int(krylov_maxiter)
        # Krylov: SuperLU factors as the preconditioner (its solve phase is
        # 2-3x cheaper than PARDISO's, which is what a reused factor costs)
        base = "splu" if self.krylov else name
        if base == "pardiso" and not pardiso_available():
            raise ValueError("linear_solver 'pardiso' needs pypardiso (and MKL), which does not import here: "
                             "pip install 'skfem-granular[pardiso]', or choose 'auto' or 'splu'")
        if base == "auto":
            base = _auto(n, coords, components)
        self.amg = None
        if base == "amg":
            self.amg = AMGSolver(coords, components, direct=lambda: _NestedDissectionSuperLU(coords))
            self.direct = None
        else:
            self.direct = _direct(base, coords)
        self.name = f"{name}+{base}" if self.krylov else base
        self._M = None                    # shape of the factored tangent (the preconditioner's, Krylov)
        self._A = None                    # the current tangent
        self._current = False             # the factors are those of the current tangent
        self.stats = dict(factorizations=0, solves=0, krylov_iterations=0, refactorizations=0,
                          amg_setups=0, direct_fallbacks=0, lu_preconditioned_solves=0, singular_solves=0)

    def _amg_stats(self):
        a = self.amg.stats
        self.stats.update(amg_setups=a["amg_setups"], direct_fallbacks=a["direct_fallbacks"],
                          krylov_iterations=a["krylov_iterations"],
                          lu_preconditioned_solves=a["lu_preconditioned_solves"],
                          factorizations=a["direct_fallbacks"] + a["monitor_factorizations"])

    def _factor(self, A):
        self.stats["factorizations"] += 1
        self._M = None
        self.direct.factor(A)
        self._M = A.shape
        self._current = True

    def factor(self, A):
        """Take the tangent A for the next solves: direct methods factor it;
        Krylov methods factor only the first one (or one of a new shape)."""
        self._A = A
        if self.amg is not None:
            self.amg.factor(A)
            self._amg_stats()
            return
        if not self.krylov or self._M != A.shape:
            self._factor(A)
        else:
            self._current = False

    def solve(self, b, rtol=1e-10):
        """x with ‖A x − b‖ ≤ rtol ‖b‖ (Krylov; each column) or the direct
        solution, for the tangent of the last :meth:`factor`; b (n,) or (n, k)."""
        b = np.asarray(b, dtype=float)
        self.stats["solves"] += 1
        if self.amg is not None:
            try:
                return self.amg.solve(b, rtol)
            finally:
                self._amg_stats()
        if self._current:
            return self._checked(self.direct.solve(b), b)
        cols = b.reshape(b.shape[0], -1)
        xs = []
        for j in range(cols.shape[1]):
            x = self._krylov(self._A, cols[:, j], rtol)
            if x is None:                 # too many iterations: refactor on this tangent
                self.stats["refactorizations"] += 1
                self._factor(self._A)
                return self._checked(self.direct.solve(b), b)
            xs.append(x)
        return xs[0] if b.ndim == 1 else np.column_stack(xs)

    def _checked(self, x, b):
        """x of a direct solve, its residual measured: one product with A;
        a relative residual ‖A x − b‖/‖b‖ above DIRECT_RTOL (any column) is
        counted in ``stats["singular_solves"]``.  A factorisation whose pivot is
        zero to rounding but not exactly 0 (a mechanism of the tangent: a
        node whose elements all slide in its direction, a homogeneous box
        in gross slip) returns such a solution without an error.  It is an
        error indicator, not a failure: the Newton loops of homogeneous boxes
        and single arrays, whose tangents are singular in gross slip, reach
        their equilibria through such increments (raising here moved their
        limit loads of 8 tests down by 3–90 %; docs/linear_solve.md)."""
        A = self._A
        X, B = x.reshape(x.shape[0], -1), b.reshape(b.shape[0], -1)
        rel = np.linalg.norm(A @ X - B, axis=0) / np.maximum(np.linalg.norm(B, axis=0), 1e-300)
        if not np.all(rel <= DIRECT_RTOL):                # NaN counts too
            self.stats["singular_solves"] += 1
        return x

    def factor_of_current(self):
        """The direct solver when it holds a SuperLU factorisation of the
        current tangent (with ``det_sign()`` and ``solve_t(b)``), else None
        (``amg``: the ``splu-nd`` factors of the current tangent, factored on
        this call unless a fallback already did; the stability monitors call
        it once per converged step)."""
        if self.amg is not None:
            try:
                return self.amg.factor_of_current()
            finally:
                self._amg_stats()
        ok = self._current and getattr(self.direct, "_lu", None) is not None and hasattr(self.direct, "solve_t")
        return self.direct if ok else None

    def _krylov(self, A, b, rtol):
        import scipy.sparse.linalg as spla      # third-party, lazy: see the imports above
        M = spla.LinearOperator(A.shape, matvec=self.direct.solve, dtype=float)
        count = [0]

        def cb(_):
            count[0] += 1

        m = self.krylov_maxiter
        with np.errstate(all="ignore"):
            if self.requested == "gmres":
                # left-preconditioned: the inner loop watches the preconditioned
                # residual, the true one is tested at a restart, hence 2 cycles
                x, info = spla.gmres(A, b, rtol=rtol, atol=0.0, restart=m, maxiter=2, M=M,
                                     callback=cb, callback_type="pr_norm")
            else:
                x, info = spla.bicgstab(A, b, rtol=rtol, atol=0.0, maxiter=m, M=M, callback=cb)
        self.stats["krylov_iterations"] += count[0]
        if info != 0 or count[0] > m or not np.all(np.isfinite(x)):
            return None
        # scipy's stopping test may use the preconditioned residual: check the true one
        if np.linalg.norm(A @ x - b) > rtol * np.linalg.norm(b) * (1 + 1e-6):
            return None
        return x
