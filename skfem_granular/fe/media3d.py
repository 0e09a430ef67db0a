"""3-D media: boxes of rotated cubic arrays on 20-node hexahedra (the 3-D
counterpart of the 2-D media of report Chapters 7–9 and Appendix D).

A 3-D *medium* is a box of ``cells = [nx, ny, nz]`` cells (x, y, z counts,
as the 2-D scene's ``cells = [columns, rows]``); each cell is one cubic
(e.g. simple cubic) array of spheres with its own orientation, a rotation
in SO(3) — the cubic symmetry of the array makes SO(3)/O the orientation
space (:mod:`skfem_granular.fe.orientations`).  In the finite element model
every cell becomes ``subdivide³`` 20-node serendipity hexahedra
(``ElementVector(ElementHexS2())`` on ``MeshHex``) that all keep the cell's
orientation, integrated with 2 × 2 × 2 Gauss points (``intorder=3``, the
reduced rule, as quad8 with 2 × 2 in 2-D) or 3 × 3 × 3 (``intorder=5``).

Conventions
-----------
* The box is ``[0, L]³`` (cm); cell (i, j, k) spans x ∈ [i, i + 1]·L/nx,
  y ∈ [j, j + 1]·L/ny, z ∈ [k, k + 1]·L/nz and has the flat index
  ``c = i + nx·(j + ny·k)`` (x fastest, as the 2-D ``row·n_cols + col``).
* :attr:`Medium3D.rotations` (n_cells, 3, 3) holds Q with the array's axes
  1, 2, 3 as rows in global components (the convention of
  :mod:`skfem_granular.fe.voigt`): a stiffness D of the array axes is
  ``voigt.rotate_stiffness(D, Q)`` globally.
* Elements get their cell (hence Q) from their centroid, as in 2-D, so
  nothing relies on the mesh numbering.

Why a module of its own: the 2-D :class:`~skfem_granular.fe.media.Medium`
is an array of angles β with the report's media as data files, element
labels E(k) and quad8/quad9 meshes; a 3-D medium is an array of rotation
matrices drawn by a sampler, meshed by hexahedra.  They share only the
memory check (:func:`skfem_granular.fe.media.check_mesh_memory`, which takes
three ``cells`` for a 3-D mesh).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from skfem_granular.fe.media import MeshBasis, _is_int
from skfem_granular.fe.orientations import ORIENTATION_SAMPLERS, sample_orientations

# scikit-fem is imported where a mesh or basis is built (as in fe.assembly):
# the command line imports this module and need not pay for scikit-fem.

__all__ = ["Medium3D", "MediumMesh3D", "random_medium_3d", "build_mesh_3d", "BOX_BOUNDARIES"]

#: Named boundaries of :func:`build_mesh_3d`: name → (axis, side 0 or 1).
BOX_BOUNDARIES = {"left": (0, 0), "right": (0, 1), "bottom": (1, 0), "top": (1, 1),
                  "back": (2, 0), "front": (2, 1)}


def _check_cells_3d(cells) -> tuple[int, int, int]:
    msg = f"cells must be [nx, ny, nz], three integers >= 1, got {cells!r}"
    if _is_int(cells):
        cells = (cells,) * 3
    try:
        cells = tuple(cells)
    except TypeError:
        raise ValueError(msg) from None
    if len(cells) != 3 or not all(_is_int(c) and c >= 1 for c in cells):
        raise ValueError(msg)
    return int(cells[0]), int(cells[1]), int(cells[2])


def _check_L(L) -> float:
    if isinstance(L, bool) or not isinstance(L, numbers.Real) or not math.isfinite(float(L)) or L <= 0:
        raise ValueError(f"L must be a finite number > 0 (cm), got {L!r}")
    return float(L)


def _check_rotations(Q, n):
    try:
        Q = np.array(Q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("rotations must be an (n_cells, 3, 3) array of rotation matrices") from None
    if Q.shape != (n, 3, 3):
        raise ValueError(f"rotations must have shape (n_cells, 3, 3) = ({n}, 3, 3), got {Q.shape}")
    if not np.all(np.isfinite(Q)):
        raise ValueError("rotations must be finite")
    err = np.abs(Q @ np.swapaxes(Q, 1, 2) - np.eye(3)).max(initial=0.0)
    det = np.linalg.det(Q)
    if err > 1e-10 or np.any(np.abs(det - 1.0) > 1e-10):
        raise ValueError("rotations must be proper rotations (Q Qᵀ = I to 1e-10, det Q = +1), "
                         f"got |Q Qᵀ − I| = {err:.2e}, det Q in [{det.min():.6g}, {det.max():.6g}]")
    Q.setflags(write=False)
    return Q


@dataclass(frozen=True, eq=False)
class Medium3D:
    """A box of ``cells = (nx, ny, nz)`` cubic arrays with orientations.

    Attributes
    ----------
    name : identifier, e.g. ``"random3d-icosahedral-4x4x4-seed0"``.
    cells : (nx, ny, nz).
    rotations : Q (n_cells, 3, 3), cell ``c = i + nx·(j + ny·k)``; rows are
        the array axes in global components.  Read-only.
    orientations, seed : how they were drawn ("" and None when given).
    """

    name: str
    cells: tuple
    rotations: np.ndarray
    orientations: str = ""
    seed: int | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        cells = _check_cells_3d(self.cells)
        object.__setattr__(self, "cells", cells)
        object.__setattr__(self, "rotations", _check_rotations(self.rotations, cells[0] * cells[1] * cells[2]))

    @property
    def n_cells(self) -> int:
        return self.rotations.shape[0]

    def cell_of(self, x, y, z, L: float = 1.0):
        """Flat cell index ``i + nx·(j + ny·k)`` of the point(s) (x, y, z) of
        ``[0, L]³`` (cm).  Points on an internal cell face belong to the cell
        of larger index along that axis, points on the face x = L (y = L,
        z = L) to the last cell; points outside (beyond 1e-12 L) raise
        ValueError."""
        L = _check_L(L)
        idx = []
        for v, nm, n in zip((x, y, z), "xyz", self.cells):
            a = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(a)) or np.any(a < -1e-12 * L) or np.any(a > L * (1 + 1e-12)):
                raise ValueError(f"{nm} must lie in [0, L] = [0, {L}], got {v!r}")
            idx.append(np.clip(np.floor(a / L * n).astype(np.int64), 0, n - 1))
        i, j, k = np.broadcast_arrays(*idx)
        c = i + self.cells[0] * (j + self.cells[1] * k)
        return int(c) if c.ndim == 0 else c

    def __repr__(self) -> str:
        return f"Medium3D(name={self.name!r}, cells={self.cells}, orientations={self.orientations!r})"


def random_medium_3d(cells=(4, 4, 4), seed: int = 0, orientations: str = "random",
                     name: str | None = None) -> Medium3D:
    """A box of ``cells = [nx, ny, nz]`` arrays with orientations drawn by
    the sampler ``orientations``:

    ``"random"``
        uniform in SO(3) (Haar), independent per cell;
    ``"icosahedral"``
        the 60 rotations of the icosahedral group, each ⌊n/60⌋ times plus
        n mod 60 distinct ones for the remainder, shuffled: every rotation
        equally often (and exactly isotropic Voigt and Reuss averages of a
        cubic stiffness) when the cell count n = nx·ny·nz is a multiple of
        60, counts differing by at most one otherwise.

    ``seed`` (integer >= 0) makes the draw reproducible.
    """
    nx, ny, nz = _check_cells_3d(cells)
    if not (_is_int(seed) and seed >= 0):
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if orientations not in ORIENTATION_SAMPLERS:
        raise ValueError(f"orientations must be one of {', '.join(ORIENTATION_SAMPLERS)}, got {orientations!r}")
    Q = sample_orientations(nx * ny * nz, orientations, int(seed))
    if name is None:
        name = f"random3d-{orientations}-{nx}x{ny}x{nz}-seed{int(seed)}"
    return Medium3D(name=name, cells=(nx, ny, nz), rotations=Q, orientations=orientations, seed=int(seed))


@dataclass
class MediumMesh3D(MeshBasis):
    """A 3-D medium discretised by scikit-fem.

    Attributes
    ----------
    mesh : ``MeshHex`` on ``[0, L]³`` with ``(nx·s) × (ny·s) × (nz·s)``
        elements, named boundaries :data:`BOX_BOUNDARIES`.
    element : ``ElementVector(ElementHexS2())`` (20-node serendipity).
    element_type : ``"hex20"``.
    rotations : Q (n_elements, 3, 3) of each element (its cell's).
    cell : parent cell of each element (flat index), (n_elements,).
    L, medium, subdivide : as passed to :func:`build_mesh_3d`.
    """

    mesh: object
    element: object
    element_type: str
    rotations: np.ndarray
    cell: np.ndarray
    L: float
    medium: Medium3D
    subdivide: int = 1

    def __repr__(self) -> str:
        return (f"MediumMesh3D(medium={self.medium.name!r}, element='hex20', n_elements={self.n_elements}, "
                f"subdivide={self.subdivide}, L={self.L})")


def build_mesh_3d(medium: Medium3D, L: float = 1.0, subdivide: int = 1) -> MediumMesh3D:
    """Mesh a 3-D medium on ``[0, L]³`` (cm) with 20-node hexahedra; every
    cell becomes ``subdivide³`` elements carrying its rotation (assigned
    from each element's centroid)."""
    if not isinstance(medium, Medium3D):
        raise ValueError(f"medium must be a Medium3D (see random_medium_3d), got {type(medium).__name__}")
    L = _check_L(L)
    if not (_is_int(subdivide) and subdivide >= 1):
        raise ValueError(f"subdivide must be an integer >= 1, got {subdivide!r}")
    s = int(subdivide)
    axes = [np.linspace(0.0, L, n * s + 1) for n in medium.cells]
    from skfem import ElementHexS2, ElementVector, MeshHex   # third-party, lazy: see the imports above
    mesh = MeshHex.init_tensor(*axes)
    tol = 1e-9 * L
    mesh = mesh.with_boundaries({
        name: (lambda x, a=a, v=side * L: np.abs(x[a] - v) < tol)
        for name, (a, side) in BOX_BOUNDARIES.items()})
    centroid = mesh.p[:, mesh.t].mean(axis=1)
    cell = np.asarray(medium.cell_of(centroid[0], centroid[1], centroid[2], L), dtype=np.int64)
    Q = medium.rotations[cell]
    return MediumMesh3D(mesh=mesh, element=ElementVector(ElementHexS2()), element_type="hex20",
                        rotations=Q, cell=cell, L=L, medium=medium, subdivide=s)
