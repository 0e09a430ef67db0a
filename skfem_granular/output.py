"""Writing results: per-run history CSV, PVD/VTU collections, summary.json,
the (σ1 − σ2)–γ figure (like the report's Fig. 50) and progress lines.

Everything is written so that an interrupted run leaves valid files behind:
the CSV is flushed after every row, the PVD index is rewritten (atomically)
after every VTU, and summary.json is replaced atomically.

Units: stress kgf/cm², strain dimensionless.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = [
    "HISTORY_COLUMNS", "HISTORY_UNITS", "HistoryWriter", "PVDWriter", "SolutionWriter", "LoadClock",
    "quad8_geometry", "write_summary",
    "to_jsonable", "plot_shear_curves", "Progress", "print_progress",
]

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


class PVDWriter:
    """A ParaView collection: one VTU per :meth:`add`, indexed by ``basename.pvd``.

    Files: ``dir/basename.pvd`` and ``dir/basename_00000.vtu``, … (the PVD
    refers to them by relative name).  The PVD is rewritten atomically after
    each VTU, so it stays valid if the run is interrupted.

    ``cell_type`` is a meshio cell type name: "quad8" (the report's 8-node
    elements, default) or "quad" etc.
    """

    def __init__(self, dir, basename: str = "solution", cell_type: str = "quad8"):
        if not basename or any(ch in basename for ch in "/\\"):
            raise ValueError(f"bad PVD basename {basename!r}")
        self.dir = Path(dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.basename = basename
        self.cell_type = cell_type
        self.entries: list[tuple[float, str]] = []
        self.pvd_path = self.dir / f"{basename}.pvd"
        self._closed = False
        self._write_pvd()

    def add(self, time, points, cells, cell_data=None, point_data=None, cell_type=None,
            field_data=None) -> Path:
        """Write one VTU and update the PVD.  Returns the VTU path.

        points : (n, 2) or (n, 3) node coordinates (2-D padded with z = 0)
        cells : (m, k) node indices of each cell (k = 8 for quad8)
        cell_data : name → (m,) or (m, c) array (bools become int8)
        point_data : name → (n,) or (n, c) array; (n, 2) vectors are padded to
            3 components so ParaView shows them as vectors (e.g. displacement)
        field_data : name → number, written as a one-value VTK FieldData array
            (e.g. the step number; ParaView shows it in its Information panel)
        """
        import meshio

        if self._closed:
            raise ValueError("PVDWriter is closed")
        t = float(time)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {time!r}")
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise ValueError(f"points must be (n, 2) or (n, 3), got shape {pts.shape}")
        n = pts.shape[0]
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.zeros(n)])
        conn = np.asarray(cells)
        if conn.ndim != 2 or not np.issubdtype(conn.dtype, np.integer):
            raise ValueError(f"cells must be an (m, k) integer array, got {conn.dtype} {conn.shape}")
        m = conn.shape[0]
        if m and (conn.min() < 0 or conn.max() >= n):
            raise ValueError("cells refer to nodes outside points")

        def prep(arr, count, what, name, pad):
            a = np.asarray(arr)
            if a.dtype == bool:
                a = a.astype(np.int8)
            if a.shape[:1] != (count,):
                raise ValueError(f"{what} {name!r} must have {count} rows, got shape {a.shape}")
            if pad and a.ndim == 2 and a.shape[1] == 2:
                a = np.column_stack([a, np.zeros(count, dtype=a.dtype)])
            return a

        cd = {k: [prep(v, m, "cell_data", k, False)] for k, v in (cell_data or {}).items()}
        pd = {k: prep(v, n, "point_data", k, True) for k, v in (point_data or {}).items()}
        mesh = meshio.Mesh(pts, [(cell_type or self.cell_type, conn)], point_data=pd, cell_data=cd)
        name = f"{self.basename}_{len(self.entries):05d}.vtu"
        path = self.dir / name
        tmp = self.dir / f".{name}.tmp.vtu"
        meshio.write(tmp, mesh, file_format="vtu")
        if field_data:
            _add_field_data(tmp, field_data)
        os.replace(tmp, path)
        self.entries.append((t, name))
        self._write_pvd()
        return path

    def _write_pvd(self):
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, name in self.entries:
            lines.append(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(name)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        _atomic_write_text(self.pvd_path, "\n".join(lines))

    def close(self) -> None:
        if not self._closed:
            self._write_pvd()
            self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _add_field_data(vtu_path, field_data):
    """Insert a VTK FieldData block (one value per name) into a VTU written by
    meshio (whose VTU writer drops field_data), before the first Piece."""
    arrays = []
    for name, value in field_data.items():
        if not isinstance(name, str) or not name or any(ch in name for ch in "<>&\"'"):
            raise ValueError(f"bad field_data name {name!r}")
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"field_data {name!r} must be a number, got {value!r}")
        if isinstance(value, (int, np.integer)):
            arrays.append(f'<DataArray type="Int64" Name="{name}" NumberOfTuples="1" format="ascii">'
                          f"{int(value)}</DataArray>")
        else:
            x = float(value)
            if not math.isfinite(x):
                raise ValueError(f"field_data {name!r} must be finite, got {value!r}")
            arrays.append(f'<DataArray type="Float64" Name="{name}" NumberOfTuples="1" format="ascii">'
                          f"{x!r}</DataArray>")
    text = Path(vtu_path).read_text(encoding="utf-8")
    i = text.find("<Piece")
    if i < 0:
        raise ValueError(f"{vtu_path}: no <Piece> element to put FieldData before")
    block = "<FieldData>\n" + "\n".join(arrays) + "\n</FieldData>\n"
    Path(vtu_path).write_text(text[:i] + block + text[i:], encoding="utf-8")


# ---------------------------------------------------------------------------
# the FE solution as ParaView sees it: 8-node quadratic cells, PVD time = load

def quad8_geometry(basis):
    """Points, cells and displacement DOFs of the 8-node serendipity mesh of a
    vector ``ElementQuadS2`` basis, for VTK_QUADRATIC_QUAD cells (meshio "quad8").

    Points: the mesh's corners (``mesh.p``) then one mid-side point per facet
    (the facet DOFs' locations); cells: the 4 corners of ``mesh.t`` then the
    mid-sides of edges 0-1, 1-2, 2-3, 3-0 (VTK's order; ``mesh.t2f`` lists the
    facets in that order).  ``dofs`` (2, n_points): the x and y displacement
    DOF of every point — ``u[dofs].T`` is the point displacement, exact at the
    mid-sides too because the serendipity DOFs are nodal values.

    Returns ``(points (n, 2), cells (n_el, 8), dofs (2, n))``.
    """
    mesh = basis.mesh
    nd = np.asarray(basis.nodal_dofs)
    fd = np.asarray(getattr(basis, "facet_dofs", np.zeros((0, 0))))
    interior = np.asarray(getattr(basis, "interior_dofs", np.zeros((0, 0))))
    if nd.shape[0] != 2 or fd.ndim != 2 or fd.shape[0] != 2 or fd.shape[1] != mesh.facets.shape[1] \
            or mesh.t.shape[0] != 4 or interior.size:
        raise ValueError("quad8_geometry needs a 2-D vector basis of ElementQuadS2 (one DOF per "
                         f"component at each corner and facet), got nodal {nd.shape}, facet {fd.shape}")
    n_nodes = mesh.p.shape[1]
    mid = np.asarray(basis.doflocs)[:, fd[0]]
    points = np.concatenate([np.asarray(mesh.p).T, mid.T])
    cells = np.concatenate([np.asarray(mesh.t).T, n_nodes + np.asarray(mesh.t2f).T], axis=1)
    dofs = np.concatenate([nd, fd], axis=1)
    return points, cells.astype(np.int64), dofs


#: The PVD time of each path (see :class:`LoadClock`): the load measure m
#: ("tau" = τ from the history row, "p" = the mean applied stress
#: −(σxx + σyy)/2), and whether its time counts cycles.
_CLOCKS = {
    "isotropic": ("p", False), "pure-shear": ("tau", False), "biaxial": ("tau", False),
    "moduli": ("tau", False), "cyclic-isotropic": ("p", True), "cyclic-shear": ("tau", True),
    # strain-controlled cyclic shear: the amplitude is γ_c, the measure γ
    "cyclic-shear-strain": ("gamma", True),
}


class LoadClock:
    """The PVD time of a run's steps: the path's load parameter.

    * pure-shear, biaxial, moduli: τ/σ0 (τ = (σ1 − σ2)/2 of the history row);
    * isotropic: the applied mean stress p = −(σxx + σyy)/2, kgf/cm²;
    * cyclic-shear (also strain-controlled: key "cyclic-shear-strain", the
      measure γ and the amplitude γ_c), cyclic-isotropic: the cycle time, cycles elapsed since
      the start of loading (the load measure's path length over 4 × the
      amplitude: the first quarter cycle 0 → +τ_c ends at 0.25).

    Time is the accumulated |Δm| of the load measure m (divided by the scale),
    so it equals the load parameter on monotonic paths and still increases
    (as ParaView needs) where the load reverses.  Call it with every
    accepted step's history row, written or not.
    """

    def __init__(self, path, sigma0=None, amplitude=None):
        if path not in _CLOCKS:
            raise ValueError(f"no load clock for path {path!r} (known: {', '.join(_CLOCKS)})")
        self.path = path
        self.measure, cyclic = _CLOCKS[path]
        if cyclic:
            if amplitude is None or not float(amplitude) > 0:
                raise ValueError(f"path {path!r}: the load clock needs the cycle amplitude > 0, got {amplitude!r}")
            self.scale = 4.0 * float(amplitude)
        elif self.measure == "tau":
            if sigma0 is None or not float(sigma0) > 0:
                raise ValueError(f"path {path!r}: the load clock needs sigma0 > 0, got {sigma0!r}")
            self.scale = float(sigma0)
        else:
            self.scale = 1.0
        # the load measure before the first step: τ = 0, or p = σ0 for a cyclic-isotropic path
        self._last = float(sigma0) if (path == "cyclic-isotropic" and sigma0 is not None) else 0.0
        self.time = 0.0

    def _m(self, row):
        if self.measure == "tau":
            return float(row["tau"])
        if self.measure == "gamma":
            return float(row["gamma"])
        return -0.5 * (float(row["sxx"]) + float(row["syy"]))

    def __call__(self, row) -> float:
        m = self._m(row)
        self.time += abs(m - self._last) / self.scale
        self._last = m
        return self.time


class SolutionWriter:
    """The FE solution of one run as a PVD collection of VTU files (ParaView).

    Cells are 8-node quadratic quadrilaterals (VTK_QUADRATIC_QUAD, meshio
    "quad8") carrying the mid-side displacements (:func:`quad8_geometry`);
    the PVD ``timestep`` is the caller's load parameter (:class:`LoadClock`)
    and each VTU has FieldData ``step`` and ``time``.

    ``write(step, time, cell_data, u)`` once per accepted step writes a VTU
    when ``step`` is a multiple of ``every`` and otherwise keeps the state;
    :meth:`close` writes the last state if it was kept, so the last converged
    state (e.g. at failure) is always in the collection whatever ``every`` is.
    ``cell_data`` is a dict or a callable returning one; it is evaluated at
    every step (the kept state holds copies of the values, since the solver
    state moves on).
    """

    def __init__(self, dir, basis, basename: str = "solution", every: int = 1):
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.points, self.cells, self.dofs = quad8_geometry(basis)
        self.every = int(every)
        self.pvd = PVDWriter(dir, basename=basename, cell_type="quad8")
        self._pending = None
        self._last_written = None

    @property
    def pvd_path(self):
        return self.pvd.pvd_path

    @property
    def entries(self):
        return self.pvd.entries

    def _add(self, step, time, cell_data, disp):
        self.pvd.add(time, self.points, self.cells, cell_data=cell_data,
                     point_data={"displacement": disp}, field_data={"step": int(step), "time": float(time)})
        self._last_written = step

    def write(self, step, time, cell_data, u):
        """Record accepted step ``step`` at load parameter ``time``.

        cell_data : {name: (n_el,) or (n_el, k)} or a callable returning it
        u : the DOF vector of the basis (displacement, cm)
        """
        t = float(time)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {time!r}")
        u = np.asarray(u, dtype=float)
        if u.ndim != 1 or u.size <= int(self.dofs.max()):
            raise ValueError(f"u must be the basis' DOF vector, got shape {u.shape}")
        due = int(step) % self.every == 0
        # the pending state is copied (the solver overwrites its arrays);
        # a callable is evaluated now, at the state it describes
        cd = cell_data() if callable(cell_data) else cell_data
        disp = u[self.dofs].T.copy()
        if due:
            self._pending = None
            self._add(step, t, cd, disp)
        else:
            self._pending = (int(step), t, {k: np.array(v, copy=True) for k, v in cd.items()}, disp)

    def close(self) -> None:
        """Write the kept last state (if it was skipped) and close the PVD."""
        if self.pvd._closed:
            return
        if self._pending is not None:
            step, t, cd, disp = self._pending
            self._pending = None
            self._add(step, t, cd, disp)
        self.pvd.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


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


def _failure_point(f):
    """(γ, q) of a failure marker: a dict with gamma and q (or tau, q = 2τ),
    or a (γ, q) pair; None if absent."""
    if f is None:
        return None
    if isinstance(f, dict):
        g = f.get("gamma")
        q = f.get("q")
        if q is None and f.get("tau") is not None:
            q = 2.0 * float(f["tau"])
        if g is None or q is None:
            return None
        return float(g), float(q)
    g, q = f
    return float(g), float(q)


def plot_shear_curves(path, runs, title: str | None = None, dpi: int = 150) -> Path:
    """(σ1 − σ2) against γ = ε1 − ε2 for every run, like the report's Fig. 50.

    runs : list of dicts with ``label``, ``gamma`` (array), ``q`` (array,
        σ1 − σ2 in kgf/cm²) and optionally ``failure`` (dict with gamma and q
        or tau, or a (γ, q) pair) marked with a cross.
    """
    # Figure + the Agg canvas directly: no pyplot, no global backend change
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(6.4, 4.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    markers_done = False
    for i, r in enumerate(runs):
        g = np.asarray(r["gamma"], dtype=float)
        q = np.asarray(r["q"], dtype=float)
        if g.shape != q.shape:
            raise ValueError(f"run {r.get('label', i)!r}: gamma and q differ in shape {g.shape} vs {q.shape}")
        (line,) = ax.plot(g, q, "-", lw=1.2, label=str(r.get("label", f"run {i}")))
        fp = _failure_point(r.get("failure"))
        if fp is not None:
            ax.plot([fp[0]], [fp[1]], "x", color=line.get_color(), ms=8, mew=1.5,
                    label=None if markers_done else "failure")
            markers_done = True
    ax.set_xlabel("γ = ε1 − ε2")
    ax.set_ylabel("σ1 − σ2 (kgf/cm²)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax.grid(True, alpha=0.3)
    if runs:
        ax.legend(fontsize="small", loc="lower right")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


class Progress:
    """One line to stderr every ``every`` steps (and on :meth:`done`).

    >>> p = Progress("pure-shear_s1_a0", every=10)
    >>> p.update(step, tau=0.3, gamma=1e-4)   # doctest: +SKIP
    """

    def __init__(self, label: str = "", every: int = 10, stream=None, enabled: bool = True):
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.label = label
        self.every = every
        self.stream = stream
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.last_step = None

    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    @staticmethod
    def _fields(fields):
        parts = []
        for k, v in fields.items():
            if isinstance(v, (float, np.floating)):
                parts.append(f"{k}={float(v):.4g}")
            else:
                parts.append(f"{k}={v}")
        return " ".join(parts)

    def update(self, step: int, force: bool = False, **fields) -> bool:
        """Print a line if ``step`` is a multiple of ``every`` (or ``force``).
        Returns whether a line was printed."""
        self.last_step = step
        if not self.enabled or not (force or step % self.every == 0):
            return False
        el = time.perf_counter() - self.t0
        head = f"[{self.label}] " if self.label else ""
        print(f"{head}step {step} {self._fields(fields)} ({el:.1f} s)".rstrip(),
              file=self._out(), flush=True)
        return True

    def done(self, message: str = "done", **fields) -> None:
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        head = f"[{self.label}] " if self.label else ""
        extra = self._fields(fields)
        print(f"{head}{message}{' ' + extra if extra else ''} after {self.last_step} steps "
              f"({el:.1f} s)", file=self._out(), flush=True)


def print_progress(label: str, step: int, stream=None, **fields) -> None:
    """Print one progress line now (see :class:`Progress` for throttling)."""
    Progress(label, every=1, stream=stream).update(step, force=True, **fields)
