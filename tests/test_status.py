"""The status of a run in summary.json: "ok" when it reached what its scene
asked (the last target, failure when sent to failure, ...), "stopped" with
its reason when it ended early (app/run.py run_one, loading.registry.reached).

Random 2 × 2 media (about 1 s a run): pure shear at σ0 = 1 kgf/cm² fails near
τ/σ0 = 0.45 there.
"""
import json

import pytest

from skfem_granular.app.run import run_scene
from skfem_granular.loading import registry


def scene(**loading):
    return {"medium": {"name": "random", "cells": [2, 2], "rule": "list", "seed": 0},
            "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0, **loading},
            "output": {"plots": False, "vtu": False}}


def test_a_run_that_stops_before_its_last_target_is_stopped(tmp_path):
    summary, _ = run_scene(scene(to_failure=False, targets=[0.3, 0.9]), out=tmp_path)
    e = summary["runs"][0]
    assert e["status"] == "stopped"
    assert e["reason"].startswith("step below min_step at λ = ") and e["reason"] == e["message"]
    assert e["failure"] is None                                  # not sent to failure: no failure record
    on_disk = json.loads((tmp_path / "summary.json").read_text())["runs"][0]
    assert (on_disk["status"], on_disk["reason"]) == ("stopped", e["reason"])


@pytest.mark.parametrize("loading,status,reason", [
    (dict(to_failure=False, targets=[0.1, 0.2]), "ok", None),    # the last target reached
    (dict(), "ok", None),                                         # to failure: the limit load bracketed
    (dict(max_steps=3), "stopped", "stopped: max_steps = 3 reached"),
    (dict(to_failure=False, targets=[0.3], max_steps=2), "stopped", "stopped: max_steps = 2 reached"),
])
def test_status_under_stress_control(loading, status, reason):
    e = run_scene(scene(**loading))[0]["runs"][0]
    assert (e["status"], e["reason"]) == (status, reason)
    if loading == {}:
        assert e["failure"]["bracket"][0] > 0 and e["message"].startswith("limit load bracketed")


def test_outcome_is_the_registry_entry_s():
    """Every built-in path uses the one default but anisotropic-moduli, which
    brings its own: it is "stopped" when a probe of the tangent did not
    converge even if the consolidation reached its state."""
    own = {k for k, p in registry.REGISTRY.items() if p.outcome is not registry.reached}
    assert own == {"anisotropic-moduli"}
    outcome = registry.REGISTRY["anisotropic-moduli"].outcome

    class Probed:
        message = ""
        moduli = {"elastic": {}, "loading": {}}

    assert outcome(None, Probed) == ("ok", None)
    Probed.moduli = {"elastic": {}, "loading": None}
    assert outcome(None, Probed) == ("stopped", "a probe did not converge")
    Probed.message = "anisotropic-moduli: step below min_step"
    assert outcome(None, Probed) == ("stopped", Probed.message)

    class Run:                       # what reached() reads: the loading table and the history
        class loading:
            control = "strain"

    class Res:
        message = ""
        failure = {"reason": "path followed to its end"}

    ctx = registry.PathContext(run=Run, solver=None, ctl=None, on_step=None, mesh=None)
    assert registry.reached(ctx, Res) == ("ok", None)
    Res.message = "pure-shear: step below min_step at γ = 0.001"
    assert registry.reached(ctx, Res) == ("stopped", Res.message)
    Run.loading.control, Run.loading.to_failure = "stress", True
    Res.failure, Res.message = None, "stopped: max_steps = 9 reached"
    assert registry.reached(ctx, Res) == ("stopped", Res.message)
    Res.failure = {"bracket": [0.0, 0.01]}                       # no step converged: no limit load
    assert registry.reached(ctx, Res)[0] == "stopped"
    Res.failure = {"bracket": [0.44, 0.45]}
    assert registry.reached(ctx, Res) == ("ok", None)
