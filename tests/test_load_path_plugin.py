"""A load path is one module: keys, runner (here under strain control, on the
one core's legs), summary fields and PVD clock, registered in one call — the
scene, the runner, summary.json and the VTU series pick it up with no other
change (report Ch. 8: the biaxial path mirrored, σ1 = σ0 held and σ2 lowered)."""
import json
import xml.etree.ElementTree as ET
from typing import Literal

import numpy as np
import pytest
from pydantic import Field

from skfem_granular.app.run import run_scene
from skfem_granular.io.vtk import LoadClock, gamma_of_row
from skfem_granular.loading import registry
from skfem_granular.loading.axes import principal_to_fe
from skfem_granular.loading.legs import shear_under_strain


class ExtensionLoading(registry.Controlled):
    path: Literal["demo-extension"] = "demo-extension"
    sigma0: registry.Sigma0 = Field(description="σ1, held, kgf/cm²")
    alpha: registry.Alpha = Field([0.0], description="angle of σ1 from the vertical, degrees")


def _run(ctx):
    r, ld = ctx.run, ctx.run.loading
    # σ⁰(λ) = σ0 isotropic + λ·(Δσ2 = −1): σ1 held, σ2 lowered; τ = (σ1 − σ2)/2 = λ/2
    h, gmax, fail = shear_under_strain(ctx.solver, r.sigma0, r.alpha, ctx.ctl, principal_to_fe(0.0, -1.0, r.alpha),
                                       lambda lam: 0.5 * lam, gamma_max=ld.gamma_max, on_step=ctx.on_step,
                                       label="demo-extension")
    h.failure = fail
    return h


def _summary(ctx, res, hist):
    return dict(peak_tau_ratio=float(hist["tau"].max() / ctx.run.sigma0))


@pytest.fixture
def extension_path():
    registry.register(registry.LoadPath(ExtensionLoading, _run, summary_fields=("peak_tau_ratio",), summary=_summary,
                                        clock=lambda run: LoadClock(gamma_of_row, 1e-4), omit_default=("alpha",)))
    yield
    registry.unregister("demo-extension")


def test_a_strain_controlled_path_with_a_clock_plugs_in_by_one_entry(extension_path, tmp_path):
    scene = {"medium": {"name": "medium2"},
             "loading": {"path": "demo-extension", "sigma0": 1.0, "control": "strain", "gamma_max": 3e-4},
             "output": {"vtu": True, "every": 1, "plots": False}}
    summary, hists = run_scene(scene, out=tmp_path)
    e = summary["runs"][0]
    assert e["label"] == "demo-extension_s1"
    assert e["linear_solver"] == "splu"
    h = hists[e["label"]]
    # σ1 held at σ0, σ2 lowered: τ = (σ1 − σ2)/2 and the mean stress falls with it
    np.testing.assert_allclose(h["sigma1"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(h["tau"], 0.5 * (h["sigma1"] - h["sigma2"]), rtol=1e-12)
    assert h["gamma"][-1] == pytest.approx(3e-4, rel=1e-9)          # landed on gamma_max
    assert e["peak_tau_ratio"] == pytest.approx(h["tau"].max(), rel=1e-12)
    assert e["max_residual"] < 1e-8
    # the path's own clock: PVD time = accumulated |Δγ| / 1e-4 of the written
    # steps, from step 0 (the isotropic start, γ = 0)
    pvd = ET.parse(tmp_path / e["label"] / "solution.pvd").getroot()
    times = [float(d.get("timestep")) for d in pvd.iter("DataSet")]
    assert len(times) == e["steps"] + 1
    np.testing.assert_allclose(times, np.cumsum(np.abs(np.diff(np.r_[0.0, 0.0, h["gamma"]]))) / 1e-4,
                               rtol=1e-9, atol=1e-9)
    assert json.loads((tmp_path / "summary.json").read_text())["runs"][0]["peak_tau_ratio"] == e["peak_tau_ratio"]
