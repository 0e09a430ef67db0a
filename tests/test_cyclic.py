"""Chapters 8.3 and 9: biaxial loading, cyclic isotropic and cyclic shear
loading, constrained moduli — against the report's findings and first
principles (loop closure, energy ≥ 0, symmetry, scale invariance)."""
import numpy as np
import pytest

from skfem_granular.app.run import run_scene

AMPS = [0.2, 0.3, 0.35, 0.4, 0.43]          # τ_c/σ0, report §9.2
CYC = dict(cycles=2, steps_per_cycle=24)


def cyclic(sigma0, amps, medium="medium1", alpha=45):
    s, h = run_scene({"medium": {"name": medium},
                      "loading": dict(path="cyclic-shear", sigma0=sigma0, alpha=alpha,
                                      amplitudes=[a * sigma0 for a in amps], **CYC)})
    return s["runs"], h


@pytest.fixture(scope="module")
def cyc1():
    return cyclic(1.0, AMPS)


def test_cyclic_isotropic_loop_closes():
    """§9.1, Fig. 65: 3 ± 2 kgf/cm², nonlinear elastic — no loop."""
    s, h = run_scene({"medium": {"name": "medium1"},
                      "loading": {"path": "cyclic-isotropic", "sigma0": 3.0, "amplitude": 2.0, "cycles": 3}})
    e = s["runs"][0]
    assert e["loop_closure"]["closed"] and max(e["loop_closure"]["per_cycle"]) < 1e-9
    hh = h[e["label"]]
    ev = -(hh["exx"] + hh["eyy"])
    sig = hh["sigma1"]
    # unloading retraces loading: ε_v is one function of σ on every branch
    order = np.argsort(sig)
    ref = np.interp(sig, sig[order], ev[order])
    assert np.max(np.abs(ev - ref)) < 1e-8 * np.ptp(ev)


def test_damping_grows_and_modulus_falls_with_amplitude(cyc1):
    runs, _ = cyc1
    last = [r["cycles"][-1] for r in runs]
    D = np.array([c["damping"] for c in last])
    G = np.array([c["G_ratio"] for c in last])
    assert np.all(np.diff(D) > 0), D
    assert np.all(np.diff(G) < 0), G
    assert np.all(G <= 1.0 + 1e-9)


def test_every_cycle_dissipates_and_loops_are_symmetric(cyc1):
    runs, _ = cyc1
    for r in runs:
        for c in r["cycles"]:
            assert c["loop_area"] >= 0 and c["damping"] >= 0
        c = r["cycles"][-1]
        # Masing: the loop about a virgin start is symmetric about the origin
        assert abs(c["gamma_center"]) < 0.02 * c["gamma_amplitude"], c
        assert abs(c["gamma_drift"]) < 1e-3 * c["gamma_amplitude"]


def test_cyclic_results_are_scale_free(cyc1):
    """G/G_max and damping depend on τ_c/σ0 only (Hertz–Mindlin has no scale)."""
    runs1, _ = cyc1
    ref = {round(r["parameters"]["loading"]["amplitudes"][0], 6): r["cycles"][-1] for r in runs1}
    for s0 in (0.5, 2.0):
        runs, _ = cyclic(s0, [0.3, 0.43])
        for r, a in zip(runs, (0.3, 0.43)):
            c, c1 = r["cycles"][-1], ref[a]
            assert c["G_ratio"] == pytest.approx(c1["G_ratio"], rel=1e-6)
            assert c["damping"] == pytest.approx(c1["damping"], rel=1e-5)
            assert c["gamma_amplitude"] == pytest.approx(c1["gamma_amplitude"] * s0 ** (2 / 3), rel=1e-6)


@pytest.mark.parametrize("s0", [0.5, 1.0, 2.0])
def test_biaxial_poisson_ratio_and_obliquity(s0):
    """§8.3: Poisson's ratio 0.02–0.05 in the report; we require 0.0–0.08 for
    the mean up to half the failure load.  The obliquity at failure,
    (σ1 − σ2)/(σ1 + σ2), is that of constant-mean-stress shear, τ_f/σ0."""
    s, _ = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "biaxial", "sigma0": s0}})
    e = s["runs"][0]
    nu = e["poisson_ratio"]
    assert 0.0 <= nu["initial"] <= 0.08 and 0.0 <= nu["mean_to_half_failure"] <= 0.08, nu
    s2, _ = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "pure-shear", "sigma0": s0, "alpha": 0}})
    assert e["failure"]["obliquity"] == pytest.approx(s2["runs"][0]["failure"]["ratio"], rel=0.03)


@pytest.mark.parametrize("s0,medium", [(1.0, "medium4"), (0.5, "medium2"), (2.0, "medium2")])
def test_constrained_moduli(s0, medium):
    """§9.3, Fig. 70: the modulus along σ1 rises with σ1 alone, the one along
    σ2 stays: D22(K)/D22(1) within ±10 % of 1; log-slope of D11(K)/D11(1)
    between 0.2 and 0.45 (the sc array gives 1/3; Kopperman et al. 1982's
    V_p ∝ σ_a^0.22 gives 0.44)."""
    K = [1.0, 1.5, 2.0]
    s, _ = run_scene({"medium": {"name": medium},
                      "loading": {"path": "moduli", "sigma0": s0, "ratios": K, "probe": 0.01}})
    m = s["runs"][0]["moduli"]
    D11 = np.array([x["D11_ratio"] for x in m])
    D22 = np.array([x["D22_ratio"] for x in m])
    assert np.all(np.abs(D22 - 1) <= 0.10), D22
    slope = np.polyfit(np.log(K), np.log(D11), 1)[0]
    assert 0.2 <= slope <= 0.45, slope


def test_unloading_probe_is_the_uniform_stress_elastic_estimate():
    """§9.3 with one-sided probes (medium 2, σ0 = 1 kgf/cm², K = 1 and 2.5).
    The probe that lowers σ1 − σ2 reverses every contact: the response is
    elastic, and D11(K)/D11(1), D22(K)/D22(1) must match the uniform-stress
    elastic estimate (sc arrays at the applied stress resolved in each
    element, Hertz + Mindlin's initial tangential stiffness, compliances
    averaged) to 1 %: the estimate neglects the stress non-uniformity between
    elements, and the uniform-strain (Voigt) estimate differs from it by only
    0.6 % at K = 2.5 (measured: FE 1.2677 vs 1.2633 for D11, 1.1079 vs 1.1110
    for D22).  The probe that raises σ1 − σ2 makes contacts slip: softer at
    K = 2.5 (measured 13 % and 28 % lower).  At K = 1 there is no shear
    history and the two probes differ only by the Hertz curvature of a
    finite probe, (1/3)·Δσ/σ ≈ 0.33 % at Δσ/σ = 0.01."""
    from skfem_granular.loading import uniform_stress_moduli
    from skfem_granular.fe.media import load_medium
    K = [1.0, 2.5]
    m = {}
    for sign in ("unload", "load"):
        s, _ = run_scene({"medium": {"name": "medium2"},
                          "loading": {"path": "moduli", "sigma0": 1.0, "ratios": K, "probe": 0.01,
                                      "probe_sign": sign}})
        m[sign] = s["runs"][0]["moduli"]
    D11, D22 = uniform_stress_moduli(load_medium("medium2").angles, 1.0, K)
    un, ld = m["unload"][1], m["load"][1]
    assert un["D11_ratio"] == pytest.approx(D11[1] / D11[0], rel=0.01)
    assert un["D22_ratio"] == pytest.approx(D22[1] / D22[0], rel=0.01)
    # the summary carries the same estimate
    assert un["D11_ratio_uniform_stress"] == pytest.approx(D11[1] / D11[0], rel=1e-12)
    assert ld["D11"] < un["D11"] and ld["D22"] < un["D22"]
    for k in ("D11", "D22"):
        assert m["load"][0][k] == pytest.approx(m["unload"][0][k], rel=0.005)


def test_probe_sign_is_validated():
    with pytest.raises(ValueError, match=r"loading\.probe_sign.*'central' \| 'load' \| 'unload'"):
        run_scene({"loading": {"path": "moduli", "sigma0": 1.0, "ratios": [1.0], "probe_sign": "up"}})
