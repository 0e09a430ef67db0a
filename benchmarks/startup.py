"""Whole-process wall times of the command line, warm (issue 19).

Measures in one run, for each source tree given (``--tree NAME=DIR``, put
first on PYTHONPATH; default: this checkout), with the trees' runs
interleaved so that every tree sees the same load of a shared machine:

* ``python -c pass``                          the interpreter's start-up
* ``python -c "import numpy, scipy.sparse, skfem"``  the floor of a run: the
  imports every finite-element run needs (and the same after ``import
  skfem_granular``; ``import numba``; ``import matplotlib``'s Figure and Agg:
  what the default run adds)
* ``skfem-granular --help``
* ``skfem-granular run``                      the default scene, in an empty
  temporary directory (it writes ``out/`` there), plus the split it prints
  itself (start-up and imports, runs, figures)
* ``skfem-granular arrays --out TMP`` and ``skfem-granular scm --out TMP``

Each command is run once to warm the caches (the numba kernel cache, the
bytecode, the page cache), then ``--repeat`` times (default 3); the median
of the wall and of the CPU time (user + system of the process) is printed,
and with two or more trees the ratio of each tree to the first.  Timings of
a shared machine are noisy: compare the ratios of one run, and the CPU
times rather than the wall times when the machine is loaded.

Usage::

    PYTHONPATH=. python benchmarks/startup.py
    python benchmarks/startup.py --tree before=/work/wt/old --tree after=.
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

_SPLIT = re.compile(r"total wall time ([\d.]+) s \(start-up and imports ([\d.]+) s, "
                    r"runs ([\d.]+) s, figures ([\d.]+) s\)")


def _env(tree):
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    env["PYTHONPATH"] = os.path.abspath(tree) + (os.pathsep + env["PYTHONPATH"]
                                                 if env.get("PYTHONPATH") else "")
    return env


def _script():
    """The console script's real file (a pyenv shim's target, else the one on
    PATH); run with this interpreter so that no shim is timed."""
    here = os.path.join(os.path.dirname(sys.executable), "skfem-granular")
    return here if os.path.exists(here) else shutil.which("skfem-granular")


def commands():
    """name → argv (``{tmp}`` is a fresh temporary directory per call)."""
    py = sys.executable
    cli = [py, _script()] if _script() else [py, "-m", "skfem_granular.app.cli"]
    return {
        "python -c pass": [py, "-c", "pass"],
        "floor: import numpy, scipy.sparse, skfem": [py, "-c", "import numpy, scipy.sparse, skfem"],
        # the same with the tree's package first (its lazy_numpy, if it has one)
        "  the same after import skfem_granular": [py, "-c", "import skfem_granular, scipy.sparse, skfem"],
        "  import numba": [py, "-c", "import numba"],
        "  import matplotlib (Figure, Agg)": [py, "-c", "import matplotlib.figure, matplotlib.backends.backend_agg"],
        "skfem-granular --help": cli + ["--help"],
        "skfem-granular run": cli + ["run"],
        "skfem-granular arrays": cli + ["arrays", "--out", "{tmp}"],
        "skfem-granular scm": cli + ["scm", "--out", "{tmp}"],
    }


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_once(argv, tree):
    """(wall seconds, CPU seconds, stdout) of one process, in an empty
    temporary directory."""
    with tempfile.TemporaryDirectory(prefix="startup_bench_") as tmp:
        args = [a.replace("{tmp}", tmp) for a in argv]
        c0 = _children_cpu()
        t0 = time.perf_counter()
        p = subprocess.run(args, cwd=tmp, env=_env(tree), capture_output=True, text=True)
        wall = time.perf_counter() - t0
        cpu = _children_cpu() - c0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {p.returncode}:\n{p.stderr[-2000:]}")
    return wall, cpu, p.stdout


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tree", action="append", default=None, metavar="NAME=DIR",
                    help="a source tree to time (repeatable; default: this checkout)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per command (median; default 3)")
    ap.add_argument("--only", default=None, help="time only the commands whose name contains this")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    trees = {}
    for t in a.tree or [f"this={os.path.dirname(os.path.dirname(os.path.abspath(__file__)))}"]:
        name, sep, d = t.partition("=")
        if not sep or not os.path.isdir(os.path.join(d, "skfem_granular")):
            ap.error(f"--tree must be NAME=DIR with DIR holding skfem_granular/, got {t!r}")
        trees[name] = d
    cmds = {k: v for k, v in commands().items() if a.only is None or a.only in k}
    walls = {(c, t): [] for c in cmds for t in trees}
    cpus = {(c, t): [] for c in cmds for t in trees}
    splits = {t: [] for t in trees}
    for c, argv_ in cmds.items():
        for t, d in trees.items():            # warm-up, not timed
            time_once(argv_, d)
        for _ in range(a.repeat):
            for t, d in trees.items():        # interleaved: the trees see the same load
                w, cpu, out = time_once(argv_, d)
                walls[c, t].append(w)
                cpus[c, t].append(cpu)
                m = _SPLIT.search(out) if c == "skfem-granular run" else None
                if m:
                    splits[t].append(tuple(float(x) for x in m.groups()))
    first = next(iter(trees))
    names = list(trees)
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.2f}")
    for short, title, data in (("wall s", "wall seconds", walls),
                               ("CPU s", "CPU seconds (user + system; steadier on a shared machine)", cpus)):
        head = f"{short + ', median of ' + str(a.repeat) + ', warm':<44}" + "".join(f"{n:>12}" for n in names)
        if len(names) > 1:
            head += "".join(f"{n + '/' + first:>16}" for n in names[1:])
        print(title)
        print(head)
        print("-" * len(head))
        for c in cmds:
            med = {t: statistics.median(data[c, t]) for t in trees}
            line = f"{c:<44}" + "".join(f"{med[t]:>12.2f}" for t in names)
            line += "".join(f"{med[t] / med[first]:>16.2f}" for t in names[1:])
            print(line)
    if any(splits.values()):
        print("the run's own split (median): total / start-up and imports / runs / figures (s)")
        for t in names:
            if splits[t]:
                cols = list(zip(*splits[t]))
                print(f"  {t:<10} " + " / ".join(f"{statistics.median(col):.2f}" for col in cols))
    return 0


if __name__ == "__main__":
    sys.exit(main())
