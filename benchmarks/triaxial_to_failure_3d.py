"""Where the time of a random 3-D box's triaxial run to failure goes:
converged against failed Newton solves, the cell's integrate, the linear
solver, and the cell's fallbacks per integrate (docs/cost3d.md, (c)).

    python benchmarks/triaxial_to_failure_3d.py --cells 16          # ~26 min CPU
    python benchmarks/triaxial_to_failure_3d.py --cells 10          # ~7 min CPU
    python benchmarks/triaxial_to_failure_3d.py --cells 6 --json solves.json

A random n³ box of sc arrays (uniform SO(3), ``--seed``), σ0 = 1 kgf/cm²,
triaxial compression under stress control, the default stepping (or
``--easy-iterations``), ``linear_solver = "amg"`` (what "auto" picks above
10 000 DOFs).  Prints a line per converged step, then: q_f (kgf/cm²), steps,
Newton iterations of the converged solves and of the failed ones, cut
steps, CPU seconds of this process (one thread) in converged and in failed
solves and in the cell's integrate, the linear solver's counters, and in
how many solves the count of sub-incremented points fell from one integrate
to the next that succeeded (a point that left its sub-increments: a jump of
its stress that no tangent sees; the cell keeps a point's fallbacks within
a step, so this is 0, and a rise is a point that needed them at a new
iterate); the integrates the cell could not finish (a point failed even in
its smallest sub-increments: the line search backtracks them), their CPU
and point sub-increments.  ``--json``: every solve (converged or failed)
with its residuals, per integrate the widened and sub-incremented point
counts and the point sub-increments solved, and per unfinished integrate
its CPU seconds and point sub-increments.
"""
from __future__ import annotations

import argparse
import json
import time

# the box and its "amg" Solver as the cost benchmark builds them (benchmarks/
# is on sys.path: this file's folder)
from cost_3d import build
from skfem_granular.fe.newton import NewtonFailure
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.triaxial import triaxial


def run(n, seed, easy):
    basis, mat, solver = build(n, seed)
    integ = dict(cpu=0.0, counts=[], infeasible=[])
    solves = []
    plain_integrate, plain_newton = mat.integrate, solver.newton

    def integrate(strain):
        c, k = time.process_time(), mat.subincrements_total
        try:
            out = plain_integrate(strain)
        except RuntimeError:            # an infeasible trial (backtracked by the line search): not an iterate
            dt = time.process_time() - c
            integ["cpu"] += dt
            integ["infeasible"].append((dt, mat.subincrements_total - k))
            raise
        integ["cpu"] += time.process_time() - c
        integ["counts"].append((mat.last_widened, mat.last_subdivided, mat.subincrements_total - k))
        return out

    def newton(*a, **k):
        c, integ["counts"], integ["infeasible"] = time.process_time(), [], []
        try:
            rec = plain_newton(*a, **k)
        except NewtonFailure as exc:
            solves.append(dict(ok=False, iterations=exc.iterations, residuals=exc.residuals, reason=str(exc),
                               cpu=time.process_time() - c, fallbacks=integ["counts"],
                               infeasible=integ["infeasible"]))
            raise
        solves.append(dict(ok=True, iterations=rec["iterations"], residuals=[float(x) for x in rec["residuals"]],
                           cpu=time.process_time() - c, fallbacks=integ["counts"], infeasible=integ["infeasible"]))
        return rec

    mat.integrate, solver.newton = integrate, newton
    ctl = StepControl() if easy is None else StepControl(easy_iterations=easy)
    c0 = time.process_time()

    def on_step(row, sol):
        print(f"step {row['step']:3d}  q {row['q']:.4f}  iterations {row['iterations']:2d}  "
              f"CPU {time.process_time() - c0:7.0f} s", flush=True)

    r = triaxial(solver, 1.0, "compression", ctl, on_step=on_step)
    cpu = time.process_time() - c0
    ok = [s for s in solves if s["ok"]]
    bad = [s for s in solves if not s["ok"]]
    def fell(s):
        sub = [c[1] for c in s["fallbacks"]]
        return any(b < a for a, b in zip(sub, sub[1:]))

    fell_ok, fell_bad = sum(map(fell, ok)), sum(map(fell, bad))
    inf = [t for s in solves for t in s["infeasible"]]
    print(f"\nrandom {n}^3, seed {seed}, {basis.N} DOFs: q_f = {r.failure and r.failure['q']:.4f} kgf/cm^2, "
          f"{r.steps} steps, {r.newton_iterations} Newton iterations (+{r.failed_iterations} failed), "
          f"{r.cut_steps} cut steps; {r.floor_steps} steps converged at the cells' residual floor "
          f"(largest {r.residual_floor:.1e})")
    print(f"CPU {cpu:.0f} s: converged solves {sum(s['cpu'] for s in ok):.0f} s, failed solves "
          f"{sum(s['cpu'] for s in bad):.0f} s, the cell's integrate {integ['cpu']:.0f} s")
    print(f"integrates the cell could not finish (backtracked trials): {len(inf)}, {sum(t[0] for t in inf):.0f} s CPU, "
          f"{sum(t[1] for t in inf)} point sub-increments; sub-increments in the finished integrates: "
          f"{sum(c[2] for s in solves for c in s['fallbacks'])}")
    print(f"linear solver: {solver.linear.stats}")
    print(f"solves in which the sub-incremented count fell between integrates: {fell_ok} of {len(ok)} converged, "
          f"{fell_bad} of {len(bad)} failed")
    print(f"end: {r.message}")
    return solves


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--easy-iterations", type=int, default=None)
    ap.add_argument("--json", default=None, help="write every solve's record here")
    a = ap.parse_args(argv)
    solves = run(a.cells, a.seed, a.easy_iterations)
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(solves, fh)


if __name__ == "__main__":
    main()
