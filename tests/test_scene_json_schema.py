"""The JSON Schema of scene files (``skfem-granular schema``) and the
validator accept and reject the same scenes: every example scene of the
repository (docs, README, tests, literal scenes of notebooks and
benchmarks), sweep scenes included, and every malformed scene of
tests/test_scene.py's BAD list; the schema's errors name the key.

The validator of a scene is :func:`load_scene`; of a sweep scene (a list at
a key only a sweep expands) the sweep's expansion, which validates every run
with :func:`load_scene`."""
import ast
import json
import re
from pathlib import Path

import pytest

from skfem_granular.app import sweep as sweep_mod
from skfem_granular.scene import schema as scene_schema
from skfem_granular.scene.schema import SWEEP_KEYS, json_schema, load_scene

import test_scene

jsonschema = pytest.importorskip("jsonschema")

ROOT = Path(__file__).resolve().parent.parent
#: Checks that compare two values of one scene, or reject NaN: JSON Schema
#: cannot express them (json_schema's docstring, docs/scenes.md), so only the
#: validator rejects these BAD scenes.
VALIDATOR_ONLY = {
    json.dumps({"medium": {"name": "random", "cells": [4, 4], "angles": [10, float("nan")]}}):
        "NaN (JSON has no NaN; the schema's bounds cannot reject it)",
    json.dumps({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 0, "targets": [0.4, 0.2]}}):
        "targets increasing (compares two entries)",
    json.dumps({"loading": {"min_step": 0.1, "initial_step": 0.01}}):
        "min_step <= initial_step (compares two keys)"}


def _validator():
    """Draft 2020-12, with ``integer`` meaning a TOML integer: 2.0 is a float
    in TOML (and in the parsed dict), as the validator sees it."""
    v = jsonschema.Draft202012Validator
    tc = v.TYPE_CHECKER.redefine("integer", lambda c, x: isinstance(x, int) and not isinstance(x, bool))
    schema = json_schema()
    v.check_schema(schema)
    return jsonschema.validators.extend(v, type_checker=tc)(schema)


def _is_sweep(d) -> bool:
    """A list at a sweep-only key (medium.*, material.*: [loading] lists are
    a scene's own)."""
    for dotted in SWEEP_KEYS:
        table, key = dotted.split(".")
        t = d.get(table) if isinstance(d, dict) else None
        if table != "loading" and isinstance(t, dict) and isinstance(t.get(key), list):
            if dotted != "medium.cells" or any(isinstance(x, list) for x in t[key]):
                return True
    return False


def _validator_accepts(d) -> bool:
    try:
        sweep_mod.expand(d) if _is_sweep(d) else load_scene(d)
    except ValueError:
        return False
    return True


def _fenced_toml(text):
    return re.findall(r"```toml\n(.*?)```", text, flags=re.S)


def _literal_run_scene_dicts(path):
    """Scene dicts written out literally in ``run_scene({...})`` / ``sweep({...})`` calls."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", "")) in (
                "run_scene", "sweep") and node.args and isinstance(node.args[0], ast.Dict):
            try:
                out.append(ast.literal_eval(node.args[0]))
            except ValueError:
                pass                      # built from variables: not an example to copy
    return out


def example_scenes():
    import tomllib
    found = []
    for md in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for i, block in enumerate(_fenced_toml(md.read_text(encoding="utf-8"))):
            d = tomllib.loads(block)
            if set(d) & {"title", "material", "medium", "contact", "loading", "output"}:
                found.append((f"{md.name}#{i}", d))
    import test_interrupt
    found += [("test_scene.SCENE_TOML", tomllib.loads(test_scene.SCENE_TOML)),
              ("test_interrupt.SCENE", tomllib.loads(test_interrupt.SCENE))]
    for py in sorted([*(ROOT / "notebooks").glob("*.py"), *(ROOT / "benchmarks").glob("*.py")]):
        found += [(f"{py.name}#{i}", d) for i, d in enumerate(_literal_run_scene_dicts(py))]
    return found


EXAMPLES = example_scenes()


def test_sweep_keys_are_the_sweeps():
    assert SWEEP_KEYS == sweep_mod.SWEEP_KEYS


def test_examples_found():
    names = [n for n, _ in EXAMPLES]
    assert any(n.startswith("sweeps.md") for n in names) and any(n.startswith("scenes.md") for n in names)
    assert any(n.startswith("04_monotonic") for n in names) and len(EXAMPLES) >= 10
    assert any(_is_sweep(d) for _, d in EXAMPLES)          # docs/sweeps.md's seed list


@pytest.mark.parametrize("name,scene", EXAMPLES, ids=[n for n, _ in EXAMPLES])
def test_example_scenes_accepted_by_both(name, scene):
    assert _validator_accepts(scene), name
    errs = list(_validator().iter_errors(scene))
    assert not errs, [(e.json_path, e.message) for e in errs]


@pytest.mark.parametrize("scene,key", test_scene.BAD, ids=[k for _, k in test_scene.BAD])
def test_bad_scenes_rejected_by_both_naming_the_key(scene, key):
    assert not _validator_accepts(scene)
    errs = list(_validator().iter_errors(scene))
    if json.dumps(scene) in VALIDATOR_ONLY:
        assert not errs, (key, VALIDATOR_ONLY[json.dumps(scene)])        # if the schema learns it, drop the entry
        return
    assert errs, key
    err = jsonschema.exceptions.best_match(errs)
    where = f"{err.json_path} {err.message}"
    last = re.sub(r"\[\d+\]$", "", key).rsplit(".", 1)[-1]
    assert ("$." + key) in where or repr(last) in where or f"$.{key.rsplit('.', 1)[0]}.{last}" in where, \
        (key, where)


SAME = [
    # sweep scenes: lists at the sweep keys
    ({"medium": {"name": "random", "cells": [4, 4], "seed": [0, 1, 2]}}, True),
    ({"medium": {"name": "random", "cells": [[4, 4], [8, 8]]}}, True),
    ({"medium": {"name": ["medium1", "medium2"]}}, True),
    ({"material": {"E": [1e5, 2e5], "nu": [0.1, 0.2], "friction": [0.3, 0.5]}}, True),
    ({"medium": {"name": "random", "cells": [4, 4], "seed": []}}, False),
    ({"medium": {"name": "random", "cells": [4, 4], "seed": [0, -1]}}, False),
    ({"material": {"nu": [0.1, 0.5]}}, False),
    ({"medium": {"subdivide": [1, 2]}}, False),
    # no path: the default loading (pure shear) overlaid; no law: yield-cone
    ({"loading": {"alpha": 45}}, True),
    ({"loading": {"alpha": [0, 45], "sigma0": 2.0}}, True),
    ({"loading": {"alpha": 45, "amplitudes": [0.1]}}, False),
    ({"contact": {"substeps": 4}}, True),
    ({"contact": {"springs": 400}}, False),
    # integers are TOML integers
    ({"medium": {"subdivide": 2.0}}, False),
    ({"medium": {"subdivide": 2}}, True),
    ({"loading": {"max_steps": 10.0}}, False),
    # cross-key checks the schema carries
    ({"medium": {"name": "random", "cells": [4, 4], "rule": "uniform", "angles": [10]}}, False),
    ({"medium": {"name": "medium1", "seed": 3}}, False),
    ({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 0, "control": "strain", "targets": [0.2]}}, False),
    ({"loading": {"path": "pure-shear", "sigma0": 1, "alpha": 0, "to_failure": False, "targets": [0.2]}}, True),
    ({"material": {"friction": 0.0}}, False),
]


@pytest.mark.parametrize("scene,ok", SAME, ids=[json.dumps(d) for d, _ in SAME])
def test_schema_and_validator_agree(scene, ok):
    assert _validator_accepts(scene) is ok
    assert (not list(_validator().iter_errors(scene))) is ok


def test_docs_table_lists_every_law():
    row = next(line for line in scene_schema.schema_markdown().splitlines() if line.startswith("| `law`"))
    assert "'yield-cone' \\| 'mdr'" in row
