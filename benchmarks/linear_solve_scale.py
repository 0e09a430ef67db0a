"""The linear solve at scale: candidates on the consistent tangents of random
N×N media along pure shear to failure, and the choice of ``linear_solver =
"auto"`` (docs/linear_solve.md).

    python benchmarks/linear_solve_scale.py [--sizes 64,128] [--repeat 2]

For each size: random medium (seed 0, β uniform), σ0 = 1 kgf/cm², α = 30°,
pure shear under stress control to failure with ``splu-nd``; three tangents
are kept — the first (elastic, symmetric), the last Newton iteration of the
last converged step (contacts sliding: non-symmetric) and the second
iteration of the first step that fails (near the limit: near-singular and
indefinite).  On each, every candidate that installs here is timed
(factorisation, then one solve; the best of ``--repeat``) and checked
(‖Kx − b‖/‖b‖, sign det K where the factors give it):

* ``splu`` — SuperLU with its minimum-degree ordering of AᵀA + A;
* ``splu-nd`` — SuperLU of P K Pᵀ on the geometric nested dissection;
* ``pardiso`` — MKL PARDISO (the optional extra), if pypardiso imports;
* ``bicgstab reuse`` — BiCGSTAB on K preconditioned by the splu-nd
  factors of the *first* tangent, to the Newton forcing term 1e-3 and to
  1e-10 (iterations and time; what the Krylov options cost when a factor
  is reused across iterations and steps);
* ``pyamg SA`` — smoothed aggregation on (K + Kᵀ)/2 with the rigid-body
  modes as near-null space, preconditioning GMRES on K (setup once; the
  hierarchy is reused), if pyamg imports.

Beside them, the physical limit of the same mesh in the same run: one bare
linear-elastic scikit-fem assemble + SuperLU solve.  Times in seconds, one
thread (set OMP_NUM_THREADS=1 for a fair comparison; the machine is shared:
read the ratios).
"""
import argparse
import time

import numpy as np
import scipy.sparse.linalg as spla

from skfem_granular.fe.assembly import dof_components
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.fe.linear_solve import _NestedDissectionSuperLU, _SuperLU, pardiso_available
from skfem_granular.fe.media import build_mesh, random_medium
from skfem_granular.fe.newton import NewtonFailure, Solver
from skfem_granular.loading import StepControl, pure_shear


def capture(N):
    """(solver, {label: (K, b)}, path summary) along pure shear to failure."""
    mm = build_mesh(random_medium(cells=(N, N), seed=0))
    b = mm.basis()
    sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, max_iterations=30, linear_solver="splu-nd")
    keep, cur = {}, []
    fac, solve = sol.linear.factor, sol.linear.solve

    def factor(K):
        cur.append(K.copy())
        del cur[2:-1]                                  # the first two and the newest of this Newton call
        fac(K)

    def first_rhs(rhs, rtol=1e-10):
        cur_b.append(np.asarray(rhs)[:, 0] if np.ndim(rhs) == 2 else np.asarray(rhs))
        return solve(rhs, rtol=rtol)

    cur_b = []
    sol.linear.factor, sol.linear.solve = factor, first_rhs
    newton = sol.newton

    def tracked(*a, **k):
        cur.clear()
        cur_b.clear()
        try:
            rec = newton(*a, **k)
        except NewtonFailure:
            if "near the limit" not in keep and len(cur) > 1:
                keep["near the limit"] = (cur[1], cur_b[1])
            raise
        if "elastic" not in keep and cur:
            keep["elastic"] = (cur[0], cur_b[0])
        if cur:
            keep["sliding"] = (cur[-1], cur_b[-1])
        return rec

    sol.newton = tracked
    t0 = time.perf_counter()
    h = pure_shear(sol, 1.0, 30.0, StepControl())
    path = dict(seconds=time.perf_counter() - t0, tau_f=h.failure["ratio"] if h.failure else None,
                newton=h.newton_iterations, factorizations=sol.linear.stats["factorizations"])
    return sol, b, keep, path


def best(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def rigid_modes(coords, comp):
    """The two translations and the rotation of the free DOFs (comp: the
    displacement component each DOF carries)."""
    x, y = coords
    B = np.zeros((coords.shape[1], 3))
    xs = comp == 0
    B[xs, 0] = 1.0
    B[~xs, 1] = 1.0
    B[xs, 2] = -y[xs]
    B[~xs, 2] = x[~xs]
    return B


def elastic_reference(basis, repeat):
    """One bare linear-elastic assemble + SuperLU solve of the same mesh."""
    import skfem as fe
    from skfem.models.elasticity import lame_parameters, linear_elasticity
    K0 = fe.asm(linear_elasticity(*lame_parameters(1000.0, 0.2)), basis)
    f = np.zeros(basis.N)
    f[basis.nodal_dofs[0, -1]] = 1.0
    fixed = basis.get_dofs().all()[:3]

    def run():
        K = fe.asm(linear_elasticity(*lame_parameters(1000.0, 0.2)), basis)
        return fe.solve(*fe.condense(K, f, D=np.r_[fixed, basis.nodal_dofs[:, 0]]))

    del K0
    return best(run, repeat)[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="64")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    print(f"{'N':>4} {'tangent':>15} {'solver':>22} {'factor s':>9} {'solve s':>8} {'its':>5} {'residual':>9} {'det':>4}")
    for N in map(int, a.sizes.split(",")):
        sol, basis, keep, path = capture(N)
        coords = basis.doflocs[:, sol.free]
        ref = elastic_reference(basis, a.repeat)
        print(f"{N:4d} path to failure with splu-nd: {path['seconds']:.1f} s, τ_f/σ0 {path['tau_f']:.5f}, "
              f"{path['newton']} Newton iterations, {path['factorizations']} factorisations; "
              f"{sol.free.size} free DOFs; bare elastic assemble + solve {ref:.2f} s", flush=True)
        nd0 = None
        for label in ("elastic", "sliding", "near the limit"):
            if label not in keep:
                continue
            K, rhs = keep[label]
            cands = {"splu": _SuperLU, "splu-nd": lambda: _NestedDissectionSuperLU(coords)}
            if pardiso_available():
                from skfem_granular.fe.linear_solve import _Pardiso
                cands["pardiso"] = _Pardiso
            for name, make in cands.items():
                s = make()
                s.factor(K)                                  # the ordering / analysis once per pattern
                tf, _ = best(lambda: s.factor(K), a.repeat)
                ts, x = best(lambda: s.solve(rhs), a.repeat)
                res = np.linalg.norm(K @ x - rhs) / np.linalg.norm(rhs)
                det = s.det_sign() if hasattr(s, "det_sign") else ""
                print(f"{N:4d} {label:>15} {name:>22} {tf:9.3f} {ts:8.3f} {'':>5} {res:9.1e} {det!s:>4}", flush=True)
                if name == "splu-nd" and nd0 is None:
                    nd0 = s
            for rtol in (1e-3, 1e-10):
                M = spla.LinearOperator(K.shape, matvec=nd0.solve, dtype=float)
                its = [0]
                t = time.perf_counter()
                x, info = spla.bicgstab(K, rhs, rtol=rtol, atol=0.0, maxiter=200, M=M,
                                        callback=lambda _: its.__setitem__(0, its[0] + 1))
                ts = time.perf_counter() - t
                res = np.linalg.norm(K @ x - rhs) / np.linalg.norm(rhs)
                print(f"{N:4d} {label:>15} {'bicgstab reuse ' + format(rtol, '.0e'):>22} {'':>9} {ts:8.3f} "
                      f"{its[0]:5d} {res:9.1e}", flush=True)
            try:
                import pyamg
            except ImportError:
                continue
            Ks = (0.5 * (K + K.T)).tocsr()
            t = time.perf_counter()
            ml = pyamg.smoothed_aggregation_solver(Ks, B=rigid_modes(coords, dof_components(basis)[sol.free]),
                                                   strength="symmetric")
            tset = time.perf_counter() - t
            its = [0]
            t = time.perf_counter()
            x, info = spla.gmres(K, rhs, rtol=1e-3, atol=0.0, restart=60, maxiter=5, M=ml.aspreconditioner(),
                                 callback=lambda _: its.__setitem__(0, its[0] + 1), callback_type="pr_norm")
            ts = time.perf_counter() - t
            res = np.linalg.norm(K @ x - rhs) / np.linalg.norm(rhs)
            print(f"{N:4d} {label:>15} {'pyamg SA + gmres 1e-3':>22} {tset:9.3f} {ts:8.3f} {its[0]:5d} {res:9.1e}",
                  flush=True)


if __name__ == "__main__":
    main()
