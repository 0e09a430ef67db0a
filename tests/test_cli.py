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
