"""The cost of the 3-D runs against their physical limit (docs/cost3d.md):
per Newton iteration of a real triaxial run against one bare linear-elastic
solve of the same mesh by the same solver, the AMG iterations on the
run's tangents from 8³ to 16³, and the compiled plane kernel's throughput.

    python benchmarks/cost_3d.py                      # quick: 8³ to q = 0.3 σ0
    python benchmarks/cost_3d.py --cells 8,12,16 --q 1.0

Each size n (one process, one thread; run with OMP_NUM_THREADS=1
NUMBA_NUM_THREADS=1, under ``nice`` on a shared machine):

* the box: ``random_medium_3d(cells=(n, n, n), seed)`` (uniform SO(3)
  orientations), n³ hex20, 2 × 2 × 2 Gauss points, the 3-D sc-array cell
  (compiled plane kernel), the Solver with ``linear_solver = "amg"``;
* **(a) the elastic reference**, the "physical limit" of one Newton
  iteration: scikit-fem's ``linear_elasticity`` (E = 1000 kgf/cm², ν = 0.2)
  assembled by ``asm`` on the same basis, the free-free block taken, and
  solved by the same AMG + BiCGSTAB (``fe.amg_solve.AMGSolver``, a fresh
  hierarchy) to rtol 1e-8 for the triaxial load vector;
* **the run**: isotropic σ0 = 1 kgf/cm², then triaxial compression under
  stress control with the default stepping (``StepControl()``) to q = ``--q``
  σ0; timers around the cell's ``integrate``, the tangent assembly, the
  strain / internal force, and the linear solves; per iteration = the wall
  time of the path / Newton iterations (converged and failed attempts);
* **(b)** every BiCGSTAB solve of the run: iterations and rtol (Newton's
  forcing term η = min(1e-3, rn)), so iterations per solve and per decade of
  residual reduction (its / −log10 rtol), hierarchy builds;
* **(d)** the plane kernel: ``YieldConeLaw.plane_force_step`` on 10^5
  contacts of random plane legs after 10 legs of history, one substep, one
  thread (as ``benchmarks/contact_speed.py``), and in the run itself the legs
  per second of the cell's kernel calls.

Units kgf, cm, kgf/cm².  Timings on a shared machine are noisy: read the
ratios measured in one run.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
import scipy.sparse.linalg as spla

os.environ.setdefault("SKFEM_GRANULAR_THREADS", "1")

import skfem as fe  # noqa: E402
from skfem.models.elasticity import lame_parameters, linear_elasticity  # noqa: E402

from skfem_granular import QUARTZ_1964  # noqa: E402
from skfem_granular.contact.yield_cone import YieldConeLaw  # noqa: E402
from skfem_granular.fe.amg_solve import AMGSolver, v_cycle_preconditioner  # noqa: E402
from skfem_granular.fe.assembly import dof_components  # noqa: E402
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D  # noqa: E402
from skfem_granular.fe.linear_solve import _NestedDissectionSuperLU  # noqa: E402
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d  # noqa: E402
from skfem_granular.fe.newton import Solver  # noqa: E402
from skfem_granular.fe.stepping import StepControl  # noqa: E402
from skfem_granular.loading.history3d import observer_3d  # noqa: E402
from skfem_granular.loading.legs import stress_leg  # noqa: E402
from skfem_granular.loading.triaxial import triaxial_stress  # noqa: E402

SIGMA0 = 1.0                  # kgf/cm²
E_REF, NU_REF = 1000.0, 0.2   # kgf/cm², the elastic reference


class Timers:
    """Wall time and calls of wrapped methods."""

    def __init__(self):
        self.t = {}               # wall s
        self.c = {}               # CPU s of this process
        self.n = {}

    def wrap(self, obj, name, key=None, on_call=None):
        key = key or name
        f = getattr(obj, name)

        def g(*a, **kw):
            t0, c0 = time.perf_counter(), time.process_time()
            out = f(*a, **kw)
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            self.t[key] = self.t.get(key, 0.0) + dt
            self.c[key] = self.c.get(key, 0.0) + dc
            self.n[key] = self.n.get(key, 0) + 1
            if on_call is not None:
                on_call(a, kw, out, dc)
            return out

        setattr(obj, name, g)


def build(n, seed):
    med = random_medium_3d(cells=(n, n, n), seed=seed)
    mm = build_mesh_3d(med)
    basis = mm.basis(reduced=True)
    mat = ArrayElementMaterial3D(mm.rotations, basis.X.shape[1])
    solver = Solver(basis, mat, mm.L, linear_solver="amg")
    return basis, mat, solver


def elastic_reference(basis, solver, repeats=2):
    """(a): bare asm of linear elasticity + AMG setup + BiCGSTAB to 1e-8 on
    the triaxial load; the fastest of ``repeats``.  Returns seconds of each
    part and the iterations."""
    fr = solver.free
    lam, mu = lame_parameters(E_REF, NU_REF)
    b = solver.external(triaxial_stress(SIGMA0, 1.0, "compression") - triaxial_stress(SIGMA0, 0.0, "compression"))
    best = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        K = fe.asm(linear_elasticity(lam, mu), basis)
        Kff = K[fr][:, fr].tocsr()
        t1 = time.perf_counter()
        amg = AMGSolver(basis.doflocs[:, fr], dof_components(basis)[fr],
                        direct=lambda: _NestedDissectionSuperLU(basis.doflocs[:, fr]))
        amg.factor(Kff)
        t2 = time.perf_counter()
        x = amg.solve(b[fr], rtol=1e-8)
        t3, c3 = time.perf_counter(), time.process_time()
        res = np.linalg.norm(Kff @ x - b[fr]) / np.linalg.norm(b[fr])
        rec = dict(K=Kff, ml=amg._ml, assemble=t1 - t0, setup=t2 - t1, solve=t3 - t2, total=t3 - t0, cpu=c3 - c0,
                   its=amg.stats["krylov_iterations"], residual=res, fallback=amg.stats["direct_fallbacks"])
        if best is None or rec["total"] < best["total"]:
            best = rec
    return best


def preconditioner_ab(K, ml, rtol=1e-8, repeats=3):
    """BiCGSTAB on K to rtol with pyamg's ``aspreconditioner`` against
    ``fe.amg_solve.v_cycle_preconditioner`` on the same hierarchy, alternated
    (CPU s, the fastest of ``repeats`` each); returns (pyamg s, ours s,
    iterations of each, max |x_pyamg − x_ours|)."""

    b = np.random.default_rng(1).standard_normal(K.shape[0])
    out = {}
    for _ in range(repeats):
        for name, M in (("pyamg", ml.aspreconditioner(cycle="V")), ("ours", v_cycle_preconditioner(ml))):
            its = [0]
            c0 = time.process_time()
            x, _ = spla.bicgstab(K, b, rtol=rtol, atol=0.0, maxiter=200, M=M,
                                 callback=lambda _x, _its=its: _its.__setitem__(0, _its[0] + 1))
            dt = time.process_time() - c0
            t, _, _ = out.get(name, (np.inf, 0, None))
            out[name] = (min(t, dt), its[0], x)
    return out["pyamg"][0], out["ours"][0], (out["pyamg"][1], out["ours"][1]), \
        float(np.abs(out["pyamg"][2] - out["ours"][2]).max())


def triaxial_run(solver, mat, q_end):
    """Stress-controlled triaxial compression to q_end (kgf/cm²) with timers;
    returns the history and the measurements."""
    tm = Timers()
    kernel = dict(contacts=0, seconds=0.0)          # CPU seconds

    def count_legs(a, kw, out, dt):
        kernel["contacts"] += a[0].n
        kernel["seconds"] += dt

    tm.wrap(mat, "integrate")
    tm.wrap(mat.legs.law, "plane_force_step", "kernel", on_call=count_legs)
    tm.wrap(solver.asm, "stiffness", "assemble")
    tm.wrap(solver.asm, "strain")
    tm.wrap(solver.asm, "force")
    amg = solver.linear.amg
    solves = []

    def log_solve(a, kw, out, dt):
        solves.append(dict(its=out[1], rtol=a[1], cap=a[2], cpu=dt))

    tm.wrap(amg, "_bicgstab", "krylov", on_call=log_solve)
    tm.wrap(amg, "_build", "amg_setup")
    solver.set_isotropic(SIGMA0)
    t0, c0 = time.perf_counter(), time.process_time()
    r = stress_leg(solver, lambda lam: triaxial_stress(SIGMA0, lam, "compression"), q_end, StepControl(),
                   SIGMA0, 0.0, tau_of=lambda lam: lam, observe=observer_3d(solver), label="triaxial")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    iters = r.newton_iterations + r.retry_failed_iterations
    return r, dict(wall=wall, cpu=cpu, iterations=iters, timers=tm, solves=solves, kernel=kernel, stats=dict(amg.stats))


def kernel_throughput(n=100_000, reps=5):
    """(d): plane_force_step updates per second at n contacts (one thread)."""
    law = YieldConeLaw(material=QUARTZ_1964, substeps=1)
    f = law.f
    rng = np.random.default_rng(0)

    def legs(N, T):
        N = np.clip(N + rng.normal(0, 0.1, n), 0.3, 3.0)
        T = T + rng.normal(0, 0.2, (n, 2))
        rr = np.linalg.norm(T, axis=1)
        return N, T * np.minimum(1.0, 0.9 * f * N / np.maximum(rr, 1e-300))[:, None]

    s = law.initial_state(n, 1.0)
    N, T = np.full(n, 1.0), np.zeros((n, 2))
    for _ in range(10):
        N, T = legs(N, T)
        s, _ = law.plane_force_step(s, N, T)
    N1, T1 = legs(N, T)
    law.plane_force_step(s, N1, T1)
    ts, cs = [], []
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.process_time()
        law.plane_force_step(s, N1, T1)
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return n / float(np.median(cs)), n / float(np.median(ts)), float(np.mean(s.ng))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", default="8", help="box sizes n (n³ cells), comma separated, e.g. 8,12,16")
    ap.add_argument("--q", type=float, default=0.3, help="the run's end, q/σ0 (default 0.3)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rate, rate_wall, groups = kernel_throughput()
    print(f"(d) plane kernel, 1e5 contacts, random plane legs, 1 substep, one thread: {rate:.3e} legs per CPU "
          f"second ({rate_wall:.3e} per wall second; mean groups {groups:.2f}; target >= 5e5)", flush=True)
    rows = []
    for n in map(int, args.cells.split(",")):
        basis, mat, solver = build(n, args.seed)
        ref = elastic_reference(basis, solver)
        print(f"n={n}: {solver.free.size} free DOFs, {mat.n} points, {3 * mat.n} contacts; elastic reference: "
              f"asm {ref['assemble']:.2f} s + AMG setup {ref['setup']:.2f} s + solve {ref['solve']:.2f} s "
              f"({ref['its']} its to 1e-8, residual {ref['residual']:.1e}) = {ref['total']:.2f} s", flush=True)
        tp, to, its_ab, dx = preconditioner_ab(ref["K"], ref["ml"])
        print(f"n={n}: BiCGSTAB to 1e-8 on the elastic K: pyamg aspreconditioner {tp:.2f} s, "
              f"v_cycle_preconditioner {to:.2f} s CPU, ratio {tp / to:.2f}; iterations {its_ab}, "
              f"max |Δx| = {dx:.1e}", flush=True)
        del ref["K"], ref["ml"]
        r, m = triaxial_run(solver, mat, args.q * SIGMA0)
        it = max(m["iterations"], 1)
        tm = m["timers"]
        per = m["wall"] / it
        sv = m["solves"]
        its = np.array([s["its"] for s in sv], dtype=float)
        dec = np.array([s["its"] / max(-np.log10(s["rtol"]), 1.0) for s in sv])
        parts = {k: tm.c.get(k, 0.0) / it for k in ("integrate", "assemble", "krylov", "amg_setup", "strain", "force")}
        cper = m["cpu"] / it
        other = cper - sum(v for k, v in parts.items() if k != "amg_setup")   # the setup is inside krylov's solve
        kern = m["kernel"]
        lps = kern["contacts"] / kern["seconds"] if kern["seconds"] else float("nan")
        slid = r.rows[-1]["slid_fraction"] if r.rows else 0.0
        print(f"n={n}: {r.steps} steps to q = {args.q:g} σ0 ({r.cut_steps} cut), {it} Newton iterations, "
              f"{m['wall']:.1f} s ({m['cpu']:.1f} s CPU); per iteration {per:.2f} s = {per / ref['total']:.2f} × elastic "
              f"({per / (ref['setup'] + ref['solve']):.2f} × its AMG setup + solve alone); CPU per iteration "
              f"{cper:.2f} s = {cper / ref['cpu']:.2f} × elastic CPU {ref['cpu']:.2f} s [CPU s: integrate {parts['integrate']:.2f}, assemble {parts['assemble']:.3f}, linear solve "
              f"{parts['krylov']:.2f} (of it AMG setup {parts['amg_setup']:.2f}), strain+force "
              f"{parts['strain'] + parts['force']:.3f}, other {other:.3f}]; slid fraction {slid:.3f}", flush=True)
        print(f"n={n}: AMG {len(sv)} BiCGSTAB solves, its/solve mean {its.mean():.1f} median "
              f"{np.median(its):.0f} max {its.max():.0f}; its/decade mean {dec.mean():.2f}; "
              f"setups {m['stats']['amg_setups']}, fallbacks {m['stats']['direct_fallbacks']}; "
              f"kernel in the run {lps:.3e} legs/s ({kern['contacts']} legs)", flush=True)
        rows.append(dict(n=n, dofs=solver.free.size, ref=ref["cpu"], per=cper, ratio=cper / ref["cpu"],
                         its=its.mean(), dec=dec.mean(), lps=lps, parts=parts, steps=r.steps, it=it))
    print("\n(CPU seconds of this process)\n| n | DOFs | elastic s | per iteration s | ratio | integrate | assemble | solve | "
          "AMG its/solve | its/decade | kernel legs/s in run |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for x in rows:
        p = x["parts"]
        print(f"| {x['n']} | {x['dofs']} | {x['ref']:.2f} | {x['per']:.2f} | {x['ratio']:.2f} | "
              f"{p['integrate']:.2f} | {p['assemble']:.3f} | {p['krylov']:.2f} | {x['its']:.1f} | "
              f"{x['dec']:.2f} | {x['lps']:.2e} |")
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        print(f"(b) AMG its/solve {b['n']}³ / {a['n']}³ = {b['its'] / a['its']:.2f}, its/decade "
              f"{b['dec'] / a['dec']:.2f} (target within 1.3)")


if __name__ == "__main__":
    main()
