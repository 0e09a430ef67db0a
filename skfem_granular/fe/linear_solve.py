"""The linear solve of the Newton correction K du = -r on the free DOFs: direct (SuperLU,
PARDISO) and Krylov methods, chosen by name (docs/linear_solve.md).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla


class SingularTangent(RuntimeError):
    """The factorisation met a zero pivot (or PARDISO had to perturb one)."""


# --------------------------------------------------------------------------- #
# linear solvers of the Newton correction K du = −r on the free DOFs
# --------------------------------------------------------------------------- #
# Measured choices (docs/linear_solve.md, benchmarks/linear_solve.py): below
# AUTO_PARDISO_DOFS free DOFs SuperLU is as fast as PARDISO and costs no import
# (pypardiso + MKL take ~0.5 s to import and load); above it PARDISO with the
# symbolic analysis done once per pattern is several times faster.
AUTO_PARDISO_DOFS = 20_000


LINEAR_SOLVERS = {
    "auto": "pardiso above AUTO_PARDISO_DOFS free DOFs when pypardiso imports, else splu",
    "splu": "SuperLU (scipy), minimum-degree ordering of AᵀA + A (MMD_AT_PLUS_A)",
    "splu-colamd": "SuperLU with scipy's default COLAMD ordering (the driver's solver before issue 9)",
    "pardiso": "Intel MKL PARDISO through pypardiso, ordering and symbolic analysis once per pattern",
    "gmres": "GMRES on the consistent tangent, preconditioned by the SuperLU factors of an earlier "
             "tangent; refactored when GMRES needs more than krylov_maxiter iterations",
    "bicgstab": "BiCGSTAB, otherwise as gmres",
}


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
        try:
            self._lu = spla.splu(A.tocsc(), permc_spec=self.permc_spec)
        except RuntimeError as exc:           # "Factor is exactly singular"
            self._lu = None
            raise SingularTangent(str(exc)) from None

    def solve(self, b):
        return self._lu.solve(b)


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


def _direct(name):
    if name == "splu":
        return _SuperLU("MMD_AT_PLUS_A")
    if name == "splu-colamd":
        return _SuperLU("COLAMD")
    if name == "pardiso":
        return _Pardiso()
    raise AssertionError(name)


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
    and solves with Kᵀ of the *current* tangent: :meth:`lu_of_current`
    returns a SuperLU factorisation of it when this solver holds one
    (``splu``, ``splu-colamd``, and Krylov right after a refactorisation),
    else None; the monitors then factor the tangent themselves (once per
    converged step, not per iteration).
    """

    def __init__(self, name="auto", n=None, krylov_maxiter=10):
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
            big = n is None or n > AUTO_PARDISO_DOFS
            base = "pardiso" if big and pardiso_available() else "splu"
        self.direct = _direct(base)
        self.name = f"{name}+{base}" if self.krylov else base
        self._M = None                    # shape of the factored tangent (the preconditioner's, Krylov)
        self._A = None                    # the current tangent
        self._current = False             # the factors are those of the current tangent
        self.stats = dict(factorizations=0, solves=0, krylov_iterations=0, refactorizations=0)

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
        if not self.krylov or self._M != A.shape:
            self._factor(A)
        else:
            self._current = False

    def solve(self, b, rtol=1e-10):
        """x with ‖A x − b‖ ≤ rtol ‖b‖ (Krylov; each column) or the direct
        solution, for the tangent of the last :meth:`factor`; b (n,) or (n, k)."""
        b = np.asarray(b, dtype=float)
        self.stats["solves"] += 1
        if self._current:
            return self.direct.solve(b)
        cols = b.reshape(b.shape[0], -1)
        xs = []
        for j in range(cols.shape[1]):
            x = self._krylov(self._A, cols[:, j], rtol)
            if x is None:                 # too many iterations: refactor on this tangent
                self.stats["refactorizations"] += 1
                self._factor(self._A)
                return self.direct.solve(b)
            xs.append(x)
        return xs[0] if b.ndim == 1 else np.column_stack(xs)

    def lu_of_current(self):
        """The SuperLU factorisation of the current tangent, or None."""
        lu = getattr(self.direct, "_lu", None)
        return lu if self._current else None

    def _krylov(self, A, b, rtol):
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
