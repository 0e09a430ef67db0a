"""The linear solves near the limit load of a random 3-D box: the LU of one
near-failure tangent as the preconditioner of the next Newton tangents,
against a fresh factorisation and a fresh AMG hierarchy (docs/cost3d.md, (c);
docs/linear_solve.md, "The last LU preconditions the next tangents").

    python benchmarks/near_failure_solves_3d.py --cells 16          # ~30 min CPU to reach failure
    python benchmarks/near_failure_solves_3d.py --cells 6 --amg-maxiter 2   # a quick check of the mechanics

A random n³ box of sc arrays (uniform SO(3), seed 0), σ0 = 1 kgf/cm²,
triaxial compression under stress control with the default stepping and
``linear_solver = "amg"``.  From the first tangent on which a fresh
hierarchy fails (the solver then factors it, ``splu-nd``) the next
``--tangents`` − 1 tangents the Newton loop assembles are kept, and the run
stops.  Then, on those tangents, with one random right-hand side of unit
norm, CPU seconds of this process (one thread):

* ‖K_i − K_1‖ / ‖K_1‖ and ‖K_i − K_{i−1}‖ / ‖K_{i−1}‖;
* ``splu-nd`` factorisation of K_1 and one solve with it;
* BiCGSTAB on K_i preconditioned by LU(K_1), to 1e-3 and 1e-8 (≤ 60 its);
* BiCGSTAB on K_i with a fresh hierarchy of K_i (setup + ≤ 100 its), to 1e-3.

Units: K in kgf/cm (the FE tangent of the free DOFs).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pyamg
import scipy.sparse.linalg as spla

# the box and its "amg" Solver as the cost benchmark builds them (one thread;
# benchmarks/ is on sys.path: this file's folder)
from cost_3d import build
from skfem_granular.fe import amg_solve
from skfem_granular.fe.amg_solve import v_cycle_preconditioner
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.triaxial import triaxial


class _Enough(Exception):
    pass


def collect(n, count, amg_maxiter):
    """The first near-failure tangent of the random n³ box and the ``count``
    − 1 following ones (CSR), with the solver (its direct-solver factory)."""
    kept, seen = [], [False]
    fallback, factor = amg_solve.AMGSolver._fallback, amg_solve.AMGSolver.factor

    def on_fallback(self, b):
        if not seen[0]:
            seen[0] = True
            kept.append(self._A.copy())
            print(f"first fallback at {time.process_time():.0f} s CPU, stats {self.stats}", flush=True)
        return fallback(self, b)

    def on_factor(self, A):
        if seen[0]:
            if len(kept) >= count:
                raise _Enough
            kept.append(A.tocsr().copy())
        return factor(self, A)

    _, _, solver = build(n, 0)
    solver.linear.amg.maxiter = amg_maxiter
    amg_solve.AMGSolver._fallback, amg_solve.AMGSolver.factor = on_fallback, on_factor
    try:
        r = triaxial(solver, 1.0, "compression", StepControl())
        print(f"the run ended before {count} tangents were kept: q_f = {r.failure and r.failure.get('q')}")
    except _Enough:
        pass
    finally:
        amg_solve.AMGSolver._fallback, amg_solve.AMGSolver.factor = fallback, factor
    return kept, solver


def _bicgstab(A, b, M, rtol, maxiter):
    count = [0]
    t = time.process_time()
    with np.errstate(all="ignore"):
        x, info = spla.bicgstab(A, b, rtol=rtol, atol=0.0, maxiter=maxiter, M=M,
                                callback=lambda _: count.__setitem__(0, count[0] + 1))
    return count[0], float(np.linalg.norm(A @ x - b)), time.process_time() - t


def measure(kept, solver):
    amg = solver.linear.amg
    b = np.random.default_rng(0).standard_normal(kept[0].shape[0])
    b /= np.linalg.norm(b)
    print(f"{len(kept)} tangents of {kept[0].shape[0]} free DOFs; "
          f"‖K1 − K1ᵀ‖/‖K1‖ = {spla.norm(kept[0] - kept[0].T) / spla.norm(kept[0]):.3f}")
    t = time.process_time()
    lu = amg._new_direct()
    lu.factor(kept[0])
    tf = time.process_time() - t
    t = time.process_time()
    x = lu.solve(b)
    ts = time.process_time() - t
    print(f"splu-nd of K1: factor {tf:.1f} s, solve {ts:.2f} s, residual {np.linalg.norm(kept[0] @ x - b):.1e}")
    M = spla.LinearOperator(kept[0].shape, lu.solve, dtype=float)
    print("| i | ‖Ki − K1‖/‖K1‖ | ‖Ki − Ki−1‖/‖Ki−1‖ | LU(K1) its to 1e-3 (s) | to 1e-8 (s) | fresh AMG setup s | its to 1e-3 (residual, s) |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for i, A in enumerate(kept[1:], start=2):
        d1 = spla.norm(A - kept[0]) / spla.norm(kept[0])
        dp = spla.norm(A - kept[i - 2]) / spla.norm(kept[i - 2])
        a = _bicgstab(A, b, M, 1e-3, 60)
        c = _bicgstab(A, b, M, 1e-8, 60)
        t = time.process_time()
        ml = pyamg.smoothed_aggregation_solver((0.5 * (A + A.T)).tocsr(), B=amg.B, strength="symmetric")
        setup = time.process_time() - t
        g = _bicgstab(A, b, v_cycle_preconditioner(ml), 1e-3, 100)
        print(f"| {i} | {d1:.2e} | {dp:.2e} | {a[0]} ({a[2]:.1f}) | {c[0]} ({c[2]:.1f}) | {setup:.1f} | "
              f"{g[0]} ({g[1]:.1e}, {g[2]:.1f}) |", flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cells", type=int, default=16, help="n of the n³ box (default 16)")
    p.add_argument("--tangents", type=int, default=4, help="tangents kept from the first fallback on (default 4)")
    p.add_argument("--amg-maxiter", type=int, default=100,
                   help="BiCGSTAB iterations a fresh hierarchy gets (default 100, the solver's; "
                        "a small value forces an early fallback, to check the mechanics)")
    a = p.parse_args(argv)
    if a.cells < 2 or a.tangents < 2 or a.amg_maxiter < 1:
        p.error("--cells >= 2, --tangents >= 2 and --amg-maxiter >= 1")
    print(f"random {a.cells}³ box, triaxial compression, σ0 = 1 kgf/cm², linear_solver = 'amg' "
          f"(fresh hierarchy ≤ {a.amg_maxiter} its); CPU seconds, one thread", flush=True)
    kept, solver = collect(a.cells, a.tangents, a.amg_maxiter)
    if len(kept) < 2:
        print("no fallback: nothing to measure")
        return
    measure(kept, solver)


if __name__ == "__main__":
    main()
