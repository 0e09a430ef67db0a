"""The FE driver: assembly, boundary tractions, rigid-body modes and the
Newton–Raphson solver with adaptive load steps (report Chapters 7–8).

* Assembly uses scikit-fem's basis (shape-function gradients at the quadrature
  points, integration weights ``dx``, element DOF numbering): the strain
  operator B is taken from ``basis.basis`` once, and the internal force
  ∫ Bᵀσ dx and the tangent ∫ Bᵀ D B dx are contracted with einsum over arrays
  shaped (…, n_elements, n_qp), then scattered into a sparse matrix.  It equals
  scikit-fem's ``BilinearForm`` assembly of the same D (a test checks this).
* Loads: boundary tractions σ⁰·n on all four edges for any macroscopic stress
  σ⁰ (FacetBasis + LinearForm, one vector per stress component, scaled).
* Rigid-body modes: one corner pinned, the adjacent corner on a roller — a
  statically determinate support, so a self-equilibrated load meets zero
  reactions and no deformation is restrained.
* Newton–Raphson with the consistent tangent, factored by sparse LU (the
  tangent is not symmetric once a contact slides); convergence on the relative
  residual and the relative increment; iteration counts and residual norms of
  every step recorded.

Signs: tension positive in this module (FE convention); the element material
converts to the compression-positive contact laws.  Units kgf/cm².
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem as fe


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
        self.dx = basis.dx
        self.dofs = basis.element_dofs           # (nloc, nel)
        self.N = basis.N
        self.rows = np.broadcast_to(self.dofs[:, None, :], (nloc, nloc, nel)).ravel()
        self.cols = np.broadcast_to(self.dofs[None, :, :], (nloc, nloc, nel)).ravel()
        self.area = float(np.sum(self.dx))

    def strain(self, u):
        """[εxx, εyy, γxy] at the quadrature points, (3, nel, nqp)."""
        return np.einsum("aieq,ie->aeq", self.B, u[self.dofs], optimize=True)

    def force(self, sig):
        """Internal force vector ∫ Bᵀ σ dx."""
        fe_ = np.einsum("aieq,aeq,eq->ie", self.B, sig, self.dx, optimize=True)
        return np.bincount(self.dofs.ravel(), fe_.ravel(), minlength=self.N)

    def stiffness(self, D):
        """Tangent ∫ Bᵀ D B dx as a CSR matrix (D: (3, 3, nel, nqp))."""
        DB = np.einsum("abeq,bjeq,eq->ajeq", D, self.B, self.dx, optimize=True)
        Ke = np.einsum("aieq,ajeq->ije", self.B, DB, optimize=True)
        return sp.coo_matrix((Ke.ravel(), (self.rows, self.cols)), shape=(self.N, self.N)).tocsr()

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


class Solver:
    """Static equilibrium of the aggregate under boundary tractions.

    Holds the committed displacement; :meth:`solve_step` runs Newton for a
    target macroscopic stress and, on success, leaves a trial state that the
    caller commits (:meth:`commit`) or throws away (:meth:`revert`).
    """

    def __init__(self, basis, material, L, tol=1e-8, tol_u=1e-8, max_iterations=25):
        self.asm = Assembler(basis)
        self.material = material
        self.L = float(L)
        self.F = traction_vectors(basis.mesh, basis.elem)
        fixed = support_dofs(basis, self.L)
        self.free = np.setdiff1d(np.arange(basis.N), fixed)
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
                    return dict(iterations=it, residuals=res, du=du_norms)
            if it == self.max_iterations:
                break
            if it >= 3 and rn > 10 * res[1] and rn > 1e-3:
                self.material.revert()
                raise NewtonFailure(f"diverging after {it} iterations (residual {rn:.3e}, "
                                    f"first {res[1]:.3e})")
            K = self.asm.stiffness(D)
            Kff = K[fr][:, fr].tocsc()
            try:
                lu = spla.splu(Kff)
                du = lu.solve(-r[fr])
            except RuntimeError:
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
