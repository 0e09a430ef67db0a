"""The pure-shear path on 3-D media (loading.pure_shear_3d): τ = (σ1 − σ3)/2
at constant mean stress with the intermediate-stress parameter b.

* closed form: a box of arrays rotated 45° about y carries σ11 = σ33 =
  (σx + σz)/2, |σ13| = |σz − σx|/2 and σ22 = σy in the array's axes, so at
  α = 0 contacts 1 and 3 slide (report Eq. 9) at sin φ = f whatever b
  (σ2 = σy does not enter): τ_f = fσ0/(1 − f(1 − 2b)/3);
* the path: p = σ0 and b held at every step, σ1 along z, σ2 along y;
* strain control passes the peak of τ on a random box;
* b = 0 and b = 1 are axisymmetric compression and extension at constant p:
  the same stress ratio σ1/σ3 at failure as the triaxial paths on the same
  box (which load at constant σ3, resp. σ1);
* the scene: b one run per value, default 0.5 in 3-D, refused in 2-D and
  outside [0, 1] naming loading.b.
"""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.app.run import run_scene
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media3d import Medium3D, build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.axes3d import lode_angle, lode_stresses
from skfem_granular.loading.failure_criteria import mohr_coulomb_tau
from skfem_granular.loading.history3d import AXES3D_COLUMNS, HISTORY3D_COLUMNS
from skfem_granular.loading.pure_shear_3d import (b_sweep, first_slip_prediction_3d, pure_shear_3d,
                                                  strain_controlled_pure_shear_3d)
from skfem_granular.loading.triaxial import triaxial
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.scene import validate_scene
from scene_errors import scene_error

MAT = QUARTZ_1964


def _rotated_box():
    """One cell, its array rotated 45° about y (rows of Q: the array's axes)."""
    Q = Rotation.from_euler("y", 45.0, degrees=True).as_matrix().T
    mm = build_mesh_3d(Medium3D(name="rot-y45", cells=(1, 1, 1), rotations=Q[None]))
    basis = mm.basis()
    return Solver(basis, ArrayElementMaterial3D(mm.rotations, basis.X.shape[1], material=MAT), mm.L), mm


@pytest.mark.parametrize("b", [0.0, 0.5, 1.0])
def test_rotated_box_fails_at_sin_phi_f_for_every_b(b):
    f, s0 = MAT.friction, 1.3
    solver, mm = _rotated_box()
    ctl = StepControl()
    r = pure_shear_3d(solver, s0, 0.0, b, ctl)
    tau_f = f * s0 / (1 - f * (1 - 2 * b) / 3)
    assert abs(mohr_coulomb_tau(np.degrees(np.arcsin(f)), b, s0) - tau_f) <= 1e-14
    fl = r.failure
    lo, hi = fl["bracket"]
    assert lo <= tau_f <= hi * (1 + 1e-12)
    assert hi - lo < 2 * ctl.failure_resolution * lo        # bracketed to the failure resolution
    assert fl["tau"] == lo and fl["ratio"] == lo / s0 and fl["control"] == "stress"
    # the failure record: b, the Lode angle, σ1–σ3 at constant p, sin φ = f to the bracket
    assert fl["b"] == b and fl["lode_angle"] == lode_angle(b)
    s1, s2, s3 = fl["sigma1"], fl["sigma2"], fl["sigma3"]
    assert abs((s1 + s2 + s3) / 3 - s0) <= 1e-14 and abs((s2 - s3) - b * (s1 - s3)) <= 1e-14
    sin_hi = hi / (s0 + hi * (1 - 2 * b) / 3)              # sin φ at the bracket's upper end
    assert fl["sin_phi"] <= f + 1e-12 <= sin_hi + 2e-12
    assert abs(np.sin(np.radians(fl["phi"])) - fl["sin_phi"]) <= 1e-12
    # the uniform-stress first slip: contacts 1, 3 reach f at once (the box is uniform)
    assert abs(first_slip_prediction_3d(mm.rotations, 0.0, b, f) - tau_f / s0) <= 1e-12
    # the path: σ1 = σz, σ2 = σy, σ3 = σx, no shear; p = σ0 and b held; τ, γ columns
    h = {c: r.array(c) for c in HISTORY3D_COLUMNS + AXES3D_COLUMNS}
    np.testing.assert_allclose(h["p"], s0, rtol=1e-14)
    np.testing.assert_allclose(-h["szz"], h["sigma1"], rtol=1e-14)
    np.testing.assert_allclose(-h["syy"], h["sigma2"], rtol=1e-14)
    np.testing.assert_allclose(-h["sxx"], h["sigma3"], rtol=1e-14)
    assert np.abs(np.stack([h["syz"], h["sxz"], h["sxy"]])).max() <= 1e-14
    np.testing.assert_allclose(h["tau"], (h["sigma1"] - h["sigma3"]) / 2, rtol=1e-14)
    np.testing.assert_allclose(h["sigma2"] - h["sigma3"], b * (h["sigma1"] - h["sigma3"]), atol=1e-14)
    np.testing.assert_allclose(h["gamma"], h["eps1"] - h["eps3"], rtol=1e-14)
    np.testing.assert_allclose(h["eps1"], h["eps_z"], rtol=1e-14)
    assert np.all(np.diff(h["gamma"]) > 0) and np.all(np.diff(h["tau"]) > 0)
    # elastic (partial slip) until the last steps: no contact slides before
    assert h["slid_fraction"][: len(h["tau"]) // 2].max() == 0.0


def _one_array(seed):
    """One cell, its array in a random orientation (homogeneous box)."""
    Q = Rotation.random(random_state=seed).as_matrix().T
    mm = build_mesh_3d(Medium3D(name=f"one-{seed}", cells=(1, 1, 1), rotations=Q[None]))
    basis = mm.basis()
    return Solver(basis, ArrayElementMaterial3D(mm.rotations, basis.X.shape[1], material=MAT), mm.L), mm


def _random_box(cells, seed=1):
    """A box of randomly oriented arrays (as a scene's [medium] random)."""
    mm = build_mesh_3d(random_medium_3d(cells=cells, seed=seed, orientations="random"))
    basis = mm.basis()
    return Solver(basis, ArrayElementMaterial3D(mm.rotations, basis.X.shape[1], material=MAT), mm.L), mm


#: the smallest random box found to pass a peak of τ under strain control, and its steps
STRAIN_BOX = (2, 2, 1)          # (2, 1, 1) hardens to γ = 10⁻³ without a peak
STRAIN_STEPS = StepControl()


#: fewer, larger steps than the default (the bracket is still cut to failure_resolution)
FAST = StepControl(initial_step=0.05, max_step=0.1)


@pytest.mark.parametrize("b, alpha, mode", [(0.0, 0.0, "compression"), (1.0, 90.0, "extension")])
def test_b0_and_b1_fail_at_the_triaxial_stress_ratio(b, alpha, mode):
    """One array in a random orientation is statically determinate (its
    contact forces are the stress on its faces: N_i = 4R²σ'ii, T_i =
    4R²(σ'ij, σ'ik)), so it fails where the first contact reaches |T| = fN
    (Eq. 9) — the uniform-stress first slip, a function of the stress ratio
    only.  b = 0 (b = 1) at constant p and triaxial compression (extension)
    at constant σ3 (σ1) have the same deviator direction — b = 0 with σ1
    along z (α = 0), b = 1 with σ3 along z (α = 90°: σ1 = σ2 on x and y, as
    in triaxial extension; at α = 0 the minor stress would lie along x) — so
    they fail at
    the same σ1/σ3 = R, i.e. the same φ; q_f = σ0(R − 1) (compression),
    σ0(1 − 1/R) (extension), while 2τ_f = 3σ0(R − 1)/(R + 2), resp.
    3σ0(R − 1)/(2R + 1) at constant p: q_f ≠ 2τ_f."""
    f, s0, res = MAT.friction, 1.0, FAST.failure_resolution
    solver, mm = _one_array(7)
    x = first_slip_prediction_3d(mm.rotations, alpha, b, f)          # τ_f/σ0 from statics
    s1, _, s3 = lode_stresses(s0, x * s0, b)
    R = s1 / s3
    ps = pure_shear_3d(solver, s0, alpha, b, FAST).failure
    lo, hi = ps["bracket"]
    assert lo <= x * s0 <= hi * (1 + 1e-12) and hi - lo < 2 * res * lo
    solver, _ = _one_array(7)
    tx = triaxial(solver, s0, mode, FAST).failure
    q_f = s0 * (R - 1) if mode == "compression" else s0 * (1 - 1 / R)
    qlo, qhi = tx["bracket"]
    assert qlo <= q_f <= qhi * (1 + 1e-12) and qhi - qlo < 2 * res * qlo
    # the same φ to the failure resolution (each bracket's relative width < 2 res)
    assert abs(ps["phi"] - tx["phi"]) <= 4 * res * ps["phi"]
    assert abs(ps["sigma1"] / ps["sigma3"] - tx["sigma1"] / tx["sigma3"]) <= 4 * res * R
    two_tau = 3 * s0 * (R - 1) / (R + 2) if b == 0.0 else 3 * s0 * (R - 1) / (2 * R + 1)
    assert abs(2 * ps["tau"] - two_tau) <= 2 * res * two_tau and abs(q_f / two_tau - 1) > 0.1


def test_strain_control_passes_the_peak_of_a_random_box():
    """γ = ε1 − ε3 prescribed (b = 0.5): τ rises, turns down at the peak and
    the path stops at twice γ at the peak; the failure record is the peak
    of τ with b, σ1–σ3 at constant p and φ there; γ grows by the prescribed
    steps (monotonic) and p stays σ0."""
    s0, b = 1.0, 0.5
    solver, _ = _random_box(STRAIN_BOX)
    r = strain_controlled_pure_shear_3d(solver, s0, 0.0, b, STRAIN_STEPS)
    tau, gam = r.array("tau"), r.array("gamma")
    f = r.failure
    k = int(np.argmax(tau))
    assert f["peak_passed"] and 0 < k < tau.size - 1 and tau[-1] < tau[k]
    assert f["tau"] == tau[k] and f["gamma"] == gam[k] and f["control"] == "strain" and f["b"] == b
    assert gam[-1] >= 2 * gam[k] * (1 - 1e-9) and np.all(np.diff(gam) > 0)
    assert f["stress_control_limit"] is not None and f["stress_control_limit"]["tau"] <= f["tau"]
    s1, s2, s3 = f["sigma1"], f["sigma2"], f["sigma3"]
    assert abs(s1 - s3 - 2 * f["tau"]) <= 1e-12 and abs(s2 - s0) <= 1e-12
    assert abs(f["sin_phi"] - (s1 - s3) / (s1 + s3)) <= 1e-14
    np.testing.assert_allclose(r.array("p"), s0, rtol=1e-12)


_bad = scene_error


BOX = {"name": "random", "cells": [2, 2, 2]}
PS = {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0}


def test_scene_keys_of_the_3d_pure_shear():
    sc = validate_scene({"medium": BOX, "loading": PS})
    assert sc.loading.b == [0.5] and [r.label for r in sc.runs()] == ["pure-shear_s1_a0_b0.5"]
    assert validate_scene(sc.to_dict()) == sc
    sc = validate_scene({"medium": BOX, "loading": dict(PS, b=[0, 0.25, 0.5, 0.75, 1], control="strain")})
    assert [r.label for r in sc.runs()] == [f"pure-shear_s1_a0_b{b:g}" for b in (0, 0.25, 0.5, 0.75, 1)]
    assert [r.loading.b for r in sc.runs()] == [[0.0], [0.25], [0.5], [0.75], [1.0]]
    msg = _bad({"medium": {"name": "random", "cells": [3, 3]}, "loading": dict(PS, b=0.5)}, "loading.b")
    assert "3-D" in msg
    _bad({"loading": dict(PS, b=[0.0])}, "loading.b")                    # the default 2-D medium
    msg = _bad({"medium": BOX, "loading": dict(PS, b=1.5)}, "loading.b")
    assert "[0, 1]" in msg
    _bad({"medium": BOX, "loading": dict(PS, b=-0.1)}, "loading.b")
    _bad({"medium": BOX, "loading": dict(PS, b=[0.5, 0.5])}, "loading.b")
    _bad({"medium": BOX, "loading": dict(PS, control="arc-length")}, "loading.control")
    # 2-D pure shear is as it was: no b, labels without it
    sc2 = validate_scene({"loading": PS})
    assert sc2.loading.b is None and [r.label for r in sc2.runs()] == ["pure-shear_s1_a0"]
    assert "b" not in sc2.to_dict()["loading"]


def test_b_sweep_scene_writes_the_rows_the_failures_and_the_figure(tmp_path):
    """A b-sweep from a scene (one random array, b = 0 and 1): the history
    rows along the principal axes from step 0, the failure record of each b
    at the uniform-stress first slip, and b_sweep.png with MC and MN
    through the b = 0 failure (MN and MC meet at b = 1)."""
    sc = {"medium": {"name": "random", "cells": [1, 1, 1], "seed": 4},
          "loading": dict(PS, b=[0, 1], initial_step=0.05, max_step=0.1), "output": {"plots": True}}
    summary, hists = run_scene(sc, out=tmp_path)
    es = summary["runs"]
    assert [e["label"] for e in es] == ["pure-shear_s1_a0_b0", "pure-shear_s1_a0_b1"]
    cols = HISTORY3D_COLUMNS + AXES3D_COLUMNS
    for e, b in zip(es, (0.0, 1.0)):
        assert e["status"] == "ok" and e["dimension"] == 3 and e["G_max"] > 0 and e["K_max"] > 0
        f = e["failure"]
        assert f["b"] == b and f["control"] == "stress" and f["lode_angle"] == lode_angle(b)
        lo, hi = f["bracket"]
        # one array: the failure is the uniform-stress first slip (statics, Eq. 9)
        assert lo <= e["first_slip_uniform_prediction"] * 1.0 <= hi * (1 + 1e-12)
        rows = np.genfromtxt(tmp_path / e["label"] / "history.csv", delimiter=",", names=True)
        assert list(rows.dtype.names) == cols and rows["step"][0] == 0
        assert rows["tau"][0] == 0 and rows["gamma"][0] == 0 and rows["sigma2"][0] == 1.0
        np.testing.assert_allclose(rows["p"], 1.0, rtol=1e-12)
        np.testing.assert_allclose(rows["tau"][1:], hists[e["label"]]["tau"], rtol=1e-12)
        units = json.loads((tmp_path / e["label"] / "history_units.json").read_text())["columns"]
        assert set(units) == set(cols)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["runs"][1]["failure"]["sigma1"] == es[1]["failure"]["sigma1"]
    assert {n.rsplit("/", 1)[-1] for n in s["figures"]} == {"shear_curves.png", "b_sweep.png"}
    assert (tmp_path / "b_sweep.png").stat().st_size > 0
    (g,) = b_sweep(es)
    assert list(g["b"]) == [0.0, 1.0] and g["phi_tc"] == es[0]["failure"]["phi"]
    np.testing.assert_allclose(g["mc_ratio"][0], es[0]["failure"]["ratio"], rtol=1e-12)   # through b = 0
    np.testing.assert_allclose(g["mn_ratio"], g["mc_ratio"], rtol=1e-12)                   # MN meets MC at b = 0, 1
    np.testing.assert_allclose(g["mn_phi"], g["phi_tc"], rtol=1e-12)
