"""Newton–Raphson with the consistent tangent (report Chapters 7–8).

Signs: tension positive (FE convention).  Units kgf/cm².
"""
from __future__ import annotations

from skfem_granular.fe.assembly import Assembler, support_dofs, traction_vectors
from skfem_granular.fe.linear_solve import LinearSolver, SingularTangent

import numpy as np


class NewtonFailure(RuntimeError):
    """A load step whose Newton iteration did not converge."""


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
