"""3-D runs from scenes: a box of sc arrays under the isotropic path has the
Hertz strain of the sc array exactly and the cubic bulk modulus as K_max;
triaxial compression and extension of a box of arrays rotated 45° about y
fail where contacts 1 and 3 slide (sin φ = f, report Eq. 9) and its G_max is
the array's C44; G_max of an icosahedral 5×4×3 box lies between the Reuss
and Voigt bounds; bad keys name the key."""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.app.run import run_scene
from skfem_granular.contact import hertz
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media import MeshTooLarge
from skfem_granular.fe.media3d import Medium3D, build_mesh_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.orientations import cubic_bounds
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.history3d import HISTORY3D_COLUMNS, MODULUS_PROBE
from skfem_granular.loading.triaxial import mobilised_friction_angle, strain_controlled_triaxial, triaxial
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra
from skfem_granular.scene import validate_scene
from scene_errors import scene_error

MAT = QUARTZ_1964
#: regular_arrays orders Voigt components (11, 22, 33, 12, 13, 23); the FE (23, 13, 12)
RA_TO_FE = [0, 1, 2, 5, 4, 3]


def _sc(sigma):
    return ra.stiffness("sc", sigma, MAT)[np.ix_(RA_TO_FE, RA_TO_FE)]


def test_isotropic_box_has_the_hertz_strain_and_the_cubic_bulk_modulus(tmp_path):
    sc = {"medium": {"name": "random", "cells": [2, 2, 2], "orientations": "icosahedral", "seed": 3},
          "loading": {"path": "isotropic", "targets": [1.0, 2.5], "start": 0.5},
          "output": {"vtu": True, "plots": False}}
    summary, hists = run_scene(sc, out=tmp_path)
    e = summary["runs"][0]
    h = hists[e["label"]]
    assert e["status"] == "ok" and e["steps"] > 2
    # every step: εxx = εyy = εzz = −α(4R²p)/(2R) (sc array, Hertz), whatever the orientations
    eps = hertz.approach(4.0 * h["p"], MAT, 1.0) / 2.0
    for c in ("exx", "eyy", "ezz"):
        np.testing.assert_allclose(-h[c], eps, rtol=1e-10)
    np.testing.assert_allclose(h["eps_vol"], 3 * eps, rtol=1e-10)
    assert np.abs(np.stack([h[c] for c in ("gyz", "gxz", "gxy")])).max() <= 1e-12 * eps.max()
    np.testing.assert_allclose(h["p"][-1], 2.5, rtol=1e-14)
    # K_max = (C11 + 2 C12)/3 of the sc stiffness at the last target (central probe)
    K = cubic_bounds(_sc(2.5))["K"]
    assert e["moduli_p"] == 2.5
    assert abs(e["K_max"] / K - 1) <= 1e-6
    # files: history with the 3-D columns from step 0, units sidecar, hex20 VTU with 6 components
    rdir = tmp_path / e["label"]
    rows = np.genfromtxt(rdir / "history.csv", delimiter=",", names=True)
    assert list(rows.dtype.names) == HISTORY3D_COLUMNS and rows["step"][0] == 0 and rows["p"][0] == 0.5
    units = json.loads((rdir / "history_units.json").read_text())["columns"]
    assert set(units) == set(HISTORY3D_COLUMNS)
    vtu = (rdir / "solution_00001.vtu").read_text()
    for name in ("sigma_zz", "sigma_yz", "gamma_xz", "N_3", "axis_1", "displacement"):
        assert f'Name="{name}"' in vtu
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["runs"][0]["K_max"] == e["K_max"] and s["runs"][0]["dimension"] == 3
    # the point solve's report: every committed step of the path, no contact
    # sheared, so no fallback and the default band (10⁻⁶ fN)
    ps = s["runs"][0]["point_solve"]
    assert ps["points"] == 8 * 8 and ps["steps"] == e["steps"]
    assert ps["steps_with_fallbacks"] == 0 and ps["points_backward"] == 0 and ps["widest_band"] == pytest.approx(1e-6)
    # no point off its smooth law: no step accepted at a residual floor
    assert s["runs"][0]["floor_steps"] == 0 and s["runs"][0]["residual_floor"] == 0.0


def test_a_2d_run_has_no_point_solve_report():
    summary, _ = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "isotropic", "targets": [1.5]}})
    assert summary["runs"][0]["point_solve"] is None
    assert summary["runs"][0]["floor_steps"] == 0 and summary["runs"][0]["residual_floor"] == 0.0


def _rotated_box(angle_deg=45.0):
    """One cell, its array rotated about y: axes 1 and 3 at 45° between x and z."""
    Q = Rotation.from_euler("y", angle_deg, degrees=True).as_matrix().T   # rows: the array axes
    med = Medium3D(name="rot-y45", cells=(1, 1, 1), rotations=Q[None])
    mm = build_mesh_3d(med)
    basis = mm.basis()
    cell = ArrayElementMaterial3D(mm.rotations, basis.X.shape[1], material=MAT)
    return Solver(basis, cell, mm.L)


@pytest.mark.parametrize("mode", ["compression", "extension"])
def test_triaxial_of_a_rotated_box_fails_where_contacts_1_and_3_slide(mode):
    """σ11 = σ33 = (σx + σz)/2, |σ13| = |σz − σx|/2: contacts 1 and 3 slide at
    |σ13| = f σ11, σ1/σ3 = (1 + f)/(1 − f), sin φ = f; G_max = C44, K_max =
    (C11 + 2C12)/3 of the sc array at σ0 (G_max: the secant at the probe)."""
    f, s0 = MAT.friction, 1.3
    solver = _rotated_box()
    ctl = StepControl()
    r = triaxial(solver, s0, mode, ctl)
    ratio = (1 + f) / (1 - f)
    q_f = s0 * (ratio - 1) if mode == "compression" else s0 * (1 - 1 / ratio)
    lo, hi = r.failure["bracket"]
    assert lo <= q_f <= hi * (1 + 1e-12)
    # the step beyond lo was cut until half of it fell below failure_resolution × q
    assert hi - lo < 2 * ctl.failure_resolution * lo
    assert r.failure["q"] == lo
    # the reported φ from q, p is asin f to the bracket's resolution
    phi_f = np.degrees(np.arcsin(f))
    phi_hi = mobilised_friction_angle(hi / (s0 + hi / 3 if mode == "compression" else s0 - hi / 3), mode)
    assert r.failure["phi"] <= phi_f + 1e-9 <= phi_hi + 2e-9
    D = _sc(s0)
    # the probe is the secant of Mindlin's virgin curve at τ = probe·σ0 on contacts 1, 3
    # (N = 4R²σ0): δ ∝ 1 − (1 − x)^(2/3), x = τ/(fσ0), so G_max = C44/(1 + x/6 + 2x²/27 + …)
    x = MODULUS_PROBE / f
    assert abs(r.G_max * (1 + x / 6 + 2 * x * x / 27) / D[3, 3] - 1) <= 1e-8
    assert abs(r.K_max / cubic_bounds(D)["K"] - 1) <= 1e-6
    # no contact slides before the last steps: the box is homogeneous and elastic-partial-slip
    h = r.array("slid_fraction")
    assert h[: len(h) // 2].max() == 0.0


@pytest.mark.parametrize("mode", ["compression", "extension"])
def test_strain_controlled_triaxial_of_a_rotated_box_approaches_the_same_limit(mode):
    """ε_z prescribed: q rises to the plateau σ1/σ3 = (1 + f)/(1 − f) of the
    sliding contacts 1, 3 from below (the box is perfectly plastic there, the
    run stops where no step converges), monotonically."""
    f, s0 = MAT.friction, 1.3
    r = strain_controlled_triaxial(_rotated_box(), s0, mode, StepControl())
    ratio = (1 + f) / (1 - f)
    q_f = s0 * (ratio - 1) if mode == "compression" else s0 * (1 - 1 / ratio)
    q = r.array("q")
    assert np.all(np.diff(q) > 0) and q[-1] <= q_f * (1 + 1e-12)
    assert r.failure["q"] == q[-1] and r.failure["control"] == "strain" and not r.failure["peak"]
    assert q_f - r.failure["q"] <= 1e-4 * q_f
    ez = r.array("eps_z")
    assert np.all(np.diff(ez) > 0) if mode == "compression" else np.all(np.diff(ez) < 0)


def test_mobilised_friction_angle_closed_forms():
    """sin φ = (σ1 − σ3)/(σ1 + σ3) from η = q/p in both modes."""
    for s1, s3 in [(3.0, 1.0), (2.2, 1.1), (1.0, 0.25)]:
        q = s1 - s3
        phi = np.degrees(np.arcsin((s1 - s3) / (s1 + s3)))
        assert abs(mobilised_friction_angle(q / ((s1 + 2 * s3) / 3), "compression") - phi) <= 1e-12
        assert abs(mobilised_friction_angle(q / ((2 * s1 + s3) / 3), "extension") - phi) <= 1e-12


def test_icosahedral_box_G_max_between_reuss_and_voigt():
    sc = {"medium": {"name": "random", "cells": [5, 4, 3], "orientations": "icosahedral", "seed": 1},
          "loading": {"path": "isotropic", "targets": [1.0], "start": 0.9},
          "output": {"plots": False}}
    summary, _ = run_scene(sc)
    e = summary["runs"][0]
    b = cubic_bounds(_sc(1.0))
    assert b["G_reuss"] < e["G_max"] < b["G_voigt"], (b, e["G_max"])
    assert abs(e["K_max"] / b["K"] - 1) <= 1e-6


_bad = scene_error


BOX = {"name": "random", "cells": [2, 2, 2]}


def test_bad_keys_name_the_key():
    msg = _bad({"medium": {"name": "random", "cells": [3, 3], "orientations": "random"}}, "medium.orientations")
    assert "3-D" in msg
    _bad({"medium": dict(BOX, rule="uniform")}, "medium.rule")
    _bad({"medium": dict(BOX, angles=[10, 20])}, "medium.angles")
    _bad({"medium": dict(BOX, orientations="cubic")}, "medium.orientations")
    _bad({"medium": {"name": "random", "cells": [2, 2, 2, 2]}}, "medium.cells")
    msg = _bad({"medium": BOX, "loading": {"path": "biaxial", "sigma0": 1.0}}, "loading.path")
    assert "'triaxial'" in msg and "'isotropic'" in msg and "'pure-shear'" in msg
    _bad({"medium": {"name": "random", "cells": [2, 2]}, "loading": {"path": "triaxial", "sigma0": 1.0}},
         "loading.path")
    _bad({"medium": BOX, "loading": {"path": "triaxial", "sigma0": 1.0, "mode": "shear"}}, "loading.mode")
    _bad({"medium": BOX, "loading": {"path": "triaxial", "sigma0": 1.0, "control": "arc-length"}},
         "loading.control")
    _bad({"medium": BOX, "loading": {"path": "triaxial", "sigma0": 1.0, "strain_max": 0.01}}, "loading.strain_max")
    _bad({"medium": BOX, "loading": {"path": "triaxial", "sigma0": 1.0}, "output": {"stress_map": True}},
         "output.stress_map")
    _bad({"medium": BOX, "contact": {"law": "mdr"}, "loading": {"path": "triaxial", "sigma0": 1.0}},
         "contact.law")
    ok = validate_scene({"medium": BOX, "loading": {"path": "triaxial", "sigma0": [1.0, 2.0]}})
    assert ok.medium.orientations == "random" and [r.label for r in ok.runs()] == ["triaxial_s1", "triaxial_s2"]
    assert validate_scene(ok.to_dict()) == ok


def test_memory_refusal_applies_to_a_3d_box(tmp_path):
    sc = {"medium": {"name": "random", "cells": [1000, 1000, 1000]},
          "loading": {"path": "triaxial", "sigma0": 1.0}}
    with pytest.raises(MeshTooLarge, match="medium.cells"):
        run_scene(sc, out=tmp_path)
    assert not any(tmp_path.iterdir())
