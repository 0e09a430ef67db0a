"""The anisotropic-moduli path (report §5.1, Eqs. 22–23; Ch. 2, Eqs. 3–5):
one sc array in its axes has the closed-form D and G at anisotropic stress
and the closed-form velocity exponents; the elastic tangent of a rotated
array is the uniform-stress Hertz–Mindlin stiffness and symmetric, the
loading-sign one is not; the icosahedral box under isotropic stress has
isotropic velocities inside the Reuss–Voigt gap; bad keys name the key."""
import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.app.run import run_scene
from skfem_granular.fe import voigt
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media3d import Medium3D, build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.orientations import cubic_bounds, stiffness_of_moduli
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.anisotropic_moduli import (AXES, anisotropic_moduli, christoffel_velocities,
                                                       fit_exponents, principal_fe, sc_density, velocity_record)
from skfem_granular.loading.history3d import MODULUS_PROBE
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra
from skfem_granular.packings.regular_arrays import DYN_CM2_PER_KGF_CM2
from skfem_granular.scene import validate_scene
from scene_errors import scene_error

MAT = QUARTZ_1964
RA_TO_FE = [0, 1, 2, 5, 4, 3]          # regular_arrays Voigt (11, 22, 33, 12, 13, 23) → FE (…, 23, 13, 12)
STEPS = StepControl(initial_step=0.1, max_step=0.25)


def _solver(medium):
    mm = build_mesh_3d(medium)
    b = mm.basis()
    return Solver(b, ArrayElementMaterial3D(mm.rotations, b.X.shape[1], material=MAT), mm.L)


def _one(Q):
    return _solver(Medium3D(name="one", cells=(1, 1, 1), rotations=np.asarray(Q)[None]))


def _closed_form_stiffness(sig_axes):
    """Hertz normal and Mindlin initial tangential stiffness of the sc array
    (Eqs. 19–23) at the normal stresses σ_ii of its axes, FE Voigt order."""
    D, G = ra.sc_moduli(sig_axes, MAT)
    return np.diag([D[0], D[1], D[2], G[1, 2], G[0, 2], G[0, 1]])


def test_christoffel_velocities_of_isotropic_and_orthotropic_stiffness():
    """Isotropic (K, G): V_p = √((K + 4G/3)/ρ), every V_s = √(G/ρ) (a
    degenerate S pair); orthotropic: V_p = √(C_aa/ρ), V_s(a, b) = √(C_abab/ρ);
    m/s from kgf/cm² and g/cm³."""
    rho, K, G = 1.4, 2000.0, 1500.0
    v = lambda M: math.sqrt(M * DYN_CM2_PER_KGF_CM2 / rho) / 100.0
    vp, vs = christoffel_velocities(stiffness_of_moduli(K, G), rho)
    np.testing.assert_allclose(vp, v(K + 4 * G / 3), rtol=1e-13)
    np.testing.assert_allclose(vs[~np.eye(3, dtype=bool)], v(G), rtol=1e-13)
    C = np.diag([3000.0, 3100.0, 3200.0, 1500.0, 1510.0, 1490.0])
    C[0, 1] = C[1, 0] = 40.0
    vp, vs = christoffel_velocities(C, rho)
    np.testing.assert_allclose(vp, [v(3000.0), v(3100.0), v(3200.0)], rtol=1e-13)
    for (a, b), k in {(1, 2): 3, (0, 2): 4, (0, 1): 5}.items():
        assert math.isclose(vs[a, b], v(C[k, k]), rel_tol=1e-13) and math.isclose(vs[b, a], v(C[k, k]), rel_tol=1e-13)


def test_one_array_in_its_axes_has_the_closed_form_moduli():
    """D_i ∝ σ_ii^(1/3), G_ij of Eq. 23 (independent of σ_kk), at σ = (0.7, 1.0, 1.4).

    D: the Hertz law is smooth, central differences are exact to O(probe²)
    (1e-6 asked); the one-sided loading probe (Δ_L = 10⁻³ p) has the
    secant's first-order error Δ_L/(6σ_ii), with its sign.  G: no contact carries shear (principal stresses along the
    axes), so both probe signs are on the virgin Mindlin curve, whose secant
    over the probe is below the tangent by ≈ Δ/(6fσ_ii) ≤ 5e-5 (Δ = 1e-4 p):
    G/G_closed − 1 must lie in [−1e-4, 0] (the loading probe, one-sided over
    Δ_L = 10⁻³ p: [−1e-3, 0])."""
    sig = np.array([0.7, 1.0, 1.4])
    r = anisotropic_moduli(_one(np.eye(3)), sig, STEPS)
    assert r.moduli["slid_fraction"] == 0.0
    np.testing.assert_array_equal(r.moduli["loading"]["stress"], sig)
    for which in ("elastic", "loading"):
        m = r.moduli[which]                    # the elastic probes at the reversed stress (10⁻³ p towards p)
        D, G = ra.sc_moduli(m["stress"], MAT)
        vp, vs = ra.sc_wave_velocities(m["stress"], MAT)
        err = np.array([m["D"][c] for c in "xyz"]) / D - 1.0
        if which == "elastic":
            assert np.abs(err).max() <= 1e-6, err
        else:
            # one-sided: the secant of D ∝ σ^(1/3) over ±Δ_L is D(1 ± Δ_L/(6σ)), + for more compression
            g = np.where(sig >= sig.mean(), 1.0, -1.0)
            assert m["probe_size"] == 1e-3 * sig.mean()
            np.testing.assert_allclose(err, g * m["probe_size"] / (6 * sig), rtol=0, atol=1e-6)
        g = np.array([m["G"]["yz"] / G[1, 2], m["G"]["xz"] / G[0, 2], m["G"]["xy"] / G[0, 1]]) - 1.0
        assert np.all(g <= 1e-8) and np.all(g >= (-1e-4 if which == "elastic" else -1e-3)), (which, g)
        tol = 1e-4 if which == "elastic" else 1e-3
        np.testing.assert_allclose([m["V_p"][c] for c in AXES], vp, rtol=tol)
        for a, b in itertools.permutations(range(3), 2):
            assert abs(m["V_s"][AXES[a] + AXES[b]] / vs[a, b] - 1) <= tol
    C = np.array(r.moduli["elastic"]["stiffness"])
    off = C - np.diag(np.diag(C))
    assert np.abs(off).max() <= 1e-6 * np.abs(C).max()          # orthotropic in the array axes, ν_array = 0


def test_one_array_gives_the_closed_form_exponents():
    """Over a 2³ factorial of stress states the fitted exponents are those of
    Eqs. 22–23: V_p = L σa^(1/6) (n_b = n_c = 0), V_s with n_a = n_b and
    n_c = 0 (G_ij is symmetric in i, j and independent of σ_kk), and the FE
    fit equals the fit of the closed form over the same states."""
    solver = _one(np.eye(3))
    recs, cf = [], []
    for s in itertools.product((0.8, 1.25), repeat=3):
        r = anisotropic_moduli(solver, s, STEPS)
        recs.append(velocity_record(r.moduli))
        cf.append((s, *ra.sc_wave_velocities(np.array(s), MAT)))
    fit, ref = fit_exponents(recs), fit_exponents(cf)
    np.testing.assert_allclose(fit["V_p"]["n"], [1 / 6, 0.0, 0.0], atol=1e-6)
    assert fit["V_p"]["rms"] <= 1e-6
    na, nb, nc = fit["V_s"]["n"]
    # n_c: the virgin secant of G (≈ Δ/(6fσ_ii) low, Δ = 10⁻⁴ p) moves with σ_c through p; its
    # log-derivative is ≤ 10⁻⁴/(6f)/3/2 ≈ 6e-6 in V, so 1e-5 is asked
    assert abs(na - nb) <= 1e-6 and abs(nc) <= 1e-5, fit["V_s"]
    np.testing.assert_allclose(fit["V_s"]["n"], ref["V_s"]["n"], atol=1e-5)
    # the closed form's split: d log G_ij / d log σ_ii = (1/3) σ_jj^(1/3)/(σ_ii^(1/3) + σ_jj^(1/3)) → 1/12 of V
    assert abs(na - 1 / 12) <= 2e-3 and abs(na + nb + nc - 1 / 6) <= 1e-5


def test_rotated_array_elastic_tangent_is_hertz_mindlin_and_symmetric():
    """One array at a generic rotation under σ = (0.7, 1.0, 1.4): its contacts
    carry tangential force.  The elastic tangent (after the reversal of 10⁻³ p)
    is the rotated Hertz + initial-Mindlin stiffness at the array's normal
    stresses: the unloading branch at the reversal is softer by about
    reversal/(6fN) relative (measured 0.08 × the reversal over 10⁻²…10⁻³, with
    probes of 10⁻⁴ and 10⁻⁵ p alike), so 3e-4 is asked in norm; its
    compliance is symmetric to 1e-4 of its largest entry (the same order).  The
    loading-sign tangent includes slip: softer and not symmetric."""
    Q = Rotation.from_euler("zyx", [20, 35, 10], degrees=True).as_matrix().T
    sig = np.array([0.7, 1.0, 1.4])
    r = anisotropic_moduli(_one(Q), sig, STEPS)
    m = r.moduli["elastic"]
    Sa = Q @ voigt.voigt_to_stress(-principal_fe(m["stress"])) @ Q.T      # compression positive, array axes
    Cref = voigt.rotate_stiffness(_closed_form_stiffness(np.diag(Sa)), Q)
    C = np.array(m["stiffness"])
    assert np.linalg.norm(C - Cref) <= 3e-4 * np.linalg.norm(Cref), np.linalg.norm(C - Cref) / np.linalg.norm(Cref)
    S = np.array(m["compliance"])
    assert np.abs(S - S.T).max() <= 1e-4 * np.abs(S).max()
    # the reversal moved the largest deviator component by 10⁻³ p, towards p
    p = sig.mean()
    np.testing.assert_allclose(np.abs(np.array(m["stress"]) - sig).max(), 1e-3 * p, rtol=1e-12)
    ld = r.moduli["loading"]
    Sl = np.array(ld["compliance"])
    assert np.abs(Sl - Sl.T).max() >= 1e-2 * np.abs(Sl).max()
    assert all(ld["G"][c] < m["G"][c] for c in ("yz", "xz", "xy"))


def test_icosahedral_box_is_isotropic_under_isotropic_stress():
    """The icosahedral 5×4×3 box (every rotation once) at σ = (1, 1, 1): V_p
    equal along x, y, z and all six V_s equal, to the Reuss–Voigt gap of the
    sc array's cubic stiffness (half its relative width in velocity), each G
    inside the bounds, V = √(M/ρ) with ρ the sc packing's density."""
    med = random_medium_3d(cells=[5, 4, 3], seed=0, orientations="icosahedral")
    r = anisotropic_moduli(_solver(med), (1.0, 1.0, 1.0), STEPS, probe=MODULUS_PROBE)
    m = r.moduli["elastic"]
    b = cubic_bounds(ra.stiffness("sc", 1.0, MAT)[np.ix_(RA_TO_FE, RA_TO_FE)])
    gap = (b["G_voigt"] - b["G_reuss"]) / b["G_reuss"]                  # 1.7e-3
    vp, vs = np.array(list(m["V_p"].values())), np.array(list(m["V_s"].values()))
    assert vp.max() / vp.min() - 1 <= 0.5 * gap * (4 / 3) * b["G_voigt"] / (b["K"] + 4 / 3 * b["G_reuss"])
    assert vs.max() / vs.min() - 1 <= 0.5 * gap
    for c in ("yz", "xz", "xy"):
        assert b["G_reuss"] <= m["G"][c] <= b["G_voigt"], (c, m["G"][c], b)
    rho = sc_density()
    assert math.isclose(rho, 2.65 * math.pi / 6, rel_tol=1e-14)
    for c in "xyz":
        assert math.isclose(m["V_p"][c], math.sqrt(m["D"][c] * DYN_CM2_PER_KGF_CM2 / rho) / 100, rel_tol=1e-3)


def test_scene_runs_one_run_per_state(tmp_path):
    sc = {"medium": {"name": "random", "cells": [1, 1, 1], "seed": 2},
          "loading": {"path": "anisotropic-moduli", "states": [[1.0, 1.0, 1.3], [0.8, 1.0, 1.0]],
                      "initial_step": 0.1, "max_step": 0.25}}
    summary, _ = run_scene(sc, out=tmp_path)
    runs = summary["runs"]
    assert [e["label"] for e in runs] == ["anisotropic-moduli_st1-1-1.3", "anisotropic-moduli_st0.8-1-1"]
    for e, s in zip(runs, ([1.0, 1.0, 1.3], [0.8, 1.0, 1.0])):
        assert e["status"] == "ok", e.get("reason")
        m = e["moduli"]
        assert m["state"] == s and m["units"]["velocity"] == "m/s" and m["density"] == sc_density()
        assert set(m["elastic"]["V_s"]) == {"xy", "xz", "yx", "yz", "zx", "zy"}
        assert (tmp_path / e["label"] / "history.csv").exists()


def _bad(loading, key, medium=None):
    return scene_error({"medium": medium or {"name": "random", "cells": [2, 2, 2]}, "loading": loading}, key)


def test_bad_keys_name_the_key():
    L = {"path": "anisotropic-moduli", "states": [[1.0, 1.0, 1.4]]}
    msg = _bad(dict(L), "loading.path", medium={"name": "medium1"})
    assert "3-D" in msg
    _bad(dict(L, states=[[1.0, 1.4]]), "loading.states")
    _bad(dict(L, states=[[1.0, -1.0, 1.4]]), "loading.states")
    _bad(dict(L, states=[[1.0, 1.0, 1.4], [1.0, 1.0, 1.4]]), "loading.states")
    _bad(dict(L, states=1.0), "loading.states")
    _bad(dict(L, probe=0.5), "loading.probe")
    msg = _bad(dict(L, reversal=5e-4), "loading.reversal")
    assert "10 × probe" in msg
    _bad(dict(L, control="strain"), "loading.control")
    _bad(dict(L, sphere_density=0.0), "loading.sphere_density")
    ok = validate_scene({"medium": {"name": "random", "cells": [2, 2, 2]}, "loading": L})
    assert [r.label for r in ok.runs()] == ["anisotropic-moduli_st1-1-1.4"]
    assert validate_scene(ok.to_dict()) == ok
