"""Build docs/accuracy.md: error against run time for the contact laws, the
FE driver and the cyclic runs, and the stiff/extreme-case table, from the
benchmarks in this folder, run in one process tree on this machine.

    python benchmarks/build_accuracy_page.py [--full]

Default: every benchmark in its --quick mode (about 4 minutes); --full runs
their default modes (about 12 minutes).  The prose of the page — which
defaults were chosen and why — is kept here beside the code that measures
them, so a change of defaults and its evidence land together.

Beside each error-against-time table the page shows the same numbers as a
log-log plot, one line per setting (docs/figures/accuracy_*.png), drawn from
the series the benchmark writes with ``--json``; the series are kept in
docs/figures/accuracy_series.json.
"""
import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PAGE = HERE.parent / "docs" / "accuracy.md"
FIGURES = PAGE.parent / "figures"

#: per benchmark: (figure file, table key in its --json output, title, y label)
PLOTS = {
    "contact_accuracy.py": [
        ("accuracy_contact_a.png", "a", "contact law, constant N (table a): Masing loop", "max rel. error in δ"),
        ("accuracy_contact_b4.png", "b4", "contact law, displacement drive (table b4)", "max rel. error in T"),
    ],
    "fe_convergence.py": [
        ("accuracy_fe_1a.png", "1a", "FE, medium 2, α = 0° (table 1a): step size h along each line",
         "curve deviation from the reference"),
    ],
    "cyclic_accuracy.py": [
        ("accuracy_cyclic_damping.png", "damping", "cyclic shear: steps per cycle along each line",
         "rel. error in damping (vs 80 steps/cycle)"),
        ("accuracy_cyclic_G.png", "G_ratio", "cyclic shear: steps per cycle along each line",
         "rel. error in G/G_max (vs 80 steps/cycle)"),
    ],
}


def plot_series(path, series, title, ylabel):
    """Log-log error against run time, one line per setting, each point
    labelled with its parameter.  Points with error 0 (the reference run
    itself) cannot be drawn on a log axis and are left out."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    lines = {}
    for p in series:
        if p["error"] is not None and p["error"] > 0 and p["time"] > 0:
            lines.setdefault(p["line"], []).append(p)
    for name, pts in lines.items():             # in the benchmark's order of the setting
        t = [p["time"] for p in pts]
        e = [p["error"] for p in pts]
        (ln,) = ax.loglog(t, e, "o-", ms=4, label=name)
        for p in pts:
            ax.annotate(p["setting"], (p["time"], p["error"]), textcoords="offset points", xytext=(4, 3),
                        fontsize=7, color=ln.get_color())
    ax.set_xlabel("run time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    if lines:
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path

INTRO = """# Accuracy against run time, and stiff and extreme cases

Built by `python benchmarks/build_accuracy_page.py{full}` on {date}; every table
below is the verbatim output of the benchmark named in its heading, run in this
build (timings are this machine's, noisy: read ratios, not absolute seconds).

## Defaults and why

| setting | default | why (measured below) |
|---|---|---|
| contact law substeps per leg (`follow_force_path`, `follow_displacement_path`) | 20 | yield-cone is exact to round-off at constant N, with N rising and on elastic legs for any substep count; only where N falls while the contact slips is it first order (1.6e-2 of δ with 1 substep on N 2.01→1.61 kgf, ≈8e-4 with 20). 20 keeps that below 1e-3 at ~10 µs per contact update. |
| mdr springs | 2000 | error ∝ 1/springs² (4e-7 at 1000, 9e-8 at 2000 on a Masing loop); beyond 2000 the cost grows faster than the error falls. |
| element substeps per load step (FE) | 1 | the default scene's τ_f/σ0 is identical with 4 substeps and γ_f changes by 0.1 %; each substep multiplies the material cost (90 % of a Newton iteration). |
| FE load steps: `initial_step` 0.02, `max_step` 0.05 (fractions of σ0) | | τ_f/σ0 spans 3e-4 over h = 0.1 … 0.005 (below the 0.1 % failure bracket) and the curve moves by ≤ 1.5e-3 from h = 0.05 to the finest; the default scene runs in ~1.2 s. |
| failure bracket `failure_resolution` | 1e-3 | the issue's 0.1 %; halving steps below it costs iterations in failed steps (about half of all iterations are spent bracketing). |
| cyclic `steps_per_cycle` | 40 | damping within 0.6 % and G/G_max within 0.06 % of 80 steps per cycle at τ_c = 0.2 and 0.43 kgf/cm²; 16 steps give 3 %. |
| integration | reduced (2×2) | the report's CPE8R; full 3×3 raises τ_f by 3.5–3.9 % on 16 elements (1.2–1.4 % on 64): a corner mode of the reduced rule softens the 16-element media near failure. |

"""

SECTIONS = [
    ("Contact laws: substeps, springs, §4.1.1 increment sensitivity, throughput", "contact_accuracy.py"),
    ("FE driver: step size, subdivide, 16 vs 64 elements, integration, time per Newton iteration",
     "fe_convergence.py"),
    ("Cyclic shear: steps per cycle against damping and G/G_max", "cyclic_accuracy.py"),
    ("Stiff and extreme cases", "extremes_table.py"),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--full", action="store_true")
    a = ap.parse_args()
    parts = [INTRO.format(full=" --full" if a.full else "", date=datetime.date.today().isoformat())]
    all_series = {}
    for title, script in SECTIONS:
        path = HERE / script
        if not path.exists():
            parts.append(f"## {title}\n\n(`benchmarks/{script}` is not in this checkout.)\n")
            continue
        args = [sys.executable, str(path)]
        jpath = None
        if script in PLOTS:
            fd, jpath = tempfile.mkstemp(suffix=".json")
            os.close(fd)
            args += ["--json", jpath]
        if script == "extremes_table.py":
            args.append("--markdown")           # its cases are the test module's: no quick mode
            if a.full:
                args.append("--slow")
        elif not a.full:
            args.append("--quick")
        t0 = time.perf_counter()
        p = subprocess.run(args, capture_output=True, text=True)
        dt = time.perf_counter() - t0
        body = p.stdout.strip()
        figs = ""
        if jpath is not None:
            try:
                data = json.loads(Path(jpath).read_text(encoding="utf-8") or "{}")
            except (OSError, ValueError):
                data = {}
            finally:
                Path(jpath).unlink(missing_ok=True)
            all_series[script] = data
            for fname, key, ftitle, ylabel in PLOTS[script]:
                if data.get(key):
                    plot_series(FIGURES / fname, data[key], ftitle, ylabel)
                    figs += f"![{ftitle}](figures/{fname})\n"
            if figs:
                figs = ("Error against run time, log-log, one line per setting (the table's numbers):\n\n"
                        + figs + "\n")
        if script == "extremes_table.py" and p.returncode == 0:
            parts.append(f"## {title}\n\n`python benchmarks/{script} --markdown` ({dt:.0f} s)\n\n{body}\n")
        else:
            parts.append(f"## {title}\n\n`python benchmarks/{script}{'' if a.full else ' --quick'}` "
                         f"({dt:.0f} s, exit {p.returncode})\n\n{figs}```text\n{body}\n```\n")
            if p.returncode != 0:
                parts.append(f"```text\n{p.stderr.strip()[-3000:]}\n```\n")
        print(f"{script}: {dt:.0f} s, exit {p.returncode}", flush=True)
    PAGE.parent.mkdir(parents=True, exist_ok=True)
    PAGE.write_text("\n".join(parts), encoding="utf-8")
    FIGURES.mkdir(parents=True, exist_ok=True)
    (FIGURES / "accuracy_series.json").write_text(json.dumps(all_series, indent=1, ensure_ascii=False) + "\n",
                                                  encoding="utf-8")
    print(f"wrote {PAGE}")


if __name__ == "__main__":
    main()
