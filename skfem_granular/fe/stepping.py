"""Adaptive load stepping: the one loop that follows every load path under
every control (report Chapter 8).

:func:`march` advances a *control* step by step: it asks the control for a
step of size d (a Newton solve from the committed state), commits it on
success and records the history row, and on a Newton failure reverts to the
committed state (history included) and halves the step.  Easy steps
(≤ ``easy_iterations`` Newton iterations) make the next one ``grow`` times
larger, up to ``max_step``.  What differs between the controls is held by
the control objects:

* :class:`StressControl` — the load factor λ of σ⁰(λ) prescribed; to
  failure, the limit load is bracketed by cutting until the step is below
  ``failure_resolution`` × τ;
* :class:`StrainControl` — γ = cᵀu prescribed, λ an unknown (bordered
  Newton); on monotonic paths a step in which τ turns from rising to
  falling is cut until it is below ``failure_resolution`` × γ, so every
  local maximum is sampled to that resolution; legs land exactly on
  ``gamma_to``; stability is monitored at every converged step;
* :class:`ArcLengthControl` — the first step is strain-controlled and fixes
  ρ = ‖Δu‖/Δγ; later steps prescribe the arc length Δs = ρ·Δγ.

Under strain (and arc-length) control a step that still fails when cut
below ``min_step`` is a state without quasi-static continuation of the
report's law: it is completed as a stick–slip event, by relaxation at the
prescribed strain to an exact equilibrium
(:mod:`skfem_granular.fe.slip_events`; ``StrainControl.relax_events``);
so is, already in Newton's corner retry, a strain-controlled step whose
regularised equilibrium does not polish (``Solver.relax_unpolished``).
Events are counted in ``slip_events`` with the largest stress change
``slip_event_drop``; the step of an event is not cut as a step past a peak.

Step sizes are fractions of the leg's scale (σ0 in shear, the target in
isotropic legs, σ0/G_max for γ).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from skfem_granular.fe.newton import LINE_SEARCH_CUTS, ArcLength, LinearConstraint, NewtonFailure
from skfem_granular.fe.slip_events import can_relax, relax_step
from skfem_granular.fe.stability import state_stability
from skfem_granular.key_types import Stepping, default_of

__all__ = ["StepControl", "LoadHistory", "march", "StressControl", "StrainControl", "ArcLengthControl"]


def _default(key):
    return default_of(Stepping, key)


@dataclass
class StepControl:
    """Adaptive stepping.  The defaults are the scene's ([loading] keys of
    :class:`skfem_granular.key_types.Stepping`, the one place they are
    set); step sizes are fractions of the leg's load scale.  ``grow`` and
    ``easy_iterations``: a step converged in at most ``easy_iterations``
    Newton iterations makes the next one ``grow`` times larger."""
    initial_step: float = _default("initial_step")
    max_step: float = _default("max_step")
    min_step: float = _default("min_step")
    failure_resolution: float = _default("failure_resolution")
    max_steps: int = _default("max_steps")
    grow: float = 1.5
    easy_iterations: int = _default("easy_iterations")

    @classmethod
    def of(cls, loading) -> "StepControl":
        """The stepping of a scene's [loading] table (a Stepping model)."""
        return cls(initial_step=loading.initial_step, max_step=loading.max_step, min_step=loading.min_step,
                   failure_resolution=loading.failure_resolution, max_steps=loading.max_steps,
                   easy_iterations=loading.easy_iterations)

    def fixed(self, steps):
        """The same stepping in ``steps`` equal steps of a unit leg: cut when
        needed, and after a cut grown back (``grow``, on easy steps) to the
        nominal 1/steps, never beyond it."""
        return StepControl(initial_step=1.0 / steps, max_step=1.0 / steps, min_step=self.min_step,
                           failure_resolution=self.failure_resolution, max_steps=self.max_steps, grow=self.grow,
                           easy_iterations=self.easy_iterations)


@dataclass
class LoadHistory:
    """History of one load path (one row per converged step).  Paths with
    results beyond the history return a subclass that declares them
    (:mod:`skfem_granular.loading.history`)."""
    path: str
    rows: list = field(default_factory=list)
    failure: dict | None = None
    element_first_slip: np.ndarray | None = None
    wall_time_s: float = 0.0
    newton_iterations: int = 0
    cut_steps: int = 0
    line_search_cuts: int = 0     # halved Newton increments
    corner_iterations: int = 0    # Newton iterations in which some point changed stick/slip/open state
    corner_retries: int = 0       # steps solved by the regularised-cap retry (fe.newton)
    retry_failed_iterations: int = 0   # iterations of the failed first attempts of those steps
    cap_error: float = 0.0        # largest cap error of those steps (relative to the cap f N_weak)
    retries_polished: int = 0     # of those steps: polished to an equilibrium of the report's cap (cap error 0)
    retries_continued: int = 0    # of those steps: solved by the continuation in ε_c (fe.newton)
    floor_steps: int = 0          # steps accepted above tol, at the cells' residual floor (fe.newton.FLOOR_MAX)
    residual_floor: float = 0.0   # the largest residual floor of the accepted iterates (relative, as tol)
    slip_events: int = 0          # steps completed as stick–slip events (fe.slip_events): no quasi-static continuation
    relaxation_substeps: int = 0  # the relaxation substeps of those events
    slip_event_drop: float = 0.0  # the largest |Δτ| over an event's step (kgf/cm²; the path's load measure)
    message: str = ""
    residual_log: list = field(default_factory=list)   # Newton residual norms of every step
    failed_solves: list = field(default_factory=list)  # every failed attempt: step, size, iterations, residuals, reason
    stability: list = field(default_factory=list)      # constrained controls: one record per step

    def array(self, name):
        return np.array([r[name] for r in self.rows])

    def as_(self, cls, **results):
        """This history as the subclass ``cls`` with its declared results."""
        base = {f: getattr(self, f) for f in LoadHistory.__dataclass_fields__}
        return cls(**base, **results)

    @property
    def steps(self):
        return len(self.rows)

    @property
    def failed_iterations(self):
        """Newton iterations of the failed attempts (not in ``newton_iterations``)."""
        return sum(f["iterations"] for f in self.failed_solves)

    @property
    def max_residual(self):
        return max((r["residual"] for r in self.rows), default=0.0)

    def add(self, leg, first_slip=True):
        """Add a leg's rows (numbered globally through ``step0``), residual
        log, counters, wall time, stability records and (``first_slip``) the
        first slip of its elements."""
        self.rows += leg.rows
        self.residual_log += leg.residual_log
        self.failed_solves += leg.failed_solves
        self.stability += leg.stability
        self.newton_iterations += leg.newton_iterations
        self.cut_steps += leg.cut_steps
        self.line_search_cuts += leg.line_search_cuts
        self.corner_iterations += leg.corner_iterations
        self.corner_retries += leg.corner_retries
        self.retry_failed_iterations += leg.retry_failed_iterations
        self.cap_error = max(self.cap_error, leg.cap_error)
        self.retries_polished += leg.retries_polished
        self.retries_continued += leg.retries_continued
        self.floor_steps += leg.floor_steps
        self.residual_floor = max(self.residual_floor, leg.residual_floor)
        self.slip_events += leg.slip_events
        self.relaxation_substeps += leg.relaxation_substeps
        self.slip_event_drop = max(self.slip_event_drop, leg.slip_event_drop)
        self.wall_time_s += leg.wall_time_s
        if first_slip and leg.element_first_slip is not None:
            if self.element_first_slip is None:
                self.element_first_slip = leg.element_first_slip.copy()
            else:
                new = (self.element_first_slip < 0) & (leg.element_first_slip > 0)
                self.element_first_slip[new] = leg.element_first_slip[new]


# ------------------------------------------------------------------ loop
def march(control, ctl: StepControl, observe, on_step=None, step0=0, label=""):
    """Follow ``control`` with adaptive steps (see the module docstring).

    ``observe(step, tau, stress_fe, rec) -> (row, slipped elements)`` makes
    the history row of a committed step; ``on_step(row, solver)`` is called
    after each.  Returns a :class:`LoadHistory`."""
    sol = control.solver
    t0 = time.perf_counter()
    res = LoadHistory(label)
    first = np.full(sol.material.n_el, -1)
    d = control.first_step(ctl)
    step = 0
    while True:
        if control.finished(res):
            break
        if step >= ctl.max_steps:
            res.message = f"stopped: max_steps = {ctl.max_steps} reached"
            break
        dd = control.clip(d)
        try:
            rec = control.attempt(dd)
        except NewtonFailure as exc:
            sol.revert()
            res.cut_steps += 1
            res.failed_solves.append(dict(step=step0 + step + 1, size=float(dd), iterations=int(exc.iterations),
                                          residuals=[float(x) for x in exc.residuals], reason=str(exc)))
            d = 0.5 * dd
            if not control.give_up(d, dd, exc, res, ctl):
                continue
            # no step converges: a state without quasi-static continuation
            # (strain control: a stick–slip event, fe.slip_events), or the end
            rec = control.relax(dd, res)
            if rec is None:
                break
            res.message = ""
        event = rec["relaxation_substeps"] > 0
        if control.overshoots(rec, dd, ctl):
            sol.revert()
            res.cut_steps += 1
            d = 0.5 * dd
            continue
        tau_before = control.tau()
        control.accept(rec)
        step += 1
        if event:
            res.slip_events += 1
            res.relaxation_substeps += rec["relaxation_substeps"]
            res.slip_event_drop = max(res.slip_event_drop, abs(control.tau() - tau_before))
        res.newton_iterations += rec["iterations"]
        res.line_search_cuts += rec["line_search_cuts"]
        res.corner_iterations += rec["corner_iterations"]
        res.corner_retries += rec["corner_retries"]
        res.retry_failed_iterations += rec["failed_iterations"]
        res.cap_error = max(res.cap_error, rec["cap_error"])
        res.retries_polished += rec["polished"]
        res.retries_continued += rec["continued"]
        res.floor_steps += rec["at_floor"]
        res.residual_floor = max(res.residual_floor, rec["floor"])
        tau, stress = control.tau(), control.stress()
        row, slip_el = observe(step0 + step, tau, stress, rec)
        first[(first < 0) & slip_el] = step0 + step
        res.rows.append(row)
        res.residual_log.append(list(rec["residuals"]))
        control.after(rec, row, res, step0 + step)
        if on_step is not None:
            on_step(row, sol)
        d = control.next_step(dd, rec, ctl)
    res.element_first_slip = first
    res.wall_time_s = time.perf_counter() - t0
    return res


class StressControl:
    """λ prescribed: σ⁰ = stress_of(λ) from ``lam0`` to ``lam_end`` (or to
    failure); ``scale`` is the step scale, ``tau_of(λ)`` the history's τ."""

    line_search = LINE_SEARCH_CUTS

    def __init__(self, solver, stress_of, lam_end, scale, lam0=0.0, to_failure=False, tau_of=None):
        self.solver = solver
        self.stress_of = stress_of
        self.lam_end = lam_end
        self.scale = scale
        self.lam = lam0
        self.to_failure = to_failure
        self.tau_of = tau_of if tau_of is not None else (lambda lam: lam)

    def first_step(self, ctl):
        return ctl.initial_step * self.scale

    def finished(self, res):
        return not self.to_failure and self.lam >= self.lam_end - 1e-14 * self.scale

    def clip(self, d):
        return d if self.to_failure else min(d, self.lam_end - self.lam)

    def attempt(self, d):
        self._d = d
        return self.solver.solve_step(self.stress_of(self.lam + d), line_search=self.line_search)

    def give_up(self, d_new, d, exc, res, ctl):
        lam = self.lam
        if self.to_failure and lam > 0 and d_new < ctl.failure_resolution * abs(self.tau_of(lam)):
            res.failure = dict(lam=lam, bracket=[lam, lam + d], reason=str(exc))
            res.message = f"limit load bracketed: no convergence beyond λ = {lam:.6g} ({exc})"
            return True
        if d_new < ctl.min_step * self.scale:
            res.message = f"step below min_step at λ = {lam:.6g}: {exc}"
            if self.to_failure:
                res.failure = dict(lam=lam, bracket=[lam, lam + d], reason=str(exc))
            return True
        return False

    def overshoots(self, rec, d, ctl):
        return False

    def relax(self, d, res):
        """A stress-controlled step without continuation is the limit load:
        never relaxed (None)."""
        return None

    def accept(self, rec):
        self.solver.commit()
        self.lam = self.lam + self._d

    def tau(self):
        return self.tau_of(self.lam)

    def stress(self):
        return self.stress_of(self.lam)

    def after(self, rec, row, res, step):
        pass

    def next_step(self, d, rec, ctl):
        return min(d * ctl.grow, ctl.max_step * self.scale) if rec["iterations"] <= ctl.easy_iterations else d


class StrainControl:
    """γ = cᵀu prescribed, λ unknown, under σ⁰(λ) = s_base + λ g_fe.

    ``scale``: the γ scale σ0/G_max (step keys are fractions of it).  Stops
    at ``gamma_to`` (a leg's end, landed on exactly; γ may decrease), at
    ``gamma_end`` (monotonic), or — with neither — once τ has passed its
    maximum and γ ≥ ``stop_after_peak`` × γ at the peak.  ``fixed_steps``:
    the leg in that many equal steps (a step cut at a corner grows back to
    the nominal size on easy steps, as on any other leg).  ``first`` (with
    ``fixed_steps``): a graded start — the first step's Δγ when it is
    smaller than the nominal step; the steps then grow by ``grow`` each step
    to the nominal, whatever their iteration counts (a planned grading: the
    small steps after a reversal of a cycle, where τ(γ) turns fastest); a
    cut ends the grading, and the leg goes on as an adaptive one.  ``eig_every``: the symmetric-part
    eigenvalue every that many steps (0: no stability records).
    ``relax_events`` (class attribute, default True): a step that fails
    below ``min_step`` is completed as a stick–slip event where the cells
    allow it and the solver's ``corner_retry`` (the regularised cap) is on
    (:meth:`relax`).
    ``origin``: γ is cᵀu − origin (a strain measured from the isotropic
    start when c measures a total strain, e.g. ε_z of a 3-D box);
    ``load_key``, ``strain_key``: the history row's names of τ and γ (the
    2-D rows' "tau", "gamma"; a 3-D triaxial row's "q" and None: γ = cᵀu −
    origin itself, the axial strain from the isotropic start)."""

    line_search = LINE_SEARCH_CUTS
    relax_events = True

    def __init__(self, solver, s_base, g_fe, c, scale, tau_of=None, lam0=0.0, gamma_end=None, gamma_to=None,
                 fixed_steps=None, stop_after_peak=2.0, eig_every=1, label="", origin=0.0, load_key="tau",
                 strain_key="gamma", first=None):
        self.solver = solver
        self.origin = float(origin)
        self.load_key, self.strain_key = load_key, strain_key
        self.s_base = np.asarray(s_base, dtype=float)
        self.g_fe = np.asarray(g_fe, dtype=float)
        self.f0 = solver.external(self.s_base)
        self.g = solver.external(self.g_fe)
        self.c = c
        self.scale = scale
        self.tau_of = tau_of if tau_of is not None else (lambda lam: lam)
        self.lam = lam0
        self.gamma_end, self.gamma_to = gamma_end, gamma_to
        self.fixed_steps = fixed_steps
        if first is not None and not first > 0:
            raise ValueError(f"first (the first step's Δγ) must be > 0, got {first!r}")
        self.first = first
        self.graded = None      # the planned size of a graded start's current step (None: not grading)
        self.stop_after_peak = stop_after_peak
        self.eig_every = int(eig_every)
        self.K0_scale = None
        self.label = label
        g0 = self.gamma()
        self.sign = 1.0 if gamma_to is None or gamma_to >= g0 else -1.0
        self.refine = fixed_steps is None and gamma_to is None
        self.rising = True
        self.peak = None

    def gamma(self, u=None):
        return float(self.c @ (self.solver.u if u is None else u)) - self.origin

    def first_step(self, ctl):
        if self.fixed_steps is not None:
            # the nominal step is also the largest: a cut step grows back to it
            d = abs(self.gamma_to - self.gamma()) / self.fixed_steps
            self.dmax, self.grow = d, ctl.grow
            if self.first is not None and self.first < d:      # a graded start
                d = self.graded = self.first
            self.dmin = min(ctl.min_step * self.scale, d * 1e-3)
        else:
            d = ctl.initial_step * self.scale
            self.dmax, self.grow, self.dmin = ctl.max_step * self.scale, ctl.grow, ctl.min_step * self.scale
        return d

    def finished(self, res):
        g = self.gamma()
        if self.gamma_to is not None and self.sign * (self.gamma_to - g) <= 1e-12 * self.scale:
            return True
        if self.gamma_end is not None and g >= self.gamma_end - 1e-12 * self.scale:
            return True
        if self.gamma_to is None and self.gamma_end is None and self.peak is not None \
                and res.rows[-1][self.load_key] < self.peak[0] and g >= self.stop_after_peak * self.peak[1]:
            return True
        return False

    def clip(self, d):
        g = self.gamma()
        if self.gamma_to is not None:
            d = min(d, self.sign * (self.gamma_to - g))
        if self.gamma_end is not None:
            d = min(d, self.gamma_end - g)
        return d

    def _constraint(self, d):
        return LinearConstraint(self.c[self.solver.free], self.origin + self.gamma() + self.sign * d, self.scale)

    def attempt(self, d):
        return self.solver.newton(self.f0, self.g, self.lam, self._constraint(d), line_search=self.line_search)

    def give_up(self, d_new, d, exc, res, ctl):
        if d_new < self.dmin:
            res.message = f"{self.label}: step below min_step at γ = {self.gamma():.6g}: {exc}"
            return True
        return False

    def overshoots(self, rec, d, ctl):
        """A step in which τ turned down on a monotonic path: a local maximum
        lies inside it — cut it until below failure_resolution × γ."""
        if rec["relaxation_substeps"] > 0:    # a stick–slip event: not a step to cut
            self.rising = self.tau_of(rec["lam"]) >= self.tau_of(self.lam)
            return False
        tau_new = self.tau_of(rec["lam"])
        turned = tau_new < self.tau_of(self.lam)
        if self.refine and self.rising and turned and d > ctl.failure_resolution * max(abs(self.gamma()),
                                                                                      self.scale):
            return True
        self.rising = not turned
        return False

    def relax(self, d, res):
        """The step of size ``d`` that failed below ``min_step``, completed
        as a stick–slip event (:func:`skfem_granular.fe.slip_events.relax_step`)
        at γ + d with λ free: the record of the exact equilibrium it reaches
        (the message of the failure cleared), or None (the run stops at the
        failure) when the cells cannot relax or the relaxation finds none
        (its reason then added to ``res.message``)."""
        if not (self.relax_events and self.solver.corner_retry and can_relax(self.solver.material)):
            return None
        try:
            rec = relax_step(self.solver, self.f0, self.g, self.lam, self._constraint(d), self.line_search)
        except NewtonFailure as exc:
            res.message += f"; not a stick–slip event either: {exc}"
            return None
        return rec

    def accept(self, rec):
        self.du_prev = (rec["u"] - self.solver.u)[self.solver.free]
        self.solver.commit()
        self.lam = rec["lam"]

    def tau(self):
        return self.tau_of(self.lam)

    def stress(self):
        return self.s_base + self.lam * self.g_fe

    def after(self, rec, row, res, step):
        K = self.solver.last_tangent
        if K is not None and rec["iterations"] > 0:
            gf = self.g[self.solver.free]
            fac = self.solver.linear.factor_of_current()
            want_eig = self.eig_every > 0 and (len(res.rows) % self.eig_every == 0)
            if self.K0_scale is None and self.eig_every > 0:
                s0 = state_stability(K, gf, fac, eig=True)
                self.K0_scale = abs(s0["eig_min"]) if s0["eig_min"] else 1.0
            st = state_stability(K, gf, fac, eig=want_eig, K0_scale=self.K0_scale or 1.0)
        else:
            st = dict(det_sign=None, eig_min=None, mode_load=None)
        gam = row[self.strain_key] if self.strain_key is not None else self.gamma()
        st.update(step=step, tau=row[self.load_key], gamma=gam)
        res.stability.append(st)
        if self.peak is None or row[self.load_key] > self.peak[0]:
            self.peak = (row[self.load_key], gam, step)

    def next_step(self, d, rec, ctl):
        if self.graded is not None:
            if d >= self.graded * (1.0 - 1e-12):     # a graded step, not cut: the next one as planned
                nxt = min(d * self.grow, self.dmax)
                self.graded = nxt if nxt < self.dmax else None
                return nxt
            self.graded = None                       # cut: adaptive from here on
        return min(d * self.grow, self.dmax) if rec["iterations"] <= ctl.easy_iterations else d


class ArcLengthControl(StrainControl):
    """Crisfield's cylindrical arc length: the first step strain-controlled
    (it fixes ρ = ‖Δu‖/Δγ), then Δs = ρ·Δγ; stops (with a message) where
    the predictor turns back through τ = 0 on a monotonic path."""

    rho = None
    du_prev = None

    def finished(self, res):
        if super().finished(res):
            return True
        if self.gamma_to is None and res.rows and res.rows[-1][self.load_key] < 0:
            res.message = (f"{self.label}: arc length turned back through τ = 0 (γ = {self.gamma():.6g}); "
                           "stopped (the predictor followed the unloading branch)")
            return True
        return False

    def attempt(self, d):
        if self.rho is None:
            return super().attempt(d)
        return self.solver.newton(self.f0, self.g, self.lam, ArcLength(d * self.rho, self.du_prev),
                                  line_search=self.line_search)

    def accept(self, rec):
        g = self.gamma()
        super().accept(rec)
        if self.rho is None:
            self.rho = float(np.linalg.norm(self.du_prev)) / max(abs(self.gamma() - g), 1e-300)
