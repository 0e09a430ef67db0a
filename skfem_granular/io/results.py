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


#: Default history columns (one row per accepted step).  Applied stresses
#: σxx σyy σxy, average strains εxx εyy γxy, principal σ1 σ2 ε1 ε2,
#: γ = ε1 − ε2, and the fraction of contacts/elements sliding.
HISTORY_COLUMNS = (
    "step", "sigma_xx", "sigma_yy", "sigma_xy", "eps_xx", "eps_yy", "gamma_xy",
    "sigma_1", "sigma_2", "eps_1", "eps_2", "gamma", "slid_fraction",
)


#: Units and signs of :data:`HISTORY_COLUMNS` (the sidecar of a default
#: :class:`HistoryWriter`): column → {unit, sign, description}.
_FE = "FE signs: tension positive"
_CP = "compression positive"
HISTORY_UNITS = {
    "step": dict(unit="-", sign="", description="step number (0: the consolidated start)"),
    "sigma_xx": dict(unit="kgf/cm²", sign=_FE, description="applied stress σxx"),
    "sigma_yy": dict(unit="kgf/cm²", sign=_FE, description="applied stress σyy"),
    "sigma_xy": dict(unit="kgf/cm²", sign=_FE, description="applied stress σxy"),
    "eps_xx": dict(unit="-", sign=_FE, description="average strain εxx"),
    "eps_yy": dict(unit="-", sign=_FE, description="average strain εyy"),
    "gamma_xy": dict(unit="-", sign=_FE, description="average engineering shear strain γxy"),
    "sigma_1": dict(unit="kgf/cm²", sign=_CP, description="major principal stress"),
    "sigma_2": dict(unit="kgf/cm²", sign=_CP, description="minor principal stress"),
    "eps_1": dict(unit="-", sign=_CP, description="principal strain along σ1"),
    "eps_2": dict(unit="-", sign=_CP, description="principal strain along σ2"),
    "gamma": dict(unit="-", sign=_CP, description="γ = ε1 − ε2"),
    "slid_fraction": dict(unit="-", sign="", description="fraction of elements sliding"),
}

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
    writes no sidecar.  The default is :data:`HISTORY_UNITS` for the default
    columns and no sidecar for others.
    """

    def __init__(self, path, columns=HISTORY_COLUMNS, units=HISTORY_UNITS):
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
        if units is HISTORY_UNITS and columns != tuple(HISTORY_COLUMNS):
            units = None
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
