"""History CSV and summary.json, written so that an interrupted run leaves valid files:
the CSV is flushed after every row, summary.json is replaced atomically.

Units: stress kgf/cm², strain dimensionless.
"""
from __future__ import annotations

import dataclasses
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


#: The commented first line of every history CSV.
HISTORY_UNITS = ("# units: stress kgf/cm², strain dimensionless "
                 "(compression positive for principal values)")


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

    The file starts with the units comment :data:`HISTORY_UNITS` and a line of
    column names; read it back with
    ``numpy.genfromtxt(path, delimiter=",", names=True, skip_header=1)``
    (or ``comments="#"``-aware CSV readers).  Missing values in a row are
    written as ``nan``; keys not in ``columns`` are an error.
    """

    def __init__(self, path, columns=HISTORY_COLUMNS, units: str = HISTORY_UNITS):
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
        self._fh = open(self.path, "w", encoding="utf-8", newline="\n")
        units = units if units.startswith("#") else "# " + units
        self._fh.write(units.rstrip("\n") + "\n")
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
