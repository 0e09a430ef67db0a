"""3-D media (fe/media3d.py): boxes of rotated cubic arrays on hex20, the
orientation per element from its centroid, validation, and the 3-D memory
estimate and refusal (fe/media.py check_mesh_memory with three cells)."""
import numpy as np
import pytest
import skfem as fe

from skfem_granular.fe import media
from skfem_granular.fe import orientations as ori
from skfem_granular.fe.media3d import BOX_BOUNDARIES, Medium3D, build_mesh_3d, random_medium_3d


@pytest.mark.parametrize("orientations", ["random", "icosahedral"])
def test_random_medium_3d_reproducible(orientations):
    a = random_medium_3d((3, 4, 5), seed=7, orientations=orientations)
    b = random_medium_3d([3, 4, 5], seed=7, orientations=orientations)
    c = random_medium_3d((3, 4, 5), seed=8, orientations=orientations)
    assert a.cells == (3, 4, 5) and a.n_cells == 60 and a.rotations.shape == (60, 3, 3)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    assert not np.array_equal(a.rotations, c.rotations)
    assert not a.rotations.flags.writeable
    Q = a.rotations
    np.testing.assert_allclose(Q @ np.swapaxes(Q, 1, 2), np.broadcast_to(np.eye(3), Q.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(Q), 1.0, atol=1e-12)


def test_icosahedral_medium_of_60_cells_is_balanced():
    """60 cells: every rotation of I exactly once."""
    m = random_medium_3d((5, 4, 3), seed=2, orientations="icosahedral")
    I = ori.icosahedral_group()
    match = np.abs(m.rotations[:, None] - I[None]).max(axis=(2, 3)) < 1e-12
    np.testing.assert_array_equal(match.sum(axis=0), 1)
    np.testing.assert_array_equal(match.sum(axis=1), 1)


@pytest.mark.parametrize("subdivide", [1, 2])
def test_build_mesh_3d_orientation_by_centroid(subdivide):
    """subdivide³ hex20 elements per cell, each with its cell's Q (from the
    centroid, checked against the cell's box), named boundaries on the 6 faces."""
    med = random_medium_3d((2, 3, 2), seed=1, orientations="random")
    L = 2.5
    mm = build_mesh_3d(med, L=L, subdivide=subdivide)
    assert isinstance(mm.mesh, fe.MeshHex) and mm.element_type == "hex20"
    assert mm.n_elements == 12 * subdivide ** 3
    np.testing.assert_array_equal(np.bincount(mm.cell, minlength=12), subdivide ** 3)
    c = mm.mesh.p[:, mm.mesh.t].mean(axis=1)
    nx, ny, nz = med.cells
    i = np.floor(c[0] / L * nx).astype(int)
    j = np.floor(c[1] / L * ny).astype(int)
    k = np.floor(c[2] / L * nz).astype(int)
    np.testing.assert_array_equal(mm.cell, i + nx * (j + ny * k))
    np.testing.assert_array_equal(mm.rotations, med.rotations[mm.cell])
    for name, (axis, side) in BOX_BOUNDARIES.items():
        f = mm.mesh.boundaries[name]
        np.testing.assert_allclose(mm.mesh.p[axis, mm.mesh.facets[:, f]], side * L, atol=1e-12)
        assert f.size == (nx * ny * nz * subdivide ** 2) // med.cells[axis]


def test_hex20_basis_points_and_dofs():
    """ElementHexS2: 3 DOFs at the corners and edge mid-points, 2 × 2 × 2
    points (reduced) or 3 × 3 × 3 (full)."""
    mm = build_mesh_3d(random_medium_3d((2, 2, 2), seed=0), L=1.0, subdivide=1)
    m = mm.mesh
    b = mm.basis()
    assert b.X.shape[1] == 8 and b.nelems == 8
    assert b.N == 3 * (m.p.shape[1] + m.edges.shape[1]) == 3 * (27 + 54)
    assert mm.basis(reduced=False).X.shape[1] == 27
    assert mm.basis(intorder=5, reduced=True).X.shape[1] == 27      # an explicit intorder overrides reduced
    with pytest.raises(ValueError, match="intorder"):
        mm.basis(intorder=0)


def test_cell_of_edges_and_outside():
    med = random_medium_3d((2, 2, 2), seed=0)
    assert med.cell_of(0.0, 0.0, 0.0) == 0
    assert med.cell_of(1.0, 1.0, 1.0) == 7                 # the far faces belong to the last cell
    assert med.cell_of(0.5, 0.0, 0.0) == 1                 # an internal face: the cell of larger index
    assert med.cell_of(0.0, 0.5, 0.0) == 2 and med.cell_of(0.0, 0.0, 0.5) == 4
    with pytest.raises(ValueError, match="z must lie"):
        med.cell_of(0.1, 0.1, 1.1)


@pytest.mark.parametrize("kwargs, match", [
    (dict(cells=(2, 2)), r"cells must be \[nx, ny, nz\], three integers >= 1"),
    (dict(cells=(2, 0, 2)), r"cells must be \[nx, ny, nz\]"),
    (dict(cells=(2, 2.0, 2)), r"cells must be \[nx, ny, nz\]"),
    (dict(cells="abc"), r"cells must be \[nx, ny, nz\]"),
    (dict(seed=-1), "seed must be an integer >= 0"),
    (dict(orientations="haar"), "orientations must be one of random, icosahedral"),
])
def test_random_medium_3d_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        random_medium_3d(**kwargs)


def test_build_mesh_3d_validation():
    med = random_medium_3d((1, 1, 1), seed=0)
    with pytest.raises(ValueError, match="subdivide must be an integer >= 1"):
        build_mesh_3d(med, subdivide=0)
    with pytest.raises(ValueError, match="L must be a finite number > 0"):
        build_mesh_3d(med, L=-1.0)
    with pytest.raises(ValueError, match="medium must be a Medium3D"):
        build_mesh_3d(media.random_medium((2, 2)))
    with pytest.raises(ValueError, match="rotations must be proper rotations"):
        Medium3D("bad", (1, 1, 1), -np.eye(3)[None])
    with pytest.raises(ValueError, match=r"rotations must have shape \(n_cells, 3, 3\) = \(2, 3, 3\)"):
        Medium3D("bad", (2, 1, 1), np.eye(3)[None])


def test_2d_cells_error_points_to_3d():
    """The 2-D medium refuses three cells, naming the 3-D builder."""
    with pytest.raises(ValueError, match="random_medium_3d"):
        media.random_medium(cells=(2, 2, 2))


def test_memory_estimate_3d():
    """Three cells: n_el = nx·ny·nz·subdivide³ with the 3-D estimate
    (n_qp = 8), larger than a 2-D mesh of as many elements, growing with n;
    a mesh beyond the available memory is refused naming medium.cells and
    medium.subdivide."""
    e3 = media.check_mesh_memory((4, 4, 4), 2, n_qp=8, available=2**50)
    assert e3 == media.run_memory_estimate(512, n_qp=8, dim=3)
    assert e3 > media.run_memory_estimate(512, n_qp=4)
    assert media.run_memory_estimate(4096, n_qp=8, dim=3) > 4 * media.run_memory_estimate(512, n_qp=8, dim=3) / 2
    assert media.run_memory_estimate(512, n_qp=27, dim=3) > e3
    with pytest.raises(media.MeshTooLarge, match=r"medium.cells = \[40, 40, 40\] with medium.subdivide = 2 is 512000"):
        media.check_mesh_memory((40, 40, 40), 2, n_qp=8, available=8 * 2**30)
    # 2-D unchanged
    assert media.check_mesh_memory((8, 8), 2, available=2**50) == media.run_memory_estimate(256, 4)
    with pytest.raises(ValueError, match="cells"):
        media.check_mesh_memory((8, 8, 8, 8), 1, available=2**50)
    with pytest.raises(ValueError, match="dim"):
        media.run_memory_estimate(10, dim=4)


def test_memory_estimate_3d_is_above_the_measured_peaks():
    """The 3-D estimate errs high against the peak RSS of one linear-elastic
    hex20 solve (benchmarks/media3d_check.py --memory; fe.media._MEM3_PER_EL),
    but by less than 1.5 × + 256 MiB."""
    for n, mb in ((4, 109), (6, 167), (8, 300), (10, 499), (12, 884)):
        est = media.run_memory_estimate(n ** 3, 8, dim=3)
        assert mb * 2**20 < est < 1.5 * mb * 2**20 + 2**28, (n, est / 2**20)
