"""A run's files cannot mislead: a rerun replaces the files of the previous
run in ``<out>/<label>/`` (and keeps a user's), history.csv and the VTU series
start at step 0 (the consolidated isotropic state) and VTU numbers are step
numbers, history.csv reads with a plain ``pandas.read_csv``, the VTU field
names say their sign convention, and summary.json states the domain and the
element size."""
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from skfem_granular.app.run import VTU_CELL_FIELDS, run_scene
from skfem_granular.loading.history import HISTORY_COLUMNS, HISTORY_UNITS

meshio = pytest.importorskip("meshio")


def _scene(**output):
    return {"medium": {"name": "random", "cells": [2, 2], "seed": 1},
            "loading": {"path": "isotropic", "targets": [1.0, 2.0]},
            "output": dict({"vtu": True, "every": 1, "plots": False}, **output)}


def _pvd_files(path):
    return [d.get("file") for d in ET.parse(path).getroot().iter("DataSet")]


def _step(vtu):
    root = ET.parse(vtu).getroot()
    return int(next(a.text for a in root.iter("DataArray") if a.get("Name") == "step"))


def test_rerun_replaces_the_previous_files_and_keeps_the_users(tmp_path):
    s, _ = run_scene(_scene(every=1, stress_map=True), out=tmp_path)
    e = s["runs"][0]
    rdir = tmp_path / e["label"]
    n = e["steps"]
    assert n >= 4
    assert sorted(p.name for p in rdir.glob("solution_*.vtu")) == [f"solution_{k:05d}.vtu" for k in range(n + 1)]
    assert (rdir / "stress_map.png").exists()
    (rdir / "notes.txt").write_text("my notes")
    # every = 3: the PVD lists step 0, 3, 6, … and the last; no other VTU is left
    s, _ = run_scene(_scene(every=3), out=tmp_path)
    e = s["runs"][0]
    listed = _pvd_files(rdir / "solution.pvd")
    assert sorted(listed) == sorted(p.name for p in rdir.glob("solution_*.vtu"))
    steps = sorted(set(range(0, e["steps"] + 1, 3)) | {e["steps"]})
    assert listed == [f"solution_{k:05d}.vtu" for k in steps]
    assert [_step(rdir / f) for f in listed] == steps          # the file number is the step number
    assert not (rdir / "stress_map.png").exists()               # not asked for this time
    # vtu = false: no VTU or PVD of the earlier runs beside the new history
    run_scene(_scene(vtu=False), out=tmp_path)
    assert sorted(p.name for p in rdir.iterdir()) == ["history.csv", "history_units.json", "notes.txt"]
    assert (rdir / "notes.txt").read_text() == "my notes"


def test_step_zero_is_the_consolidated_state(tmp_path):
    pd = pytest.importorskip("pandas")
    s, h = run_scene(_scene(every=2), out=tmp_path)
    e = s["runs"][0]
    rdir = tmp_path / e["label"]
    df = pd.read_csv(rdir / "history.csv")                     # no options needed
    assert list(df.columns) == HISTORY_COLUMNS
    assert df["step"].dtype.kind == "i" and df["iterations"].dtype.kind == "i"
    assert all(df[c].dtype.kind == "f" for c in HISTORY_COLUMNS if c not in ("step", "iterations"))
    assert df["step"].tolist() == list(range(e["steps"] + 1))
    # in memory and in the summary: the load steps only (1 … n), the same values
    assert e["steps"] == len(h[e["label"]]["step"]) and h[e["label"]]["step"][0] == 1
    for c in HISTORY_COLUMNS:
        np.testing.assert_array_equal(df[c].to_numpy()[1:], h[e["label"]][c])
    r0 = df.iloc[0]
    start = 1.0 / 100                                           # isotropic: targets[0]/100
    assert (r0["sxx"], r0["syy"], r0["sxy"]) == (-start, -start, 0.0)
    assert (r0["sigma1"], r0["sigma2"]) == pytest.approx((start, start), rel=1e-15)
    assert r0["tau"] == 0 and r0["iterations"] == 0 and r0["residual"] == 0
    assert r0["exx"] < 0 and r0["exx"] == pytest.approx(r0["eyy"], rel=1e-12)
    assert abs(r0["gamma"]) < 1e-12 * abs(r0["exx"]) and abs(r0["gxy"]) < 1e-12 * abs(r0["exx"])
    assert r0["slid_fraction"] == 0 and r0["open_fraction"] == 0
    # solution_00000.vtu is that state: its global stress is the applied isotropic one
    m = meshio.read(rdir / "solution_00000.vtu")
    np.testing.assert_allclose(m.cell_data["sigma_xx"][0], -start, rtol=1e-9)
    np.testing.assert_allclose(m.cell_data["sigma11_axes_compression"][0], start, rtol=1e-9)
    np.testing.assert_allclose(m.cell_data["eps_xx"][0], r0["exx"], rtol=1e-9)
    # the sidecar: every column's unit and sign
    side = json.loads((rdir / "history_units.json").read_text(encoding="utf-8"))
    assert side["file"] == "history.csv" and list(side["columns"]) == HISTORY_COLUMNS
    assert side["columns"] == HISTORY_UNITS
    assert side["columns"]["sxx"]["unit"] == "kgf/cm²" and "tension" in side["columns"]["sxx"]["sign"]
    assert "compression" in side["columns"]["sigma1"]["sign"]


@pytest.mark.parametrize("loading", [
    {"path": "cyclic-isotropic", "sigma0": 1.0, "amplitude": 0.5, "cycles": 1, "steps_per_cycle": 8},
    {"path": "moduli", "sigma0": 1.0, "ratios": [1.0, 1.5, 2.0]},
])
def test_one_step_zero_per_run_on_paths_of_several_legs(tmp_path, loading):
    pd = pytest.importorskip("pandas")
    scene = {"medium": {"name": "random", "cells": [2, 2], "seed": 1}, "loading": loading,
             "output": {"vtu": True, "every": 1, "plots": False}}
    s, _ = run_scene(scene, out=tmp_path)
    e = s["runs"][0]
    df = pd.read_csv(tmp_path / e["label"] / "history.csv")
    assert df["step"].tolist() == list(range(e["steps"] + 1))
    assert (df["sxx"][0], df["syy"][0], df["iterations"][0]) == (-1.0, -1.0, 0)
    files = _pvd_files(tmp_path / e["label"] / "solution.pvd")
    assert files == [f"solution_{k:05d}.vtu" for k in range(e["steps"] + 1)]


def test_vtu_fields_say_their_sign_and_are_documented(tmp_path):
    s, _ = run_scene(_scene(), out=tmp_path)
    m = meshio.read(tmp_path / s["runs"][0]["label"] / "solution_00001.vtu")
    assert set(m.cell_data) == set(VTU_CELL_FIELDS)
    assert not any(k.endswith("_axes") for k in m.cell_data)       # the element-axis names say the sign
    for k in ("sigma11_axes_compression", "sigma22_axes_compression", "sigma12_axes_compression"):
        assert "compression" in VTU_CELL_FIELDS[k]["sign"] and VTU_CELL_FIELDS[k]["unit"] == "kgf/cm²"
    for k in ("sigma_xx", "sigma_yy", "sigma_xy"):
        assert "tension" in VTU_CELL_FIELDS[k]["sign"]
    assert all(v["unit"] for v in VTU_CELL_FIELDS.values())


@pytest.mark.parametrize("cells,L,sub,size", [([4, 2], 1.0, 1, [0.25, 0.5]), ([3, 3], 2.0, 2, [1 / 3, 1 / 3])])
def test_summary_states_domain_and_element_size(tmp_path, cells, L, sub, size):
    scene = {"medium": {"name": "random", "cells": cells, "seed": 1, "L": L, "subdivide": sub},
             "loading": {"path": "isotropic", "targets": [1.0]},
             "output": {"vtu": False, "plots": False}}
    s, _ = run_scene(scene, out=tmp_path)
    e = s["runs"][0]
    assert e["domain"] == [L, L]
    assert e["element_size"] == pytest.approx(size, rel=1e-15)
    assert e["n_elements"] == cells[0] * cells[1] * sub * sub
    d = json.loads((tmp_path / "summary.json").read_text())["runs"][0]
    assert d["domain"] == [L, L] and d["element_size"] == pytest.approx(size, rel=1e-15)


def test_summary_records_every_failed_attempt(tmp_path):
    """Stress control to failure (medium 2, pure shear): every cut step is a
    failed Newton attempt, recorded in summary.json with the step it tried,
    its size, its iterations (with the corner retry's) and residuals (of
    the plain attempt: its start and each iteration) and its reason; the
    steps beyond the limit are bisected; their iterations, which are not in
    ``newton_iterations``, are summed in ``failed_iterations``; the last one
    is the failure's reason."""
    scene = {"medium": {"name": "medium2"}, "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0},
             "output": {"vtu": False, "plots": False}}
    run_scene(scene, out=tmp_path)
    d = json.loads((tmp_path / "summary.json").read_text())["runs"][0]
    fs = d["failed_solves"]
    assert len(fs) == d["cut_steps"] > 0
    assert d["failed_iterations"] == sum(f["iterations"] for f in fs) > 0
    assert all(1 <= f["step"] <= d["steps"] + 1 and f["size"] > 0 for f in fs)
    assert all(3 < len(f["residuals"]) <= f["iterations"] + 1 for f in fs)   # diverging after 3, or stalled
    assert fs[-1]["reason"] == d["failure"]["reason"] and fs[-1]["step"] == d["steps"] + 1
    sizes = [f["size"] for f in fs if f["step"] == d["steps"] + 1]
    assert all(b == pytest.approx(a / 2, rel=1e-12) for a, b in zip(sizes, sizes[1:]))   # the bisection
