"""Stress-uniformity maps (skfem_granular.viz)."""
import numpy as np
import pytest

from skfem_granular.figures.stress_map import (pyvista_offscreen_available, resolved_stress, stress_map_from_vtu, stress_map_png, stress_ratio_fields)
from skfem_granular.figures.stress_map import FIELD_CENTRES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def grid(nx=4, ny=4):
    xs, ys = np.meshgrid(np.linspace(0.0, 1.0, nx + 1), np.linspace(0.0, 1.0, ny + 1))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    cells = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            cells.append([a, a + 1, a + nx + 2, a + nx + 1])  # counter-clockwise
    return pts, np.array(cells)


def test_resolved_stress_is_tensor_rotation():
    rng = np.random.default_rng(1)
    beta = rng.uniform(-180.0, 180.0, 50)
    for _ in range(5):
        sxx, syy, sxy = rng.normal(size=3)
        got = resolved_stress(beta, (sxx, syy, sxy))
        assert got.shape == (3, beta.size)
        S = np.array([[sxx, sxy], [sxy, syy]])
        for k, b in enumerate(np.deg2rad(beta)):
            c, s = np.cos(b), np.sin(b)
            R = np.array([[c, s], [-s, c]])  # rows: element axes 1, 2 in global coordinates
            Sa = R @ S @ R.T
            np.testing.assert_allclose(got[:, k], [Sa[0, 0], Sa[1, 1], Sa[0, 1]], atol=1e-12)


def test_resolved_stress_special_angles_and_invariants():
    sa = (1.3, 0.7, 0.2)
    np.testing.assert_allclose(resolved_stress(0.0, sa), sa, atol=1e-14)
    # β = 90°: axes swap, shear changes sign
    np.testing.assert_allclose(resolved_stress(90.0, sa), (0.7, 1.3, -0.2), atol=1e-14)
    r = resolved_stress(np.linspace(0, 180, 13), sa)
    np.testing.assert_allclose(r[0] + r[1], 2.0, atol=1e-14)  # trace invariant
    np.testing.assert_allclose(r[0] * r[1] - r[2] ** 2, 1.3 * 0.7 - 0.04, atol=1e-14)


def test_ratios_are_one_for_the_uniform_field():
    rng = np.random.default_rng(2)
    beta = rng.uniform(0.0, 180.0, 40)
    sa = (1.2, 0.8, 0.3)
    f = stress_ratio_fields(beta, resolved_stress(beta, sa), sa)
    assert set(f) == {"sigma11_ratio", "sigma22_ratio", "sigma12_excess"}
    for k, v in f.items():
        assert v.shape == (40,)
        # ratios 1, the shear excess 0 (round-off of the rotation, relative to τ)
        np.testing.assert_allclose(v, FIELD_CENTRES[k], rtol=1e-12, atol=1e-12)


def test_shear_excess_is_finite_where_the_resolved_shear_vanishes():
    beta = np.array([0.0, 90.0, 45.0, 30.0])
    sa = (1.5, 0.5, 0.0)  # principal axes along x, y: no resolved shear at 0° and 90°
    tau = 0.5             # applied max shear (1.5 − 0.5)/2
    sig = 1.1 * resolved_stress(beta, sa)
    f = stress_ratio_fields(beta, sig, sa)
    np.testing.assert_allclose(f["sigma11_ratio"], 1.1)
    x12 = f["sigma12_excess"]
    # (σ12 − σ12,applied)/τ = 0.1 σ12,applied/τ = −0.1 sin 2β (σ12,applied = −τ sin 2β)
    np.testing.assert_allclose(x12, -0.1 * np.sin(np.deg2rad(2 * beta)), atol=1e-15)
    assert np.isfinite(x12).all()
    # a shear 0.2 τ in an element whose resolved applied shear is zero: 0.2, not ∞
    sig0 = resolved_stress(beta[:1], sa)
    sig0[2] = 0.2 * tau
    assert stress_ratio_fields(beta[:1], sig0, sa)["sigma12_excess"][0] == pytest.approx(0.2)
    # isotropic stress: no shear scale, the excess is undefined
    f = stress_ratio_fields(beta, resolved_stress(beta, (1, 1, 0)), (1, 1, 0))
    assert np.isnan(f["sigma12_excess"]).all()
    with pytest.raises(ValueError):
        stress_ratio_fields(beta, sig, (0, 0, 0))
    with pytest.raises(ValueError):
        stress_ratio_fields(beta, sig[:, :3], sa)


def _fields():
    pts, cells = grid()
    rng = np.random.default_rng(3)
    beta = rng.choice([0.0, 30.0, 60.0, 90.0, 120.0, 150.0], size=len(cells))
    sa = (1.3, 0.7, 0.0)
    sig = resolved_stress(beta, sa) * (1 + 0.1 * rng.standard_normal((3, len(cells))))
    return pts, cells, beta, stress_ratio_fields(beta, sig, sa)


def test_matplotlib_png(tmp_path):
    pts, cells, beta, f = _fields()
    out, used = stress_map_png(tmp_path / "sub" / "map.png", pts, cells, f, title="4×4",
                               backend="matplotlib", beta=beta)
    assert used == "matplotlib"
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5000
    with pytest.raises(ValueError):
        stress_map_png(tmp_path / "x.png", pts, cells, f, backend="paraview")
    with pytest.raises(ValueError):
        stress_map_png(tmp_path / "x.png", pts, cells, {"a": np.ones(3)}, backend="matplotlib")


def test_from_vtu_matplotlib(tmp_path):
    meshio = pytest.importorskip("meshio")
    pts, cells, beta, _ = _fields()
    sa = (0.9, 1.4, -0.3)  # compression positive
    s = resolved_stress(beta, sa)
    # as skfem_granular.app.run writes it: the element-axis stresses compression
    # positive (their names say so), the global stresses with FE signs
    fe_global = -np.array(sa)
    glob = {"sigma_xx": [np.full(len(beta), fe_global[0])], "sigma_yy": [np.full(len(beta), fe_global[1])],
            "sigma_xy": [np.full(len(beta), fe_global[2])]}
    for tail in ("_compression", ""):     # "": files of earlier versions
        cd = {"beta": [beta], "sigma11_axes" + tail: [s[0]], "sigma22_axes" + tail: [s[1]],
              "sigma12_axes" + tail: [s[2]], **glob}
        vtu = tmp_path / f"solution{tail}_00003.vtu"
        meshio.write(vtu, meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("quad", cells)],
                                      cell_data=cd))
        for given in (sa, None):  # None: applied stress = area mean of the global stresses
            out, used, f = stress_map_from_vtu(vtu, tmp_path / "from_vtu.png", given, backend="matplotlib")
            assert used == "matplotlib" and out.stat().st_size > 5000
            for k, v in f.items():
                np.testing.assert_allclose(v, FIELD_CENTRES[k], rtol=1e-9, atol=1e-9)


def test_pyvista_png(tmp_path):
    pytest.importorskip("pyvista")
    if not pyvista_offscreen_available():
        pytest.skip("pyvista cannot render off-screen here")
    pts, cells, beta, f = _fields()
    out, used = stress_map_png(tmp_path / "pv.png", pts, cells, f, title="4x4", backend="pyvista",
                               beta=beta, panel_px=300)
    assert used == "pyvista"
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5000
    out, used = stress_map_png(tmp_path / "auto.png", pts, cells, f, backend="auto", panel_px=300)
    assert used == "pyvista" and out.stat().st_size > 5000
