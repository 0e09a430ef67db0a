"""Scenes: defaults, TOML round trip, errors that name the key, expansion of
list-valued alpha and sigma0 into runs."""
import json

import pytest

from skfem_granular.materials import QUARTZ_1964, QUARTZ_TABLE3
from skfem_granular.scene.schema import (DEFAULT_SCENE, default_scene, load_scene, loads_scene, path_names, schema_text)


def test_default_scene():
    s = default_scene()
    assert s.material.resolve() == QUARTZ_1964 and s.material.name == "QUARTZ_1964"
    assert s.medium.name == "medium2" and s.medium.cells == (4, 4)
    assert s.medium.integration == "reduced" and s.medium.quadrature_order == 2
    assert s.contact.law == "yield-cone" and s.contact.options == {}
    ld = s.loading
    assert ld.path == "pure-shear" and ld.sigma0 == [1.0] and ld.alpha == [0.0]
    assert ld.to_failure is True and ld.tol == 1e-8 and ld.failure_resolution == 1e-3
    assert s.output.dir == "out" and s.output.vtu is False
    runs = s.runs()
    assert [r.label for r in runs] == ["pure-shear_s1_a0"]
    assert runs[0].sigma0 == 1.0 and runs[0].alpha == 0.0
    # the dict is not modified by loading it
    assert DEFAULT_SCENE["loading"]["sigma0"] == 1.0


def test_missing_tables_use_defaults():
    s = load_scene({"output": {"dir": "elsewhere"}})
    assert s.medium.name == "medium2" and s.loading.sigma0 == [1.0]
    assert s.output.dir == "elsewhere"
    # [loading] without path overlays the default loading
    s = load_scene({"loading": {"alpha": [0, 45]}})
    assert s.loading.path == "pure-shear" and s.loading.sigma0 == [1.0]
    assert s.loading.alpha == [0.0, 45.0]


SCENE_TOML = """
title = "Fig. 50, media 1"

[material]
E = 295182.0
nu = 0.15
friction = 0.5

[medium]
name = "random"
cells = [6, 3]
seed = 7
angles = [10, 20.5, 80]
subdivide = 2
integration = "full"

[contact]
law = "mdr"
springs = 300
substeps = 4

[loading]
path = "pure-shear"
sigma0 = [0.5, 1.0, 2.0]
alpha = [0, 22.5, 45, 67.5, 90]
to_failure = true
targets = [0.2, 0.4]
max_step = 0.02

[output]
dir = "results"
vtu = true
every = 5
"""


def test_toml_file_round_trip(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text(SCENE_TOML, encoding="utf-8")
    s = load_scene(p)
    assert s.source == str(p) and s.title == "Fig. 50, media 1"
    assert s.medium.name == "random" and s.medium.cells == (6, 3) and s.medium.seed == 7
    assert s.medium.angles == (10.0, 20.5, 80.0) and s.medium.rule == "list"
    assert s.medium.subdivide == 2 and s.medium.quadrature_order == 3
    assert s.contact.law == "mdr" and s.contact.options == {"springs": 300, "substeps": 4}
    assert s.loading.targets == [0.2, 0.4] and s.loading.max_step == 0.02
    assert s.output.vtu and s.output.every == 5 and s.output.dir == "results"
    assert len(s.runs()) == 15
    assert load_scene(str(p)) == s
    # to_dict is a valid scene that loads back equal
    assert load_scene(s.to_dict()) == s
    # and survives TOML itself (written by hand: no TOML writer in the stdlib)
    assert loads_scene(_to_toml(s.to_dict())) == s


def _to_toml(d):
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        return "[" + ", ".join(val(x) for x in v) + "]"
    out = [f"{k} = {val(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, t in d.items():
        if isinstance(t, dict):
            out.append(f"[{k}]")
            out += [f"{kk} = {val(vv)}" for kk, vv in t.items()]
    return "\n".join(out) + "\n"


def test_material_preset_and_override():
    s = load_scene({"material": {"preset": "QUARTZ_TABLE3"}})
    assert s.material.resolve() == QUARTZ_TABLE3
    s = load_scene({"material": {"friction": 0.3}})
    assert s.material.E == QUARTZ_1964.E and s.material.friction == 0.3 and s.material.name == "custom"


def test_expansion_alpha_times_sigma0():
    s = load_scene({"loading": {"path": "pure-shear", "sigma0": [0.5, 1, 2],
                                "alpha": [0, 22.5, 45, 67.5, 90]}})
    runs = s.runs()
    assert len(runs) == 15
    assert [(r.sigma0, r.alpha) for r in runs[:6]] == [
        (0.5, 0.0), (0.5, 22.5), (0.5, 45.0), (0.5, 67.5), (0.5, 90.0), (1.0, 0.0)]
    labels = [r.label for r in runs]
    assert len(set(labels)) == 15
    assert "pure-shear_s1_a22.5" in labels and "pure-shear_s0.5_a67.5" in labels
    r = runs[7]
    assert r.loading.sigma0 == [r.sigma0] and r.loading.alpha == [r.alpha]
    assert r.index == 7 and r.to_dict()["label"] == r.label


def test_isotropic_runs():
    s = load_scene({"loading": {"path": "isotropic", "targets": [3, 5]}, "medium": {"name": "medium1"}})
    runs = s.runs()
    assert len(runs) == 1 and runs[0].label == "isotropic_t3-5"
    assert runs[0].sigma0 is None and s.loading.targets == [3.0, 5.0]
    assert "to_failure" not in type(s.loading).model_fields      # isotropic never fails


def test_schema_text_lists_every_path():
    t = schema_text()
    for path in path_names():
        assert repr(path) in t
    for key in ("failure_resolution", "subdivide", "springs", "stress_map"):
        assert key in t


BAD = [
    ({"loading": {"path": "pure-shear", "sigma0": 1, "alfa": 0}}, "loading.alfa"),
    ({"materials": {}}, "materials"),
    ({"material": {"E": -3.0}}, "material.E"),
    ({"material": {"E": "stiff"}}, "material.E"),
    ({"material": {"nu": 0.5}}, "material.nu"),
    ({"material": {"friction": -0.1}}, "material.friction"),
    ({"material": {"friction": 0.0}}, "material.friction"),        # no frictional strength: refused
    ({"medium": {"subdivide": 2.0}}, "medium.subdivide"),          # a TOML float, not an integer
    ({"material": {"preset": "granite"}}, "material.preset"),
    ({"medium": {"name": "medium6"}}, "medium.name"),
    ({"medium": {"subdivide": 0}}, "medium.subdivide"),
    ({"medium": {"subdivide": 1.5}}, "medium.subdivide"),
    ({"medium": {"name": "random"}}, "medium.cells"),
    ({"medium": {"name": "random", "cells": [4]}}, "medium.cells"),
    ({"medium": {"name": "random", "cells": [4, 0]}}, "medium.cells[1]"),
    ({"medium": {"name": "random", "cells": [4, 4], "angles": [10, 190]}}, "medium.angles[1]"),
    ({"medium": {"name": "random", "cells": [4, 4], "angles": [10, float("nan")]}}, "medium.angles[1]"),
    ({"medium": {"name": "medium1", "cells": [4, 4]}}, "medium.cells"),
    ({"medium": {"integration": "exact"}}, "medium.integration"),
    ({"medium": {"L": 0}}, "medium.L"),
    ({"contact": {"law": "coulomb"}}, "contact.law"),
    ({"contact": {"law": "mdr", "springs": 1}}, "contact.springs"),
    ({"contact": {"law": "yield-cone", "springs": 100}}, "contact.springs"),
    ({"contact": {"substeps": 0}}, "contact.substeps"),
    ({"loading": {"path": "pure-shear", "sigma0": -1.0, "alpha": 0}}, "loading.sigma0"),
    ({"loading": {"path": "pure-shear", "sigma0": 0, "alpha": 0}}, "loading.sigma0"),
    ({"loading": {"path": "pure-shear", "sigma0": [1, 2, 1], "alpha": 0}}, "loading.sigma0"),
    ({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 180}}, "loading.alpha"),
    ({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": [0, -5]}}, "loading.alpha[1]"),
    ({"loading": {"path": "pure-shear", "alpha": 0}}, "loading.sigma0"),
    ({"loading": {"path": "pure-shear", "sigma0": 1}}, "loading.alpha"),
    ({"loading": {"path": "isotropic"}}, "loading.targets"),
    ({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 0, "targets": [0.4, 0.2]}}, "loading.targets"),
    ({"loading": {"path": "isotropic", "targets": [3, -5]}}, "loading.targets[1]"),
    ({"loading": {"path": "isotropic", "targets": [3], "alpha": 0}}, "loading.alpha"),
    ({"loading": {"path": "simple-shear"}}, "loading.path"),
    ({"loading": {"sigma0": 1, "alpha": 0, "path": "pure-shear", "targets": [0.5, 1.2]}},
     "loading.targets[1]"),
    ({"loading": {"to_failure": False}}, "loading.targets"),
    ({"loading": {"to_failure": "yes"}}, "loading.to_failure"),
    ({"loading": {"min_step": 0.1, "initial_step": 0.01}}, "loading.min_step"),
    ({"loading": {"max_steps": 0}}, "loading.max_steps"),
    ({"loading": {"tol": 0.0}}, "loading.tol"),
    ({"loading": {"max_iterations": True}}, "loading.max_iterations"),
    ({"loading": {"failure_resolution": 0.5}}, "loading.failure_resolution"),
    ({"loading": {"easy_iterations": 0}}, "loading.easy_iterations"),
    ({"output": {"every": 0}}, "output.every"),
    ({"output": {"vtu": 1}}, "output.vtu"),
    ({"output": {"dir": ""}}, "output.dir"),
    ({"output": {"format": "hdf5"}}, "output.format"),
    ({"loading": 3}, "loading"),
]


@pytest.mark.parametrize("scene,key", BAD, ids=[k for _, k in BAD])
def test_bad_scene_names_the_key(scene, key):
    with pytest.raises(ValueError) as e:
        load_scene(scene)
    assert key in str(e.value)


def test_unknown_key_lists_allowed():
    with pytest.raises(ValueError, match=r"unknown key 'loading.alfa' \(allowed: .*alpha"):
        load_scene({"loading": {"path": "pure-shear", "sigma0": 1, "alfa": 0}})


def test_empty_and_non_table(tmp_path):
    p = tmp_path / "empty.toml"
    p.write_text("  \n# only a comment\n", encoding="utf-8")
    with pytest.raises(ValueError, match="empty"):
        load_scene(p)
    with pytest.raises(ValueError, match="empty"):
        load_scene({})
    with pytest.raises(ValueError, match="table"):
        load_scene([1, 2])  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        load_scene(3)  # type: ignore[arg-type]


def test_syntax_error_names_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[loading]\nsigma0 = = 1\n", encoding="utf-8")
    with pytest.raises(ValueError) as e:
        load_scene(p)
    assert "broken.toml" in str(e.value) and "TOML" in str(e.value)


def test_files_must_be_toml_and_exist(tmp_path):
    p = tmp_path / "scene.py"
    p.write_text("import os\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"\.toml"):
        load_scene(p)
    with pytest.raises(ValueError, match="cannot read"):
        load_scene(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="not TOML text"):
        load_scene('[loading]\npath = "isotropic"\n')


def test_a_path_is_added_by_one_registry_entry():
    """A new path plugs in through one LoadPath: its keys model (defaults,
    ranges, checks), its runner and declared summary fields; the scene
    schema, schema_text and the JSON Schema pick it up."""
    from typing import Literal
    from pydantic import Field
    from skfem_granular.loading import registry as paths
    from skfem_granular.key_types import Stepping, integer
    from skfem_granular.scene.schema import json_schema

    class Demo(Stepping):
        path: Literal["demo-path"] = "demo-path"
        sigma0: paths.Sigma0 = Field(description="σ0")
        wiggles: integer(1, 1000) = Field(2, description="demo key")

    paths.register(paths.LoadPath(Demo, run=lambda ctx: None, expand=(("sigma0", "s"),)))
    try:
        s = load_scene({"loading": {"path": "demo-path", "sigma0": 1}})
        assert s.loading.wiggles == 2
        assert s.runs()[0].label == "demo-path_s1"
        assert load_scene(s.to_dict()) == s
        assert "'demo-path'" in schema_text() and "wiggles" in schema_text()
        assert "demo-path" in json.dumps(json_schema())
        with pytest.raises(ValueError, match=r"loading\.wiggles.*allowed: integer in \[1, 1000\]"):
            load_scene({"loading": {"path": "demo-path", "sigma0": 1, "wiggles": 0}})
        with pytest.raises(ValueError, match="loading.wiggles"):
            load_scene({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 45, "wiggles": 2}})
    finally:
        paths.unregister("demo-path")
    with pytest.raises(ValueError, match="loading.path"):
        load_scene({"loading": {"path": "demo-path", "sigma0": 1}})


def test_cyclic_shear_runs_one_path_per_amplitude():
    s = load_scene({"loading": {"path": "cyclic-shear", "sigma0": 1, "alpha": 45, "amplitudes": [0.2, 0.3]}})
    runs = s.runs()
    assert [r.label for r in runs] == ["cyclic-shear_s1_a45_tc0.2", "cyclic-shear_s1_a45_tc0.3"]
    assert runs[1].loading.amplitudes == [0.3] and runs[1].loading.cycles == 3
    assert load_scene(s.to_dict()) == s
    with pytest.raises(ValueError, match=r"loading\.amplitudes\[0\]"):
        load_scene({"loading": {"path": "cyclic-shear", "sigma0": 1, "alpha": 45, "amplitudes": [1.2]}})
    with pytest.raises(ValueError, match="loading.amplitude"):
        load_scene({"loading": {"path": "cyclic-isotropic", "sigma0": 1, "amplitude": 1.5}})
    with pytest.raises(ValueError, match="loading.ratios"):
        load_scene({"loading": {"path": "moduli", "sigma0": 1, "ratios": [0.5]}})


def test_media_are_discovered_from_the_meshes_dir(tmp_path, monkeypatch):
    """A mediumN.toml dropped into the media directory is usable at once;
    cells of a named medium are filled in from the file as [columns, rows]."""
    import shutil
    from skfem_granular.fe import media
    from skfem_granular.app.run import _medium
    for p in media.media_dir().glob("*.toml"):
        shutil.copy(p, tmp_path / p.name)
    (tmp_path / "medium9.toml").write_text(
        'name = "medium9"\nrows = [[0, 10, 20], [30, 40, 50]]\n', encoding="utf-8")
    from skfem_granular.scene.schema import schema_markdown
    doc = schema_markdown()
    monkeypatch.setattr(media, "_MEDIA_DIRS", (tmp_path,))
    assert schema_markdown() == doc          # docs/scenes.md holds: media are described by rule
    s = load_scene({"medium": {"name": "medium9"}})
    assert s.medium.cells == (3, 2) and (s.medium.n_cols, s.medium.n_rows) == (3, 2)
    assert _medium(s.medium).shape == (2, 3)
    from skfem_granular.scene.schema import json_schema
    assert "medium9" in json.dumps(json_schema()) and "'medium9'" in schema_text()
    with pytest.raises(ValueError, match=r"medium\.name.*allowed: .*'medium9'"):
        load_scene({"medium": {"name": "medium10"}})


def test_random_cells_are_columns_then_rows():
    """cells = [columns, rows]: a 3 × 2 random medium is 3 elements wide and
    2 high (media.random_medium takes (n_rows, n_cols))."""
    from skfem_granular.app.run import _medium
    s = load_scene({"medium": {"name": "random", "cells": [3, 2], "seed": 1}})
    med = _medium(s.medium)
    assert med.shape == (2, 3) and (med.n_rows, med.n_cols) == (2, 3)
    with pytest.raises(ValueError, match=r"medium\.angles.*multiple"):
        load_scene({"medium": {"name": "random", "cells": [3, 3], "rule": "balanced", "angles": [10, 20]}})


def test_errors_name_key_and_allowed_range():
    """Every problem is reported, one line each, as 'key: message (allowed: …)'."""
    from skfem_granular.key_types import SceneError
    with pytest.raises(SceneError) as e:
        load_scene({"material": {"nu": 0.7}, "output": {"every": 0}})
    lines = str(e.value).splitlines()
    assert lines[0].startswith("material.nu: ") and lines[0].endswith("(allowed: number in (-1, 0.5))")
    assert lines[1].startswith("output.every: ") and "(allowed: integer >= 1)" in lines[1]
    assert [p[0] for p in e.value.problems] == ["material.nu", "output.every"]


def test_defaults_have_one_source():
    """StepControl's defaults are the scene's (they used to disagree)."""
    from skfem_granular.key_types import Stepping
    from skfem_granular.loading import StepControl
    c, d = StepControl(), default_scene().loading
    for k in ("initial_step", "max_step", "min_step", "failure_resolution", "max_steps", "easy_iterations"):
        assert getattr(c, k) == getattr(d, k) == Stepping.model_fields[k].default
    assert StepControl.of(default_scene().loading.model_copy(update={"easy_iterations": 9})).easy_iterations == 9


def test_json_schema_accepts_scenes_and_rejects_bad_ones():
    """The JSON Schema (for editors) agrees with the validator on examples."""
    jsonschema = pytest.importorskip("jsonschema")
    from skfem_granular.scene.schema import json_schema
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    # integer = a TOML integer (subdivide = 2.0 is a TOML float)
    tc = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine(
        "integer", lambda c, x: isinstance(x, int) and not isinstance(x, bool))
    v = jsonschema.validators.extend(jsonschema.Draft202012Validator, type_checker=tc)(schema)
    good = [_toml_dict(SCENE_TOML), default_scene().to_dict(),
            {"loading": {"path": "moduli", "sigma0": 1, "ratios": [1, 2], "probe_sign": "unload"}}]
    for d in good:
        load_scene(d)
        assert not list(v.iter_errors(d)), d
    # checks comparing two values of a scene are the validator's alone (and
    # JSON has no NaN); the rest of the cross-key checks the schema carries
    # (a random medium needs cells, a named one takes none).  min_step > initial_step
    # without loading.path: the schema used to reject it only for the missing
    # path, which the validator fills in (tests/test_scene_json_schema.py)
    cross_key = [{"medium": {"name": "random", "cells": [4, 4], "angles": [10, float("nan")]}},
                 {"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 0, "targets": [0.4, 0.2]}},
                 {"loading": {"min_step": 0.1, "initial_step": 0.01}}]
    for d, _ in BAD:
        assert bool(list(v.iter_errors(d))) is (json.dumps(d) not in map(json.dumps, cross_key)), d


def _toml_dict(text):
    import tomllib
    return tomllib.loads(text)


def test_schema_markdown_is_docs_scenes_md():
    """docs/scenes.md carries the generated key tables verbatim."""
    from pathlib import Path
    from skfem_granular.scene.schema import schema_markdown
    doc = (Path(__file__).resolve().parent.parent / "docs" / "scenes.md").read_text(encoding="utf-8")
    begin, end = "<!-- BEGIN GENERATED: python -m skfem_granular.scene --markdown -->", "<!-- END GENERATED -->"
    assert doc[doc.index(begin) + len(begin):doc.index(end)].strip() == schema_markdown().strip()
