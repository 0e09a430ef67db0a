"""Media of the 2-D finite element aggregate (report Chapters 7–9, Appendix D).

A *medium* is a square of ``n_rows × n_cols`` cells; each cell is one simple cubic
(sc) array of spheres rotated by an angle β and, in the finite element model, one
finite element (or, with ``subdivide > 1``, a block of ``subdivide²`` elements that
all keep the cell's orientation).

Conventions
-----------
* β in degrees = angle from the global x axis to the element's axis 1,
  counter-clockwise (docs/conventions.md).
* :attr:`Medium.angles` is indexed ``[row from bottom, column from left]``.  The
  data files in ``meshes/`` list rows *top to bottom* exactly as printed in the
  report and are flipped on loading.
* The report numbers elements E1 (bottom-left) left to right, then bottom to top,
  so report element ``E(k)`` is ``angles.flat[k - 1]`` and has cell index
  ``k - 1 = row * n_cols + col``.

3-D media (boxes of arrays rotated in SO(3), on 20-node hexahedra) live in
:mod:`skfem_granular.fe.media3d`; :func:`check_mesh_memory` serves both.

The five media of Appendix D are data (``meshes/medium1.toml`` …
``medium5.toml``), loaded by :func:`load_medium`.  They are looked for in the
repository's top-level ``meshes/`` directory (source checkout, editable install)
and then in the package's ``data/meshes/`` directory (non-editable install, where
the build copies them).

Finite element choice
---------------------
:func:`build_mesh` defaults to ``element="quad8"``: the 8-node serendipity
quadrilateral ``ElementVector(ElementQuadS2())`` on a plain ``MeshQuad`` (straight
edges), the element of the report (ABAQUS CPE8R: plane strain, 8 nodes), used with
the report's reduced 2 × 2 Gauss integration (:meth:`MediumMesh.basis` with
``reduced=True``, i.e. ``intorder=3``).  ``element="quad9"`` gives the 9-node
Lagrange quadrilateral (``MeshQuad2`` + ``ElementVector(ElementQuad2())``) for
comparison.  Full integration (``reduced=False``) is 3 × 3 (``intorder=5``).
Note that a single 2 × 2-integrated quad8 has a (non-communicable) spurious
zero-energy mode; it does not propagate in meshes of more than one element with
adequate supports, which is why the report could use CPE8R.

Mesh layout: nodes on a regular grid over ``[0, L]²``, quadrilaterals numbered row
by row from the bottom-left with counter-clockwise vertices (positive Jacobian), so
with ``subdivide=1`` mesh element ``k`` is report element ``E(k+1)``.  Nothing
relies on that numbering, though: β and the parent cell are assigned from each
element's centroid (:meth:`Medium.cell_of`), and that is what the tests check.
"""
from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as _toml

__all__ = [
    "MeshTooLarge",
    "run_memory_estimate",
    "available_memory",
    "check_mesh_memory",
    "Medium",
    "MediumMesh",
    "ELEMENTS",
    "RULES",
    "REPORT_ANGLES",
    "media_dir",
    "available_media",
    "load_medium",
    "load_medium_file",
    "random_medium",
    "build_mesh",
]

#: Finite element choices of :func:`build_mesh`.
ELEMENTS = ("quad8", "quad9")
#: Rules of :func:`random_medium`.
RULES = ("uniform", "list", "balanced")
#: The angles used in the report's random media (10° steps), the default list of
#: the ``"list"`` and ``"balanced"`` rules of :func:`random_medium`.
REPORT_ANGLES = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0)

#: Where the medium files are looked for, in order.
_MEDIA_DIRS = (
    Path(__file__).resolve().parents[2] / "meshes",  # source tree / editable
    Path(__file__).resolve().parents[1] / "data" / "meshes",  # installed package
)


# --------------------------------------------------------------------------- #
# validation helpers
# --------------------------------------------------------------------------- #
def _is_int(x) -> bool:
    return isinstance(x, numbers.Integral) and not isinstance(x, bool)


def _is_real(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _check_angles(values, argname: str) -> np.ndarray:
    """Return ``values`` as a float array; raise ValueError unless all finite in [0, 180)."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{argname} must be numbers (degrees) in [0, 180), got {values!r}"
        ) from None
    if a.size == 0:
        raise ValueError(f"{argname} must not be empty; allowed: numbers in [0, 180)")
    if not np.all(np.isfinite(a)) or np.any(a < 0.0) or np.any(a >= 180.0):
        raise ValueError(
            f"{argname} must be finite numbers (degrees) in [0, 180), got {values!r}"
        )
    return a


def _check_cells(cells) -> tuple[int, int]:
    if _is_int(cells):
        cells = (cells, cells)
    try:
        cells = tuple(cells)
    except TypeError:
        raise ValueError(
            f"cells must be (n_rows, n_cols), two integers >= 1, got {cells!r}"
        ) from None
    if len(cells) != 2 or not all(_is_int(c) and c >= 1 for c in cells):
        hint = (" (three cells are a 3-D box: skfem_granular.fe.media3d.random_medium_3d)"
                if len(cells) == 3 else "")
        raise ValueError(
            f"cells must be (n_rows, n_cols), two integers >= 1, got {cells!r}{hint}"
        )
    return int(cells[0]), int(cells[1])


# --------------------------------------------------------------------------- #
# Medium
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class Medium:
    """A square medium of ``n_rows × n_cols`` sc arrays.

    Attributes
    ----------
    name
        Identifier, e.g. ``"medium1"``.
    angles
        β in degrees, float array of shape ``(n_rows, n_cols)`` indexed
        ``[row from bottom, column from left]``; ``angles.flat[k - 1]`` is report
        element E(k).  Read-only.
    description, source
        Free text; ``source`` cites the report figure.
    """

    name: str
    angles: np.ndarray
    description: str = ""
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        a = _check_angles(self.angles, "angles")
        if a.ndim != 2:
            raise ValueError(
                f"angles must be a 2-D array (n_rows, n_cols), got shape {a.shape}"
            )
        a = a.copy()
        a.setflags(write=False)
        object.__setattr__(self, "angles", a)

    # -- shape ---------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(n_rows, n_cols)``."""
        return self.angles.shape

    @property
    def n_rows(self) -> int:
        return self.angles.shape[0]

    @property
    def n_cols(self) -> int:
        return self.angles.shape[1]

    @property
    def n_cells(self) -> int:
        return self.angles.size

    @property
    def rows_top_to_bottom(self) -> list[list[float]]:
        """The angles as printed in the report (top row first)."""
        return self.angles[::-1].tolist()

    def label(self, row: int, col: int) -> str:
        """Report label ``"E<k>"`` of the cell at (row from bottom, col from left)."""
        if not (_is_int(row) and 0 <= row < self.n_rows):
            raise ValueError(f"row must be an integer in [0, {self.n_rows - 1}], got {row!r}")
        if not (_is_int(col) and 0 <= col < self.n_cols):
            raise ValueError(f"col must be an integer in [0, {self.n_cols - 1}], got {col!r}")
        return f"E{row * self.n_cols + col + 1}"

    def cell_of(self, x, y, L: float = 1.0):
        """(row, col) of the cell containing the point(s) (x, y) of ``[0, L]²``.

        Row counted from the bottom, column from the left.  Scalars give a tuple
        of ints, arrays a tuple of int arrays.  Points on an internal cell edge
        belong to the cell above / to the right; points on the outer edge x = L
        or y = L to the last cell.  Points outside the square (beyond a relative
        tolerance of 1e-12) raise ValueError.
        """
        L = _check_L(L)
        xa = np.asarray(x, dtype=float)
        ya = np.asarray(y, dtype=float)
        tol = 1e-12 * L
        for v, nm in ((xa, "x"), (ya, "y")):
            if not np.all(np.isfinite(v)) or np.any(v < -tol) or np.any(v > L + tol):
                raise ValueError(f"{nm} must lie in [0, L] = [0, {L}], got {x if nm == 'x' else y!r}")
        col = np.clip(np.floor(xa / L * self.n_cols).astype(int), 0, self.n_cols - 1)
        row = np.clip(np.floor(ya / L * self.n_rows).astype(int), 0, self.n_rows - 1)
        if row.ndim == 0:
            return int(row), int(col)
        return row, col

    def beta_at(self, x, y, L: float = 1.0):
        """β (degrees) of the cell containing the point(s) (x, y)."""
        row, col = self.cell_of(x, y, L)
        return self.angles[row, col]

    def __repr__(self) -> str:  # numpy arrays make the dataclass repr noisy
        return f"Medium(name={self.name!r}, shape={self.shape})"

    def __eq__(self, other) -> bool:
        if not isinstance(other, Medium):
            return NotImplemented
        return (self.name == other.name and self.description == other.description
                and self.source == other.source
                and self.angles.shape == other.angles.shape
                and bool(np.all(self.angles == other.angles)))

    __hash__ = None


# --------------------------------------------------------------------------- #
# loading the report's media
# --------------------------------------------------------------------------- #
def media_dir() -> Path:
    """The directory the medium files are read from (first of the candidates that exists)."""
    for d in _MEDIA_DIRS:
        if d.is_dir() and any(d.glob("*.toml")):
            return d
    raise FileNotFoundError(
        "medium data files not found; looked in "
        + ", ".join(str(d) for d in _MEDIA_DIRS)
        + " (a non-editable install must ship meshes/*.toml as "
        "skfem_granular/data/meshes/*.toml)"
    )


def available_media() -> tuple[str, ...]:
    """Names accepted by :func:`load_medium` (the ``*.toml`` stems, sorted)."""
    return tuple(sorted(p.stem for p in media_dir().glob("*.toml")))


def load_medium_file(path) -> Medium:
    """Read one medium TOML file (``name``, ``rows`` top to bottom, ``description``, ``source``)."""
    path = Path(path)
    with path.open("rb") as fh:
        data = _toml.load(fh)
    if "rows" not in data:
        raise ValueError(f"{path}: missing 'rows' (list of rows, top to bottom)")
    rows = data["rows"]
    if (not isinstance(rows, list) or not rows
            or not all(isinstance(r, list) and r for r in rows)
            or len({len(r) for r in rows}) != 1):
        raise ValueError(f"{path}: 'rows' must be a non-empty list of equal-length lists")
    angles = _check_angles(rows, f"{path}: rows")[::-1]
    return Medium(
        name=str(data.get("name", path.stem)),
        angles=angles,
        description=str(data.get("description", "")),
        source=str(data.get("source", "")),
    )


def load_medium(name) -> Medium:
    """One of the report's media: ``"medium1"`` … ``"medium5"``.

    Case-insensitive; ``1`` … ``5`` (int, or a digit string) are accepted too.
    Unknown names raise ValueError listing the allowed names.
    """
    allowed = available_media()
    if _is_int(name):
        key = f"medium{int(name)}"
    elif isinstance(name, str):
        key = name.strip().lower().replace(" ", "").replace("_", "")
        if key.isdigit():
            key = f"medium{int(key)}"
    else:
        key = None
    if key not in allowed:
        raise ValueError(
            f"name must be one of {', '.join(allowed)} (or their numbers), got {name!r}"
        )
    return load_medium_file(media_dir() / f"{key}.toml")


# --------------------------------------------------------------------------- #
# random media
# --------------------------------------------------------------------------- #
def random_medium(cells=(4, 4), seed: int = 0, angles=None, rule: str = "uniform",
                  name: str | None = None) -> Medium:
    """A random medium of ``cells = (n_rows, n_cols)`` sc arrays.

    Rules
    -----
    ``"uniform"``
        β uniform in [0°, 90°) (an sc array is symmetric under a 90° rotation,
        so this covers every orientation).  ``angles`` must be None.
    ``"list"``
        β drawn with replacement from ``angles`` (default :data:`REPORT_ANGLES`,
        10°, 20°, …, 80° as in the report's media).
    ``"balanced"``
        Every listed angle appears equally often, randomly permuted; the number
        of cells must be a multiple of ``len(angles)``.

    ``seed`` (integer >= 0) makes the draw reproducible (``numpy.random.default_rng``).
    """
    n_rows, n_cols = _check_cells(cells)
    if not (_is_int(seed) and seed >= 0):
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if rule not in RULES:
        raise ValueError(f"rule must be one of {', '.join(RULES)}, got {rule!r}")
    n = n_rows * n_cols
    rng = np.random.default_rng(int(seed))
    if rule == "uniform":
        if angles is not None:
            raise ValueError("angles must be None for rule 'uniform' (β uniform in [0, 90))")
        beta = rng.uniform(0.0, 90.0, size=n)
    else:
        if angles is None:
            angles = REPORT_ANGLES
        if isinstance(angles, (str, bytes)) or np.ndim(angles) != 1:
            raise ValueError(
                f"angles must be a non-empty 1-D list of numbers in [0, 180), got {angles!r}"
            )
        a = _check_angles(angles, "angles")
        if rule == "list":
            beta = rng.choice(a, size=n, replace=True)
        else:
            if n % a.size != 0:
                raise ValueError(
                    f"rule 'balanced' needs the number of cells (cells={cells!r}, "
                    f"{n} cells) to be a multiple of the number of angles "
                    f"(len(angles) = {a.size})"
                )
            beta = rng.permutation(np.repeat(a, n // a.size))
    if name is None:
        name = f"random-{rule}-{n_rows}x{n_cols}-seed{int(seed)}"
    return Medium(
        name=name,
        angles=beta.reshape(n_rows, n_cols),
        description=f"random medium, rule {rule!r}, seed {int(seed)}",
        source="skfem_granular.media.random_medium",
    )


# --------------------------------------------------------------------------- #
# finite element mesh
# --------------------------------------------------------------------------- #
def _check_L(L) -> float:
    if not _is_real(L) or not math.isfinite(float(L)) or float(L) <= 0.0:
        raise ValueError(f"L must be a finite number > 0, got {L!r}")
    return float(L)


class MeshBasis:
    """What a discretised medium (:class:`MediumMesh`, 2-D, and
    :class:`skfem_granular.fe.media3d.MediumMesh3D`) offers the run: its
    element count and its ``skfem.Basis`` with the report's reduced or the
    full Gauss rule (``intorder`` 3: 2 points per direction, 5: 3)."""

    _REDUCED = 3  # 2 Gauss points per direction
    _FULL = 5     # 3

    @property
    def n_elements(self) -> int:
        return self.mesh.nelements

    def basis(self, intorder: int | None = None, reduced: bool = True):
        """A ``skfem.Basis`` of :attr:`element` on :attr:`mesh`.

        ``intorder=None`` chooses the rule from ``reduced``: 2 Gauss points
        per direction (``intorder=3``, the report's reduced integration: 2 × 2
        on quads, 2 × 2 × 2 on hexahedra) or 3 (``intorder=5``, full).  An
        explicit ``intorder`` (integer >= 1) overrides ``reduced`` (ceil((intorder + 1)/2)
        points per direction).
        """
        from skfem import Basis           # third-party, lazy: see fe.assembly

        if intorder is None:
            intorder = self._REDUCED if reduced else self._FULL
        elif not (_is_int(intorder) and intorder >= 1):
            raise ValueError(f"intorder must be an integer >= 1 or None, got {intorder!r}")
        return Basis(self.mesh, self.element, intorder=int(intorder))


@dataclass
class MediumMesh(MeshBasis):
    """A medium discretised by scikit-fem.

    Attributes
    ----------
    mesh
        ``MeshQuad`` (quad8) or ``MeshQuad2`` (quad9) on ``[0, L]²`` with
        ``n_cols·subdivide × n_rows·subdivide`` elements; named boundaries
        ``"left"``, ``"right"``, ``"bottom"``, ``"top"``.
    element
        The scikit-fem (vector) element.
    element_type
        ``"quad8"`` or ``"quad9"``.
    beta
        β (degrees) of each mesh element, shape ``(n_elements,)``, from its centroid.
    cell
        Parent cell of each mesh element, ``row * n_cols + col`` (report element
        E(cell + 1)), shape ``(n_elements,)``.
    L, medium, subdivide
        As passed to :func:`build_mesh`.
    """

    mesh: object
    element: object
    element_type: str
    beta: np.ndarray
    cell: np.ndarray
    L: float
    medium: Medium
    subdivide: int = 1

    def __repr__(self) -> str:
        return (f"MediumMesh(medium={self.medium.name!r}, element={self.element_type!r}, "
                f"n_elements={self.n_elements}, subdivide={self.subdivide}, L={self.L})")


def _grid_quad_mesh(nx: int, ny: int, L: float):
    """``MeshQuad`` on [0, L]² with nx × ny cells, numbered row by row from the
    bottom-left, vertices counter-clockwise (BL, BR, TR, TL)."""
    from skfem import MeshQuad

    xs = np.linspace(0.0, L, nx + 1)
    ys = np.linspace(0.0, L, ny + 1)
    X, Y = np.meshgrid(xs, ys)  # X[j, i] = xs[i], node (i, j) -> j*(nx+1) + i
    p = np.vstack((X.ravel(), Y.ravel()))
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    n0 = (j * (nx + 1) + i).ravel()
    t = np.vstack((n0, n0 + 1, n0 + nx + 2, n0 + nx + 1))
    return MeshQuad(p, t.astype(np.int64))


def build_mesh(medium: Medium, L: float = 1.0, subdivide: int = 1,
               element: str = "quad8") -> MediumMesh:
    """Mesh a medium on ``[0, L]²``; every cell becomes ``subdivide²`` elements.

    ``element="quad8"`` (default): 8-node serendipity ``ElementVector(ElementQuadS2())``
    on ``MeshQuad``, the report's element (ABAQUS CPE8R), to be used with the
    reduced 2 × 2 integration of :meth:`MediumMesh.basis`.
    ``element="quad9"``: ``MeshQuad2`` + ``ElementVector(ElementQuad2())``.

    β and the parent cell of each element come from its centroid, so every
    subdivided element keeps its cell's orientation whatever the numbering.
    """
    from skfem import ElementQuad2, ElementQuadS2, ElementVector, MeshQuad2

    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a Medium (see load_medium), got {type(medium).__name__}")
    L = _check_L(L)
    if not (_is_int(subdivide) and subdivide >= 1):
        raise ValueError(f"subdivide must be an integer >= 1, got {subdivide!r}")
    if element not in ELEMENTS:
        raise ValueError(f"element must be one of {', '.join(ELEMENTS)}, got {element!r}")
    s = int(subdivide)
    nx, ny = medium.n_cols * s, medium.n_rows * s
    mesh = _grid_quad_mesh(nx, ny, L)
    tol = 1e-9 * L
    mesh = mesh.with_boundaries({
        "left": lambda x: np.abs(x[0]) < tol,
        "right": lambda x: np.abs(x[0] - L) < tol,
        "bottom": lambda x: np.abs(x[1]) < tol,
        "top": lambda x: np.abs(x[1] - L) < tol,
    })
    if element == "quad8":
        elem = ElementVector(ElementQuadS2())
    else:
        mesh = MeshQuad2.from_mesh(mesh)
        elem = ElementVector(ElementQuad2())
        if not mesh.boundaries:  # keep the named boundaries on the quadratic mesh
            mesh = mesh.with_boundaries({
                "left": lambda x: np.abs(x[0]) < tol,
                "right": lambda x: np.abs(x[0] - L) < tol,
                "bottom": lambda x: np.abs(x[1]) < tol,
                "top": lambda x: np.abs(x[1] - L) < tol,
            })
    centroid = mesh.p[:, mesh.t[:4]].mean(axis=1)
    row, col = medium.cell_of(centroid[0], centroid[1], L)
    cell = row * medium.n_cols + col
    beta = medium.angles[row, col].astype(float)
    return MediumMesh(mesh=mesh, element=elem, element_type=element, beta=beta,
                      cell=cell.astype(np.int64), L=L, medium=medium, subdivide=s)


# ------------------------------------------------------------ memory check
#: Peak memory of a run, bytes ≈ _MEM_BASE + _MEM_PER_EL · N · log2 N for N
#: quad8 elements with 2 × 2 points (the sc-array state of every point, the
#: CSR tangent and its SuperLU factors, whose fill grows as N log N).  Fitted
#: to the peak RSS of an isotropic run with SuperLU on random media of 32², 64²,
#: 96², 128² elements (269, 462, 839, 1422 MB; the fit gives 238, 490, 896,
#: 1476 MB: it errs on the high side, as a refusal should).
_MEM_BASE = 250 * 2**20
_MEM_PER_EL = 6 * 2**10
#: 3-D (hex20, 2 × 2 × 2 points): bytes ≈ _MEM_BASE + _MEM3_PER_EL · N^(4/3)
#: (the nested-dissection fill of a 3-D mesh grows as N^(4/3)).  Fitted to the
#: peak RSS of a linear-elastic hex20 Solver (one factorisation, splu / splu-nd)
#: on boxes of 4³, 6³, 8³, 10³, 12³ elements (109–116, 167, 300, 499, 884 MB
#: without the application's imports); with the run's base the estimate is
#: 260, 302, 414, 650, 1079 MB, high as a refusal should be.  A 3-D cell with
#: more state per point than linear elasticity adds to it.
_MEM3_PER_EL = 0.04 * 2**20


class MeshTooLarge(ValueError):
    """A mesh whose run would not fit in the machine's memory (refused before
    the mesh is built)."""


def run_memory_estimate(n_elements: int, n_qp: int = 4, dim: int = 2) -> int:
    """Estimated peak memory (bytes) of a run on ``n_elements`` quad8
    elements (``dim=2``; ``n_qp`` points per element, 9 for full
    integration: the per-element part scales with it) or hex20 elements
    (``dim=3``; 8 points, 27 for full integration)."""
    n = max(int(n_elements), 2)
    if dim == 2:
        return int(_MEM_BASE + _MEM_PER_EL * n * math.log2(n) * max(n_qp, 4) / 4)
    if dim == 3:
        return int(_MEM_BASE + _MEM3_PER_EL * n ** (4.0 / 3.0) * max(n_qp, 8) / 8)
    raise ValueError(f"dim must be 2 or 3, got {dim!r}")


def available_memory() -> int | None:
    """Memory available to a new run, bytes: MemAvailable of /proc/meminfo,
    else the physical memory (os.sysconf); None when neither is known."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def check_mesh_memory(cells, subdivide: int = 1, n_qp: int = 4, available: int | None = None) -> int:
    """Refuse a mesh of ``cells = (columns, rows)`` medium elements split
    ``subdivide`` × ``subdivide`` — or, with three cells ``(nx, ny, nz)``, a
    3-D box split ``subdivide``³ (hex20, ``n_qp = 8``) — whose estimated
    run memory (:func:`run_memory_estimate`) exceeds the available memory
    (:func:`available_memory` unless given): raises :class:`MeshTooLarge`
    naming medium.cells and medium.subdivide, the estimate and the limit.
    Returns the estimate.  Nothing is built."""
    if len(cells) not in (2, 3):
        raise ValueError(f"medium.cells must have 2 (2-D) or 3 (3-D) entries, got {list(cells)!r}")
    dim = len(cells)
    n_el = math.prod(int(c) for c in cells) * int(subdivide) ** dim
    est = run_memory_estimate(n_el, n_qp, dim)
    limit = available_memory() if available is None else available
    if limit is not None and est > limit:
        gib = lambda b: f"{b / 2**30:.1f} GiB"
        shown = ", ".join(str(c) for c in cells)
        raise MeshTooLarge(
            f"medium.cells = [{shown}] with medium.subdivide = {subdivide} is {n_el} FE "
            f"elements: the run needs about {gib(est)} of memory, more than the {gib(limit)} available; "
            "use fewer cells or a smaller subdivide")
    return est
