"""The command line: help, the contact job (main job until the FE driver
lands), the array figures, and clean errors on bad arguments."""
import json
import subprocess
import sys

import pytest

from skfem_granular.app.cli import main


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("contact", "arrays", "scm", "schema"):
        assert cmd in out


def test_contact_job_writes_figure_and_deviations(tmp_path, capsys):
    assert main(["contact", "--out", str(tmp_path), "--springs", "400"]) in (0, None)
    out = capsys.readouterr().out
    png = tmp_path / "contact_verification.png"
    assert png.exists() and png.stat().st_size > 10000
    assert "wrote" in out and "kgf" in out


def test_contact_figure_deviations():
    import tempfile, os
    from skfem_granular.figures.contact import verification_figure
    with tempfile.TemporaryDirectory() as d:
        res = verification_figure(os.path.join(d, "f.png"), law_options={"springs": 400})
    c = res["cases"]
    # case 1 (constant N, Masing loop): yield-cone exact, mdr to its
    # discretisation (1.7e-6 at 400 springs, ∝ 1/springs²)
    assert c["1"]["yield-cone_vs_closed"] < 1e-12
    assert c["1"]["mdr_vs_closed"] < 1e-5
    # cases 3–5 agree between the laws to mdr's discretisation
    for k in ("3", "4", "5"):
        assert c[k]["yield-cone_vs_mdr"] < 1e-5
    # case 2: a loop in the first cycle only
    assert c["2"]["loop_first_cycle"] > 0.1 and c["2"]["loop_last_cycle"] < 1e-12


@pytest.mark.parametrize("args", [["contact", "--springs", "1"], ["contact", "--substeps", "x"], ["nope"]])
def test_bad_arguments_exit_2_without_traceback(args):
    p = subprocess.run([sys.executable, "-m", "skfem_granular", *args], capture_output=True, text=True)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr


def test_arrays_and_scm_figures(tmp_path):
    assert main(["arrays", "--out", str(tmp_path)]) in (0, None)
    assert main(["scm", "--out", str(tmp_path)]) in (0, None)
    assert len(list(tmp_path.glob("*.png"))) >= 6


def test_run_default_scene(tmp_path, capsys):
    """The main job: the built-in default scene prints τ_f/σ0 and where it wrote."""
    assert main(["run", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "pure-shear_s1_a0" in out and "wrote" in out
    s = json.loads((tmp_path / "summary.json").read_text())
    assert 0.44 <= s["runs"][0]["failure"]["ratio"] <= 0.48


def test_run_bad_scene_file_exits_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[medium]\nname = "medium9"\n')
    proc = subprocess.run([sys.executable, "-m", "skfem_granular", "run", str(p), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "medium.name" in proc.stderr and "Traceback" not in proc.stderr


def test_schema_prints_json_schema_and_text(capsys):
    """`skfem-granular schema`: the JSON Schema of scene files (every load
    path a tag of the loading union, the media of meshes/ an enum); --text:
    the key table of scene.schema_text()."""
    from skfem_granular.scene.schema import path_names, media_names, schema_text
    assert main(["schema"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["$schema"].endswith("2020-12/schema") and d["additionalProperties"] is False
    tags = d["properties"]["loading"]["discriminator"]["mapping"]
    assert sorted(tags) == sorted(path_names())
    name = d["$defs"]["MediumTable"]["properties"]["name"]       # a name, or a list of names (sweeps)
    assert name["anyOf"][0]["enum"] == name["anyOf"][1]["items"]["enum"] == list(media_names())
    assert main(["schema", "--text"]) == 0
    assert capsys.readouterr().out.strip() == schema_text().strip()


def test_run_unwritable_out_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    """A read-only or full output directory: one line naming it and the OS
    reason, exit 2 (as for one that cannot be created), no traceback.  The
    OSError is injected where summary.json is written (the tests run as root,
    for whom chmod does not make a directory read-only)."""
    import errno
    from skfem_granular.app import run as run_mod

    def refuse(path, summary):
        raise OSError(errno.EROFS, "Read-only file system", str(path))

    monkeypatch.setattr(run_mod, "write_summary", refuse)
    out = tmp_path / "ro"
    assert main(["run", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out) in err[0] and "Read-only file system" in err[0]


def test_run_refuses_a_mesh_too_large_before_building_it(tmp_path, monkeypatch, capsys):
    """cells = [1000, 1000]: refused in well under 2 s, before any mesh is
    built, with the estimate and the limit, naming medium.cells and
    medium.subdivide; exit 2."""
    import time
    from skfem_granular.app import run as run_mod
    from skfem_granular.fe import media

    monkeypatch.setattr(media, "available_memory", lambda: 16 * 2**30)
    monkeypatch.setattr(run_mod, "build_mesh", lambda *a, **k: pytest.fail("a mesh was built"))
    monkeypatch.setattr(run_mod, "_medium", lambda *a, **k: pytest.fail("a medium was generated"))
    p = tmp_path / "big.toml"
    p.write_text('[medium]\nname = "random"\ncells = [1000, 1000]\n')
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main(["run", str(p), "--out", str(tmp_path / "o")])
    assert time.perf_counter() - t0 < 2.0 and e.value.code == 2
    err = capsys.readouterr().err
    assert "medium.cells = [1000, 1000]" in err and "medium.subdivide = 1" in err
    assert "16.0 GiB available" in err and "GiB of memory" in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_memory_estimate_is_above_the_measured_peaks():
    """The estimate errs high against the peak RSS measured with SuperLU
    (isotropic runs on random media; fe.media._MEM_BASE), and the default
    scene passes on any machine with 1 GiB free."""
    from skfem_granular.fe.media import check_mesh_memory, run_memory_estimate
    for n, mb in ((32, 269), (64, 462), (96, 839), (128, 1422)):
        assert mb * 2**20 * 0.85 < run_memory_estimate(n * n) < 1.3 * mb * 2**20 + 2**28
    assert check_mesh_memory((4, 4), 1, available=2**30) < 2**30
    with pytest.raises(ValueError, match=r"medium\.cells = \[64, 64\] with medium\.subdivide = 4"):
        check_mesh_memory((64, 64), 4, available=2**30)


def test_closed_pipe_is_not_a_traceback():
    """``skfem-granular schema | head -c 10``: the reader closes the pipe after
    10 bytes of a 70 kB schema; the command stops quietly with 141 (128 +
    SIGPIPE), not a BrokenPipeError traceback."""
    p = subprocess.Popen([sys.executable, "-m", "skfem_granular", "schema"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    head = p.stdout.read(10)
    p.stdout.close()
    err = p.stderr.read().decode()
    rc = p.wait(timeout=60)
    assert head.startswith(b"{")
    assert "Traceback" not in err and "BrokenPipe" not in err
    assert rc == 141
