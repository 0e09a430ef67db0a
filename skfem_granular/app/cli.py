"""Command line: ``skfem-granular`` (or ``python -m skfem_granular.cli``).

Subcommands
-----------
run       the FE aggregate on a scene (TOML), or the built-in default scene
sweep     every combination of a scene's list-valued keys on Dask, one table
contact   the six §4.1.2 verification paths of the contact laws (PNG + table)
arrays    figures of the regular arrays (Chapter 5)
scm       figures of the self-consistent model
schema    the JSON Schema of scene files (for editors); --text: keys, defaults, ranges

Units: kgf, cm.  Bad argument values exit with status 2 and a message.
"""
from __future__ import annotations

import time

_T_CLI = time.perf_counter()         # first line of the command line: what the user waits starts here


def _since_process_start():
    """Seconds from the process's start to now (Linux: /proc; elsewhere from
    the import of this module, which misses only the interpreter's start)."""
    try:
        with open("/proc/self/stat") as f:
            start = int(f.read().rsplit(")", 1)[1].split()[19])       # field 22: start time in ticks
        with open("/proc/uptime") as f:
            up = float(f.read().split()[0])
        return max(0.0, up - start / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0


import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402

#: process start, on the perf_counter clock
_T_START = _T_CLI - _since_process_start()

import numpy as np  # noqa: E402

from skfem_granular import __version__  # noqa: E402
from skfem_granular.app.run import run_scene  # noqa: E402
from skfem_granular.app.sweep import SweepError, expand, run_hint, sweep  # noqa: E402
from skfem_granular.figures.arrays import RATIO_SIGMA0_PSI, write_array_figures, write_scm_figures  # noqa: E402
from skfem_granular.figures.contact import verification_figure  # noqa: E402
from skfem_granular.materials import KPA_PER_KGF_CM2, PSI_PER_KGF_CM2, QUARTZ_TABLE3  # noqa: E402
from skfem_granular.packings import regular_arrays as ra  # noqa: E402
from skfem_granular.scene.schema import default_scene, json_schema, load_scene, schema_text  # noqa: E402

# Matplotlib, Dask and pyvista are imported only where a figure, a sweep or
# a render is made (skfem_granular.figures.canvas, app.sweep, figures.stress_map).


def _positive_int(name, lo=1):
    def conv(s):
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {s!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{name} must be >= {lo}, got {v}")
        return v
    return conv


def _outdir(s):
    if not s or not s.strip():
        raise argparse.ArgumentTypeError("--out must be a non-empty directory name")
    return s


def _ensure_dir(parser, d):
    try:
        os.makedirs(d, exist_ok=True)
    except OSError as exc:
        parser.error(f"cannot create output directory {d!r}: {exc.strerror or exc}")
    if not os.path.isdir(d):
        parser.error(f"output path {d!r} is not a directory")


def _fmt(x):
    return "—" if x is None else f"{x:.2e}"


def cmd_contact(args, parser):
    _ensure_dir(parser, args.out)
    path = os.path.join(args.out, "contact_verification.png")
    opts = {"springs": args.springs}
    if args.substeps is not None:
        opts["substeps"] = args.substeps
    try:
        res = verification_figure(path, law_options=opts)
    except ValueError as exc:
        parser.error(str(exc))
    sub = (f"{args.substeps} substeps per segment" if args.substeps is not None
           else "substeps per segment: yield-cone 20, mdr 2")
    print(f"contact verification (§4.1.2), mdr {args.springs} springs, {sub}")
    print("largest deviation of δ, relative to max |δ| of the curve (δ in cm, forces in kgf)")
    head = f"{'case':>4}  {'max|δ| (cm)':>12}  {'yield-cone vs closed':>20}  {'mdr vs closed':>13}  {'yield-cone vs mdr':>17}"
    print(head)
    print("-" * len(head))
    for key, r in res["cases"].items():
        print(f"{key:>4}  {r['max_delta_cm']:>12.4e}  {_fmt(r['yield-cone_vs_closed']):>20}  "
              f"{_fmt(r['mdr_vs_closed']):>13}  {_fmt(r['yield-cone_vs_mdr']):>17}")
    c2 = res["cases"].get("2", {})
    if "loop_first_cycle" in c2:
        print(f"case 2 (dT/dN = 0.3 < f): loop width, first cycle {c2['loop_first_cycle']:.2e}, "
              f"last cycle {c2['loop_last_cycle']:.2e} (relative to max |δ|; yield-cone)")
    print("closed form: case 1 Mindlin + Masing loop; cases 2–6 the constant-N Mindlin curves "
          "(N = 1.61 kgf to T = 0.8 kgf, N = 2.01 kgf to T = 1.0 kgf)")
    print(f"wall time {res['wall_time_s']:.2f} s")
    print(f"wrote {path}")
    return 0


def _files_table(paths, out):
    print(f"{'figure':<32} directory")
    for v in paths:
        print(f"{os.path.basename(str(v)):<32} {os.path.dirname(str(v)) or out}")


def cmd_arrays(args, parser):
    """Chapter 5 figures of the regular arrays and a table of their values."""
    _ensure_dir(parser, args.out)
    try:
        paths = write_array_figures(args.out)
    except ValueError as exc:
        parser.error(str(exc))
    m = ra.psi_material(QUARTZ_TABLE3)
    print("regular arrays of quartz spheres (Table 3), isotropic pressure σ0 in psi")
    s0 = np.array([1.0, 10.0, 100.0, 1000.0])
    sc, bcc = 100 * ra.threshold_strain("sc", s0, m), 100 * ra.threshold_strain("bcc", s0, m)
    head = f"{'σ0 (psi)':>9}  {'threshold strain sc (%)':>23}  {'bcc (%)':>9}"
    print(head)
    print("-" * len(head))
    for s, a_, b_ in zip(s0, sc, bcc):
        print(f"{s:>9g}  {a_:>23.3e}  {b_:>9.3e}")
    f = np.array([0.3, 0.5, 0.7])
    head = f"{'friction f':>10}  " + "  ".join(f"{'σ22/σ0 ' + k:>11}" for k in ra.KINDS) + f"  {'Mohr–Coulomb':>12}"
    print("obliquity at triaxial failure")
    print(head)
    print("-" * len(head))
    for fi in f:
        vals = "  ".join(f"{float(ra.failure_obliquity(k, fi)):>11.3f}" for k in ra.KINDS)
        print(f"{fi:>10.2f}  {vals}  {float(ra.mohr_coulomb_obliquity(fi)):>12.3f}")
    _files_table(paths, args.out)
    return 0


def cmd_scm(args, parser):
    """Figures of the self-consistent model and a table of G*/G_Hardin–Richart."""
    _ensure_dir(parser, args.out)
    try:
        paths, info = write_scm_figures(args.out, verbose=False)
    except ValueError as exc:
        parser.error(str(exc))
    print("self-consistent model, quartz spheres (Table 3): phase fractions, ν*, and G* against "
          "Hardin–Richart (Eq. 1, uncycled sand) at σ0 in psi")
    head = (f"{'e':>5}  {'c_sc':>6}  {'c_bcc':>6}  {'c_fcc':>6}  {'ν*':>7}  "
            + "  ".join(f"{'G*/G_HR ' + format(s, 'g'):>12}" for s in RATIO_SIGMA0_PSI))
    print(head)
    print("-" * len(head))
    for e, ratio in info["ratio"].items():
        c = [float(x) for x in info["fractions"][e]]
        nu = float(info["nu_star"][e])
        vals = "  ".join(f"{float(ratio[s]):>12.2f}" for s in RATIO_SIGMA0_PSI)
        print(f"{e:>5.2f}  {c[0]:>6.3f}  {c[1]:>6.3f}  {c[2]:>6.3f}  {nu:>7.4f}  {vals}")
    _files_table(paths, args.out)
    return 0


def _run_table_3d(entries):
    """The result table of 3-D runs: q, p, η = q/p and φ at failure (triaxial),
    G_max and K_max, steps, Newton iterations, residual, computation time."""
    print(f"{'run':<28} {'q_f':>9} {'p_f':>9} {'eta_f':>7} {'phi_f':>6} {'G_max':>9} {'K_max':>9} "
          f"{'steps':>5} {'newton':>6} {'max res':>8} {'time s':>7}")
    num = lambda v, w, fmt: f"{v:{w}{fmt}}" if v is not None else f"{'—':>{w}}"      # noqa: E731
    for e in entries:
        f = e.get("failure") or {}
        print(f"{e['label']:<28} {num(f.get('q'), 9, '.4f')} {num(f.get('p'), 9, '.4f')} "
              f"{num(f.get('eta'), 7, '.4f')} {num(f.get('phi'), 6, '.2f')} {num(e.get('G_max'), 9, '.1f')} "
              f"{num(e.get('K_max'), 9, '.1f')} {e['steps']:5d} {e['newton_iterations']:6d} "
              f"{e['max_residual']:8.1e} {e['wall_time_s']:7.2f}")
        if e.get("message"):
            print(f"  {e['message']}")
    print("  q_f, p_f, G_max, K_max in kgf/cm²; phi_f: mobilised friction angle, degrees; G_max, K_max: the "
          "small-strain moduli at moduli_p (docs/runs3d.md)")


def _run_table_shear_3d(entries):
    """The result table of 3-D pure-shear runs: b, τ_f/σ0, φ at failure,
    σ1, σ2, σ3 there, G_max, steps, Newton iterations, residual, time."""
    print(f"{'run':<28} {'b':>5} {'tau_f/s0':>9} {'phi_f':>6} {'sigma1':>8} {'sigma2':>8} {'sigma3':>8} "
          f"{'G_max':>9} {'steps':>5} {'newton':>6} {'max res':>8} {'time s':>7}")
    num = lambda v, w, fmt: f"{v:{w}{fmt}}" if v is not None else f"{'—':>{w}}"      # noqa: E731
    for e in entries:
        f = e.get("failure") or {}
        print(f"{e['label']:<28} {num(f.get('b'), 5, '.2f')} {num(f.get('ratio'), 9, '.4f')} "
              f"{num(f.get('phi'), 6, '.2f')} {num(f.get('sigma1'), 8, '.4f')} {num(f.get('sigma2'), 8, '.4f')} "
              f"{num(f.get('sigma3'), 8, '.4f')} {num(e.get('G_max'), 9, '.1f')} {e['steps']:5d} "
              f"{e['newton_iterations']:6d} {e['max_residual']:8.1e} {e['wall_time_s']:7.2f}")
        if e.get("message"):
            print(f"  {e['message']}")
    print("  tau_f = (sigma1 - sigma3)/2 at failure, at constant p = sigma0; sigma in kgf/cm²; phi_f: mobilised "
          "friction angle, degrees (docs/runs3d.md)")


def _run_table(summary):
    """The result table of a run: one line per run (τ_f/σ0, τ_f, γ_f, steps,
    Newton iterations, residual, merge error, computation time); 3-D runs in
    their own table (:func:`_run_table_3d`)."""
    runs3 = [e for e in summary["runs"] if e.get("dimension") == 3 and e["parameters"]["path"] != "pure-shear"]
    if runs3:
        _run_table_3d(runs3)
    shear3 = [e for e in summary["runs"] if e.get("dimension") == 3 and e["parameters"]["path"] == "pure-shear"]
    if shear3:
        _run_table_shear_3d(shear3)
    runs2 = [e for e in summary["runs"] if e.get("dimension") != 3]
    if runs2:
        _run_table_2d(runs2)
    render = sum((e.get("stress_map") or {}).get("render_time_s", 0.0) for e in summary["runs"])
    print(f"run time {summary['wall_time_s']:.2f} s" + (f" (stress maps rendered in {render:.2f} s more)"
                                                         if render else ""), flush=True)


def _run_table_2d(entries):
    print(f"{'run':<28} {'tau_f/s0':>9} {'tau_f':>9} {'gamma_f':>10} {'slid':>5} {'steps':>5} "
          f"{'newton':>6} {'max res':>8} {'merge err':>9} {'time s':>7}")
    for e in entries:
        f = e.get("failure")
        me = (e.get("history") or {}).get("merge_error", 0.0)
        if f:
            print(f"{e['label']:<28} {f['ratio']:9.4f} {f['tau']:9.4f} {f['gamma']:10.3e} "
                  f"{f['slid_fraction']:5.2f} {e['steps']:5d} {e['newton_iterations']:6d} "
                  f"{e['max_residual']:8.1e} {me:9.1e} {e['wall_time_s']:7.2f}")
        else:
            print(f"{e['label']:<28} {'—':>9} {'—':>9} {'—':>10} {'—':>5} {e['steps']:5d} "
                  f"{e['newton_iterations']:6d} {e['max_residual']:8.1e} {me:9.1e} {e['wall_time_s']:7.2f}")
        if e.get("message"):
            print(f"  {e['message']}")
        if e.get("slip_events"):
            print(f"  {e['slip_events']} stick–slip event(s): steps without quasi-static continuation, relaxed at "
                  f"their strain to an equilibrium of the report's cap; largest stress drop "
                  f"{e['slip_event_drop']:.3g} kgf/cm² (docs/failure.md)")
    print("  tau_f, s0 in kgf/cm²; max res: largest relative Newton residual of a converged step; "
          "merge err: bound of the history merges (relative, in δ; docs/history.md); time s: the computation")


def cmd_run(args, parser, t_start=None):
    """Run a scene; print τ_f/σ0 per run as soon as the runs are done, then
    draw the figures the scene asks for and say where the files went."""
    t_start = time.perf_counter() if t_start is None else t_start
    try:
        sc = default_scene() if args.scene is None else load_scene(args.scene)
    except ValueError as exc:
        parser.error(str(exc) + ("" if args.scene is None else run_hint(args.scene)))
    out = args.out if args.out is not None else sc.output.dir
    _ensure_dir(parser, out)
    what = "built-in default scene (medium 2, σ0 = 1 kgf/cm², pure shear α = 0° to failure)" \
        if args.scene is None else args.scene
    print(f"skfem-granular run: {what}")
    print(f"units: stress kgf/cm² (1 kgf/cm² = {PSI_PER_KGF_CM2:.4f} psi = {KPA_PER_KGF_CM2:g} kPa), "
          "strain dimensionless", flush=True)
    t_runs = time.perf_counter()
    last = {"t": t_runs, "label": None, "step": 0}

    def progress(label, row):
        last["label"], last["step"] = label, row["step"]
        now = time.perf_counter()
        if now - last["t"] > 2.0:
            last["t"] = now
            load = (f"tau {row['tau']:.4f}, gamma {row['gamma']:.3e}" if "tau" in row   # 2-D; 3-D cyclic shear
                    else f"q {row['q']:.4f}, eps_z {row['eps_z']:.3e}")
            print(f"  {label}: step {row['step']}, {load}, slid {row['slid_fraction']:.2f}",
                  file=sys.stderr, flush=True)

    def on_result(summary, _hists):
        _run_table(summary)
        if sc.output.plots and sc.path.figures is not None:
            print("drawing the figures…", flush=True)

    try:
        summary, _ = run_scene(sc, out=out, progress=progress, on_result=on_result)
    except ValueError as exc:
        parser.error(str(exc))
    except OSError as exc:      # exit 2, as for an output directory that cannot be created (_ensure_dir)
        print(f"skfem-granular run: error: cannot write to output directory {out!r}: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(_interrupted(out, sc, last["label"], last["step"]), file=sys.stderr)
        return 130
    for f in summary.get("figures") or []:
        print(f"wrote {f}")
    print(f"wrote {os.path.join(out, 'summary.json')} and per-run history.csv under {out}")
    now = time.perf_counter()
    fig = summary.get("figure_time_s", 0.0)
    print(f"total wall time {now - t_start:.2f} s (start-up and imports {t_runs - t_start:.2f} s, "
          f"runs {summary['wall_time_s']:.2f} s, figures {fig:.2f} s)")
    return 0


def _interrupted(out, sc, label, step):
    """The line of a run stopped by Ctrl-C: where it stopped and what it left
    (summary.json names the run in progress; history.csv is flushed per step)."""
    where = f"after step {step} of {label}" if label else "before the first step"
    kept = [f"{os.path.join(out, 'summary.json')} (in_progress names the run)"]
    if label:
        kept.append(f"{os.path.join(out, label, 'history.csv')} (steps 1–{step})")
        if sc.output.vtu:
            kept.append(f"{os.path.join(out, label, 'solution.pvd')} (the VTU files written)")
    return f"interrupted {where}; kept: " + ", ".join(kept) + " and the runs finished before it"


def cmd_schema(args, parser):
    """Print the scene schema: JSON Schema (default) or the plain-text table."""
    print(schema_text() if args.text else json.dumps(json_schema(), indent=2, ensure_ascii=False))
    return 0


def cmd_sweep(args, parser):
    """Expand a sweep scene, run it on Dask, print the status counts and the table."""
    if args.scheduler is not None and args.workers is not None:
        parser.error("--workers applies to the local cluster only; with --scheduler the cluster has its workers")
    try:
        runs = expand(args.scene)
    except SweepError as exc:
        parser.error(str(exc))
    raw_out = None
    if args.out is None:
        raw_out = load_scene(runs[0].scene).output.dir
    out = args.out if args.out is not None else raw_out
    # sweep() checks out and creates it only once the cluster is there (a bad --scheduler leaves nothing)
    print(f"skfem-granular sweep: {args.scene}, {len(runs)} runs, output {out}")
    print("units: stress kgf/cm² (1 kgf/cm² = 14.2233 psi = 98.0665 kPa), strain dimensionless, time s")
    try:
        df = sweep(args.scene, client=args.scheduler, out=out, workers=args.workers)
    except SweepError as exc:
        parser.error(str(exc))
    except KeyboardInterrupt:
        print(f"interrupted: the finished runs are in {os.path.join(out, 'results.parquet')}; "
              "the same command resumes", file=sys.stderr)
        return 130
    n_err = int((df["status"] == "error").sum())
    n_stop = int((df["status"] == "stopped").sum())
    print(f"{len(df)} runs: {len(df) - n_err - n_stop} ok, {n_stop} stopped, {n_err} errors")
    for _, r in df[df["status"] != "ok"].iterrows():
        print(f"  {r['key']} {r['label']} {r['status']}: {r['error'] if r['status'] == 'error' else r['reason']}")
    print(f"wrote {os.path.join(out, 'results.parquet')}, {os.path.join(out, 'results.csv')} "
          f"and per-run outputs under {os.path.join(out, 'runs')}")
    return 1 if n_err else 0


def build_parser():
    p = argparse.ArgumentParser(
        prog="skfem-granular",
        description="Dry granular soil at small strain as an aggregate of elastic rough spheres "
                    "(Petrakis & Dobry 1987). Units: kgf, cm.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("run", help="the FE aggregate on a scene file (TOML) or the built-in default",
                       description="Run the FE aggregate on SCENE.toml, or with no scene on the built-in "
                                   "default (medium 2, σ0 = 1 kgf/cm², pure shear α = 0° to failure).")
    r.add_argument("scene", nargs="?", default=None, help="scene file (TOML)")
    r.add_argument("--out", type=_outdir, default=None, help="output directory (default: the scene's output.dir)")
    r.set_defaults(func=cmd_run)
    w = sub.add_parser("sweep", help="every combination of a scene's list-valued keys, on Dask, into one table",
                       description="Run every combination of the scene's list-valued keys (medium.name, "
                                   "medium.cells as a list of [columns, rows] pairs, medium.seed, material.E, "
                                   "material.nu, material.friction, loading.sigma0, loading.alpha, "
                                   "loading.amplitudes) as one task each on a Dask cluster; one row per run "
                                   "in OUT/results.parquet and OUT/results.csv, per-run outputs in "
                                   "OUT/runs/<key>/. Rerunning into the same OUT skips finished runs. "
                                   "Exit status 1 when some runs raised (their rows hold the message).")
    w.add_argument("scene", help="sweep scene file (TOML)")
    w.add_argument("--out", type=_outdir, default=None, help="output directory (default: the scene's output.dir)")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler (default: start a local cluster)")
    w.add_argument("--workers", type=_positive_int("--workers"), default=None,
                   help="local cluster: worker processes, one thread each (default: the usable cores)")
    w.set_defaults(func=cmd_sweep)
    c = sub.add_parser("contact", help="verification paths of the contact laws (§4.1.2): PNG and table",
                       description="Draw the six §4.1.2 verification paths (T in kgf against δ in cm) for "
                                   "the yield-cone and mdr laws and print the largest deviations.")
    c.add_argument("--out", type=_outdir, default="out", help="output directory (default: out)")
    c.add_argument("--springs", type=_positive_int("--springs", 2), default=1000,
                   help="mdr spring count (default 1000)")
    c.add_argument("--substeps", type=_positive_int("--substeps", 1), default=None,
                   help="substeps per plotted segment of 0.05 kgf, both laws (default: yield-cone 20, mdr 2)")
    c.set_defaults(func=cmd_contact)
    a = sub.add_parser("arrays", help="figures of the regular arrays (Chapter 5) and a table of their values",
                       description="Draw the Chapter 5 figures of the sc, bcc and fcc arrays of quartz spheres "
                                   "(Figs. 27, 30, 32, 33: threshold strain, G_max against stress ratio, "
                                   "Poisson's ratio, obliquity at failure) into OUT and print the threshold "
                                   "strains and failure obliquities as a table.")
    a.add_argument("--out", type=_outdir, default="out", help="output directory (default: out)")
    a.set_defaults(func=cmd_arrays)
    s = sub.add_parser("scm", help="figures of the self-consistent model and a table of G*/G_Hardin-Richart",
                       description="Draw the self-consistent model's figures (Figs. 41–43: G* against σ0 "
                                   "beside Hardin–Richart for e = 0.46, 0.54, 0.58; Fig. 44: isotropic "
                                   "compression) into OUT and print the phase fractions, ν* and G*/G_HR as "
                                   "a table.")
    s.add_argument("--out", type=_outdir, default="out", help="output directory (default: out)")
    s.set_defaults(func=cmd_scm)
    sc = sub.add_parser("schema", help="the JSON Schema of scene files (for editors)",
                        description="Print the JSON Schema of scene files (TOML), generated from the scene "
                                    "models; with --text, every key with its default and allowed values.")
    sc.add_argument("--text", action="store_true", help="plain-text key table instead of JSON Schema")
    sc.set_defaults(func=cmd_schema)
    return p, {"run": r, "sweep": w, "contact": c, "arrays": a, "scm": s, "schema": sc}


def main(argv=None):
    """``skfem-granular`` with ``argv`` (default: the process's arguments; then
    ``run`` counts its total wall time from the process's start)."""
    t_start = _T_START if argv is None else time.perf_counter()
    parser, subs = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        if args.func is cmd_run:
            return cmd_run(args, subs[args.command], t_start=t_start)
        return args.func(args, subs[args.command])
    except BrokenPipeError:
        # the reader went away (``skfem-granular schema | head``): not an
        # error of ours; stop writing, and exit as a process killed by
        # SIGPIPE would (128 + 13), as Ctrl-C exits with 130
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
