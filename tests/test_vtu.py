"""The FE solution for ParaView: 8-node quadratic cells with the mid-side
displacements, the last converged state always written, PVD time = the
path's load parameter, read back with meshio (and pyvista when installed)."""
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from skfem_granular.fe.media import build_mesh, random_medium
from skfem_granular.io.vtk import LoadClock, SolutionWriter, quad8_geometry
from skfem_granular.io.results import write_summary
from skfem_granular.app.run import run_scene

meshio = pytest.importorskip("meshio")


def _basis(cells=(3, 2)):
    mm = build_mesh(random_medium(cells=cells, seed=1), L=1.0, subdivide=1)
    return mm, mm.basis(reduced=True)


def _pvd(path):
    ds = ET.parse(path).getroot().findall("./Collection/DataSet")
    return [float(d.get("timestep")) for d in ds], [path.parent / d.get("file") for d in ds]


def _field_data(vtu):
    """The FieldData values of a VTU (meshio does not read them)."""
    root = ET.parse(vtu).getroot()
    return {a.get("Name"): float(a.text) for a in root.iter("DataArray")
            if a in list(root.find("./UnstructuredGrid/FieldData"))}


def test_quad8_geometry_points_cells_and_midside_dofs():
    mm, b = _basis()
    pts, cells, dofs = quad8_geometry(b)
    n_nodes, n_facets = mm.mesh.p.shape[1], mm.mesh.facets.shape[1]
    assert pts.shape == (n_nodes + n_facets, 2) and cells.shape == (mm.n_elements, 8)
    assert dofs.shape == (2, len(pts)) and len(np.unique(dofs)) == dofs.size == b.N
    # VTK_QUADRATIC_QUAD: corners 0-3, then the mid-sides of edges 01, 12, 23, 30
    c = pts[cells]
    for k in range(4):
        np.testing.assert_allclose(c[:, 4 + k], 0.5 * (c[:, k] + c[:, (k + 1) % 4]), atol=1e-15)
    # a quadratic displacement is represented exactly by the serendipity DOFs
    # (nodal values): u[dofs] at every point, mid-sides included, is the field there
    field = lambda x, y: np.stack([x * x - 0.3 * x * y, 0.5 * y * y + x])  # noqa: E731
    u = np.zeros(b.N)
    X = b.doflocs
    for comp in (0, 1):
        idx = dofs[comp]
        u[idx] = field(X[0, idx], X[1, idx])[comp]
    np.testing.assert_allclose(u[dofs].T, field(pts[:, 0], pts[:, 1]).T, atol=1e-15)
    # and the FE field evaluated at the mid-side points (probes: x values, then y)
    # is what the VTU carries there
    mid = (b.probes(pts[n_nodes:].T) @ u).reshape(2, -1)
    np.testing.assert_allclose(mid, u[dofs][:, n_nodes:], atol=1e-12)
    # a 9-node Lagrange basis has a centre DOF quad8 cells cannot carry: refused
    mm9 = build_mesh(random_medium(cells=(2, 2), seed=1), L=1.0, subdivide=1, element="quad9")
    with pytest.raises(ValueError, match="ElementQuadS2"):
        quad8_geometry(mm9.basis())


def test_writer_every_keeps_and_writes_the_last_state(tmp_path):
    mm, b = _basis()
    w = SolutionWriter(tmp_path, b, every=3)
    calls = []
    for step in range(1, 8):                      # steps 1..7: 3 and 6 are due, 7 is the last
        u = np.full(b.N, 1e-4 * step)
        w.write(step, 0.1 * step, lambda s=step: calls.append(s) or {"beta": mm.beta + s}, u)
    w.close()
    w.close()                                     # idempotent: nothing written twice
    times, vtus = _pvd(w.pvd_path)
    assert times == pytest.approx([0.3, 0.6, 0.7]) and len(vtus) == 3
    assert [v.name for v in vtus] == ["solution_00003.vtu", "solution_00006.vtu", "solution_00007.vtu"]
    assert calls == list(range(1, 8))             # evaluated at its own step, never later
    m = meshio.read(vtus[-1])
    assert m.cells[0].type == "quad8" and m.cells[0].data.shape == (mm.n_elements, 8)
    np.testing.assert_allclose(m.cell_data["beta"][0], mm.beta + 7)
    np.testing.assert_allclose(m.point_data["displacement"][:, :2], 7e-4)
    assert _field_data(vtus[-1]) == {"step": 7.0, "time": pytest.approx(0.7)}
    # every = 1: the last state was written at its step, close adds nothing
    w1 = SolutionWriter(tmp_path / "one", b, every=1)
    for step in (1, 2):
        w1.write(step, step, {"beta": mm.beta}, np.zeros(b.N))
    w1.close()
    assert len(_pvd(w1.pvd_path)[0]) == 2
    with pytest.raises(ValueError, match="every"):
        SolutionWriter(tmp_path, b, every=0)
    with pytest.raises(ValueError, match="DOF vector"):
        SolutionWriter(tmp_path / "x", b).write(1, 0.0, {}, np.zeros(3))


def _clock(path, **loading):
    """The PVD clock a path's registry entry builds for a run of these keys."""
    from types import SimpleNamespace
    from skfem_granular.loading import registry
    ld = SimpleNamespace(control="stress", **loading)
    return registry.get(path).clock(SimpleNamespace(sigma0=loading.get("sigma0_run", 1.0), loading=ld))


def test_load_clock():
    rows = lambda taus: [{"tau": t, "sxx": -1.0, "syy": -1.0, "gamma": 0.0} for t in taus]  # noqa: E731
    c = _clock("pure-shear", sigma0_run=2.0)
    assert [c(r) for r in rows([0.1, 0.4, 0.9])] == pytest.approx([0.05, 0.2, 0.45])     # τ/σ0
    # cyclic shear ±0.2: a quarter cycle up, then full cycles (time in cycles)
    c = _clock("cyclic-shear", amplitudes=[0.2])
    t = [c(r) for r in rows([0.1, 0.2, 0.0, -0.2, 0.0, 0.2])]
    assert t == pytest.approx([0.125, 0.25, 0.5, 0.75, 1.0, 1.25])
    # strain-controlled cycles: the measure is γ, the amplitude γ_c
    from types import SimpleNamespace
    from skfem_granular.loading import registry
    c = registry.get("cyclic-shear").clock(SimpleNamespace(sigma0=1.0, loading=SimpleNamespace(
        control="strain", amplitudes=[1e-4])))
    g = [c({"gamma": x, "tau": 0.0}) for x in (5e-5, 1e-4, -1e-4)]
    assert g == pytest.approx([0.125, 0.25, 0.75])
    # cyclic isotropic 3 ± 2 (p from σ0 = 3); isotropic 3 → 5 → 2: still increasing
    c = _clock("cyclic-isotropic", amplitude=2.0, sigma0_run=3.0)
    iso = lambda ps: [{"tau": 0.0, "sxx": -p, "syy": -p} for p in ps]  # noqa: E731
    assert [c(r) for r in iso([5.0, 1.0, 5.0])] == pytest.approx([0.25, 0.75, 1.25])
    c = _clock("isotropic")
    assert [c(r) for r in iso([3.0, 5.0, 2.0])] == pytest.approx([3.0, 5.0, 8.0])
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            LoadClock(lambda r: r["tau"], bad)


def test_run_vtu_last_state_time_and_average_stress(tmp_path):
    # 4x4 random medium to failure, a VTU every 5 steps: the failure state is
    # in the collection whatever the step count
    scene = {"medium": {"name": "random", "cells": [4, 4], "seed": 3},
             "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0},
             "output": {"vtu": True, "every": 5, "plots": False}}
    s, h = run_scene(scene, out=tmp_path)
    e = s["runs"][0]
    hh = h[e["label"]]
    n = e["steps"]
    times, vtus = _pvd(tmp_path / e["label"] / "solution.pvd")
    steps = [int(_field_data(v)["step"]) for v in vtus]
    # step 0 (the isotropic start), every 5th step and the last; files named by step
    assert steps == sorted(set(list(range(0, n + 1, 5)) + [n]))
    assert [v.name for v in vtus] == [f"solution_{k:05d}.vtu" for k in steps]
    # PVD time = τ/σ0 of the written steps (σ0 = 1; 0 at step 0), strictly increasing
    assert times[0] == 0.0
    np.testing.assert_allclose(times[1:], hh["tau"][np.array(steps[1:]) - 1] / 1.0, rtol=1e-15)
    assert np.all(np.diff(times) > 0)
    m = meshio.read(vtus[-1])
    assert [c.type for c in m.cells] == ["quad8"] and m.cells[0].data.shape == (16, 8)
    assert m.points.shape[0] == m.point_data["displacement"].shape[0] == 25 + 40
    # average-stress theorem: with traction boundaries the area average of the
    # element stresses is the applied stress.  Exact for the discrete solution
    # up to the Newton residual (relative 1e-8 of the load vector; a sum of
    # ~100 residual entries, so ~1e-6 at most); the elements are squares, so
    # the cell value (mean over the 2x2 Gauss points) is the element average.
    v = m.points[m.cells[0].data[:, :4], :2]
    x, y = v[..., 0], v[..., 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1))
    avg = [np.sum(area * m.cell_data[k][0]) / area.sum() for k in ("sigma_xx", "sigma_yy", "sigma_xy")]
    applied = [hh[k][-1] for k in ("sxx", "syy", "sxy")]
    np.testing.assert_allclose(avg, applied, atol=1e-6 * np.max(np.abs(applied)))
    # the mid-side displacement is not the mean of its corners' (quadratic field)
    d = m.point_data["displacement"][:, :2]
    c = m.cells[0].data
    assert np.max(np.abs(d[c[:, 4]] - 0.5 * (d[c[:, 0]] + d[c[:, 1]]))) > 0
    try:
        import pyvista as pv
    except ImportError:
        return                                     # pyvista is the optional viz extra
    r = pv.get_reader(str(tmp_path / e["label"] / "solution.pvd"))
    np.testing.assert_allclose(r.time_values, times, rtol=1e-12)
    r.set_active_time_value(r.time_values[-1])
    grid = r.read()[0]
    assert set(np.unique(grid.celltypes)) == {pv.CellType.QUADRATIC_QUAD}
    assert int(grid.field_data["step"][0]) == n


@pytest.mark.parametrize("loading,end", [
    ({"path": "cyclic-shear", "sigma0": 1.0, "alpha": 45, "amplitudes": [0.2]}, 1.25),
    ({"path": "cyclic-isotropic", "sigma0": 3.0, "amplitude": 2.0}, 1.25),
    ({"path": "isotropic", "targets": [1.0, 2.0]}, 2.0),
])
def test_run_pvd_time_is_the_load_parameter(tmp_path, loading, end):
    # one cycle of 8 steps (a quarter up, then ±): the cycle time ends at
    # 0.25 + 1; isotropic: the applied mean stress, ending at the last target
    scene = {"medium": {"name": "random", "cells": [2, 2], "seed": 1},
             "loading": dict(loading, **({"cycles": 1, "steps_per_cycle": 8} if "cyclic" in loading["path"] else {})),
             "output": {"vtu": True, "every": 3, "plots": False}}
    s, _ = run_scene(scene, out=tmp_path)
    e = s["runs"][0]
    times, vtus = _pvd(tmp_path / e["label"] / "solution.pvd")
    assert times[-1] == pytest.approx(end, rel=1e-12) and np.all(np.diff(times) > 0)
    assert int(_field_data(vtus[-1])["step"]) == e["steps"]


def test_outputs_have_the_usual_permissions(tmp_path):
    ref = tmp_path / "ref.txt"
    ref.write_text("x")
    mode = ref.stat().st_mode & 0o777
    write_summary(tmp_path / "summary.json", {"runs": []})
    assert (tmp_path / "summary.json").stat().st_mode & 0o777 == mode
    mm, b = _basis()
    w = SolutionWriter(tmp_path, b)
    w.write(1, 0.1, {"beta": mm.beta}, np.zeros(b.N))
    w.close()
    for p in (w.pvd_path, *_pvd(w.pvd_path)[1]):
        assert p.stat().st_mode & 0o777 == mode, p
    if os.name == "posix":
        old = os.umask(0o077)                     # the process's umask decides, as for open()
        try:
            write_summary(tmp_path / "private.json", {})
        finally:
            os.umask(old)
        assert (tmp_path / "private.json").stat().st_mode & 0o777 == 0o600
