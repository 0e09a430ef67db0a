"""Stick–slip corners (skfem_granular.fe.corners, the corner retry of
skfem_granular.fe.newton, the regularised cap of the sc array): the
regularised cap against its closed form and its tangent against finite
differences, the error that vanishes with ε_c, quadratic Newton convergence
on a step without state changes, and a strain-controlled path that stalled
at its peak before the retry and now passes it."""
import numpy as np
import pytest

from skfem_granular.contact import hertz
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.fe.corners import StateWatch, state_codes
from skfem_granular.fe.media import build_mesh, load_medium
from skfem_granular.fe.newton import Solver
from skfem_granular.loading import StepControl, principal_to_fe, strain_controlled_pure_shear


def one_point(sigma0=1.0):
    m = ArrayElementMaterial(np.array([0.0]), 1)
    e = m.set_isotropic(sigma0)
    return m, e


def shear(m, e, gamma, reg):
    """σ12 (law sign, kgf/cm²), D_xy,xy, cap error and slip of the point at
    γxy = gamma from the isotropic start, cap regularised by ``reg``."""
    m.cap_regularisation = reg
    s = e.copy()
    s[2] = gamma
    sig, D = m.integrate(s)
    out = m.fields("trial")
    ce = m.cap_error("trial")
    m.revert()
    return float(out["sigma12"][0, 0]), float(D[2, 2, 0, 0]), ce, bool(out["slip"][0, 0])


def polished_or_bounded(h, sol):
    """Every retried step of a path is polished to an equilibrium of the
    report's cap (cap error 0) or carries its cap error within the bound:
    the path's cap error is 0 exactly when every retried step was polished."""
    assert 0 <= h.retries_polished <= h.corner_retries and 0 <= h.retries_continued <= h.corner_retries
    if h.retries_polished == h.corner_retries:
        assert h.cap_error == 0.0
    else:
        assert 0.0 < h.cap_error <= sol.cap_error_max


def exact_equilibrium_check(sol, sigma0, alpha):
    """An ``on_step`` that checks every committed step of a pure-shear path
    (τ = λ): a state integrated with the report's cap (committed cap error
    0) is an equilibrium of it — ‖f_int − f0 − λ g‖/(‖f0‖ + |λ|‖g‖) on the
    free DOFs below the Newton tolerance, recomputed here from the committed
    stresses — and a regularised one has 0 < cap error ≤ the bound.  Returns
    the callback and the list of (exact, cap error) per step."""
    f0 = sol.external(principal_to_fe(sigma0, sigma0, alpha))[sol.free]
    g = sol.external(principal_to_fe(1.0, -1.0, alpha))[sol.free]
    seen = []

    def on_step(row, s):
        lam = row["tau"]
        ce = s.material.cap_error("committed")
        r = s.asm.force(s.material.fields()["stress"])[s.free] - f0 - lam * g
        rel = np.linalg.norm(r) / (np.linalg.norm(f0) + abs(lam) * np.linalg.norm(g))
        if ce == 0.0:
            assert rel < s.tol, (row["step"], rel)
        else:
            assert 0.0 < ce <= s.cap_error_max, (row["step"], ce)
        seen.append((ce == 0.0, ce))
    return on_step, seen


def test_regularised_cap_closed_form_and_tangent():
    """In gross slip the regularised cap carries σ12 = f σ_weak + ε_c k_el e
    / (4R²): the excess over the exact cap is linear in γ with slope
    ε_c k_el 2R/(4R²) (k_el the virgin series stiffness of two equal
    contacts, H0/2); its tangent D_xy,xy equals that slope and the central
    finite difference of σ12; the cap error is the excess over the cap; and
    the excess vanishes in proportion to ε_c.  With ε_c = 0 the exact law:
    σ12 = f σ0, no shear stiffness."""
    m, e = one_point()
    f = m.law.f
    N = 4 * m.R ** 2 * 1.0
    k_el = 0.5 * float(hertz.tangential_stiffness(np.array([N]), m.material, m.R)[0])
    g0 = 10 * abs(float(e[0, 0, 0]))                        # well into gross slip
    s_exact, D_exact, ce0, slip = shear(m, e, g0, 0.0)
    assert slip and s_exact == pytest.approx(f * 1.0, rel=1e-12) and D_exact == 0.0 and ce0 == 0.0
    for reg in (1e-3, 1e-2):
        slope = reg * k_el * 2 * m.R / (4 * m.R ** 2)
        s1, D1, ce1, _ = shear(m, e, g0, reg)
        s2, _, _, _ = shear(m, e, 1.5 * g0, reg)
        assert (s2 - s1) / (0.5 * g0) == pytest.approx(slope, rel=1e-9)
        assert D1 == pytest.approx(slope, rel=1e-12)
        h = 1e-6 * g0
        fd = (shear(m, e, g0 + h, reg)[0] - shear(m, e, g0 - h, reg)[0]) / (2 * h)
        assert fd == pytest.approx(D1, rel=1e-6)
        assert ce1 == pytest.approx((s1 - s_exact) / s_exact, rel=1e-9)
    # error ∝ ε_c: a tenth of the regularisation, a tenth of the excess
    ex = [shear(m, e, g0, reg)[0] - s_exact for reg in (1e-2, 1e-3)]
    assert ex[1] / ex[0] == pytest.approx(0.1, rel=1e-9)


def test_bad_cap_keys_are_value_errors():
    """ε_c (of the retry and of the continuation) and the accepted cap error
    outside (0, 0.1] are ValueErrors naming the key."""
    mm = build_mesh(load_medium("medium2"))
    b = mm.basis()
    for kw, name in ((dict(cap_regularisation=0.5), "cap_regularisation"),
                     (dict(cap_regularisation=(1e-3, 0.0)), "cap_regularisation"),
                     (dict(cap_regularisation=()), "cap_regularisation"),
                     (dict(cap_error_max=-1e-3), "cap_error_max"),
                     (dict(cap_continuation=(3e-2, 0.5)), "cap_continuation")):
        with pytest.raises(ValueError, match=name):
            Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, **kw)


def test_state_watch_counts_corner_iterations():
    """A point stick → slip → stick changes state twice (it cycles); an
    iterate without a change is not a corner iteration."""
    c0 = np.zeros((2, 1), dtype=np.int64)
    w = StateWatch(c0)
    seq = [[[1], [0]], [[1], [0]], [[0], [0]], [[0], [0]]]
    n = [w.update(np.array(s, dtype=np.int64)) for s in seq]
    assert n == [1, 0, 1, 0] and w.corner_iterations == 2 and w.cycling == 1 and w.changes == 2
    assert StateWatch(None).update(None) == 0


def test_quadratic_convergence_without_state_change():
    """A stress-controlled step at τ = 0.2 σ0 on medium 2 (no point reaches
    gross slip): no corner iteration, no retry, and the Newton residuals
    converge quadratically — ‖r_{k+1}‖/‖r_k‖² stays bounded (a linearly
    converging iteration, e.g. one on a regularised or averaged tangent,
    gives ratios growing like 1/‖r_k‖)."""
    mm = build_mesh(load_medium("medium2"))
    b = mm.basis()
    sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L)
    sol.set_isotropic(1.0)
    rec = sol.solve_step(principal_to_fe(1.2, 0.8, 0.0))
    assert rec["corner_iterations"] == 0 and rec["corner_retries"] == 0 and rec["cap_error"] == 0.0
    assert not state_codes(sol.material).any()
    r = np.array(rec["residuals"])
    assert r[-1] < 1e-8 and len(r) >= 4
    k = np.flatnonzero(r[1:] > 1e-13)                 # ratios above round-off
    ratios = r[1:][k] / r[:-1][k] ** 2
    assert ratios.size >= 2 and ratios.max() < 1e3, ratios


def test_stalled_peak_now_passed():
    """Medium 4 at α = 0°, Δγ ≤ 0.02 σ0/G_max: plain Newton stops at the
    peak (γ ≈ 3.8e-4, no convergence at the edge of gross slip); with the
    regularised retry the path passes the peak (τ falls after it) and goes
    on to γ = 4.6e-4, every retried step within the stated cap error."""
    mm = build_mesh(load_medium("medium4"))
    b = mm.basis()
    sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, max_iterations=25)
    h = strain_controlled_pure_shear(sol, 1.0, 0.0, StepControl(max_step=0.02, initial_step=0.02), eig_every=0,
                                     gamma_max=4.6e-4)
    f = h.failure
    assert f["peak_passed"] and h.array("gamma")[-1] == pytest.approx(4.6e-4, rel=1e-9)
    assert h.corner_retries >= 1
    polished_or_bounded(h, sol)
    assert h.corner_iterations > 0 and h.max_residual < 1e-8


def test_continuation_in_eps_c_solves_a_step_the_retry_could_not():
    """Medium 1 at α = 90°, Δγ ≤ 0.02 σ0/G_max, the step to γ = 3.48e-4:
    plain Newton fails, the retry at ε_c = 1e-3 fails and at ε_c = 1e-2 it
    converges with cap error 9.5e-3 > 1e-3, so without the continuation
    (``cap_continuation=()``) the step is cut.  With it ε_c is lowered from
    that regularised equilibrium until the cap error is within the bound and
    plain Newton polishes the result: the step is an equilibrium of the
    report's cap (recomputed from the committed stresses), fewer steps are
    cut, and every step of the path is exact or carries its bounded cap
    error."""
    def path(**kw):
        mm = build_mesh(load_medium("medium1"))
        b = mm.basis()
        sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, max_iterations=25, **kw)
        check, seen = exact_equilibrium_check(sol, 1.0, 90.0)
        h = strain_controlled_pure_shear(sol, 1.0, 90.0, StepControl(max_step=0.02, initial_step=0.02),
                                         eig_every=0, gamma_max=3.5e-4, on_step=check)
        return sol, h, seen

    sol0, h0, seen0 = path(cap_continuation=())
    assert h0.corner_retries == 0 and h0.cut_steps >= 1          # the step the retry could not solve: cut
    sol1, h1, seen1 = path()
    assert h1.retries_continued >= 1 and h1.retries_polished == h1.corner_retries >= 1
    polished_or_bounded(h1, sol1)
    assert h1.cap_error == 0.0 and all(exact for exact, _ in seen1)  # every step an equilibrium of the report's cap
    assert h1.cut_steps < h0.cut_steps
    assert h1.array("gamma")[-1] == pytest.approx(3.5e-4, rel=1e-9) and h1.max_residual < 1e-8
