"""Output writers: history CSV readable mid-run, PVD/VTU collections that
ParaView (and meshio) can read, strict-JSON summaries, the Fig. 50 plot."""
import io
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from skfem_granular.loading.history import HISTORY_COLUMNS, HISTORY_UNITS
from skfem_granular.io.results import (HistoryWriter, clear_run_dir, to_jsonable,
                                       units_path, write_summary)
from skfem_granular.io.vtk import PVDWriter
from skfem_granular.io.progress import Progress, print_progress
from skfem_granular.figures.aggregate import plot_shear_curves


def _read_history(path):
    return np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True, encoding="utf-8"))


def test_history_readable_while_open(tmp_path):
    p = tmp_path / "run" / "history.csv"
    with HistoryWriter(p, columns=HISTORY_COLUMNS, units=HISTORY_UNITS) as w:
        first = p.read_text(encoding="utf-8").splitlines()
        assert first == [",".join(HISTORY_COLUMNS)]          # no comment line: the names, then rows
        units = json.loads(units_path(p).read_text(encoding="utf-8"))
        assert units_path(p).name == "history_units.json" and units["file"] == "history.csv"
        assert list(units["columns"]) == list(HISTORY_COLUMNS)
        assert units["columns"]["sxx"]["unit"] == "kgf/cm²" and "tension" in units["columns"]["sxx"]["sign"]
        for k in range(3):
            row = {c: 0.1 * k + i for i, c in enumerate(HISTORY_COLUMNS)}
            row["step"] = k
            w.write(row)
            # simulate an interruption: read the file while the writer is open
            a = _read_history(p)
            assert a.shape == (k + 1,)
            assert a["step"][-1] == k
            assert a["gamma"][-1] == pytest.approx(0.1 * k + HISTORY_COLUMNS.index("gamma"))
        w.write({"step": 3, "sigma1": np.float64(1.25), "slid_fraction": np.float32(0.5)})
    a = _read_history(p)
    assert a.shape == (4,) and np.isnan(a["sxx"][-1]) and a["sigma1"][-1] == 1.25
    assert w.rows == 4 and w.closed
    with pytest.raises(ValueError):
        w.write({"step": 4})


def test_history_rejects_unknown_columns(tmp_path):
    with HistoryWriter(tmp_path / "h.csv", columns=("step", "tau")) as w:
        with pytest.raises(ValueError, match="gama"):
            w.write({"step": 0, "gama": 1.0})
    with pytest.raises(ValueError):
        HistoryWriter(tmp_path / "h2.csv", columns=("a", "a"))
    assert not units_path(tmp_path / "h.csv").exists()     # other columns: no default sidecar
    with pytest.raises(ValueError, match="tau"):
        HistoryWriter(tmp_path / "h3.csv", columns=("step", "tau"), units={"step": "-"})
    with pytest.raises(TypeError):
        HistoryWriter(tmp_path / "h4.csv", columns=("step",), units="# units: none")


def test_history_reads_with_plain_pandas(tmp_path):
    """pandas.read_csv(path) with no options: the columns by name, numbers as
    numbers (step an integer), nan for a missing value."""
    pd = pytest.importorskip("pandas")
    p = tmp_path / "history.csv"
    cols = ("step", "tau", "sxx", "slid_fraction")
    units = {"step": "step number", "tau": {"unit": "kgf/cm²", "sign": ""}, "sxx": {"unit": "kgf/cm²"},
             "slid_fraction": {"unit": "-"}}
    with HistoryWriter(p, columns=cols, units=units) as w:
        w.write({"step": 0, "tau": 0.0, "sxx": -1.0, "slid_fraction": 0.0})
        w.write({"step": 1, "tau": 0.05, "sxx": -1.05})
    df = pd.read_csv(p)
    assert list(df.columns) == list(cols) and len(df) == 2
    assert df["step"].dtype.kind == "i" and all(df[c].dtype.kind == "f" for c in cols[1:])
    assert df["sxx"].tolist() == [-1.0, -1.05] and np.isnan(df["slid_fraction"][1])
    side = json.loads((tmp_path / "history_units.json").read_text(encoding="utf-8"))["columns"]
    assert side["step"] == {"description": "step number"} and side["tau"]["unit"] == "kgf/cm²"
    assert set(HISTORY_UNITS) == set(HISTORY_COLUMNS)


def test_clear_run_dir_removes_only_the_package_files(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    ours = ["history.csv", "history_units.json", "solution.pvd", "solution_00000.vtu", "solution_00013.vtu",
            "solution_123456.vtu", "stress_map.png", ".solution_00004.vtu.tmp.vtu", ".solution.pvd.abc.tmp"]
    theirs = ["notes.txt", "solution_notes.vtu", "my_history.csv", "history.csv.bak", "other.pvd",
              "figure.png", "solution.pvd.orig"]
    for n in ours + theirs:
        (d / n).write_text("x")
    (d / "sub").mkdir()
    (d / "sub" / "history.csv").write_text("x")
    removed = clear_run_dir(d)
    assert sorted(p.name for p in removed) == sorted(ours)
    assert sorted(p.name for p in d.iterdir()) == sorted(theirs + ["sub"])
    assert (d / "sub" / "history.csv").exists()
    assert clear_run_dir(tmp_path / "missing") == []


def _quad8_mesh():
    # two quad8 elements side by side on [0, 2] × [0, 1]
    pts = np.array([[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1],
                    [0.5, 0], [1.5, 0], [0.5, 1], [1.5, 1], [0, 0.5], [1, 0.5], [2, 0.5]], float)
    cells = np.array([[0, 1, 4, 3, 6, 11, 8, 10],
                      [1, 2, 5, 4, 7, 12, 9, 11]])
    return pts, cells


def test_pvd_and_vtu(tmp_path):
    import meshio

    pts, cells = _quad8_mesh()
    w = PVDWriter(tmp_path / "vtu", "medium2")
    for k in range(3):
        cd = {"beta": np.array([30.0, 60.0]),
              "sigma_element": np.full((2, 3), float(k)),
              "normal_forces": np.array([[1.0, 2.0], [3.0, 4.0]]),
              "slip": np.array([k > 0, False]), "open": np.array([False, k > 1])}
        pd = {"displacement": np.full((len(pts), 2), 1e-5 * k)}
        w.add(0.1 * k, pts, cells, cell_data=cd, point_data=pd)
        # valid after every step, as if interrupted here
        root = ET.parse(w.pvd_path).getroot()
        ds = root.findall("./Collection/DataSet")
        assert root.get("type") == "Collection" and len(ds) == k + 1
        for d in ds:
            assert (w.dir / d.get("file")).exists()
    w.close()
    ds = ET.parse(w.pvd_path).getroot().findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in ds] == [0.0, 0.1, 0.2]
    m = meshio.read(w.dir / ds[2].get("file"))
    assert m.cells[0].type == "quad8" and m.cells[0].data.shape == (2, 8)
    np.testing.assert_array_equal(m.cell_data["beta"][0], [30.0, 60.0])
    np.testing.assert_array_equal(m.cell_data["sigma_element"][0], np.full((2, 3), 2.0))
    np.testing.assert_array_equal(m.cell_data["open"][0], [0, 1])
    assert m.point_data["displacement"].shape == (len(pts), 3)
    np.testing.assert_allclose(m.point_data["displacement"][:, :2], 2e-5)
    # no temporary files left behind
    assert not [p for p in w.dir.iterdir() if p.name.endswith(".tmp") or ".tmp." in p.name]


def test_pvd_quad_cells_and_bad_shapes(tmp_path):
    import meshio

    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    w = PVDWriter(tmp_path, "q", cell_type="quad")
    w.add(0, pts, np.array([[0, 1, 2, 3]]), cell_data={"beta": np.array([45.0])})
    assert meshio.read(tmp_path / "q_00000.vtu").cells[0].type == "quad"
    with pytest.raises(ValueError, match="beta"):
        w.add(1, pts, np.array([[0, 1, 2, 3]]), cell_data={"beta": np.array([45.0, 1.0])})
    with pytest.raises(ValueError):
        w.add(1, pts, np.array([[0, 1, 2, 7]]))


def test_summary_round_trip(tmp_path):
    summary = {
        "scene": {"title": "t"},
        "runs": [{"label": "pure-shear_s1_a0", "sigma0": np.float64(1.0),
                  "failure": {"tau": np.float32(0.448), "ratio": np.float64(0.448),
                              "gamma": 1.6e-4, "slid_fraction": np.float64(0.2),
                              "opened": np.int64(3)},
                  "history": np.array([[0.0, 1.0], [2.0, 3.0]]),
                  "converged": np.bool_(True), "wall_time_s": 1.5, "steps": np.int32(42),
                  "newton_iterations": 120, "max_residual": float("nan")},
                 {"label": "isotropic_t3-5", "failure": None}],
    }
    p = tmp_path / "out" / "summary.json"
    write_summary(p, summary)
    d = json.loads(p.read_text(encoding="utf-8"))
    r = d["runs"][0]
    assert r["failure"]["tau"] == pytest.approx(0.448, rel=1e-6)
    assert r["failure"]["opened"] == 3 and r["steps"] == 42 and r["converged"] is True
    assert r["history"] == [[0.0, 1.0], [2.0, 3.0]]
    assert r["max_residual"] is None  # strict JSON: NaN → null
    assert d["runs"][1]["failure"] is None
    # atomic: rewriting leaves one file, no temporaries
    write_summary(p, {"runs": []})
    assert json.loads(p.read_text()) == {"runs": []}
    assert [q.name for q in p.parent.iterdir()] == ["summary.json"]
    with pytest.raises(TypeError):
        to_jsonable(object())


def test_summary_accepts_scene(tmp_path):
    from skfem_granular.scene.schema import default_scene
    s = default_scene()
    write_summary(tmp_path / "s.json", {"scene": s.to_dict(), "runs": [r.to_dict() for r in s.runs()]})
    d = json.loads((tmp_path / "s.json").read_text(encoding="utf-8"))
    assert d["runs"][0]["label"] == "pure-shear_s1_a0"
    assert d["scene"]["material"]["E"] == 295182.0


def test_plot_shear_curves(tmp_path):
    g = np.linspace(0, 1.6e-4, 30)
    runs = [{"label": f"α = {a}°", "gamma": g, "q": 0.9 * (1 - np.exp(-g / (4e-5 + 1e-6 * a))),
             "failure": {"gamma": 1.6e-4, "tau": 0.448}} for a in (0, 22.5, 45)]
    runs.append({"label": "no failure", "gamma": g, "q": 0.5 * g / g[-1]})
    p = plot_shear_curves(tmp_path / "fig" / "shear.png", runs, title="medium 2")
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    with pytest.raises(ValueError):
        plot_shear_curves(tmp_path / "bad.png", [{"label": "x", "gamma": g, "q": g[:-1]}])


def test_progress_lines():
    buf = io.StringIO()
    p = Progress("run", every=5, stream=buf)
    printed = [p.update(k, tau=0.1 * k) for k in range(1, 11)]
    assert printed.count(True) == 2
    p.done("failed", tau=0.448)
    lines = buf.getvalue().splitlines()
    assert len(lines) == 3 and lines[0].startswith("[run] step 5 tau=0.5")
    assert "after 10 steps" in lines[-1]
    buf = io.StringIO()
    print_progress("x", 3, stream=buf, gamma=1e-4)
    assert buf.getvalue().startswith("[x] step 3 gamma=0.0001")
    with pytest.raises(ValueError):
        Progress(every=0)
