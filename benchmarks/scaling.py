"""How the cost of the FE aggregate grows with cells, steps and cycles,
against the physical limit: one bare linear-elastic scikit-fem assemble +
sparse direct solve of the same mesh, measured in the same process.

    python benchmarks/scaling.py [--quick] [--sizes 4,8,16] [--out docs]

Every case runs in its own subprocess (peak memory is that process's
maxrss).  For random N×N media (seed 2, β uniform), σ0 = 1 kgf/cm², α = 30°:

* regime "stick": one load step τ = 0 → 0.1σ0 (nothing slides): wall time
  per Newton iteration (material + assembly + linear solve);
* regime "slip": from τ = 0.43σ0 one step to 0.44σ0 (contacts sliding);
* regime "failure": the whole pure-shear path to failure (every Newton
  iteration, those of failed and cut steps in the failure bracket included),
  and its wall time;
* "elastic": one bare scikit-fem linear-elastic assemble (BilinearForm,
  skfem.models.elasticity) + solve (skfem.solve, SuperLU) of the same mesh;

and, once: yield-cone force updates per second at 10^5 contacts (one
substep, random legs, analytic derivatives included); the cost per cycle over
100 cycles of cyclic shear (medium 1, α = 45°, τ_c = 0.43 kgf/cm², 40 steps
per cycle); the cost per Newton iteration against the load step (medium 2);
the default scene cold (empty compilation cache) and warm.

Ratios are what to read (the machine is shared and noisy).  Writes the table
as Markdown and a log-log figure (cost against cells with the elastic line)
to --out (default: print only).  Units: seconds, MB.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


# ----------------------------------------------------------------- cases
# the elastic reference, its timing and the iteration counter are the FE
# convergence benchmark's (benchmarks/ is on sys.path: this file's folder)
from fe_convergence import CountingMaterial as _Count, elastic_solve_fn as _elastic_fn, median_time as _median


def case_mesh(N, failure=True):
    import resource
    from skfem_granular import QUARTZ_1964
    from skfem_granular.fe.newton import Solver
    from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
    from skfem_granular.loading import StepControl, principal_to_fe, pure_shear
    from skfem_granular.fe.media import build_mesh, random_medium

    mm = build_mesh(random_medium((N, N), seed=2))
    b = mm.basis(reduced=True)
    out = dict(N=N, cells=N * N, dofs=int(b.N))
    el = _elastic_fn(b, mm.L)
    el()
    out["elastic"] = _median(el, 3 if N <= 64 else 1)

    def solver():
        mat = _Count(ArrayElementMaterial(mm.beta, b.X.shape[1], material=QUARTZ_1964))
        return Solver(b, mat, mm.L, max_iterations=30), mat

    alpha = 30.0
    st = lambda t: principal_to_fe(1.0 + t, 1.0 - t, alpha)
    # stick
    sol, mat = solver()
    sol.set_isotropic(1.0)
    sol.solve_step(st(0.001))        # warm-up (compilation, first factorisation)
    sol.revert()
    mat.calls = 0
    t0 = time.perf_counter()
    sol.solve_step(st(0.1))
    out["stick"] = (time.perf_counter() - t0) / max(mat.calls, 1)
    out["stick_iterations"] = mat.calls
    sol.revert()
    # slip: take the path to 0.43σ0 first
    ctl = StepControl(max_step=0.05)
    pure_shear(sol, 1.0, alpha, ctl, tau_max=0.43, to_failure=False)
    mat.calls = 0
    t0 = time.perf_counter()
    try:
        sol.solve_step(st(0.44))
        out["slip"] = (time.perf_counter() - t0) / max(mat.calls, 1)
        out["slip_iterations"] = mat.calls
        out["slid_fraction"] = float(mat.fields("trial")["slip"].any(axis=1).mean())
    except Exception as exc:          # a medium that fails before 0.44σ0
        out["slip"] = None
        out["slip_note"] = str(exc)
    sol.revert()
    if failure:
        sol, mat = solver()
        t0 = time.perf_counter()
        r = pure_shear(sol, 1.0, alpha, StepControl())
        w = time.perf_counter() - t0
        out["failure_wall"] = w
        out["failure_iterations"] = mat.calls
        out["failure"] = w / max(mat.calls, 1)
        out["tau_f"] = r.failure["ratio"] if r.failure else None
        out["history"] = mat.history()
    out["peak_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def case_updates(n=100_000, reps=5):
    from skfem_granular import QUARTZ_1964
    from skfem_granular.contact.yield_cone import YieldConeLaw

    law = YieldConeLaw(material=QUARTZ_1964, substeps=1)
    rng = np.random.default_rng(0)
    s = law.line_state(n, 1.0)
    N = np.full(n, 1.0)
    T = np.zeros(n)
    for _ in range(10):                                # build some history
        N = np.clip(N + rng.normal(0, 0.1, n), 0.3, 3.0)
        T = np.clip(T + rng.normal(0, 0.2, n), -0.9 * 0.5 * N, 0.9 * 0.5 * N)
        s, _ = law.line_force_step(s, N, T)
    ts = []
    for _ in range(reps):
        N1 = np.clip(N + rng.normal(0, 0.1, n), 0.3, 3.0)
        T1 = np.clip(T + rng.normal(0, 0.2, n), -0.9 * 0.5 * N1, 0.9 * 0.5 * N1)
        t0 = time.perf_counter()
        law.line_force_step(s, N1, T1)
        ts.append(time.perf_counter() - t0)
    from skfem_granular.contact import kernel
    return dict(updates_per_s=n / float(np.median(ts)), threads=kernel.threads(),
                groups_mean=float(s.ng.mean()))


def case_cycles(cycles=100, spc=40):
    from skfem_granular import QUARTZ_1964
    from skfem_granular.fe.newton import Solver
    from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
    from skfem_granular.loading import StepControl, cyclic_shear
    from skfem_granular.fe.media import build_mesh, load_medium

    mm = build_mesh(load_medium("medium1"))
    b = mm.basis(reduced=True)
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1], material=QUARTZ_1964)
    sol = Solver(b, mat, mm.L, max_iterations=30)
    stamps = []
    cyclic_shear(sol, 1.0, 45.0, 0.43, cycles, spc, StepControl(),
                 on_step=lambda row, s: stamps.append(time.perf_counter()))
    st = np.array(stamps)
    q = spc // 4
    ends = [st[q - 1 + k * spc] for k in range(cycles + 1) if q - 1 + k * spc < st.size]
    pc = np.diff(ends)
    return dict(per_cycle_first10=float(np.mean(pc[:10])), per_cycle_last10=float(np.mean(pc[-10:])),
                cycles=int(pc.size), history=mat.history())


def case_steps():
    from skfem_granular import QUARTZ_1964
    from skfem_granular.fe.newton import Solver
    from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
    from skfem_granular.loading import StepControl, pure_shear
    from skfem_granular.fe.media import build_mesh, load_medium

    out = {}
    for j, h in enumerate((0.1, 0.1, 0.02, 0.005)):   # run 0 warms up (cache load), not reported
        mm = build_mesh(load_medium("medium2"))
        b = mm.basis(reduced=True)
        mat = _Count(ArrayElementMaterial(mm.beta, b.X.shape[1], material=QUARTZ_1964))
        sol = Solver(b, mat, mm.L, max_iterations=30)
        t0 = time.perf_counter()
        pure_shear(sol, 1.0, 0.0, StepControl(initial_step=h, max_step=h, grow=1.0), tau_max=0.4,
                   to_failure=False)
        if j > 0:
            out[str(h)] = dict(per_iteration=(time.perf_counter() - t0) / mat.calls, iterations=mat.calls,
                               groups_max=mat.history()["groups_max"])
    return out


def case_default(cold):
    env = dict(os.environ)
    if cold:
        # NUMBA_CACHE_DIR takes precedence over the package's __pycache__:
        # an empty one is a cold start
        env["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="nbcache-")
    code = ("import time; t0 = time.perf_counter(); from skfem_granular.run import run_scene; "
            "s, _ = run_scene(); import json; print(json.dumps(dict(wall=time.perf_counter() - t0, "
            "run=s['runs'][0]['wall_time_s'] if 'wall_time_s' in s['runs'][0] else None)))")
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode:
        return dict(error=p.stderr[-400:])
    d = json.loads(p.stdout.strip().splitlines()[-1])
    d["process_wall"] = wall
    return d


CASES = dict(mesh=case_mesh, updates=case_updates, cycles=case_cycles, steps=case_steps, default=case_default)


def _sub(name, *args):
    code = (f"import sys, json; sys.path.insert(0, {str(HERE)!r}); import scaling; "
            f"print('@@' + json.dumps(scaling.CASES[{name!r}](*{list(args)!r})))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    for line in p.stdout.splitlines():
        if line.startswith("@@"):
            return json.loads(line[2:])
    return dict(error=(p.stderr or p.stdout)[-600:])


def _fmt(x, spec=".2f"):
    return "—" if x is None else format(x, spec)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N ≤ 32, 20 cycles")
    ap.add_argument("--sizes", default=None, help="comma-separated N (default 4,8,16,32,64,128)")
    ap.add_argument("--no-failure-above", type=int, default=128,
                    help="skip the to-failure regime for N above this")
    ap.add_argument("--out", default=None, help="folder for scaling.md and scaling.png")
    a = ap.parse_args(argv)
    sizes = [int(x) for x in a.sizes.split(",")] if a.sizes else ([4, 8, 16, 32] if a.quick else
                                                                  [4, 8, 16, 32, 64, 128])
    rows = []
    for N in sizes:
        r = _sub("mesh", N, N <= a.no_failure_above)
        rows.append(r)
        print(json.dumps(r), flush=True)
    upd = _sub("updates")
    print(json.dumps(upd), flush=True)
    cyc = _sub("cycles", 20 if a.quick else 100)
    print(json.dumps(cyc), flush=True)
    steps = _sub("steps")
    print(json.dumps(steps), flush=True)
    cold = case_default(True)
    warm = case_default(False)
    print(json.dumps(dict(cold=cold, warm=warm)), flush=True)

    lines = ["| N×N | cells | dofs | elastic s | stick | slip | failure (all iterations) | to failure: wall s, "
             "iterations, τ_f/σ0 | peak MB |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r.get('N', '?')} | error: {r['error'][-120:]!r} |")
            continue
        e = r["elastic"]
        rat = lambda k: None if r.get(k) is None else r[k] / e
        fw = (f"{r['failure_wall']:.1f}, {r['failure_iterations']}, {r['tau_f']:.4f}"
              if r.get("failure_wall") else "—")
        lines.append(f"| {r['N']} | {r['cells']} | {r['dofs']} | {e:.4f} | {_fmt(rat('stick'))}× | "
                     f"{_fmt(rat('slip'))}× | {_fmt(rat('failure'))}× | {fw} | {r['peak_MB']:.0f} |")
    lines.append("")
    lines.append("Per Newton iteration, as a ratio to one bare linear-elastic scikit-fem assemble + solve "
                 "of the same mesh in the same process.")
    lines.append("")
    lines.append(f"* yield-cone force updates at 10^5 contacts: {upd.get('updates_per_s', float('nan')):.3g} "
                 f"per second on {upd.get('threads')} thread(s)")
    if "per_cycle_first10" in cyc:
        lines.append(f"* cyclic shear, medium 1, α = 45°, τ_c = 0.43, {cyc['cycles']} cycles: "
                     f"{cyc['per_cycle_first10']:.3f} s per cycle (first 10) → {cyc['per_cycle_last10']:.3f} s "
                     f"(last 10), ratio {cyc['per_cycle_last10'] / cyc['per_cycle_first10']:.2f}; "
                     f"groups ≤ {cyc['history']['groups_max']}, {cyc['history']['merges']} merges, "
                     f"merge error {cyc['history']['merge_error']:.1e}")
    if isinstance(steps, dict) and "0.1" in steps:
        s0 = steps["0.1"]["per_iteration"]
        lines.append("* cost per Newton iteration against the load step (medium 2, τ to 0.4σ0): " + ", ".join(
            f"h = {h}: {v['per_iteration'] * 1e3:.1f} ms ({v['per_iteration'] / s0:.2f}×, {v['iterations']} "
            f"iterations, groups ≤ {v['groups_max']})" for h, v in steps.items()))
    lines.append(f"* default scene: cold (empty compilation cache) {cold.get('process_wall', float('nan')):.1f} s "
                 f"process wall ({cold.get('wall', float('nan')):.2f} s in run_scene); warm "
                 f"{warm.get('process_wall', float('nan')):.1f} s process wall "
                 f"({warm.get('wall', float('nan')):.2f} s in run_scene)")
    text = "\n".join(lines)
    print()
    print(text)
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scaling_table.md").write_text(text + "\n")
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        ok = [r for r in rows if "error" not in r]
        cells = np.array([r["cells"] for r in ok])
        fig, ax = plt.subplots(figsize=(6, 4.2))
        ax.loglog(cells, [r["elastic"] for r in ok], "k--", label="bare elastic assemble + solve")
        for k, mk in (("stick", "o-"), ("slip", "s-"), ("failure", "^-")):
            pts = [(r["cells"], r[k]) for r in ok if r.get(k)]
            if pts:
                ax.loglog(*zip(*pts), mk, label=f"Newton iteration, {k}")
        ax.set_xlabel("cells")
        ax.set_ylabel("seconds")
        ax.set_title("cost per Newton iteration (random N×N media, α = 30°)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "scaling.png", dpi=120)
        print(f"wrote {out / 'scaling_table.md'} and {out / 'scaling.png'}")


if __name__ == "__main__":
    main()
