"""Strain control through and past the peak (skfem_granular.fe.stepping, skfem_granular.loading):
retracing the stress-controlled curve, the peak and the stress-control limit,
work ≥ 0, homogeneity in σ0, strain- vs stress-controlled cyclic loops, bad
keys.  Medium 2 (16 × 16) and medium 1 at the default stepping."""
import numpy as np
import pytest

from skfem_granular.fe.stability import det_sign
from skfem_granular.fe.stepping import StrainControl
from skfem_granular.loading.axes import gamma_weights, strain_vector
from skfem_granular.fe.newton import NewtonFailure, Solver
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.key_types import SceneError
from skfem_granular.loading import (StepControl, cyclic_shear, cyclic_shear_strain, principal_to_fe, pure_shear,
                                   strain_controlled_pure_shear)
from skfem_granular.fe.media import build_mesh, load_medium
from skfem_granular.scene.schema import loads_scene

FIXED = dict(initial_step=0.02, max_step=0.02, grow=1.0)     # Δγ = 0.02 σ0/G_max, never grown


def shear_strain_path(sol, sigma0, alpha, ctl, mode="strain", **kw):
    """(history, G_max, failure) of strain (or arc-length) controlled pure shear."""
    h = strain_controlled_pure_shear(sol, sigma0, alpha, ctl, control=mode, **kw)
    return h, h.G_max, h.failure


def solver(medium="medium2"):
    mm = build_mesh(load_medium(medium))
    b = mm.basis()
    return Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L)


@pytest.fixture(scope="module")
def strain_path():
    return shear_strain_path(solver(), 1.0, 0.0, StepControl(**FIXED), eig_every=5)


def test_constraint_vector_is_the_mean_gamma():
    """cᵀu equals γ = ε1 − ε2 of the area-averaged strain (for any u), and
    det_sign of a diagonal matrix is the sign of its determinant."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    s = solver()
    u = np.random.default_rng(1).standard_normal(s.asm.N)
    for alpha in (0.0, 30.0, 45.0):
        em = s.asm.average(s.asm.strain(u))
        E = np.array([[em[0], em[2] / 2], [em[2] / 2, em[1]]])
        a = np.deg2rad(alpha)
        d1, d2 = np.array([np.sin(a), np.cos(a)]), np.array([np.cos(a), -np.sin(a)])
        g = -(d1 @ E @ d1) + (d2 @ E @ d2)
        assert strain_vector(s, gamma_weights(alpha)) @ u == pytest.approx(g, rel=1e-12, abs=1e-14)
    for diag in ([1.0, 2.0, 3.0], [1.0, -2.0, 3.0], [-1.0, -2.0, 3.0, 0.5]):
        M = sp.diags(diag) @ sp.csc_matrix(np.eye(len(diag))[::-1])      # a permuted diagonal
        assert det_sign(spla.splu(M.tocsc())) == np.sign(np.linalg.det(M.toarray()))


def test_strain_control_retraces_stress_control(strain_path):
    """Below the stress-control limit the equilibrium path is the same:
    driving the stress-controlled Newton through the τ of every
    strain-controlled step gives the same γ (the same increments, so no
    step error: only the Newton tolerance 1e-8, amplified by the tangent's
    conditioning near the limit — 1e-5 relative).  The first local maximum
    of τ on the strain path is the stress-control limit: not below the
    bracketed τ_f by more than its resolution and not above the load at
    which stress control failed."""
    h, G, f = strain_path
    s = solver()
    ref = pure_shear(s, 1.0, 0.0, StepControl())
    tf, hi = ref.failure["tau"], ref.failure["bracket"][1]
    s = solver()
    s.set_isotropic(1.0)
    n = 0
    for row in h.rows:
        if row["tau"] >= tf:
            break
        s.solve_step(principal_to_fe(1.0 + row["tau"], 1.0 - row["tau"], 0.0))
        s.commit()
        em = s.mean_strain()
        E = np.array([[em[0], em[2] / 2], [em[2] / 2, em[1]]])
        g = -E[1, 1] + E[0, 0]                         # α = 0: d1 = y, d2 = x
        assert g == pytest.approx(row["gamma"], rel=1e-5)
        n += 1
    assert n > 10
    scl = f["stress_control_limit"]
    assert tf * (1 - 1e-3) <= scl["tau"] <= hi * (1 + 1e-8)


def test_peak_is_passed_and_never_exceeded(strain_path):
    """The path goes through the peak: τ after the recorded peak stays below
    it, the last τ is lower, γ grows monotonically (strain control), and the
    peak is at least the stress-control limit."""
    h, G, f = strain_path
    tau, gam = h.array("tau"), h.array("gamma")
    i = int(np.flatnonzero(h.array("step") == f["step"])[0])
    assert f["peak_passed"] and f["tau"] == tau[i] and f["gamma"] == gam[i]
    assert np.all(tau[i + 1:] <= f["tau"]) and tau[-1] < f["tau"]
    assert np.all(np.diff(gam) > 0)
    assert gam[-1] >= 2 * f["gamma"] * (1 - 1e-12)            # the default stop: twice γ at the peak
    assert f["tau"] >= f["stress_control_limit"]["tau"]
    assert set(f["det_sign"]) <= {-1, 1} and f["det_sign"][0] == 1   # K_ff regular, positive start


def test_work_is_nonnegative_along_the_path(strain_path):
    """External work W = ∫ σ⁰ : dε̄ (Hill: the boundary work of uniform
    tractions is σ⁰ times the mean strain) from the isotropic start: every
    increment ≥ 0 up to and past the peak (the frictional dissipation plus
    the stored energy never decrease on this path) — checked per step."""
    h, G, f = strain_path
    S = np.stack([h.array(c) for c in ("sxx", "syy", "sxy")])
    E = np.stack([h.array(c) for c in ("exx", "eyy", "gxy")])
    e0 = np.array([solver_initial_strain(), solver_initial_strain(), 0.0])
    S = np.column_stack([principal_to_fe(1.0, 1.0, 0.0), S])
    E = np.column_stack([e0, E])
    dW = np.sum(0.5 * (S[:, 1:] + S[:, :-1]) * np.diff(E, axis=1), axis=0)
    assert np.all(dW >= 0), dW.min()


def solver_initial_strain():
    s = solver()
    s.set_isotropic(1.0)
    return float(s.material.initial_strain)


def test_peak_is_invariant_in_sigma0(strain_path):
    """Hertz–Mindlin has no stress scale: with steps Δγ in σ0/G_max ∝ σ0^{2/3}
    the σ0 = 8 path is the σ0 = 1 path scaled, τ by 8 and γ by 4: row by
    row to 1e-6 (the Newton tolerance) as long as the two runs take the same
    steps.  At the first limit the Newton iteration is on a knife edge: one
    run may cut a step the other does not (measured: σ0 = 8 cuts one at
    step 27).  Past a limit the state carries the slip history of the steps
    taken, so from there the two paths differ by the step error (measured
    2e-6 at the peak); the peak τ is compared to 1e-4, which still fails for
    any stress scale in the model (it would shift τ/σ0 by O(1) between
    σ0 = 1 and 8), its γ/σ0^{2/3} to the sampling interval."""
    h, G, f = strain_path
    h8, G8, f8 = shear_strain_path(solver(), 8.0, 0.0, StepControl(**FIXED), eig_every=0)
    assert f8["ratio"] == pytest.approx(f["ratio"], rel=1e-4)
    # γ at a flat peak is known to its sampling: between the neighbouring steps
    gam = h.array("gamma")
    i = int(np.flatnonzero(h.array("step") == f["step"])[0])
    assert gam[i - 1] * (1 - 1e-9) <= f8["gamma"] / 4 <= gam[min(i + 1, len(gam) - 1)] * (1 + 1e-9)
    n = min(len(h.rows), len(h8.rows))
    same = np.flatnonzero(np.abs(h8.array("gamma")[:n] / 4 / h.array("gamma")[:n] - 1) > 1e-9)
    k = same[0] if same.size else n
    assert k > 10
    np.testing.assert_allclose(h8.array("tau")[:k] / 8, h.array("tau")[:k], rtol=1e-6)


def test_strain_cycle_matches_stress_cycle():
    """A strain-controlled loop of the γ_c of a stress-controlled loop ±τ_c
    gives the same G_sec and damping within 1 % (second cycle, medium 1,
    α = 45°, τ_c = 0.2 σ0).  The loops differ only by the discretisation
    (equal Δτ vs equal Δγ, trapezoidal loop area, O(Δ²)) and the memory of
    the first quarter-cycle, both far below 1 % at 24 steps per cycle."""
    ctl = StepControl()
    c = cyclic_shear(solver("medium1"), 1.0, 45.0, 0.2, 2, 24, ctl)
    ref = c.cycles[-1]
    c2 = cyclic_shear_strain(solver("medium1"), 1.0, 45.0, ref["gamma_amplitude"], 2, 24, ctl)
    got = c2.cycles[-1]
    assert got["gamma_amplitude"] == pytest.approx(ref["gamma_amplitude"], rel=1e-9)
    assert got["G_secant"] == pytest.approx(ref["G_secant"], rel=1e-2)
    assert got["damping"] == pytest.approx(ref["damping"], rel=1e-2)
    assert all(x["loop_area"] > 0 for x in c2.cycles)           # a closed strain cycle dissipates


def _fail_once(sol, at):
    """Make the ``at``-th Newton solve of ``sol`` fail once (a stalled step,
    as at a stick–slip corner); returns the list of attempted sizes."""
    real, calls = sol.newton, []

    def newton(*a, **k):
        calls.append(1)
        if len(calls) == at:
            raise NewtonFailure("injected: no convergence", retryable=True)
        return real(*a, **k)
    sol.newton = newton
    return calls


@pytest.mark.parametrize("control", ["strain", "stress"])
def test_a_fixed_step_leg_grows_back_after_a_cut(control):
    """A cyclic leg of 24 steps per cycle whose 8th step (the 2nd of the
    half-cycle leg to −τ_c) fails once (medium 1,
    α = 45°, τ_c = 0.2 σ0 or its γ_c): the step is halved there and then
    grows back (×1.5 on easy steps) to the nominal 1/24 of the cycle, never
    beyond.  Before, a cut made every later step of the leg half as large
    (and a leg cut at many corners took thousands of steps: the modulus-
    reduction amplitudes that stopped at max_steps).  The loop is the same
    as without the failure to the stepping's discretisation error."""
    ctl = StepControl()
    ref_sol, sol = solver("medium1"), solver("medium1")
    if control == "strain":
        run = lambda s: cyclic_shear_strain(s, 1.0, 45.0, 2.5e-4, 1, 24, ctl)
    else:
        run = lambda s: cyclic_shear(s, 1.0, 45.0, 0.2, 1, 24, ctl)
    ref = run(ref_sol)
    _fail_once(sol, 8)
    got = run(sol)
    assert got.cut_steps == ref.cut_steps + 1
    # the failed step is taken in two halves, then 1.5× steps: a step or two
    # more than the 6 + 24 of the reference (the first quarter + a cycle); a
    # leg that stays at half steps after its 2nd takes 12 more
    assert len(ref.rows) <= len(got.rows) <= len(ref.rows) + 2
    key = "gamma" if control == "strain" else "tau"
    x = np.abs(np.diff(got.array(key)))
    nominal = np.abs(np.diff(ref.array(key))).max()
    assert x.max() <= nominal * (1 + 1e-9)
    assert got.cycles[-1]["G_secant"] == pytest.approx(ref.cycles[-1]["G_secant"], rel=1e-2)
    assert got.cycles[-1]["damping"] == pytest.approx(ref.cycles[-1]["damping"], rel=2e-2)


BASE = '[medium]\nname = "medium2"\n[loading]\npath = "{path}"\nsigma0 = [1.0]\n{extra}\n'


@pytest.mark.parametrize("path, extra, key", [
    ("pure-shear", "alpha = [0.0]\ncontrol = 'strain'\ngamma_max = -1e-3", "loading.gamma_max"),
    ("pure-shear", "alpha = [0.0]\ncontrol = 'strain'\ngamma_max = 0.0", "loading.gamma_max"),
    ("pure-shear", "alpha = [0.0]\ncontrol = 'displacement'", "loading.control"),
    ("pure-shear", "alpha = [0.0]\ngamma_max = 1e-3", "loading.gamma_max"),
    ("pure-shear", "alpha = [0.0]\ncontrol = 'strain'\nto_failure = false\ntargets = [0.2]", "loading.targets"),
    ("isotropic", "targets = [1.0]\ncontrol = 'strain'", "loading.control"),
    ("cyclic-isotropic", "amplitude = 0.5\ncontrol = 'strain'", "loading.control"),
    ("moduli", "ratios = [1.0, 2.0]\ncontrol = 'arc-length'", "loading.control"),
    ("cyclic-shear", "alpha = [0.0]\namplitudes = [0.2]\ncontrol = 'strain'", "loading.amplitudes[0]"),
    ("cyclic-shear", "alpha = [0.0]\namplitudes = [1e-4]\ncontrol = 'arc-length'", "loading.control"),
])
def test_bad_control_keys(path, extra, key):
    text = BASE.format(path=path, extra=extra).replace("sigma0 = [1.0]\ntargets", "targets") \
        if path == "isotropic" else BASE.format(path=path, extra=extra)
    with pytest.raises(SceneError) as e:
        loads_scene(text)
    assert key in str(e.value)


def test_strain_scene_runs_and_records_failure(tmp_path):
    """A scene with control = 'strain' and gamma_max stops at gamma_max, and
    summary.json's failure says how the peak was found; history.csv holds
    every step."""
    from skfem_granular.app.run import run_scene
    sc = loads_scene(BASE.format(path="pure-shear", extra="alpha = [0.0]\ncontrol = 'strain'\n"
                                 "gamma_max = 6e-4\nmax_step = 0.02"))
    summ, hists = run_scene(sc, out=tmp_path)
    e = summ["runs"][0]
    g = hists[e["label"]]["gamma"]
    assert g[-1] == pytest.approx(6e-4, rel=1e-9)
    assert e["failure"]["control"] == "strain" and "maximum of τ" in e["failure"]["found_by"]
    assert isinstance(e["line_search_cuts"], int) and e["line_search_cuts"] >= 0
    lines = (tmp_path / e["label"] / "history.csv").read_text().splitlines()
    assert len([x for x in lines if x]) == e["steps"] + 2   # header, step 0, the steps


def test_arc_length_reaches_the_same_peak(strain_path):
    """Crisfield's cylindrical arc length follows the same curve: its peak
    τ equals the strain-controlled one to the peak sampling
    (failure_resolution = 1e-3 of γ at a flat top: τ to ≪ 1e-3)."""
    h, G, f = strain_path
    ha, Ga, fa = shear_strain_path(solver(), 1.0, 0.0, StepControl(), mode="arc-length", eig_every=0)
    assert fa["peak_passed"]
    assert fa["tau"] == pytest.approx(f["tau"], rel=1e-3)


def test_line_search_carries_the_path_past_a_stick_slip_cycle():
    """Medium 2 at α = 45° with Δγ up to 0.05 σ0/G_max: past the peak, full
    Newton steps cycle (points flip between gross slip and stick from one
    iterate to the next) and without the line search (and the corner retry) the path stopped at
    γ = 4.4e-4 (no convergence in 30 iterations, residual 3e-6).  With it the
    path goes on to twice γ at the peak, every step in equilibrium to the
    Newton tolerance, τ below the peak after it, and the cuts are counted."""
    ctl = StepControl(max_step=0.05)
    h, G, f = shear_strain_path(solver(), 1.0, 45.0, ctl, eig_every=0)
    assert f["peak_passed"] and f["reason"] == "path followed to its end"
    g, tau = h.array("gamma"), h.array("tau")
    assert g[-1] >= 2.0 * f["gamma"] * (1 - 1e-9)
    assert np.all(tau[g > f["gamma"]] <= f["tau"])
    assert h.max_residual < 1e-8
    assert h.line_search_cuts > 0
    # the full-step Newton (no halving, no corner retry) does not get there:
    # the test shows the line search at work; with the corner retry (the
    # regularised cap, fe.newton) and still no halving it does
    saved = StrainControl.line_search
    try:
        StrainControl.line_search = 0
        s0 = solver()
        s0.corner_retry = False
        h0, _, f0 = shear_strain_path(s0, 1.0, 45.0, ctl, eig_every=0)
        h1, _, f1 = shear_strain_path(solver(), 1.0, 45.0, ctl, eig_every=0)
    finally:
        StrainControl.line_search = saved
    assert h0.line_search_cuts == 0 and h0.corner_retries == 0
    assert h0.array("gamma")[-1] < 2.0 * f0["gamma"]
    assert h1.line_search_cuts == 0 and h1.corner_retries > 0
    # every retried step polished to the report's cap (cap error 0) or within the bound
    assert (h1.cap_error == 0.0) if h1.retries_polished == h1.corner_retries else 0 < h1.cap_error <= 1e-3
    assert f1["peak_passed"] and h1.array("gamma")[-1] >= 2.0 * f1["gamma"] * (1 - 1e-9)
