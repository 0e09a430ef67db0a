"""Stick–slip events (skfem_granular.fe.slip_events): a strain-controlled
step without quasi-static continuation of the report's law, completed by
relaxation at the prescribed strain to an exact equilibrium.

The case: random 4 × 4 medium, seed 2, α = 45°, σ0 = 1 kgf/cm², strain
control to γ = 3e-3 with the default stepping.  Without the events the run
stops at γ ≈ 2.49e-3 (past the peak), every step cut below min_step."""
import numpy as np
import pytest

from skfem_granular.fe import slip_events, stepping
from skfem_granular.fe.cells.linear_elastic import LinearElasticCell
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.fe.media import build_mesh, random_medium
from skfem_granular.fe.newton import LinearConstraint, NewtonFailure, Solver
from skfem_granular.loading import StepControl, principal_to_fe, strain_controlled_pure_shear

GAMMA_MAX = 3e-3


def _path(monkeypatch, relax, events=None, relax_unpolished=False):
    """The case's path; ``relax``: events where no step converges below
    min_step; ``relax_unpolished``: events in place of regularised
    equilibria the polish does not bring to the report's cap (the default).
    ``events`` collects, at each event at min_step, the start (γ, λ), the
    target, what plain Newton does there and the event's result."""
    mm = build_mesh(random_medium(cells=(4, 4), seed=2))
    b = mm.basis()
    sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, relax_unpolished=relax_unpolished)
    f0 = sol.external(principal_to_fe(1.0, 1.0, 45.0))[sol.free]
    g = sol.external(principal_to_fe(1.0, -1.0, 45.0))[sol.free]
    exact = []

    def check(row, s):
        # every committed step: an equilibrium of the report's cap (recomputed
        # from the committed stresses), or a regularised one within the bound
        ce = s.material.cap_error("committed")
        r = s.asm.force(s.material.fields()["stress"])[s.free] - f0 - row["tau"] * g
        rel = np.linalg.norm(r) / (np.linalg.norm(f0) + abs(row["tau"]) * np.linalg.norm(g))
        assert (ce == 0.0 and rel < s.tol) or 0.0 < ce <= s.cap_error_max, (row["step"], ce, rel)
        exact.append(ce == 0.0)

    orig = slip_events.relax_step

    def probe(solver, f0_, g_, lam, constraint, line_search, **kw):
        gam0 = float(constraint.c @ solver.u[solver.free])
        start_ce = solver.material.cap_error("committed")
        d = constraint.target - gam0
        tries = {}
        for dg in (d, 0.1 * d, 0.0):
            try:
                rec = solver._solve(f0_, g_, lam, LinearConstraint(constraint.c, gam0 + dg, constraint.scale),
                                    line_search, None, solver.max_iterations)
                solver.revert()
                tries[dg] = ("converged", rec["residuals"][-1])
            except NewtonFailure as exc:
                tries[dg] = ("failed", exc.residuals and min(exc.residuals[1:] or exc.residuals))
        rec = orig(solver, f0_, g_, lam, constraint, line_search, **kw)
        events.append(dict(gamma=gam0, lam=lam, d=d, tries=tries, rec=rec, start_cap_error=start_ce))
        return rec

    monkeypatch.setattr(stepping.StrainControl, "relax_events", relax)
    if events is not None:
        monkeypatch.setattr(stepping, "relax_step", probe)
    h = strain_controlled_pure_shear(sol, 1.0, 45.0, StepControl(), eig_every=0, gamma_max=GAMMA_MAX,
                                     on_step=check)
    return sol, h, exact


def test_a_state_without_continuation_is_passed_as_a_stick_slip_event(monkeypatch):
    """With regularised equilibria accepted where the polish fails
    (``relax_unpolished=False``) and without events the path stops past its
    peak: no step in the leg's
    direction converges, down to min_step.  The state it stops at is a
    regularised equilibrium accepted with its cap error (≤ 1e-3): the
    report's law has no equilibrium near it, plain Newton fails for the
    step, a tenth of it and no step at all.  With the event the path relaxes
    at that strain to an equilibrium of the report's cap (cap error 0,
    residual below tol, recomputed from the committed stresses), γ advanced
    by the tiny step only, and goes on to γ = 3e-3."""
    sol0, h0, _ = _path(monkeypatch, False)
    g0 = h0.array("gamma")
    assert "step below min_step" in h0.message and g0[-1] < 0.9 * GAMMA_MAX
    assert h0.slip_events == 0 and h0.failure["peak_passed"]

    events = []
    sol1, h1, exact = _path(monkeypatch, True, events)
    g1 = h1.array("gamma")
    assert h1.message == "" and g1[-1] == pytest.approx(GAMMA_MAX, rel=1e-9)
    assert h1.slip_events == len(events) >= 1 and h1.relaxation_substeps >= h1.slip_events
    ev = events[0]
    # the first event is where the run without events stopped (same path up to it)
    assert ev["gamma"] == pytest.approx(g0[-1], rel=1e-9, abs=1e-12)
    assert 0 < ev["d"] < 1e-6
    assert 0.0 < ev["start_cap_error"] <= sol1.cap_error_max
    assert all(t[0] == "failed" for t in ev["tries"].values()), ev["tries"]
    rec = ev["rec"]
    assert rec["cap_error"] == 0.0 and rec["residuals"][-1] < sol1.tol and rec["relaxation_substeps"] >= 1
    assert h1.slip_event_drop > 0.0
    # the event's step: exact (the on_step check above asserted it for every step)
    i = int(np.flatnonzero(np.isclose(g1, ev["gamma"] + ev["d"], rtol=0, atol=1e-15))[0])
    assert exact[i]
    assert h1.max_residual < sol1.tol


def test_relaxing_unpolished_steps_makes_every_step_exact(monkeypatch):
    """The default (``relax_unpolished``): a retried step whose regularised
    equilibrium does not polish is relaxed at its strain to an equilibrium
    of the report's cap instead of being accepted with its cap error, so no
    committed state carries the regularisation's overstress.  The same case
    reaches γ = 3e-3 with every step an equilibrium of the report's cap
    (residual below tol, recomputed from the committed stresses; cap error
    0), its events counted; accepting regularised equilibria instead leaves
    a cap error > 0 on the path."""
    sol, h, exact = _path(monkeypatch, True, relax_unpolished=True)
    assert h.message == "" and h.array("gamma")[-1] == pytest.approx(GAMMA_MAX, rel=1e-9)
    assert all(exact) and h.cap_error == 0.0 and h.retries_polished == h.corner_retries >= 1
    assert h.slip_events >= 1 and h.max_residual < sol.tol
    _, h0, exact0 = _path(monkeypatch, True, relax_unpolished=False)
    assert h0.cap_error > 0.0 and not all(exact0)


def test_a_failed_relaxation_restores_the_step_start():
    """relax_step that finds no exact equilibrium within its substeps
    raises NewtonFailure and leaves the committed cell state and the
    displacement of the step's start; cells without a regularised cap, and
    a non-strain constraint, are refused with the reason."""
    mm = build_mesh(random_medium(cells=(2, 2), seed=0))
    b = mm.basis()
    sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L)
    sol.set_isotropic(1.0)
    f0 = sol.external(principal_to_fe(1.0, 1.0, 0.0))
    g = sol.external(principal_to_fe(1.0, -1.0, 0.0))
    c = np.zeros(sol.free.size)
    c[0] = 1.0
    before = sol.material.fields()
    u0 = sol.u.copy()
    # a target 1 cm away: the regularised substeps do not converge either
    with pytest.raises(NewtonFailure):
        slip_events.relax_step(sol, f0, g, 0.0, LinearConstraint(c, float(c @ sol.u[sol.free]) + 1.0, 1e-3), 4,
                               max_substeps=2)
    after = sol.material.fields()
    assert np.array_equal(sol.u, u0) and sol.material.trial is None
    for k in ("stress", "strain", "T", "slip"):
        assert np.array_equal(after[k], before[k]), k
    lin = Solver(b, LinearElasticCell(1000.0, 0.2, mm.n_elements, b.X.shape[1], 2), mm.L)
    lin.set_isotropic(1.0)
    with pytest.raises(NewtonFailure, match="no regularised cap"):
        slip_events.relax_step(lin, f0, g, 0.0, LinearConstraint(c, 0.0, 1.0), 4)
    with pytest.raises(NewtonFailure, match="prescribed strain"):
        slip_events.relax_step(sol, f0, g, 0.0, object(), 4)
    with pytest.raises(ValueError, match="eps_range"):
        slip_events.relax_step(sol, f0, g, 0.0, LinearConstraint(c, 0.0, 1.0), 4, eps_c=0.5)
