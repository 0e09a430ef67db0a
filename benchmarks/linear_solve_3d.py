"""The linear solve of large 3-D tangents: direct SuperLU against smoothed-
aggregation AMG + Krylov on hex20 boxes, and the crossover of
``linear_solver = "auto"`` in 3-D (docs/linear_solve.md, "3-D").

    python benchmarks/linear_solve_3d.py [--sizes 6,8,12] [--skip-direct 16]

Each size n: the unit cube as n³ 20-node hexahedra (``ElementVector(
ElementHexS2())`` on ``MeshHex``, 2 × 2 × 2 Gauss points, intorder 3), the
statically determinate supports of the Solver, and a *random rotated cubic*
elastic tangent: per element the cubic stiffness C11 = 1000, C12 = 400,
C44 = 150 kgf/cm² (Voigt, engineering shear; Zener ratio 0.5) rotated by a
uniformly random rotation (there is no anisotropic cell in fe/cells yet, so
the D array is built here and assembled by fe.assembly.Assembler).  A second,
non-symmetric tangent adds a random non-symmetric D perturbation
(‖K − Kᵀ‖/‖K‖ ≈ 0.05, the size the 2-D partial-slip tangents have before
contacts slide).  On each (one right-hand side, random, seed 1):

* ``splu`` (MMD) and ``splu-nd``: factorisation + solve time, nnz(L + U) and
  its memory (12 bytes an entry: value + row index);
* ``amg`` (fe.amg_solve.AMGSolver): pyamg setup, BiCGSTAB iterations and
  time to rtol 1e-3 (a Newton forcing term) and 1e-8, the hierarchy's memory;
  beside it GMRES(50) on the same hierarchy (the choice of the Krylov method);
* ``amg reuse``: the hierarchy of the symmetric tangent applied to the
  non-symmetric one (what a reused hierarchy sees a few iterations later).

Times in seconds, one thread (set OMP_NUM_THREADS=1); the machine is shared,
so read the ratios to splu of the same run.  ``--skip-direct n`` leaves out
the direct solvers from size n on (memory).
"""
import argparse
import time

import numpy as np
import scipy.sparse.linalg as spla
import skfem as fe
from scipy.spatial.transform import Rotation

from skfem_granular.fe import voigt
from skfem_granular.fe.amg_solve import AMGSolver
from skfem_granular.fe.assembly import Assembler, dof_components, support_dofs
from skfem_granular.fe.linear_solve import _NestedDissectionSuperLU, _SuperLU

C11, C12, C44 = 1000.0, 400.0, 150.0          # kgf/cm²


def box(n):
    x = np.linspace(0.0, 1.0, n + 1)
    return fe.Basis(fe.MeshHex.init_tensor(x, x, x), fe.ElementVector(fe.ElementHexS2()), intorder=3)


def cubic_tangent(nel, nqp, seed, asym=0.0):
    """D (6, 6, nel, nqp): the cubic stiffness rotated by a random rotation
    per element, D_global = Tεᵀ D_axes Tε; plus asym·C44 × a random
    non-symmetric matrix per element."""
    Da = np.zeros((6, 6))
    Da[:3, :3] = C12
    np.fill_diagonal(Da[:3, :3], C11)
    Da[3:, 3:] = C44 * np.eye(3)
    T = voigt.strain_transform(Rotation.random(nel, random_state=seed).as_matrix())
    Dg = np.einsum("eba,bc,ecd->ead", T, Da, T)
    if asym:
        Dg = Dg + asym * C44 * np.random.default_rng(seed).standard_normal((nel, 6, 6))
    return np.ascontiguousarray(np.broadcast_to(Dg.transpose(1, 2, 0)[..., None], (6, 6, nel, nqp)))


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def direct(solver, K, rhs):
    t, _ = timed(lambda: solver.factor(K))
    ts, x = timed(lambda: solver.solve(rhs))
    res = np.linalg.norm(K @ x - rhs) / np.linalg.norm(rhs)
    nnz = solver._lu.nnz
    solver._lu = None
    return t + ts, nnz, res


def hierarchy_bytes(ml):
    out = 0
    for lev in ml.levels:
        for name in ("A", "P", "R"):
            M = getattr(lev, name, None)
            if M is not None and hasattr(M, "data"):
                out += M.data.nbytes + M.indices.nbytes + M.indptr.nbytes
    return out


def krylov(method, K, M, rhs, rtol):
    its = [0]

    def cb(_):
        its[0] += 1

    if method == "bicgstab":
        f = lambda: spla.bicgstab(K, rhs, rtol=rtol, atol=0.0, maxiter=500, M=M, callback=cb)
    else:
        f = lambda: spla.gmres(K, rhs, rtol=rtol, atol=0.0, restart=50, maxiter=10, M=M, callback=cb,
                               callback_type="pr_norm")
    t, (x, info) = timed(f)
    res = np.linalg.norm(K @ x - rhs) / np.linalg.norm(rhs)
    return t, its[0], res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="6,8,12")
    ap.add_argument("--skip-direct", type=int, default=10**9)
    args = ap.parse_args()
    print(f"{'n':>3} {'tangent':>8} {'DOFs':>7} {'nnz(K)':>9} {'solver':>22} {'setup s':>8} {'solve s':>8} "
          f"{'its':>4} {'MiB':>7} {'resid':>8} {'/ splu':>7}", flush=True)
    for n in map(int, args.sizes.split(",")):
        b = box(n)
        asm = Assembler(b)
        fr = np.setdiff1d(np.arange(b.N), support_dofs(b, 1.0))
        coords, comp = b.doflocs[:, fr], dof_components(b)[fr]
        rhs = np.random.default_rng(1).standard_normal(fr.size)
        Ks = asm.stiffness(cubic_tangent(b.nelems, b.X.shape[1], 0), fr).tocsr()
        Kn = asm.stiffness(cubic_tangent(b.nelems, b.X.shape[1], 0, asym=0.12), fr).tocsr()
        ml_sym = None
        for label, K in (("sym", Ks), ("nonsym", Kn)):
            asym = spla.norm(K - K.T) / spla.norm(K)
            head = f"{n:3d} {label:>8} {K.shape[0]:7d} {K.nnz:9d}"
            ref = None
            if n < args.skip_direct:
                for name, s in (("splu", _SuperLU()), ("splu-nd", _NestedDissectionSuperLU(coords))):
                    t, nnz, res = direct(s, K, rhs)
                    ref = ref or t
                    print(f"{head} {name + ' factor+solve':>22} {'':>8} {t:8.2f} {'':>4} {12 * nnz / 2**20:7.0f} "
                          f"{res:8.1e} {t / ref:7.3f}", flush=True)
            amg = AMGSolver(coords, comp, direct=lambda: _NestedDissectionSuperLU(coords))
            tset, _ = timed(lambda: amg._build(K))
            ml = amg._ml
            if label == "sym":
                ml_sym = ml
            mib = hierarchy_bytes(ml) / 2**20
            M = ml.aspreconditioner(cycle="V")
            for method in ("bicgstab", "gmres"):
                for rtol in (1e-3, 1e-8):
                    t, its, res = krylov(method, K, M, rhs, rtol)
                    r = "" if ref is None else f"{(tset + t) / ref:7.3f}"
                    print(f"{head} {'amg+' + method + ' ' + format(rtol, '.0e'):>22} {tset:8.2f} {t:8.2f} "
                          f"{its:4d} {mib:7.0f} {res:8.1e} {r:>7}", flush=True)
            if label == "nonsym":
                for rtol in (1e-3, 1e-8):
                    t, its, res = krylov("bicgstab", K, ml_sym.aspreconditioner(cycle="V"), rhs, rtol)
                    r = "" if ref is None else f"{t / ref:7.3f}"
                    print(f"{head} {'amg reuse ' + format(rtol, '.0e'):>22} {'':>8} {t:8.2f} {its:4d} {'':>7} "
                          f"{res:8.1e} {r:>7}", flush=True)
            print(f"{head} {'levels, |K-Kᵀ|/|K|':>22} {len(ml.levels):8d} {asym:8.3f}", flush=True)


if __name__ == "__main__":
    main()
