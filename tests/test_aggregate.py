"""The FE aggregate against the report's findings (Chapter 8) and first
principles: isotropy, failure ratio, first slip, scale invariance, element
stresses; scenes and outputs."""
import json

import numpy as np
import pytest

from skfem_granular.fe.newton import Solver
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import StepControl, pure_shear
from skfem_granular.fe.media import build_mesh, load_medium
from skfem_granular.app.run import run_scene

ALPHAS = [0, 22.5, 45, 67.5, 90]
MEDIA = ["medium1", "medium2", "medium3", "medium4"]


@pytest.fixture(scope="module")
def shear_runs():
    """Media 1–4, σ0 = 1 kgf/cm², pure shear to failure at the five α."""
    out = {}
    for med in MEDIA:
        s, h = run_scene({"medium": {"name": med},
                          "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": ALPHAS}})
        for e in s["runs"]:
            out[(med, e["parameters"]["alpha"])] = (e, h[e["label"]])
    return out


def secant_at(h, tau):
    g = np.interp(tau, np.concatenate([[0.0], h["tau"]]), np.concatenate([[0.0], h["gamma"]]))
    return 2 * tau / g                          # (σ1 − σ2)/γ


@pytest.mark.parametrize("med", MEDIA)
def test_isotropy_secant_modulus_across_alpha(shear_runs, med):
    """The user's check: at τ = 0.3σ0 the secant modulus (σ1 − σ2)/γ differs by
    at most 3 % across the five α (measured: 1.4 % medium 1 to 2.7 % medium 2)."""
    G = np.array([secant_at(shear_runs[(med, a)][1], 0.3) for a in ALPHAS])
    assert (G.max() - G.min()) / G.mean() <= 0.03, G


def test_failure_ratio_media_1_to_4(shear_runs):
    """The user's check: every τ_f/σ0 in [0.44, 0.48]; mean 0.448 ± 0.015."""
    r = np.array([shear_runs[k][0]["failure"]["ratio"] for k in shear_runs])
    assert len(r) == 20
    assert np.all((r >= 0.44) & (r <= 0.48)), r
    assert abs(r.mean() - 0.448) <= 0.015, r.mean()


def test_failure_is_bracketed_and_reported(shear_runs):
    for (med, a), (e, h) in shear_runs.items():
        f = e["failure"]
        lo, hi = f["bracket"]
        assert (hi - lo) <= 2e-3 * lo                 # 0.1 % resolution (last cut step)
        assert 0 < f["slid_fraction"] <= 1 and f["gamma"] > 0
        assert e["newton_iterations"] >= e["steps"] and e["max_residual"] < 1e-8
        first = np.array(e["element_first_slip"])
        assert np.any(first > 0)                       # some element slid, at a recorded step


def test_first_slip_near_uniform_stress_prediction(shear_runs):
    """The first element slides within 4 % of the lowest uniform-stress
    prediction f/(|sin θ| + f|cos θ|) over the medium's elements (stress
    non-uniformity between elements is a few percent, see below); the step
    at which it is detected brackets it from above."""
    for (med, a), (e, h) in shear_runs.items():
        pred = e["first_slip_uniform_prediction"]
        slid = h["slid_fraction"] > 0
        i = int(np.argmax(slid))
        tau_before = h["tau"][i - 1] if i > 0 else 0.0
        tau_at = h["tau"][i]
        assert tau_before <= pred * 1.04 and tau_at >= pred * 0.96, (med, a, tau_before, tau_at, pred)


def test_failure_ratio_is_scale_free():
    """Hertz–Mindlin has no stress scale: τ_f/σ0 at σ0 = 0.5, 1, 2 agree to the
    bracket resolution (they agree to round-off: steps scale with σ0)."""
    s, _ = run_scene({"loading": {"path": "pure-shear", "sigma0": [0.5, 1.0, 2.0], "alpha": 0}})
    r = np.array([e["failure"]["ratio"] for e in s["runs"]])
    assert np.ptp(r) <= 1e-3 * r.mean(), r
    g = np.array([e["failure"]["gamma"] for e in s["runs"]])
    # strains scale as σ0^{2/3}
    np.testing.assert_allclose(g / np.array([0.5, 1.0, 2.0]) ** (2 / 3), g[1], rtol=1e-6)


@pytest.mark.parametrize("med,alpha", [("medium1", 0), ("medium2", 45), ("medium4", 0)])
def test_element_stresses_are_the_resolved_applied_stress(med, alpha):
    """Figs. 62–64: before first slip (τ = 0.3σ0) each element's stress in
    its own axes is close to the applied stress resolved in those axes,
    independent of location.  Measured: within 7 % of τ; tolerance 10 % of τ
    (i.e. 3 % of σ0)."""
    mm = build_mesh(load_medium(med))
    b = mm.basis()
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1])
    sol = Solver(b, mat, mm.L)
    tau = 0.3
    pure_shear(sol, 1.0, alpha, StepControl(), tau_max=tau, to_failure=False)
    sax = mat.committed.stress_axes.reshape(3, mat.n_el, mat.n_qp).mean(axis=2)
    psi = np.deg2rad(mm.beta - (90.0 - alpha))
    s11 = 1 + tau * np.cos(2 * psi)
    s22 = 1 - tau * np.cos(2 * psi)
    s12 = tau * np.sin(2 * psi)
    assert np.max(np.abs(sax[0] - s11)) < 0.1 * tau
    assert np.max(np.abs(sax[1] - s22)) < 0.1 * tau
    assert np.max(np.abs(np.abs(sax[2]) - np.abs(s12))) < 0.1 * tau


def test_run_scene_writes_summary_history_vtu(tmp_path):
    import meshio
    scene = {"medium": {"name": "medium1"}, "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0},
             "output": {"vtu": True, "every": 2, "stress_map": True}}
    s, h = run_scene(scene, out=tmp_path)
    d = json.loads((tmp_path / "summary.json").read_text())
    e = d["runs"][0]
    assert e["failure"]["ratio"] == pytest.approx(s["runs"][0]["failure"]["ratio"])
    for k in ("wall_time_s", "steps", "newton_iterations", "max_residual"):
        assert k in e
    rdir = tmp_path / e["label"]
    hist = np.genfromtxt(rdir / "history.csv", delimiter=",", names=True)
    assert len(hist) == e["steps"] + 1 and hist["step"][0] == 0       # step 0: the isotropic start
    np.testing.assert_allclose(hist["gamma"][1:], h[e["label"]]["gamma"])
    pvd = (rdir / "solution.pvd").read_text()
    vtus = sorted(rdir.glob("solution_*.vtu"))
    # step 0, every 2nd step, and the last converged step whatever its parity
    assert len(vtus) == -(-e["steps"] // 2) + 1 and all(v.name in pvd for v in vtus)
    m = meshio.read(vtus[-1])
    for k in ("beta", "sigma11_axes_compression", "N_A", "slip", "open", "sigma_xy"):
        assert k in m.cell_data
    assert "displacement" in m.point_data
    assert (tmp_path / "shear_curves.png").stat().st_size > 1000
    assert (rdir / "stress_map.png").stat().st_size > 1000
    # the VTU's element-axis stresses are compression positive, like the applied stress
    from skfem_granular.figures.stress_map import stress_map_from_vtu
    _, _, fields = stress_map_from_vtu(vtus[-1], tmp_path / "m.png", backend="matplotlib")
    assert np.nanmedian(fields["sigma11_ratio"]) == pytest.approx(1.0, abs=0.1)
    # σ12 is mapped as (σ12 − applied)/τ: finite in every element at failure
    assert np.isfinite(fields["sigma12_excess"]).all()


def test_no_files_without_output_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run_scene({"medium": {"name": "medium1"}, "loading": {"path": "isotropic", "targets": [1.0, 2.0]}})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("scene,key", [
    ({"medium": {"name": "medium9"}}, "medium.name"),
    ({"loading": {"path": "pure-shear", "sigma0": -1.0, "alpha": 0}}, "loading.sigma0"),
    ({"loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 200}}, "loading.alpha"),
    ({"loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0, "to_failure": False,
                  "targets": [1.2]}}, "loading.targets"),
    ({"loading": {"path": "isotropic"}}, "loading.targets"),
    ({"materials": {"E": 1.0}}, "materials"),
])
def test_bad_scenes_fail_clearly_and_write_nothing(tmp_path, scene, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        run_scene(scene, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()
