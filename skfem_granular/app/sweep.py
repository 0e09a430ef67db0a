"""Parameter sweeps: every combination of a scene's list-valued keys is one
run, executed on a Dask cluster, collected into one table.

``skfem_granular.sweep(scene, client=None, out=None) -> pandas.DataFrame``
(this module is callable: ``skfem_granular.sweep(...)`` is
:func:`sweep`), or on the command line ``skfem-granular sweep SCENE.toml
[--out DIR] [--scheduler ADDRESS] [--workers N]``.

Expansion
---------
A sweep scene is an ordinary scene (:mod:`skfem_granular.scene`) in which the
keys of :data:`SWEEP_KEYS` may hold a list of values.  Their cartesian product,
outer to inner in the order of :data:`SWEEP_KEYS`, gives the runs; each run is
a plain scene dict with one value per key, validated by
:func:`skfem_granular.scene.load_scene` *before any run starts* — an empty
list, an unknown key, a list where a key takes one value, or an invalid
combination raises :class:`SweepError` (a ValueError) naming the key.
``medium.cells`` is a ``[columns, rows]`` pair, so a sweep over it is a list
of pairs (``cells = [[8, 8], [16, 16]]``).  ``loading.amplitudes`` (path
"cyclic-shear") is swept one amplitude per run; a path that takes all its
amplitudes in one run ("modulus-reduction") keeps the list.  Repeated values are kept:
each is its own run (its own row).

Keys and resume
---------------
A run's key is ``<hash>-<occurrence>``: the first 16 hex digits of the
SHA-256 of its validated, normalised parameters (``Scene.to_dict()`` without
``[output]`` and ``title``, so spelling a default explicitly does not change
the key, and a changed default does), and the number of earlier runs of the
sweep with the same hash (0 for the first).  With ``out`` the table is
``out/results.parquet`` and ``out/results.csv``, rewritten atomically after
every finished run (rows of this sweep in expansion order), and each run writes what ``skfem-granular run`` writes
into ``out/runs/<key>/``; ``out`` is made absolute on the client, so every
worker writes to the same path whatever its working directory.  A rerun into
the same ``out`` skips every key whose row has ``status`` "ok" or "stopped";
rows with ``status == "error"`` are run again.  Rows of other sweeps already
in the table are kept.

Status
------
``status`` is "ok" (the run reached what its scene asked: the path's
``outcome`` in :mod:`skfem_granular.loading.registry`), "stopped" (it ended
early; ``reason`` says why, e.g. "step below min_step at λ = 0.455…") or
"error" (it raised; ``error`` and ``traceback``).  Every table has the columns
of :data:`COLUMNS` (None where empty), whatever happened to its runs.

Faults
------
A run that raises becomes a row with ``status = "error"`` and ``error`` (type
and message); a worker that dies has its runs rescheduled by Dask on the other
workers (a run that kills ``distributed.scheduler.allowed-failures`` + 1
workers becomes an error row, ``KilledWorker``); an interrupted sweep leaves
the table of what finished.

Cluster
-------
``client=None`` starts a ``distributed.LocalCluster`` (processes, one thread
each, ``workers`` of them, default: the usable cores) with OMP, OpenBLAS, MKL
and Numba threads pinned to 1 in the workers; ``client`` may also be a
``distributed.Client`` or a scheduler address (``"tcp://host:8786"``).  The
local cluster is started so that the workers do not re-import the calling
script: ``sweep()`` works from a script without an
``if __name__ == "__main__":`` guard.  Its workers run with Dask's
statistical profiler off and slower housekeeping timers
(:data:`WORKER_CONFIG`), and each does one tiny run at start-up (imports and
the compiled kernel's load) before the first task.  Tasks carry their FE
element count as Dask priority: the largest meshes run first, so that a long
run does not become the tail of the sweep (longest-processing-time-first
scheduling with the element count as the proxy of the cost).

Units of the table: stress kgf/cm², strain dimensionless, time s.
"""
from __future__ import annotations

import contextlib
import copy
import hashlib
import itertools
import json
import math
import os
import socket
import sys
import time
import traceback
import types
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

from skfem_granular.app.run import run_scene
from skfem_granular.loading import registry as load_paths
from skfem_granular.scene.schema import DEFAULT_LOADING, load_scene

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as _toml

__all__ = ["sweep", "expand", "SweepRun", "SweepError", "SWEEP_KEYS", "TABLE", "CSV", "COLUMNS", "FAILURE_COLUMNS",
           "read_results", "local_cluster", "run_hint"]

#: Keys a sweep expands when they hold a list, outer to inner.
SWEEP_KEYS = ("medium.name", "medium.cells", "medium.seed", "material.E", "material.nu",
              "material.friction", "loading.sigma0", "loading.alpha", "loading.amplitudes")
#: Keys whose single value is itself a list (a list of lists sweeps them).
_PAIR_KEYS = ("medium.cells",)
#: Keys whose scene value is a list already; the sweep runs one element per run.
_ELEMENT_KEYS = ("loading.amplitudes",)
#: The table files inside ``out``.
TABLE = "results.parquet"
CSV = "results.csv"
#: Environment of the workers: one BLAS / OpenMP / Numba thread each.
PINNED_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}
#: Environment variables Dask would set in its workers that the local cluster leaves unset.
UNSET_ENV = ("MALLOC_TRIM_THRESHOLD_",)
#: Leading columns of the table.
_LEAD = ("key", "hash", "occurrence", "index", "status", "reason", "error", "label")
#: The failure record's columns, in every table (None where a run has no failure record).
FAILURE_COLUMNS = tuple(f"failure.{k}" for k in ("tau", "ratio", "gamma", "slid_fraction", "opened", "bracket",
                                                  "resolution", "reason"))
#: The random-media keys, in every table: a named medium has its cells from
#: its file and None for the rest (not part of the run's key).
_MEDIUM_COLUMNS = ("medium.cells", "medium.seed", "medium.rule", "medium.angles")
#: Columns of every table, whatever happened to its runs (None / NaN where empty).
COLUMNS = _LEAD + _MEDIUM_COLUMNS + FAILURE_COLUMNS + ("traceback",)
#: Seconds to wait for a scheduler given by address before the sweep gives up.
CONNECT_TIMEOUT_S = 10.0
#: Per-run summary entries too long for a table cell (they stay in the run's summary.json).
_SKIP_ENTRY = ("parameters", "label", "newton_residuals", "failed_solves", "element_first_slip")


class SweepError(ValueError):
    """Bad sweep input: the message names the key."""


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its key, its scene (a plain dict with one value per
    key) and its parameters (flattened ``table.key`` → value, lists as JSON)."""

    index: int
    key: str
    hash: str
    occurrence: int
    label: str
    scene: dict
    swept: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    #: FE elements of the run (columns × rows × subdivide²): the cost proxy
    #: that orders the tasks, largest first
    elements: int = 0


# --------------------------------------------------------------------------
# expansion

def _raw(scene) -> dict:
    """The raw scene dict of a dict, a .toml path or a Scene."""
    if isinstance(scene, Mapping):
        return copy.deepcopy(dict(scene))
    if hasattr(scene, "to_dict") and not isinstance(scene, (str, os.PathLike)):
        return scene.to_dict()
    if isinstance(scene, (str, os.PathLike)):
        p = Path(scene)
        if p.suffix.lower() != ".toml":
            raise SweepError(f"sweep scene file {str(p)!r} must be a .toml file")
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SweepError(f"cannot read sweep scene file {str(p)!r}: {exc}") from None
        try:
            return _toml.loads(text)
        except _toml.TOMLDecodeError as exc:
            raise SweepError(f"{p}: TOML syntax error: {exc}") from None
    raise SweepError(f"a sweep scene is a dict or a path to a .toml file, got {type(scene).__name__}")


def _axis(raw, dotted):
    """The list of values of a sweep key, or None when it holds one value."""
    table, key = dotted.split(".")
    t = raw.get(table)
    if not isinstance(t, Mapping) or key not in t:
        return None
    v = t[key]
    if not isinstance(v, (list, tuple)):
        return None
    if len(v) == 0:
        raise SweepError(f"{dotted} is an empty list; a sweep needs at least one value")
    if dotted in _PAIR_KEYS:
        nested = [isinstance(x, (list, tuple)) for x in v]
        if not any(nested):
            return None                       # one [columns, rows] pair
        if not all(nested):
            raise SweepError(f"{dotted} must be one [columns, rows] pair or a list of such pairs, got {v!r}")
        return [list(x) for x in v]
    if dotted in _ELEMENT_KEYS:
        if not _path_expands(raw, key):
            return None                       # e.g. modulus-reduction: all its amplitudes are one run
        return [[x] for x in v]
    return list(v)


def _path_expands(raw, key) -> bool:
    """Whether the scene's load path makes one run per value of the
    [loading] list ``key`` (its registry entry's ``expand``); an unknown path
    is left to the scene's validation."""
    ld = raw.get("loading")
    name = ld.get("path", DEFAULT_LOADING["path"]) if isinstance(ld, Mapping) else DEFAULT_LOADING["path"]
    entry = load_paths.REGISTRY.get(name) if isinstance(name, str) else None
    return entry is None or any(k == key for k, _ in entry.expand)


def _lists_elsewhere(raw):
    """Dotted names of list values at keys a sweep does not expand."""
    out = []
    for table, t in raw.items():
        if isinstance(t, Mapping):
            for k, v in t.items():
                if isinstance(v, (list, tuple)) and f"{table}.{k}" not in SWEEP_KEYS:
                    out.append(f"{table}.{k}")
        elif isinstance(t, (list, tuple)):
            out.append(table)
    return out


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):    # numpy scalars
        try:
            return v.item()
        except (TypeError, ValueError):
            pass
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def _canonical(d) -> str:
    return json.dumps(_jsonable(d), sort_keys=True, separators=(",", ":"), allow_nan=True)


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        elif isinstance(v, (list, tuple)):
            out[name] = json.dumps(_jsonable(v))
        else:
            out[name] = _jsonable(v)
    return out


def _normalised(sc) -> dict:
    d = sc.to_dict() if hasattr(sc, "to_dict") else sc.model_dump()
    d = {k: v for k, v in d.items() if k not in ("output", "title")}
    return d


def expand(scene) -> list[SweepRun]:
    """The runs of a sweep scene (dict, ``.toml`` path or Scene), each validated.

    Raises :class:`SweepError` naming the key for an empty list, an unknown
    key, a list at a key that takes one value, or a combination the scene
    rules reject (the first bad run is named with its swept values).
    """
    raw = _raw(scene)
    if not isinstance(raw, Mapping) or not raw:
        raise SweepError("a sweep scene must be a non-empty table")
    axes = [(k, _axis(raw, k)) for k in SWEEP_KEYS]
    axes = [(k, v) for k, v in axes if v is not None]
    others = _lists_elsewhere(raw)
    names = [k for k, _ in axes]
    runs, seen = [], {}
    for combo in itertools.product(*[v for _, v in axes]):
        d = copy.deepcopy(raw)
        swept = {}
        for k, v in zip(names, combo):
            table, key = k.split(".")
            d[table][key] = copy.deepcopy(v)
            swept[k] = v[0] if k in _ELEMENT_KEYS else v
        where = ", ".join(f"{k} = {json.dumps(_jsonable(v))}" for k, v in swept.items())
        where = f"run {len(runs)} ({where})" if where else "the scene"
        try:
            sc = load_scene(d)
            n = len(sc.runs())
        except ValueError as exc:
            msg = str(exc)
            hint = [k for k in others if k in msg]
            extra = (f"; a sweep expands lists only at {', '.join(SWEEP_KEYS)}" if hint else "")
            raise SweepError(f"sweep: {where} is invalid: {msg}{extra}") from None
        if n != 1:
            raise SweepError(f"sweep: {where} gives {n} runs, expected one; lists at "
                             f"{', '.join(others) or '?'} are not expanded by a sweep")
        norm = _normalised(sc)
        h = hashlib.sha256(_canonical(norm).encode()).hexdigest()[:16]
        occ = seen.get(h, 0)
        seen[h] = occ + 1
        params = _flatten(norm)
        # the same medium columns for named and random media (after the hash: the key is unchanged)
        params.setdefault("medium.cells", json.dumps(list(sc.medium.cells)))
        for c in _MEDIUM_COLUMNS:
            params.setdefault(c, None)
        runs.append(SweepRun(index=len(runs), key=f"{h}-{occ}", hash=h, occurrence=occ,
                             label=sc.runs()[0].label, scene=d,
                             swept={k: (json.dumps(_jsonable(v)) if isinstance(v, (list, tuple)) else v)
                                    for k, v in swept.items()},
                             params=params,
                             elements=int(sc.medium.cells[0] * sc.medium.cells[1] * sc.medium.subdivide ** 2)))
    return runs


def run_hint(source) -> str:
    """For ``skfem-granular run``: a hint when a scene holds lists that only a
    sweep expands (empty string otherwise)."""
    try:
        raw = _raw(source)
    except ValueError:
        return ""
    listed = [k for k in SWEEP_KEYS if k not in ("loading.sigma0", "loading.alpha", "loading.amplitudes")
              and _safe_axis(raw, k)]
    if listed:
        return (f" (lists at {', '.join(listed)} are expanded by `skfem-granular sweep`, "
                "not by `run`)")
    return ""


def _safe_axis(raw, k):
    try:
        return _axis(raw, k) is not None
    except SweepError:
        return True


# --------------------------------------------------------------------------
# one task (runs on a worker)

def _entry_columns(entry) -> dict:
    cols = {}
    for k, v in entry.items():
        if k in _SKIP_ENTRY or (k == "failure" and v is None):     # no failure record: failure.* None
            continue
        if isinstance(v, Mapping):
            for k2, v2 in v.items():
                if k2 == "along":
                    continue
                cols[f"{k}.{k2}"] = (json.dumps(_jsonable(v2)) if isinstance(v2, (list, tuple, dict))
                                     else _jsonable(v2))
        elif isinstance(v, (list, tuple)):
            cols[k] = json.dumps(_jsonable(v))
        else:
            cols[k] = _jsonable(v)
    if entry.get("steps"):
        cols["newton_per_step"] = entry.get("newton_iterations", 0) / entry["steps"]
    return cols


def _execute(task: dict) -> dict:
    """Run one sweep run; never raises (an exception becomes the row's error)."""
    t0, c0 = time.perf_counter(), time.process_time()
    row = {"status": "ok", "reason": None, "error": None, "traceback": None,
           "worker": f"{socket.gethostname()}:{os.getpid()}", "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    try:
        runner = task.get("runner") or run_scene
        summary, hists = runner(task["scene"], out=task.get("out"))
        entry = summary["runs"][0]
        row.update(_entry_columns(entry))
        if task.get("metrics") is not None:
            extra = task["metrics"](entry, hists.get(entry["label"]) if hists else None)
            row.update({k: _jsonable(v) for k, v in (extra or {}).items()})
    except Exception as exc:  # noqa: BLE001 - every failure becomes a row
        row["status"] = "error"
        row["reason"] = None
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["traceback"] = traceback.format_exc()[-4000:]
    row["task_wall_s"] = time.perf_counter() - t0
    row["task_cpu_s"] = time.process_time() - c0      # < task_wall_s: the core was shared
    return row


# --------------------------------------------------------------------------
# the results table

def read_results(out):
    """The results table of a sweep directory (pandas.DataFrame)."""
    import pandas as pd
    p = Path(out) / TABLE
    try:
        return pd.read_parquet(p)
    except Exception as exc:  # noqa: BLE001 - name the file
        raise SweepError(f"cannot read the sweep table {str(p)!r}: {exc}") from None


class _Table:
    """Rows by key, written to parquet + csv after every change (atomically)."""

    def __init__(self, out, order=()):
        self.out = None if out is None else Path(out)
        self.order = list(order)              # this sweep's keys, in expansion order
        self.rows: dict[str, dict] = {}
        if self.out is not None and (self.out / TABLE).exists():
            df = read_results(self.out)
            for rec in df.to_dict("records"):
                self.rows[rec["key"]] = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                                         for k, v in rec.items()}

    def finished(self, key):
        """A row that a rerun keeps: "ok" or "stopped" (the same inputs stop
        the same way); "error" rows run again."""
        r = self.rows.get(key)
        return r is not None and r.get("status") in ("ok", "stopped")

    def add(self, row):
        self.rows[row["key"]] = row
        self.write()

    def frame(self, keys=None):
        import pandas as pd
        if keys is None:                       # rows of other sweeps first, then this one's in order
            mine = set(self.order)
            keys = [k for k in self.rows if k not in mine] + self.order
        rows = [self.rows[k] for k in keys if k in self.rows]
        df = pd.DataFrame(rows)
        if df.empty:
            return df
        for c in COLUMNS:                      # the same columns whatever happened
            if c not in df.columns:
                df[c] = None
        lead = [c for c in _LEAD if c in df.columns]
        swept = [c for c in df.columns if c in SWEEP_KEYS and c not in lead]
        rest = [c for c in df.columns if c not in lead and c not in swept and c != "traceback"]
        return df[lead + swept + rest + ["traceback"]]

    def write(self):
        if self.out is None:
            return
        df = self.frame()
        for c in df.columns:                    # parquet wants one type per column
            if df[c].dtype == object:
                kinds = {type(v) for v in df[c] if v is not None and not (isinstance(v, float) and math.isnan(v))}
                if len(kinds) > 1 and not kinds <= {int, float}:
                    df[c] = [None if v is None else str(v) for v in df[c]]
        self.out.mkdir(parents=True, exist_ok=True)
        for name, fn in ((TABLE, lambda p: df.to_parquet(p, index=False)),
                         (CSV, lambda p: df.to_csv(p, index=False))):
            tmp = self.out / f".{name}.{os.getpid()}.tmp"
            fn(tmp)
            os.replace(tmp, self.out / name)


# --------------------------------------------------------------------------
# the cluster

#: A run small enough to cost nothing but the first-call costs: the imports
#: of every module a run touches and the load of the compiled contact kernel
#: from numba's cache (~1–2 s per process, otherwise paid by its first task).
_WARM_UP_SCENE = {"title": "sweep worker warm-up",
                  "medium": {"name": "random", "cells": [2, 2], "seed": 0},
                  "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0},
                  "output": {"plots": False, "vtu": False}}

#: Dask settings of the local cluster's workers.  The statistical profiler
#: samples the task thread's stack every 10 ms holding the GIL, the event
#: loop's tick watchdog runs every 20 ms and the memory monitor every 100 ms;
#: a sweep task is seconds to minutes of one Python thread's compute, so they
#: run at 1–2 s here (one A/B measurement: 2–7 % less CPU per run, about the
#: machine's noise; the large effect was the allocator, see UNSET_ENV).
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.tick.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.admin.system-monitor.interval": "2s"}


def _warm_up():
    run_scene(_WARM_UP_SCENE)


def _warm_up_plugin():
    """A Dask WorkerPlugin that warms every worker of the cluster when it
    starts — also one restarted by its nanny after a crash."""
    from distributed import WorkerPlugin

    class WarmUp(WorkerPlugin):
        name = "skfem-granular-warm-up"

        def setup(self, worker):
            _warm_up()

    return WarmUp()


@contextlib.contextmanager
def _main_not_reimported():
    """Hide the ``__main__`` module's file and spec from multiprocessing while
    the local cluster lives, so spawned workers do not re-run the calling
    script (the ``if __name__ == "__main__"`` pitfall).  Restored on exit."""
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    saved = {a: vars(main)[a] for a in ("__file__", "__spec__") if a in vars(main)}
    try:
        main.__spec__ = None
        vars(main).pop("__file__", None)
        yield
    finally:
        vars(main).pop("__spec__", None)
        vars(main).update(saved)


@contextlib.contextmanager
def _pinned_env():
    """PINNED_ENV in os.environ (dask's nanny lets os.environ override its
    pre-spawn config), restored on exit."""
    saved = {k: os.environ.get(k) for k in PINNED_ENV}
    os.environ.update(PINNED_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def local_cluster(workers=None):
    """A ``distributed.Client`` on a new LocalCluster: ``workers`` processes
    (default: the usable cores) of one thread each, BLAS/OpenMP/Numba threads
    pinned to 1, no dashboard, safe to use from a script without a main guard."""
    import logging

    import dask
    from distributed import Client, LocalCluster
    n = _cores() if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepError(f"workers must be an integer >= 1, got {workers!r}")
    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_ = 64 KiB in its workers (to hand
    # memory back to the OS); setting it switches off glibc's adaptive mmap
    # threshold, so every large numpy array of every Newton iteration is a
    # fresh mmap, page-faulted and zeroed by the kernel: +0.5 s of system time
    # per 16 × 16 run (+20 %, measured: benchmarks/sweep_speedup.py).  A run
    # allocates the same arrays again and again: the workers keep glibc's default.
    pre = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
           if k not in UNSET_ENV}
    pre.update(PINNED_ENV)
    with contextlib.ExitStack() as stack:
        stack.enter_context(_main_not_reimported())
        stack.enter_context(_pinned_env())
        stack.enter_context(dask.config.set({"distributed.nanny.pre-spawn-environ": pre,
                                             "distributed.worker.daemon": True, **WORKER_CONFIG}))
        cluster = stack.enter_context(LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, env=dict(PINNED_ENV),
            dashboard_address=":0", silence_logs=logging.ERROR))
        client = stack.enter_context(Client(cluster))
        # imports and kernel load before the first task, on every worker (restarted ones included)
        client.register_plugin(_warm_up_plugin())
        yield client


def _connect(address, timeout):
    """A Client on the scheduler at ``address``; a malformed address or one
    that does not answer within ``timeout`` s is a one-line SweepError."""
    from distributed import Client
    try:
        return Client(address, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise SweepError(f"cannot connect to the Dask scheduler at {address!r}: {msg}") from None


@contextlib.contextmanager
def _client(client, workers, timeout=None):
    if client is None:
        with local_cluster(workers) as c:
            yield c
    elif isinstance(client, str):
        with _connect(client, CONNECT_TIMEOUT_S if timeout is None else timeout) as c:
            yield c
    else:
        yield client


def _resolve_out(out):
    """``out`` as an absolute path, resolved here (on the client) so that every
    worker writes to the same place whatever its working directory; checked
    (an existing non-directory, no writable parent) without creating anything."""
    if out is None:
        return None
    if not str(out).strip():
        raise SweepError("out must be a non-empty directory name")
    p = Path(os.path.abspath(os.path.expanduser(os.fspath(out))))
    if p.exists() and not p.is_dir():
        raise SweepError(f"output path {str(p)!r} is not a directory")
    base = next(q for q in (p, *p.parents) if q.exists())
    if not base.is_dir() or not os.access(base, os.W_OK | os.X_OK):
        raise SweepError(f"cannot create output directory {str(p)!r}: {str(base)!r} is not a writable directory")
    return p


# --------------------------------------------------------------------------
# the sweep

def _fmt_s(s):
    if s is None or not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def sweep(scene, client=None, out=None, *, workers=None, resume=True, progress=True,
          runner: Callable | None = None, metrics: Callable | None = None, connect_timeout: float | None = None):
    """Run every combination of a scene's list-valued keys on Dask; one row per run.

    scene : dict, path to a ``.toml`` file, or Scene; lists at :data:`SWEEP_KEYS`
        are expanded (see the module doc).  Validated before any run starts.
    client : None (start a LocalCluster of ``workers`` processes), a
        ``distributed.Client``, or a scheduler address string (a malformed
        address, or one that does not answer within ``connect_timeout`` s,
        default :data:`CONNECT_TIMEOUT_S`, raises SweepError before anything
        is written).
    out : directory for ``results.parquet``, ``results.csv`` and ``runs/<key>/``
        (what ``run`` writes), or None to write nothing (and resume nothing);
        a relative path is resolved here, against this process's working
        directory, and the tasks carry the absolute path.
    resume : skip runs whose key already has a row with status "ok" or
        "stopped" in ``out`` (rows with status "error" run again).
    progress : print done/total, failed, elapsed and ETA to stderr.
    runner : ``runner(scene_dict, out=dir) -> (summary, histories)``, default
        :func:`skfem_granular.run.run_scene` (must be picklable).
    metrics : optional ``metrics(entry, history) -> dict`` of extra columns,
        evaluated on the worker (entry: the run's summary entry; history: its
        column arrays).

    Returns a pandas.DataFrame with the rows of this sweep in expansion order.
    """
    runs = expand(scene)
    if client is not None and workers is not None:
        raise SweepError("workers applies to the local cluster (client=None) only")
    if not isinstance(progress, bool):
        raise SweepError(f"progress must be true or false, got {progress!r}")
    out = _resolve_out(out)
    table = _Table(out, [r.key for r in runs])
    todo = [r for r in runs if not (resume and table.finished(r.key))]
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    total = len(runs)
    skipped = total - len(todo)
    say(f"sweep: {total} runs, {skipped} already done" + (f" in {out}" if out is not None else ""))
    if todo:
        token = uuid.uuid4().hex[:8]
        t0 = time.perf_counter()
        done = failed = stopped = 0
        with _client(client, workers, connect_timeout) as c:
            from distributed import as_completed
            futs = {}
            # largest meshes first, in submission order and in Dask priority
            for r in sorted(todo, key=lambda r: -r.elements):
                task = dict(scene=r.scene, runner=runner, metrics=metrics,      # out: absolute
                            out=None if out is None else str(out / "runs" / r.key))
                futs[c.submit(_execute, task, key=f"skfem-sweep-{r.key}-{token}", pure=False,
                              priority=r.elements)] = r
            try:
                for fut in as_completed(list(futs)):
                    r = futs.pop(fut)
                    try:
                        res = fut.result()
                    except Exception as exc:  # noqa: BLE001 - a worker lost too often, cancelled, ...
                        res = {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
                    row = {"key": r.key, "hash": r.hash, "occurrence": r.occurrence, "index": r.index,
                           "label": r.label, **r.params, **res}
                    if out is not None:
                        row.setdefault("dir", str(out / "runs" / r.key))
                    table.add(row)
                    done += 1
                    failed += row["status"] == "error"
                    stopped += row["status"] == "stopped"
                    el = time.perf_counter() - t0
                    eta = el / done * (len(todo) - done)
                    why = row.get("error") or row.get("reason")
                    say(f"sweep: {skipped + done}/{total} done, {failed} failed, {stopped} stopped, elapsed "
                        f"{_fmt_s(el)}, ETA {_fmt_s(eta)}" + (f"  [{r.label} {r.key}: {why}]" if why else ""))
            finally:
                for f in futs:
                    f.cancel()
    return table.frame([r.key for r in runs])


class _CallableModule(types.ModuleType):
    """``skfem_granular.sweep(...)`` calls :func:`sweep`."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
