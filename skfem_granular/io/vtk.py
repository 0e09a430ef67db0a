"""PVD/VTU collections of the FE solution for ParaView (8-node quadratic
quadrilaterals in 2-D, 20-node quadratic hexahedra in 3-D), with the PVD index
rewritten atomically after every VTU.

Cell layouts (VTK's node orders, written out in :func:`quad8_geometry` and
:func:`hex20_geometry`): VTK_QUADRATIC_QUAD (type 23, meshio "quad8") and
VTK_QUADRATIC_HEXAHEDRON (type 25, meshio "hexahedron20").

Units: displacement cm, stress kgf/cm², strain dimensionless.
"""
from __future__ import annotations

from skfem_granular.fe import voigt
from skfem_granular.io.results import _atomic_write_text

import math
import os
from pathlib import Path
import numpy as np


#: what :func:`quoteattr` replaces, in this order (``&`` first)
_ATTR_ENTITIES = (("&", "&amp;"), (">", "&gt;"), ("<", "&lt;"), ("\n", "&#10;"), ("\r", "&#13;"), ("\t", "&#9;"))


def quoteattr(data: str) -> str:
    """An XML attribute value, quoted: the result of
    ``xml.sax.saxutils.quoteattr(data)``, without importing xml.sax (which
    imports urllib.request, http.client and email: 10-30 ms of every start)."""
    for a, b in _ATTR_ENTITIES:
        data = data.replace(a, b)
    if '"' not in data:
        return f'"{data}"'
    if "'" not in data:
        return f"'{data}'"
    return '"' + data.replace('"', "&quot;") + '"'


class PVDWriter:
    """A ParaView collection: one VTU per :meth:`add`, indexed by ``basename.pvd``.

    Files: ``dir/basename.pvd`` and ``dir/basename_NNNNN.vtu`` (the PVD
    refers to them by relative name), ``NNNNN`` the ``index`` given to
    :meth:`add` (the step number, for :class:`SolutionWriter`) or, without
    one, the count of files written before.  The PVD is rewritten atomically after
    each VTU, so it stays valid if the run is interrupted.

    ``cell_type`` is a meshio cell type name: "quad8" (the report's 8-node
    elements, default), "hexahedron20" (3-D) or "quad" etc.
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
            field_data=None, index=None) -> Path:
        """Write one VTU and update the PVD.  Returns the VTU path.

        index : the number in the file name (an integer >= 0, each used once);
            None: the number of entries so far

        points : (n, 2) or (n, 3) node coordinates (2-D padded with z = 0)
        cells : (m, k) node indices of each cell (k = 8 for quad8, 20 for hexahedron20)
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
        k = len(self.entries) if index is None else index
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ValueError(f"index must be an integer >= 0, got {index!r}")
        name = f"{self.basename}_{int(k):05d}.vtu"
        if any(n == name for _, n in self.entries):
            raise ValueError(f"{name} is already in the collection (index {k} used twice)")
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


#: skfem's local corner of each VTK hexahedron corner.  VTK numbers the
#: corners of its reference cube (r, s, t) as 0 (0,0,0), 1 (1,0,0), 2 (1,1,0),
#: 3 (0,1,0), 4 (0,0,1), 5 (1,0,1), 6 (1,1,1), 7 (0,1,1); scikit-fem's hexahedra
#: (``MeshHex``, ``ElementHexS2``) number the same reference corners 0 (0,0,0),
#: 1 (0,0,1), 2 (0,1,0), 3 (1,0,0), 4 (0,1,1), 5 (1,0,1), 6 (1,1,0), 7 (1,1,1)
#: (``MeshHex().p``; the first 8 entries of skfem.io.meshio's HEX_MAPPING).
HEX_VTK_CORNERS = np.array([0, 3, 6, 2, 1, 5, 7, 4])
#: The 12 edges of a VTK_QUADRATIC_HEXAHEDRON in VTK's order of its mid-edge
#: nodes 8 … 19, as pairs of VTK corners.
HEX20_VTK_EDGES = np.array([(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
                            (0, 4), (1, 5), (2, 6), (3, 7)])


def hex20_geometry(basis):
    """Points, cells and displacement DOFs of the 20-node serendipity mesh of
    a vector ``ElementHexS2`` basis on ``MeshHex``, for VTK_QUADRATIC_HEXAHEDRON
    cells (VTK type 25, meshio "hexahedron20").

    Points: the mesh's corners (``mesh.p``), then one mid-edge point per mesh
    edge (``mesh.edges``; the location of its edge DOFs).  Cells (n_el, 20):
    the 8 corners in VTK's order (:data:`HEX_VTK_CORNERS` of ``mesh.t``), then
    the mid-edge points of the VTK edges 01, 12, 23, 30, 45, 56, 67, 74, 04,
    15, 26, 37 (:data:`HEX20_VTK_EDGES`), each found among ``mesh.edges`` by
    its two corners.  ``dofs`` (3, n_points): the x, y, z displacement DOF of
    every point — exact at the mid-edges too, the serendipity DOFs being
    nodal values.

    Returns ``(points (n, 3), cells (n_el, 20), dofs (3, n))``.
    """
    mesh = basis.mesh
    nd = np.asarray(basis.nodal_dofs)
    ed = np.asarray(getattr(basis, "edge_dofs", np.zeros((0, 0))))
    fd = np.asarray(getattr(basis, "facet_dofs", np.zeros((0, 0))))
    interior = np.asarray(getattr(basis, "interior_dofs", np.zeros((0, 0))))
    if mesh.p.shape[0] != 3 or mesh.t.shape[0] != 8 or nd.shape[0] != 3 or ed.ndim != 2 \
            or ed.shape[0] != 3 or ed.shape[1] != mesh.edges.shape[1] or fd.size or interior.size:
        raise ValueError("hex20_geometry needs a 3-D vector basis of ElementHexS2 on MeshHex (one DOF per "
                         f"component at each corner and edge), got nodal {nd.shape}, edge {ed.shape}, "
                         f"facet {fd.shape}, interior {interior.shape}")
    n_nodes = mesh.p.shape[1]
    corners = np.asarray(mesh.t)[HEX_VTK_CORNERS].T                      # (n_el, 8), VTK order
    a = corners[:, HEX20_VTK_EDGES[:, 0]]
    b = corners[:, HEX20_VTK_EDGES[:, 1]]
    want = np.minimum(a, b) * n_nodes + np.maximum(a, b)                 # (n_el, 12)
    e = np.sort(np.asarray(mesh.edges), axis=0)
    have = e[0] * n_nodes + e[1]
    order = np.argsort(have)
    pos = np.clip(np.searchsorted(have[order], want), 0, have.size - 1)
    edge = order[pos]
    if not np.array_equal(have[edge], want):
        raise ValueError("hex20_geometry: an element edge is not among mesh.edges")
    mid = np.asarray(basis.doflocs)[:, ed[0]]
    points = np.concatenate([np.asarray(mesh.p).T, mid.T])
    cells = np.concatenate([corners, n_nodes + edge], axis=1)
    dofs = np.concatenate([nd, ed], axis=1)
    return points, cells.astype(np.int64), dofs


def solution_geometry(basis):
    """``(points, cells, dofs, cell_type)`` of a quad8 (2-D,
    :func:`quad8_geometry`, meshio "quad8") or hex20 (3-D,
    :func:`hex20_geometry`, meshio "hexahedron20") basis."""
    if basis.mesh.p.shape[0] == 3:
        return (*hex20_geometry(basis), "hexahedron20")
    return (*quad8_geometry(basis), "quad8")


def voigt_cell_data(stress, strain):
    """Element means of FE stress and strain (n_v, n_el, n_qp) as VTU cell
    data, one scalar per component, named as a 2-D run's (sigma_xx, sigma_yy,
    sigma_xy, eps_xx, eps_yy, gamma_xy) and in 3-D with all six components
    (sigma_xx, sigma_yy, sigma_zz, sigma_yz, sigma_xz, sigma_xy; eps_xx,
    eps_yy, eps_zz, gamma_yz, gamma_xz, gamma_xy: engineering shear),
    kgf/cm², tension positive (FE signs)."""
    stress = np.asarray(stress, dtype=float)
    strain = np.asarray(strain, dtype=float)
    if stress.ndim != 3 or strain.shape != stress.shape or stress.shape[0] not in (3, 6):
        raise ValueError(f"stress and strain must both be (n_v, n_el, n_qp) with n_v = 3 or 6, "
                         f"got {stress.shape} and {strain.shape}")
    I, J = voigt.index_pairs(voigt.dim_of(stress.shape[0]))
    out = {}
    for a, (i, j) in enumerate(zip(I, J)):
        out[f"sigma_{'xyz'[i]}{'xyz'[j]}"] = stress[a].mean(axis=1)
    for a, (i, j) in enumerate(zip(I, J)):
        out[(f"eps_{'xyz'[i]}{'xyz'[j]}" if i == j else f"gamma_{'xyz'[i]}{'xyz'[j]}")] = strain[a].mean(axis=1)
    return out


def orientation_cell_data(Q):
    """VTU cell data of the element orientations Q (n_el, 3, 3) (rows: the
    array axes 1, 2, 3 in global components): ``orientation`` (n_el, 9), Q
    flattened row by row (Q11, Q12, Q13, Q21, …), and ``axis_1``, ``axis_2``,
    ``axis_3`` (n_el, 3), the rows as vectors ParaView can draw as glyphs."""
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 3 or Q.shape[1:] != (3, 3):
        raise ValueError(f"Q must be (n_el, 3, 3) rotation matrices, got shape {Q.shape}")
    out = {"orientation": Q.reshape(-1, 9).copy()}
    for k in range(3):
        out[f"axis_{k + 1}"] = Q[:, k, :].copy()
    return out


#: The PVD time of each path (see :class:`LoadClock`): the load measure m
#: ("tau" = τ from the history row, "p" = the mean applied stress
#: −(σxx + σyy)/2), and whether its time counts cycles.
class LoadClock:
    """The PVD time of a run's steps: the accumulated |Δm|/scale of a load
    measure m(row) of the history row, so that it equals the load parameter
    on monotonic paths and still increases (as ParaView needs) where the
    load reverses.  Each load path builds its clock (its registry entry's
    ``clock``): τ/σ0 on monotonic shear paths, the mean stress p on
    isotropic ones, cycles elapsed (scale 4 × the amplitude) on cyclic ones.
    Call it with every accepted step's history row, written or not."""

    def __init__(self, measure, scale=1.0, start=0.0):
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"the load clock's scale must be > 0, got {scale!r}")
        self.measure = measure
        self.scale = float(scale)
        self._last = float(start)
        self.time = 0.0

    def __call__(self, row) -> float:
        m = float(self.measure(row))
        self.time += abs(m - self._last) / self.scale
        self._last = m
        return self.time


def tau_of_row(row):
    """τ = (σ1 − σ2)/2 of a history row (kgf/cm²)."""
    return row["tau"]


def gamma_of_row(row):
    """γ = ε1 − ε2 of a history row."""
    return row["gamma"]


def mean_stress_of_row(row):
    """The applied mean stress p = −(σxx + σyy)/2 of a history row (kgf/cm²)."""
    return -0.5 * (float(row["sxx"]) + float(row["syy"]))


class SolutionWriter:
    """The FE solution of one run as a PVD collection of VTU files (ParaView).

    Cells are 8-node quadratic quadrilaterals (VTK_QUADRATIC_QUAD, meshio
    "quad8") carrying the mid-side displacements (:func:`quad8_geometry`,
    point data ``displacement``, cm, padded to 3 components) for a 2-D
    basis, and 20-node quadratic hexahedra (VTK_QUADRATIC_HEXAHEDRON, meshio
    "hexahedron20", :func:`hex20_geometry`) with the mid-edge displacements
    (3 components) for a 3-D ``ElementHexS2`` basis; the PVD ``timestep`` is the caller's
    load parameter (:class:`LoadClock`) and each VTU has FieldData ``step``
    and ``time``.  Files are numbered by step: ``solution_00000.vtu`` is
    step 0 (a run's consolidated start), ``solution_00012.vtu`` step 12.
    The cell data (names, units, signs) are the caller's; a run's are listed
    in :data:`skfem_granular.app.run.VTU_CELL_FIELDS`; :func:`voigt_cell_data`
    gives the stress and strain components of any d (6 each in 3-D) and
    :func:`orientation_cell_data` a 3-D medium's element orientations.

    ``write(step, time, cell_data, u)`` once per accepted step writes a VTU
    when ``step`` is a multiple of ``every`` (so step 0 always) and otherwise keeps the state;
    :meth:`close` writes the last state if it was kept, so the last converged
    state (e.g. at failure) is always in the collection whatever ``every`` is.
    ``cell_data`` is a dict or a callable returning one; it is evaluated at
    every step (the kept state holds copies of the values, since the solver
    state moves on).
    """

    def __init__(self, dir, basis, basename: str = "solution", every: int = 1):
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.points, self.cells, self.dofs, self.cell_type = solution_geometry(basis)
        self.every = int(every)
        self.pvd = PVDWriter(dir, basename=basename, cell_type=self.cell_type)
        self._pending = None
        self._last_written = None

    @property
    def pvd_path(self):
        return self.pvd.pvd_path

    @property
    def entries(self):
        return self.pvd.entries

    def _add(self, step, time, cell_data, disp):
        self.pvd.add(time, self.points, self.cells, cell_data=cell_data, index=int(step),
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
