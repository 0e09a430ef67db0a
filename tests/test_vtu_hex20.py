"""3-D solutions for ParaView: hex20 cells (VTK type 25, meshio
"hexahedron20") with the mid-edge displacements, read back with meshio; the
orientation and the six stress and strain components as cell data."""
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import skfem as fe

from skfem_granular.app.run import VTU_CELL_FIELDS
from skfem_granular.fe.cells import AnisotropicElasticCell, oriented_stiffness
from skfem_granular.fe.media import build_mesh, random_medium
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.io.vtk import (HEX20_VTK_EDGES, HEX_VTK_CORNERS, SolutionWriter, hex20_geometry,
                                   orientation_cell_data, quad8_geometry, solution_geometry, voigt_cell_data)
from skfem_granular.packings.regular_arrays import stiffness

meshio = pytest.importorskip("meshio")

#: VTK's reference corners of a hexahedron, in VTK's order.
VTK_REF = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)], float)


def _mm(cells=(2, 3, 2), subdivide=1, distort=0.0):
    mm = build_mesh_3d(random_medium_3d(cells, seed=1), L=2.0, subdivide=subdivide)
    if distort:
        m = mm.mesh
        p = m.p.copy()
        interior = np.setdiff1d(np.arange(p.shape[1]), m.boundary_nodes())
        p[:, interior] += distort * np.random.default_rng(0).uniform(-1, 1, (3, interior.size))
        mm.mesh = fe.MeshHex(p, m.t)
    return mm


def _field(x):
    """A quadratic displacement field (3, n), represented exactly by hex20."""
    X, Y, Z = x
    return np.stack([X * X - 0.3 * Y * Z + 0.1, 0.5 * Y * Y + X * Z, Z - 0.2 * X * Y + 0.4 * Z * Z])


def test_skfem_corner_order_against_vtk():
    """HEX_VTK_CORNERS maps VTK's reference corners onto scikit-fem's
    reference hexahedron (MeshHex() is the reference cube, t = 0 … 7)."""
    ref = fe.MeshHex()
    np.testing.assert_array_equal(ref.t[:, 0], np.arange(8))
    np.testing.assert_array_equal(ref.p.T[HEX_VTK_CORNERS], VTK_REF)


@pytest.mark.parametrize("distort", [0.0, 0.08])
def test_hex20_geometry(distort):
    """Corners in VTK order (positive trilinear Jacobian at the centre: VTK's
    orientation), mid-edge points at the midpoints of VTK's edges 01, 12, 23,
    30, 45, 56, 67, 74, 04, 15, 26, 37, every DOF once, and u[dofs] the
    displacement at every point (mid-edges included, checked by probes)."""
    mm = _mm(subdivide=2 if distort else 1, distort=distort)
    b = mm.basis()
    pts, cells, dofs = hex20_geometry(b)
    n_nodes, n_edges = mm.mesh.p.shape[1], mm.mesh.edges.shape[1]
    assert pts.shape == (n_nodes + n_edges, 3) and cells.shape == (mm.n_elements, 20)
    assert dofs.shape == (3, len(pts)) and np.unique(dofs).size == dofs.size == b.N
    c = pts[cells]
    np.testing.assert_allclose(c[:, 8:], 0.5 * (c[:, HEX20_VTK_EDGES[:, 0]] + c[:, HEX20_VTK_EDGES[:, 1]]),
                               atol=1e-14)
    # trilinear map of VTK's corner order: ∂x/∂r etc. at the centre, det > 0
    dN = np.stack([2 * VTK_REF[:, k] - 1 for k in range(3)], axis=1) / 4.0   # (8, 3) ∂N/∂(r,s,t) at centre
    J = np.einsum("eka,kb->eab", c[:, :8], dN)
    assert np.all(np.linalg.det(J) > 0)
    # corners 0-3 and 4-7 are the two faces t = 0, t = 1 of VTK's frame:
    # on the undistorted mesh each lies in a plane x, y or z = const
    if not distort:
        for face in (c[:, :4], c[:, 4:8]):
            assert np.all(np.ptp(face, axis=1).min(axis=1) < 1e-14)
    u = np.zeros(b.N)
    for comp in range(3):
        idx = dofs[comp]
        u[idx] = _field(b.doflocs[:, idx])[comp]
    np.testing.assert_allclose(u[dofs].T, _field(pts.T).T, atol=1e-14)
    probe = (b.probes(pts[n_nodes:].T) @ u).reshape(3, -1)
    np.testing.assert_allclose(probe, u[dofs][:, n_nodes:], atol=1e-12)


def test_hex20_geometry_refuses_other_bases():
    m = fe.MeshHex.init_tensor(*[np.linspace(0, 1, 3)] * 3)
    with pytest.raises(ValueError, match="ElementHexS2"):
        hex20_geometry(fe.Basis(m, fe.ElementVector(fe.ElementHex1())))
    with pytest.raises(ValueError, match="ElementHexS2"):
        hex20_geometry(fe.Basis(m, fe.ElementVector(fe.ElementHex2())))     # 27 nodes: facet, interior DOFs


def test_solution_writer_3d_round_trip(tmp_path):
    """A solved oriented-cubic box written by SolutionWriter and read back:
    type hexahedron20, mid-edge coordinates at the edge midpoints, the
    displacement equal at every node (3 components), the orientation (Q row
    by row) and the six stress and strain components as cell data, the
    PVD clock and the step FieldData."""
    mm = _mm()
    b = mm.basis()
    cell = AnisotropicElasticCell(oriented_stiffness(stiffness("sc", 1.0), mm.rotations), b.nelems, b.X.shape[1])
    s = Solver(b, cell, L=mm.L)
    w = SolutionWriter(tmp_path, b, basename="box")
    assert w.cell_type == "hexahedron20"
    pts, cells, dofs = hex20_geometry(b)
    sig = np.array([-1.0, -1.2, -0.8, 0.1, -0.05, 0.2])
    for step, lam in enumerate((0.5, 1.0)):
        s.solve_step(lam * sig)
        s.commit()
        f = cell.fields()
        w.write(step, lam, {**orientation_cell_data(mm.rotations), **voigt_cell_data(f["stress"], f["strain"])}, s.u)
    w.close()
    root = ET.parse(tmp_path / "box.pvd").getroot()
    ds = root.findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in ds] == [0.5, 1.0]
    m = meshio.read(tmp_path / "box_00001.vtu")
    assert len(m.cells) == 1 and m.cells[0].type == "hexahedron20"
    np.testing.assert_array_equal(m.cells[0].data, cells)
    np.testing.assert_allclose(m.points, pts, atol=0)
    E = HEX20_VTK_EDGES
    q = m.points[m.cells[0].data]
    np.testing.assert_allclose(q[:, 8:], 0.5 * (q[:, E[:, 0]] + q[:, E[:, 1]]), atol=1e-14)
    d = m.point_data["displacement"]
    assert d.shape == (len(pts), 3)
    np.testing.assert_array_equal(d, s.u[dofs].T)
    # the same nodal values from the FE field itself (probes at every point)
    np.testing.assert_allclose(d.T, (b.probes(m.points.T) @ s.u).reshape(3, -1), atol=1e-12 * np.abs(d).max())
    cd = {k: v[0] for k, v in m.cell_data.items()}
    np.testing.assert_array_equal(cd["orientation"].reshape(-1, 3, 3), mm.rotations)
    np.testing.assert_array_equal(cd["axis_1"], mm.rotations[:, 0])
    names = ["sigma_xx", "sigma_yy", "sigma_zz", "sigma_yz", "sigma_xz", "sigma_xy",
             "eps_xx", "eps_yy", "eps_zz", "gamma_yz", "gamma_xz", "gamma_xy"]
    assert set(names) <= set(cd)
    st = cell.fields()
    for a in range(6):
        np.testing.assert_allclose(cd[names[a]], st["stress"][a].mean(axis=1), rtol=1e-15)
        np.testing.assert_allclose(cd[names[6 + a]], st["strain"][a].mean(axis=1), rtol=1e-15)
    # the box-mean stress of the cell data is the applied one (equilibrium)
    vol = b.dx.sum(axis=1)
    np.testing.assert_allclose([np.sum(cd[n] * vol) / vol.sum() for n in names[:6]], sig, atol=1e-10)
    root = ET.parse(tmp_path / "box_00001.vtu").getroot()
    fd = {a.get("Name"): float(a.text) for a in root.find("./UnstructuredGrid/FieldData")}
    assert fd == {"step": 1.0, "time": 1.0}


def test_voigt_cell_data_2d_names_are_a_runs():
    """In 2-D the names are those of a run's VTU (app.run.VTU_CELL_FIELDS)."""
    out = voigt_cell_data(np.ones((3, 4, 4)), np.ones((3, 4, 4)))
    assert list(out) == ["sigma_xx", "sigma_yy", "sigma_xy", "eps_xx", "eps_yy", "gamma_xy"]
    assert set(out) <= set(VTU_CELL_FIELDS)
    with pytest.raises(ValueError, match="n_v"):
        voigt_cell_data(np.ones((4, 2, 2)), np.ones((4, 2, 2)))
    with pytest.raises(ValueError, match="Q must be"):
        orientation_cell_data(np.eye(3))


def test_solution_geometry_2d_is_quad8():
    b = build_mesh(random_medium(cells=(2, 3), seed=1)).basis()
    p, c, d, t = solution_geometry(b)
    p2, c2, d2 = quad8_geometry(b)
    assert t == "quad8"
    np.testing.assert_array_equal(p, p2)
    np.testing.assert_array_equal(c, c2)
    np.testing.assert_array_equal(d, d2)
