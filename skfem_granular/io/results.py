"""History CSV and summary.json, written so that an interrupted run leaves valid files:
the CSV is flushed after every row, summary.json is replaced atomically; and
the files of one run's directory (:func:`clear_run_dir`).

A history CSV is plain: one line of column names, then one line per step, no
comment lines, so ``pandas.read_csv(path)`` and
``numpy.genfromtxt(path, delimiter=",", names=True)`` read it as it is.  The
units and sign convention of every column are in the sidecar
``<stem>_units.json`` beside it (``history.csv`` → ``history_units.json``):
``{"file": …, "columns": {name: {"unit": …, "sign": …, "description": …}}}``.

Units: stress kgf/cm², strain dimensionless.
"""
from __future__ import annotations

import dataclasses
import fnmatch
import json
import math
import os
import tempfile
from pathlib import Path
import numpy as np


#: The names :func:`clear_run_dir` removes from a run's directory: every file
#: this package writes there, and nothing else (fnmatch patterns; ``{base}``
#: is the VTU basename).
RUN_FILES = ("history.csv", "history_units.json", ".history_units.json.*.tmp",
             "{base}.pvd", ".{base}.pvd.*.tmp", "{base}_[0-9][0-9][0-9][0-9][0-9]*.vtu",
             ".{base}_*.tmp.vtu", "stress_map.png")


def units_path(path) -> Path:
    """The units sidecar of a history CSV: ``history.csv`` → ``history_units.json``."""
    path = Path(path)
    return path.with_name(path.stem + "_units.json")


def clear_run_dir(rdir, basename: str = "solution") -> list:
    """Remove from ``rdir`` the files a previous run wrote there, so that a
    rerun into the same directory replaces them: ``history.csv`` and its
    ``history_units.json``, ``<basename>.pvd`` and every
    ``<basename>_NNNNN.vtu``, ``stress_map.png`` and the temporary files of
    interrupted writes (:data:`RUN_FILES`).  Files of other names (a user's
    notes, other tools' output) and subdirectories are never touched.
    Returns the removed paths (sorted); a missing ``rdir`` is no error."""
    rdir = Path(rdir)
    if not rdir.is_dir():
        return []
    pats = [p.format(base=basename) for p in RUN_FILES]
    removed = []
    for f in sorted(rdir.iterdir()):
        # files and links to files (the link goes, never its target); never directories
        if (f.is_symlink() or f.is_file()) and any(fnmatch.fnmatchcase(f.name, p) for p in pats):
            f.unlink()
            removed.append(f)
    return removed


def _usual_mode():
    """The mode open() gives a new file: 0o666 less the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _atomic_write_text(path, text):
    """Write text to path via a temporary file in the same directory and
    os.replace.  The file gets the process's usual permissions (mkstemp
    alone would leave it 0600)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, _usual_mode())
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _fmt_value(v):
    if v is None:
        return "nan"
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"history values must be numbers, got {v!r}") from None
    return repr(x) if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))


class HistoryWriter:
    """A CSV of one run's history, one row per step, flushed after each row.

    The file is one line of column names and one line per row, nothing else:
    read it back with ``pandas.read_csv(path)`` or
    ``numpy.genfromtxt(path, delimiter=",", names=True)``.  Missing values in
    a row are written as ``nan``; keys not in ``columns`` are an error.

    ``units``: column → {"unit", "sign", "description"} (or a plain string),
    written atomically as the sidecar :func:`units_path` (``<stem>_units.json``)
    when the CSV is opened; every column must have an entry.  ``None``
    writes no sidecar.  (A run's columns and units are those of
    :mod:`skfem_granular.loading.history`.)
    """

    def __init__(self, path, columns, units=None):
        columns = tuple(columns)
        if not columns:
            raise ValueError("HistoryWriter needs at least one column")
        for c in columns:
            if not isinstance(c, str) or not c or any(ch in c for ch in ",\n\r#\" "):
                raise ValueError(f"bad history column name {c!r}")
        if len(set(columns)) != len(columns):
            raise ValueError(f"repeated history column names: {columns}")
        self.path = Path(path)
        self.columns = columns
        self.rows = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if units is not None:
            if isinstance(units, str) or not hasattr(units, "items"):
                raise TypeError("units must be a mapping column → {unit, sign, description} (or None)")
            missing = [c for c in columns if c not in units]
            if missing:
                raise ValueError(f"units: no entry for column(s) {missing}")
            cols = {c: (dict(units[c]) if hasattr(units[c], "items") else {"description": str(units[c])})
                    for c in columns}
            write_summary(units_path(self.path), {"file": self.path.name, "columns": cols})
        self._fh = open(self.path, "w", encoding="utf-8", newline="\n")
        self._fh.write(",".join(columns) + "\n")
        self._fh.flush()

    @property
    def closed(self) -> bool:
        return self._fh is None or self._fh.closed

    def write(self, row: dict) -> None:
        """Append one row (a dict column → value) and flush it to disk."""
        if self.closed:
            raise ValueError(f"history file {str(self.path)!r} is closed")
        unknown = [k for k in row if k not in self.columns]
        if unknown:
            raise ValueError(f"unknown history column(s) {unknown} (columns: {', '.join(self.columns)})")
        self._fh.write(",".join(_fmt_value(row.get(c)) for c in self.columns) + "\n")
        self._fh.flush()
        self.rows += 1

    def close(self) -> None:
        if not self.closed:
            self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


def to_jsonable(obj):
    """Convert numpy scalars/arrays, paths, dataclasses, tuples and sets to
    JSON types; non-finite floats become None (strict JSON)."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        seq = sorted(obj, key=repr) if isinstance(obj, (set, frozenset)) else obj
        return [to_jsonable(v) for v in seq]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, complex):
        raise TypeError(f"cannot write complex value {obj!r} to JSON")
    raise TypeError(f"cannot write {type(obj).__name__} to JSON: {obj!r}")


def write_summary(path, summary: dict) -> Path:
    """Write ``summary`` as indented JSON, atomically (temp file + os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(to_jsonable(summary), indent=2, ensure_ascii=False, allow_nan=False)
    _atomic_write_text(path, text + "\n")
    return path
