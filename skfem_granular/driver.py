"""The FE driver: assembly, boundary tractions, rigid-body modes and the
Newton–Raphson solver with adaptive load steps (report Chapters 7–8).

* Assembly uses scikit-fem's basis (shape-function gradients at the quadrature
  points, integration weights ``dx``, element DOF numbering): the strain
  operator B is taken from ``basis.basis`` once; the internal force ∫ Bᵀσ dx
  is contracted with einsum, the element tangents ∫ Bᵀ D B dx by batched
  matrix products, and summed by ``np.bincount`` into a CSR pattern of the
  free-free block built once per mesh (:class:`StiffnessPattern`) — each
  Newton iteration only fills ``data``.  It equals scikit-fem's
  ``BilinearForm`` assembly of the same D (a test checks this).
* Loads: boundary tractions σ⁰·n on all four edges for any macroscopic stress
  σ⁰ (FacetBasis + LinearForm, one vector per stress component, scaled).
* Rigid-body modes: one corner pinned, the adjacent corner on a roller — a
  statically determinate support, so a self-equilibrated load meets zero
  reactions and no deformation is restrained.
* Newton–Raphson with the consistent tangent (not symmetric once a contact
  slides); the correction K du = −r by the ``linear_solver`` of
  :data:`LINEAR_SOLVERS` — by default SuperLU (minimum-degree ordering of
  AᵀA + A) for small systems, MKL PARDISO (pypardiso, analysis once per
  pattern) above :data:`AUTO_PARDISO_DOFS` free DOFs when it imports;
  measurements and the reasons in docs/linear_solve.md.  Convergence on the
  relative residual and the relative increment; iteration counts, residual
  norms and linear-solver counts of every step recorded.

Signs: tension positive in this module (FE convention); the element material
converts to the compression-positive contact laws.  Units kgf/cm².
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem as fe


class StiffnessPattern:
    """Sparsity pattern of an assembled stiffness, built once per mesh and DOF
    set, and the map from the element matrices to its CSR ``data``.

    ``pos[e, i, j]`` is the position in ``data`` of the element-matrix entry
    K_e[i, j] (element DOFs in scikit-fem's order), or ``nnz`` (a dump bin)
    when its row or column is not kept; assembly is then one
    ``np.bincount(pos, weights=Ke, minlength=nnz + 1)`` — no COO triplets, no
    sort, no duplicate summation per call.  Columns are sorted within each row
    (canonical CSR, as SuperLU and PARDISO expect).
    """

    def __init__(self, dofs, n, keep=None):
        nloc, nel = dofs.shape
        if keep is None:
            keep = np.arange(n)
        keep = np.asarray(keep, dtype=np.int64)
        fmap = np.full(n, -1, dtype=np.int64)
        fmap[keep] = np.arange(keep.size)
        m = keep.size
        d = fmap[dofs.T]                                      # (nel, nloc)
        r = np.broadcast_to(d[:, :, None], (nel, nloc, nloc)).ravel()
        c = np.broadcast_to(d[:, None, :], (nel, nloc, nloc)).ravel()
        ok = (r >= 0) & (c >= 0)
        key = r[ok] * m + c[ok]
        ukey = np.sort(key)                 # (np.unique's hash path is ~50x slower here)
        ukey = ukey[np.concatenate(([True], ukey[1:] != ukey[:-1]))]
        rows = ukey // m
        self.indices = (ukey - rows * m).astype(np.int32)
        self.indptr = np.searchsorted(rows, np.arange(m + 1)).astype(np.int32)
        self.nnz = int(ukey.size)
        pos = np.full(r.size, self.nnz, dtype=np.int64)
        pos[ok] = np.searchsorted(ukey, key)
        self.pos = pos
        self.shape = (m, m)
        self.keep = keep

    def fill(self, Ke):
        """CSR matrix of the element matrices ``Ke`` (nel, nloc, nloc) summed
        into the pattern (the index arrays are shared between calls)."""
        data = np.bincount(self.pos, weights=Ke.ravel(), minlength=self.nnz + 1)[:self.nnz]
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape, copy=False)
        K.has_sorted_indices = True          # by construction (sorted keys)
        return K


class Assembler:
    """Strain operator and assembly on a vector quadrilateral basis."""

    def __init__(self, basis):
        self.basis = basis
        nloc = basis.Nbfun
        nel, nqp = basis.dx.shape
        B = np.zeros((3, nloc, nel, nqp))
        for i in range(nloc):
            G = basis.basis[i][0].grad          # (2, 2, nel, nqp): ∂u_c/∂x_d
            B[0, i] = G[0, 0]
            B[1, i] = G[1, 1]
            B[2, i] = G[0, 1] + G[1, 0]
        self.B = B
        # the same operator element-major for the batched products of the
        # tangent: (nel, nqp, 3, nloc) and its transpose (nel, nloc, 3·nqp)
        self._Bq = np.ascontiguousarray(B.transpose(2, 3, 0, 1))
        self._BqT = np.ascontiguousarray(self._Bq.reshape(nel, nqp * 3, nloc).transpose(0, 2, 1))
        self.dx = basis.dx
        self.dofs = basis.element_dofs           # (nloc, nel)
        self.N = basis.N
        self.area = float(np.sum(self.dx))
        self._patterns = {}

    def strain(self, u):
        """[εxx, εyy, γxy] at the quadrature points, (3, nel, nqp)."""
        return np.einsum("aieq,ie->aeq", self.B, u[self.dofs], optimize=True)

    def force(self, sig):
        """Internal force vector ∫ Bᵀ σ dx."""
        fe_ = np.einsum("aieq,aeq,eq->ie", self.B, sig, self.dx, optimize=True)
        return np.bincount(self.dofs.ravel(), fe_.ravel(), minlength=self.N)

    def element_stiffness(self, D):
        """Element tangents K_e = Σ_q B_qᵀ D_q B_q dx_q, shape (nel, nloc, nloc),
        for D of shape (3, 3, nel, nqp) (units of D × area)."""
        nel, nqp = self.dx.shape
        Dq = (D * self.dx).transpose(2, 3, 0, 1)             # (nel, nqp, 3, 3)
        DB = np.matmul(Dq, self._Bq)                         # (nel, nqp, 3, nloc)
        return np.matmul(self._BqT, DB.reshape(nel, nqp * 3, -1))

    def pattern(self, keep=None):
        """The :class:`StiffnessPattern` of the rows and columns ``keep``
        (default all DOFs), built on first use and cached."""
        k = None if keep is None else np.asarray(keep, dtype=np.int64)
        tag = None if k is None else (k.size, hash(k.tobytes()))
        p = self._patterns.get(tag)
        if p is None or (k is not None and not np.array_equal(p.keep, k)):
            p = StiffnessPattern(self.dofs, self.N, k)
            self._patterns[tag] = p
        return p

    def stiffness(self, D, keep=None):
        """Tangent ∫ Bᵀ D B dx as a CSR matrix (D: (3, 3, nel, nqp)); with
        ``keep`` only the block of those rows and columns (e.g. the free DOFs),
        in the order given."""
        return self.pattern(keep).fill(self.element_stiffness(D))

    def average(self, field):
        """Area average of a quadrature field (…, nel, nqp)."""
        return np.sum(field * self.dx, axis=(-2, -1)) / self.area


def traction_vectors(mesh, element, intorder=4):
    """Load vectors of unit boundary tractions σ⁰·n for σ⁰ = e_xx, e_yy, e_xy."""
    fb = fe.FacetBasis(mesh, element, facets=mesh.boundary_facets(), intorder=intorder)

    @fe.LinearForm
    def Lxx(v, w):
        return w.n[0] * v[0]

    @fe.LinearForm
    def Lyy(v, w):
        return w.n[1] * v[1]

    @fe.LinearForm
    def Lxy(v, w):
        return w.n[1] * v[0] + w.n[0] * v[1]

    return np.stack([Lxx.assemble(fb), Lyy.assemble(fb), Lxy.assemble(fb)])


def support_dofs(basis, L):
    """DOFs fixed to remove rigid-body modes: corner (0, 0) in x and y, corner
    (L, 0) in y."""
    p = basis.mesh.p
    i0 = int(np.argmin(np.hypot(p[0], p[1])))
    i1 = int(np.argmin(np.hypot(p[0] - L, p[1])))
    nd = basis.nodal_dofs
    return np.array([nd[0, i0], nd[1, i0], nd[1, i1]])


class NewtonFailure(RuntimeError):
    """A load step whose Newton iteration did not converge."""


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
    """K du = b on the free DOFs, for :class:`Solver`.

    ``name`` is one of :data:`LINEAR_SOLVERS`.  Direct methods factor every
    tangent.  The Krylov methods keep the factors of an earlier tangent as a
    preconditioner for the current consistent tangent and solve to the
    relative residual ``rtol`` the caller gives (Newton passes a forcing term
    that keeps its convergence quadratic); they refactor when the Krylov
    solve needs more than ``krylov_maxiter`` iterations or stops short.
    ``stats`` counts factorisations, solves and Krylov iterations.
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
        self._M = None                    # the preconditioner's factors are those of self.direct
        self.stats = dict(factorizations=0, solves=0, krylov_iterations=0, refactorizations=0)

    def _factor(self, A):
        self.stats["factorizations"] += 1
        self._M = None
        self.direct.factor(A)
        self._M = A.shape

    def solve(self, A, b, rtol=1e-10):
        """x with ‖A x − b‖ ≤ rtol ‖b‖ (Krylov) or the direct solution."""
        self.stats["solves"] += 1
        if not self.krylov or self._M != A.shape:
            self._factor(A)
            return self.direct.solve(b)
        x = self._krylov(A, b, rtol)
        if x is None:                     # too many iterations: refactor on this tangent
            self.stats["refactorizations"] += 1
            self._factor(A)
            x = self.direct.solve(b)
        return x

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


class Solver:
    """Static equilibrium of the aggregate under boundary tractions.

    Holds the committed displacement; :meth:`solve_step` runs Newton for a
    target macroscopic stress and, on success, leaves a trial state that the
    caller commits (:meth:`commit`) or throws away (:meth:`revert`).

    ``linear_solver``: one of :data:`LINEAR_SOLVERS` (``"auto"``, ``"splu"``,
    ``"splu-colamd"``, ``"pardiso"``, ``"gmres"``, ``"bicgstab"``); an unknown
    name is a ValueError listing them.  ``linear_solver`` after construction
    holds what ``"auto"`` resolved to.
    """

    def __init__(self, basis, material, L, tol=1e-8, tol_u=1e-8, max_iterations=25,
                 linear_solver="auto"):
        self.asm = Assembler(basis)
        self.material = material
        self.L = float(L)
        self.F = traction_vectors(basis.mesh, basis.elem)
        fixed = support_dofs(basis, self.L)
        self.free = np.setdiff1d(np.arange(basis.N), fixed)
        self.linear = LinearSolver(linear_solver, n=self.free.size)
        self.linear_solver = self.linear.name       # what "auto" resolved to
        self.doflocs = basis.doflocs
        self.tol = float(tol)
        self.tol_u = float(tol_u)
        self.max_iterations = int(max_iterations)
        self.u = np.zeros(basis.N)
        self.u_trial = None

    def set_isotropic(self, sigma0):
        """Exact initial state under isotropic compression σ0 (kgf/cm²):
        uniform strain, u = ε·x (corner at the origin stays put)."""
        eps = self.material.set_isotropic(sigma0)
        e0 = eps[0, 0, 0]                        # FE strain (negative)
        b = self.asm.basis
        comp = np.zeros(self.asm.N, dtype=int)   # which component each DOF carries
        for name in ("nodal_dofs", "facet_dofs", "interior_dofs"):
            d = getattr(b, name, None)
            if d is not None and d.size:
                comp[d[1]] = 1
        self.u = e0 * self.doflocs[comp, np.arange(self.asm.N)]
        return self.u

    def external(self, sig0):
        """Load vector of the FE stress σ⁰ = (σxx, σyy, σxy) (tension positive)."""
        return sig0[0] * self.F[0] + sig0[1] * self.F[1] + sig0[2] * self.F[2]

    def solve_step(self, sig0, u0=None):
        """Newton for the FE stress σ⁰.  Returns a record dict; raises
        NewtonFailure when it does not converge."""
        f_ext = self.external(np.asarray(sig0, dtype=float))
        fr = self.free
        fnorm = max(np.linalg.norm(f_ext[fr]), 1e-300)
        u = (self.u if u0 is None else u0).copy()
        res = []
        du_norms = []
        st0 = dict(self.linear.stats)
        for it in range(self.max_iterations + 1):
            eps = self.asm.strain(u)
            try:
                sig, D = self.material.integrate(eps)
            except RuntimeError as exc:
                self.material.revert()
                raise NewtonFailure(f"material: {exc}") from None
            r = self.asm.force(sig) - f_ext
            rn = float(np.linalg.norm(r[fr]) / fnorm)
            res.append(rn)
            if not np.isfinite(rn):
                self.material.revert()
                raise NewtonFailure("residual is not finite")
            if rn < self.tol and (it > 0 or rn == 0.0):
                if not du_norms or du_norms[-1] < self.tol_u or rn < 1e-3 * self.tol:
                    self.u_trial = u
                    st = {k: v - st0[k] for k, v in self.linear.stats.items()}
                    return dict(iterations=it, residuals=res, du=du_norms, linear=st)
            if it == self.max_iterations:
                break
            if it >= 3 and rn > 10 * res[1] and rn > 1e-3:
                self.material.revert()
                raise NewtonFailure(f"diverging after {it} iterations (residual {rn:.3e}, "
                                    f"first {res[1]:.3e})")
            Kff = self.asm.stiffness(D, fr)
            try:
                # inexact Newton with forcing term η = min(1e-3, rn) keeps the
                # convergence quadratic (direct solvers ignore it)
                du = self.linear.solve(Kff, -r[fr], rtol=min(1e-3, max(rn, 1e-12)))
            except SingularTangent:
                self.material.revert()
                raise NewtonFailure("singular tangent (limit load reached?)") from None
            if not np.all(np.isfinite(du)):
                self.material.revert()
                raise NewtonFailure("singular tangent (limit load reached?)")
            u[fr] += du
            du_norms.append(float(np.linalg.norm(du) / max(np.linalg.norm(u[fr] - self.u[fr]), 1e-300)))
        self.material.revert()
        raise NewtonFailure(f"no convergence in {self.max_iterations} iterations (residual {res[-1]:.3e})")

    def commit(self):
        self.u = self.u_trial
        self.u_trial = None
        self.material.commit()

    def revert(self):
        self.u_trial = None
        self.material.revert()

    def mean_strain(self, which="committed"):
        """Area-averaged FE strain (εxx, εyy, γxy) of the committed state."""
        return self.asm.average(self.material.fields(which)["strain"])
