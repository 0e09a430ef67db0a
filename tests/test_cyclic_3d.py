"""Cyclic shear of 3-D boxes of sc arrays (report §9.2 in 3-D: σ1 = σ0 + τ
at α from z, σ2 = σ0 along y, σ3 = σ0 − τ) and the stress-uniformity view
of 3-D runs.

* A box of one orientation rotated 45° about y is one Mindlin–Deresiewicz
  contact pair at constant N = 4R²σ0 (contacts 1 and 3, T = 4R²τ): its loops
  are the Masing loops of Eq. B1 (report Eqs. 9–17) point by point, its
  small-amplitude G_sec the array's C44 rotated (arrays.stiffness('sc')).
* A random 2×2×2 box below first slip: no contact slides, the loops close,
  G_sec → G_max (the probe at the same α) and the damping → 0 linearly in
  the amplitude with the Masing ratio D / (1 − G_sec/G_max) → 2/(3π) of
  Mindlin contacts (microslip, not zero: Mindlin contacts dissipate at any
  amplitude); above first slip contacts slide and every cycle dissipates.
* Strain control at the γ_c a stress-controlled run reached returns its τ_c.
* Stress uniformity: ratio 1 everywhere in a homogeneous box; the volume
  average of the element stresses is the applied stress (traction BCs).

Units kgf, cm, kgf/cm²."""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.app.run import run_scene
from skfem_granular.app.run3d import STRESS_HISTOGRAM_PNG
from skfem_granular.contact import closed_forms as cf
from skfem_granular.fe import voigt
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media3d import Medium3D, build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.orientations import cubic_bounds
from skfem_granular.fe.stepping import StepControl
from skfem_granular.figures.stress_histogram import UniformityRecorder, element_mean_stress, uniformity
from skfem_granular.loading.axes3d import gamma_weights_3d, principal_to_fe_3d
from skfem_granular.loading.cyclic_shear import cyclic_shear
from skfem_granular.loading.history3d import AXES3D_COLUMNS, HISTORY3D_COLUMNS, MODULUS_PROBE, shear_modulus_3d
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra
from skfem_granular.scene import SceneError, validate_scene

MAT = QUARTZ_1964
R = 1.0                                   # the cell's sphere radius (cm)
#: regular_arrays orders Voigt components (11, 22, 33, 12, 13, 23); the FE (23, 13, 12)
RA_TO_FE = [0, 1, 2, 5, 4, 3]
STEPS, CYCLES = 24, 2
ALPHA = 30.0
CTL = StepControl()


def _solver(rotations, cells):
    mm = build_mesh_3d(Medium3D(name="test", cells=cells, rotations=rotations))
    basis = mm.basis()
    return Solver(basis, ArrayElementMaterial3D(mm.rotations, basis.X.shape[1], material=MAT), mm.L)


def _one_orientation(Q, cells=(1, 1, 1)):
    return _solver(np.repeat(Q[None], int(np.prod(cells)), axis=0), cells)


def _random_box(seed=1):
    med = random_medium_3d(cells=(2, 2, 2), seed=seed, orientations="random")
    return _solver(med.rotations, med.cells)


Q45 = Rotation.from_euler("y", 45.0, degrees=True).as_matrix().T      # rows: the array axes


# ----------------------------------------------------- the rotated box: Masing loops of Eq. B1
def _masing_gamma(tau, tau_c, s0):
    """γ = ε1 − ε3 of the rotated box along its history: γ = δ/R of contacts
    1 and 3 (γ13 = (δ₁ + δ₃)/2R), virgin Eq. B1 up to the first reversal,
    then the Mindlin–Deresiewicz unloading / reloading branches (Masing)."""
    A = 4.0 * R * R
    N, Ts = A * s0, A * tau_c
    out, rev, prev = [], 0, 0.0
    for t in tau:
        if rev == 0 and t < prev:
            rev = 1
        elif rev and (t - prev) * (1 if rev == 2 else -1) < 0:
            rev = 3 - rev
        prev = t
        if rev == 0:
            d = cf.mindlin_loading(A * t, N, MAT, R)
        elif rev == 1:
            d = cf.md_unloading(A * t, Ts, N, MAT, R)
        else:
            d = cf.md_reloading(A * t, Ts, N, MAT, R)
        out.append(float(d) / R)
    return np.array(out)


def test_rotated_box_small_amplitude_G_sec_is_C44_rotated():
    """The closed form: in the array's axes σ11 = σ33 = σ0, σ13 = τ; the
    global pure shear at α = 0 sees the compliance of the rotated stiffness,
    τ/γ = C44 of the sc array (rotate_stiffness of arrays.stiffness('sc')).
    The FE G_sec of a loop ±τ_c is the Mindlin secant C44·(2x/3)/(1 − (1 −
    x)^(2/3)), x = τ_c/(fσ0) → C44 as τ_c → 0, and the probe at α = 0 is
    C44 to its own secant correction (1 + x/6 + 2x²/27, x = 1e-4/f)."""
    s0, f = 1.0, MAT.friction
    D_axes = ra.stiffness("sc", s0, MAT)[np.ix_(RA_TO_FE, RA_TO_FE)]
    D = voigt.rotate_stiffness(D_axes, Q45)
    dstrain = np.linalg.solve(D, principal_to_fe_3d(1.0, 0.0, -1.0, 0.0))
    G0 = 1.0 / float(gamma_weights_3d(0.0) @ dstrain)
    assert abs(G0 / D_axes[4, 4] - 1) <= 1e-12          # C44 (the 13 shear) of the array
    for tau_c in (0.01, 0.05):
        r = cyclic_shear(_one_orientation(Q45), s0, 0.0, tau_c, 1, STEPS, CTL)
        x = tau_c / (f * s0)
        G_sec = G0 * (2 * x / 3) / (1 - (1 - x) ** (2 / 3))
        assert abs(r.cycles[-1]["G_secant"] / G_sec - 1) <= 1e-8, (tau_c, r.cycles[-1])
        xp = MODULUS_PROBE / f
        assert abs(r.G_max * (1 + xp / 6 + 2 * xp * xp / 27) / G0 - 1) <= 1e-8
    # and the secant → C44 linearly: 1 − G_sec/C44 ≈ x/6 (x = 0.1 here)
    assert abs((1 - r.cycles[-1]["G_secant"] / G0) / (x / 6) - 1) < 0.1


def test_rotated_box_loops_are_the_masing_loops_of_mindlin_deresiewicz():
    """τ_c = 0.3σ0 (x = 0.6, strongly nonlinear): every row's γ is the
    closed-form Masing branch at its τ (to 1e-8 γ_c: the law integrates each
    step exactly at constant N), the loops close and are centred, and the
    loop area is ∮τdγ of the closed-form branches at the same τ (the
    trapezoids are the only discretisation)."""
    s0, tau_c = 1.0, 0.3
    r = cyclic_shear(_one_orientation(Q45), s0, 0.0, tau_c, CYCLES, STEPS, CTL)
    assert not r.message and r.array("slid_fraction").max() == 0.0
    tau, gam = r.array("tau"), r.array("gamma")
    ref = _masing_gamma(tau, tau_c, s0)
    g_c = ref.max()
    assert np.max(np.abs(gam - ref)) <= 1e-8 * g_c
    for c in r.cycles:
        assert abs(c["gamma_drift"]) <= 1e-9 * g_c and abs(c["gamma_center"]) <= 1e-9 * g_c
        assert abs(c["amplitude"] - tau_c) <= 1e-12
        assert c["loop_area"] > 0
    # ΔW of the steps' trapezoids on the closed-form branches, and the exact MD energy (Johnson 7.59)
    q = STEPS // 4
    sl = slice(q - 1, q - 1 + STEPS + 1)
    t, g = tau[sl], ref[sl]
    dW_trap = float(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(g)))
    assert abs(r.cycles[0]["loop_area"] / dW_trap - 1) <= 1e-6
    # the trapezoids converge to the Mindlin–Deresiewicz energy (Johnson 7.59), two contacts per (2R)³:
    # on 2000 steps per branch the closed-form branches' trapezoids are that energy to O(h²)
    A = 4 * R * R
    dW = 2 * float(cf.md_energy_per_cycle(A * tau_c, A * s0, MAT, R)) / (2 * R) ** 3
    tf = np.concatenate([np.linspace(tau_c, -tau_c, 2001), np.linspace(-tau_c, tau_c, 2001)[1:]])
    gf = _masing_gamma(np.concatenate([[0.0], tf]), tau_c, s0)[1:]      # after the virgin 0 → τ_c
    dW_fine = float(np.sum(0.5 * (tf[1:] + tf[:-1]) * np.diff(gf)))
    assert abs(dW_fine / dW - 1) < 1e-5
    # so the damping differs from Mindlin–Deresiewicz's only by the trapezoids of the run's 12 steps per branch
    D = dW / (2 * np.pi * tau_c * g_c)
    assert r.cycles[-1]["damping"] == pytest.approx(D * dW_trap / dW, rel=1e-6)


# ------------------------------------------------------ a random box below and above first slip
@pytest.fixture(scope="module")
def small():
    """A random 2×2×2 box at α = 30°, τ_c = 0.02 σ0 and 0.04 σ0 (first slip
    of this box: between 0.42 σ0, no slip, and 0.45 σ0)."""
    return {t: cyclic_shear(_random_box(), 1.0, ALPHA, t, CYCLES, STEPS, CTL) for t in (0.02, 0.04)}


def test_below_first_slip_loops_close_and_G_sec_tends_to_G_max(small):
    """No contact slides; the second cycle's γ drift is below 1e-4 γ_c and
    below a fifth of the first's (the loops shake down to closed ones: the
    first cycle's drift ∝ τ_c is the box's redistribution, not round-off);
    G_max is the probe at α = 30° (shear_modulus_3d) and G_sec → G_max: the
    defect 1 − G_sec/G_max is linear in τ_c (Mindlin: x/6, x = T/fN), so its
    linear extrapolation to τ_c = 0 vanishes to O(x²) ≈ 1e-4."""
    G_probe = shear_modulus_3d(_started(_random_box()), 1.0, ALPHA)
    d = {}
    for t, r in small.items():
        assert not r.message and r.array("slid_fraction").max() == 0.0
        c1, c2 = r.cycles
        assert abs(c2["gamma_drift"]) < 1e-4 * c2["gamma_amplitude"]
        assert abs(c2["gamma_drift"]) < 0.2 * abs(c1["gamma_drift"])
        assert r.G_max == pytest.approx(G_probe, rel=1e-12)
        d[t] = 1 - c2["G_secant"] / r.G_max
        assert 0 < d[t] < 0.01
    assert abs(2 * d[0.02] - d[0.04]) < 2e-4
    assert abs(d[0.04] / d[0.02] - 2) < 0.1


def _started(solver, s0=1.0):
    solver.set_isotropic(s0)
    return solver


def test_below_first_slip_damping_is_mindlin_microslip(small):
    """Damping → 0 linearly in τ_c, with the Masing ratio of Mindlin contacts
    D / (1 − G_sec/G_max) = 2/(3π) (1 + 2x/9 + …) (a Masing loop on the
    backbone γ ∝ τ(1 + aτ): ΔW = (4/3)aCτ³); 3 % allows the O(x) term and the
    part of the dissipation not in the Masing form (normal forces vary
    with τ in a heterogeneous box; measured ≈ 1.5 %)."""
    D = {t: r.cycles[-1]["damping"] for t, r in small.items()}
    for t, r in small.items():
        for c in r.cycles:
            assert c["loop_area"] > 0 and c["damping"] > 0
        ratio = D[t] / (1 - r.cycles[-1]["G_ratio"])
        assert abs(ratio / (2 / (3 * np.pi)) - 1) < 0.03, ratio
    assert D[0.02] < 1e-3
    assert abs(D[0.04] / D[0.02] - 2) < 0.1


def test_above_first_slip_contacts_slide_and_every_cycle_dissipates(small):
    r = cyclic_shear(_random_box(), 1.0, ALPHA, 0.45, CYCLES, STEPS, CTL)
    assert not r.message and r.array("slid_fraction").max() > 0
    for c in r.cycles:
        assert c["loop_area"] >= 0 and c["damping"] > 0
    # more dissipation and less stiffness than below first slip
    assert r.cycles[-1]["damping"] > 10 * small[0.04].cycles[-1]["damping"]
    assert r.cycles[-1]["G_ratio"] < small[0.04].cycles[-1]["G_ratio"]


def test_strain_control_at_the_reached_gamma_gives_the_stress_amplitude(small, tmp_path):
    """The scene path with control = 'strain' on the 3-D box at the γ the
    stress-controlled run reached at its first peak: the first quarter ends
    at τ_c (the same proportional stress path, steps of equal Δγ instead of
    Δτ: the contact force paths of a heterogeneous box are not straight, so
    the end state depends on the steps, at O(Δ²); 1e-6); the cycles ±γ_c
    give τ_c to within the stress run's first-cycle ratchet |Δγ|/γ_c (a
    stress-controlled loop may drift in γ, a strain-controlled one cannot),
    and the same G_sec and damping within 1 % (as in 2-D, test_control).
    The files: history.csv with the 3-D columns and τ, γ; summary G_max at
    α and K_max (the cubic bulk modulus: isotropic Hertz in any orientation)."""
    ref = small[0.04]
    q = STEPS // 4
    g_peak = ref.rows[q - 1]["gamma"]
    assert ref.rows[q - 1]["tau"] == pytest.approx(0.04, rel=1e-12)
    sc = {"medium": {"name": "random", "cells": [2, 2, 2], "orientations": "random", "seed": 1},
          "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": ALPHA, "amplitudes": [g_peak],
                      "control": "strain", "cycles": CYCLES, "steps_per_cycle": STEPS},
          "output": {"plots": True}}
    summary, hists = run_scene(sc, out=tmp_path)
    e = summary["runs"][0]
    h = hists[e["label"]]
    assert e["status"] == "ok" and e["dimension"] == 3
    assert h["tau"][q - 1] == pytest.approx(0.04, rel=1e-6)          # measured 8e-8
    assert h["gamma"][q - 1] == pytest.approx(g_peak, rel=1e-9)
    got, want = e["cycles"][-1], ref.cycles[-1]
    ratchet = abs(ref.cycles[0]["gamma_drift"]) / ref.cycles[0]["gamma_amplitude"]
    assert abs(got["amplitude"] / 0.04 - 1) <= ratchet
    assert got["G_secant"] == pytest.approx(want["G_secant"], rel=1e-2)
    assert got["damping"] == pytest.approx(want["damping"], rel=1e-2)
    assert e["G_max"] == pytest.approx(ref.G_max, rel=1e-12)
    K = cubic_bounds(ra.stiffness("sc", 1.0, MAT)[np.ix_(RA_TO_FE, RA_TO_FE)])["K"]
    assert abs(e["K_max"] / K - 1) <= 1e-6 and e["moduli_p"] == 1.0
    rdir = tmp_path / e["label"]
    rows = np.genfromtxt(rdir / "history.csv", delimiter=",", names=True)
    assert list(rows.dtype.names) == HISTORY3D_COLUMNS + AXES3D_COLUMNS
    assert rows["step"][0] == 0 and rows["tau"][0] == 0 and rows["gamma"][0] == 0
    np.testing.assert_allclose(rows["gamma"][1:], rows["eps1"][1:] - rows["eps3"][1:], rtol=0, atol=1e-15)
    np.testing.assert_allclose(rows["sigma1"] - rows["sigma3"], 2 * rows["tau"], atol=1e-12)
    np.testing.assert_allclose(rows["sigma2"], 1.0, atol=1e-12)
    units = json.loads((rdir / "history_units.json").read_text())["columns"]
    assert set(units) == set(HISTORY3D_COLUMNS + AXES3D_COLUMNS)
    assert (tmp_path / "cyclic_shear_loops.png").exists()
    # the uniformity view of the run: volume means of the ratios are 1 (traction BCs)
    u = e["stress_uniformity"]
    assert (rdir / STRESS_HISTOGRAM_PNG).exists() and u["figure"].endswith(STRESS_HISTOGRAM_PNG)
    for which in ("peak", "last"):
        for k in ("sigma1", "tau"):
            assert abs(u[which][k]["mean"] - 1) < 1e-7, (which, k, u[which])
            assert u[which][k]["min"] < 1 < u[which][k]["max"]       # a random box is not uniform
    assert u["peak"]["tau_applied"] == pytest.approx(max(abs(h["tau"])), rel=1e-12)


def test_3d_amplitudes_are_checked_against_sigma0():
    sc = {"medium": {"name": "random", "cells": [2, 2, 2]},
          "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": 0.0, "amplitudes": [1.0]}}
    with pytest.raises(SceneError, match=r"loading\.amplitudes\[0\].*σ3"):
        validate_scene(sc)


# ------------------------------------------------------------ the stress-uniformity view
def test_homogeneous_box_has_ratio_one_everywhere():
    """All eight cells of a 2×2×2 box in one (arbitrary) orientation: the FE
    solution is uniform, every element carries the applied stress: the
    ratios of σ1 and τ are 1 to 1e-10 at every step recorded (the hook of
    run3d on the stepping loop's on_step)."""
    Q = Rotation.from_euler("zyx", [20.0, 35.0, 50.0], degrees=True).as_matrix().T
    solver = _one_orientation(Q, cells=(2, 2, 2))
    rec = UniformityRecorder()
    steps = []

    def on_step(row, s):
        rec.record(row["step"], [row[f"s{c}"] for c in ("xx", "yy", "zz", "yz", "xz", "xy")],
                   s.material.fields()["stress"], s.asm.dx)
        u = uniformity(rec.last["element_stress"], rec.last["applied"], rec.last["volumes"])
        steps.append(u)

    r = cyclic_shear(solver, 1.0, 60.0, 0.2, 1, 8, CTL, on_step=on_step)
    assert not r.message and len(steps) == r.steps
    for u in steps:
        for k in ("sigma1", "tau"):
            if u[k] is None:
                continue
            assert max(abs(u[k]["min"] - 1), abs(u[k]["max"] - 1)) <= 1e-10 and u[k]["std"] <= 1e-10
    s = rec.summary()
    assert s["peak"]["tau_applied"] == pytest.approx(0.2, rel=1e-12) and s["last"]["step"] == r.steps
    # the first peak of |τ| (+τ_c at the end of the first quarter, σ1 at α; the later ±τ_c peaks are equal)
    assert s["peak"]["step"] == 2 and abs(s["peak"]["alpha"] - 60.0) <= 1e-9


def test_volume_average_of_element_stress_is_the_applied_stress(tmp_path):
    """Traction boundary conditions on statically determinate supports: the
    volume average of the FE stress equals the applied stress (∫σ dV = ∮ x⊗t
    dA) to the Newton tolerance (1e-8 relative residual): checked on a
    random box after a cycle, and through the scene for a strain-controlled
    triaxial run (the view is hooked for every 3-D path)."""
    solver = _random_box(seed=4)
    r = cyclic_shear(solver, 1.0, ALPHA, 0.3, 1, 8, CTL)
    last = r.rows[-1]
    applied = np.array([last[f"s{c}"] for c in ("xx", "yy", "zz", "yz", "xz", "xy")])
    se, vol = element_mean_stress(solver.material.fields()["stress"], solver.asm.dx)
    mean = (vol @ se) / vol.sum()
    assert np.max(np.abs(mean - applied)) <= 1e-7 * np.abs(applied).max()
    assert np.ptp(se[:, 2]) > 1e-3                       # the elements do differ
    sc = {"medium": {"name": "random", "cells": [2, 2, 2], "orientations": "random", "seed": 2},
          "loading": {"path": "triaxial", "sigma0": 1.0, "control": "strain", "strain_max": 2e-4},
          "output": {"plots": False}}
    summary, _ = run_scene(sc, out=tmp_path)
    u = summary["runs"][0]["stress_uniformity"]
    assert "figure" not in u                             # plots = false: the numbers only
    assert u["peak"]["alpha"] == pytest.approx(0.0, abs=1e-9)   # compression: σ1 along z
    for which in ("peak", "last"):
        for k in ("sigma1", "tau"):
            assert abs(u[which][k]["mean"] - 1) < 1e-7, (which, k, u[which])
