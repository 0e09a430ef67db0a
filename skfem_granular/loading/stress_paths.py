"""Load paths of the aggregate and the stepping that follows them
(report Chapter 8).

Conventions: compression positive for principal stresses and
strains reported here; α = angle between the major principal stress σ1 and
the vertical (y) axis, degrees, σ1's direction d1 = (sin α, cos α);
pure shear at constant mean stress: σ1 = σ0 + τ, σ2 = σ0 − τ,
τ = (σ1 − σ2)/2, γ = ε1 − ε2 with εi = di·ε·di of the area-averaged strain.

Load steps are adaptive: a step whose Newton iteration fails is cut in half
and retried from the committed state; easy steps (≤ 4 iterations) grow by
1.5×.  Under stress control the limit load is where no step converges: it is
bracketed by cutting until the step is below ``failure_resolution`` × τ.
Strain and arc-length control (``[loading] control``), which follow the path
through and past the peak, live in :mod:`skfem_granular.control` (its
:func:`~skfem_granular.control.strain_controlled_shear` and
:func:`~skfem_granular.control.cyclic_shear_strain` return the same history
types as the stress-controlled paths).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from skfem_granular.fe.newton import NewtonFailure
from skfem_granular.scene.keys import Stepping, default_of

HISTORY_COLUMNS = ["step", "tau", "sxx", "syy", "sxy", "exx", "eyy", "gxy", "sigma1", "sigma2",
                   "eps1", "eps2", "gamma", "slid_fraction", "open_fraction", "iterations", "residual"]


def directions(alpha_deg):
    a = np.deg2rad(alpha_deg)
    d1 = np.array([np.sin(a), np.cos(a)])
    d2 = np.array([np.cos(a), -np.sin(a)])
    return d1, d2


def first_slip_prediction(beta, alpha, f):
    """Uniform-stress estimate of the first slip, τ/σ0 = min over elements of
    f/(|sin θ| + f|cos θ|), θ = 2(β − φ1), φ1 = 90° − α the angle of σ1 from x."""
    th = np.deg2rad(2.0 * (np.asarray(beta, dtype=float) - (90.0 - alpha)))
    r = f / (np.abs(np.sin(th)) + f * np.abs(np.cos(th)))
    return float(np.min(r))


def principal_to_fe(sigma1, sigma2, alpha_deg):
    """FE stress (σxx, σyy, σxy), tension positive, of compressive principal
    stresses σ1 (along d1, at α from vertical) and σ2."""
    d1, d2 = directions(alpha_deg)
    S = sigma1 * np.outer(d1, d1) + sigma2 * np.outer(d2, d2)
    return -np.array([S[0, 0], S[1, 1], S[0, 1]])


def _default(key):
    return default_of(Stepping, key)


@dataclass
class StepControl:
    """Adaptive stepping.  The defaults are the scene's ([loading] keys of
    :class:`skfem_granular.keys.Stepping`, the one place they are set); step
    sizes are fractions of the leg's load scale (σ0 in shear, the target in
    isotropic legs).  ``grow`` and ``easy_iterations``: a step converged in
    at most ``easy_iterations`` Newton iterations makes the next one
    ``grow`` times larger."""
    initial_step: float = _default("initial_step")
    max_step: float = _default("max_step")
    min_step: float = _default("min_step")
    failure_resolution: float = _default("failure_resolution")
    max_steps: int = _default("max_steps")
    grow: float = 1.5
    easy_iterations: int = 4

    @classmethod
    def of(cls, loading) -> "StepControl":
        """The stepping of a scene's [loading] table (a Stepping model)."""
        return cls(initial_step=loading.initial_step, max_step=loading.max_step, min_step=loading.min_step,
                   failure_resolution=loading.failure_resolution, max_steps=loading.max_steps)


@dataclass
class LoadHistory:
    """History of one load path (arrays, one row per converged step).  Not
    to be confused with :class:`skfem_granular.contact.paths.PathResult`
    (one contact's force/displacement path).  Paths with results beyond the
    history return a subclass that declares them."""
    path: str
    rows: list = field(default_factory=list)
    failure: dict | None = None
    element_first_slip: np.ndarray | None = None
    wall_time_s: float = 0.0
    newton_iterations: int = 0
    cut_steps: int = 0
    line_search_cuts: int = 0     # halved Newton increments (strain / arc-length control)
    message: str = ""
    residual_log: list = field(default_factory=list)   # Newton residual norms of every step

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
    def max_residual(self):
        return max((r["residual"] for r in self.rows), default=0.0)


@dataclass
class ShearHistory(LoadHistory):
    """Pure shear: and G_max (kgf/cm²) of a 1e-4 σ0 probe at the start (None
    if the probe did not converge)."""
    G_max: float | None = None


@dataclass
class BiaxialHistory(LoadHistory):
    """Biaxial: Poisson's ratio ν = −Δε2/Δε1 at every step (None without steps)."""
    poisson: np.ndarray | None = None


@dataclass
class CyclicIsotropicHistory(LoadHistory):
    """Cyclic isotropic: |Δε_v| over each full cycle / the ε_v range."""
    loop_closure: list = field(default_factory=list)


@dataclass
class CyclicShearHistory(LoadHistory):
    """Cyclic shear: per-cycle loop measures, G_max (kgf/cm²) and the first
    cycle from which the damping changes by < 1e-3 (None: never)."""
    cycles: list = field(default_factory=list)
    G_max: float | None = None
    stable_from: int | None = None


@dataclass
class ModuliHistory(LoadHistory):
    """Constrained moduli: one dict per stress ratio K (D11, D22 in kgf/cm²
    and their ratios to K = 1)."""
    moduli: list = field(default_factory=list)
    probe_sign: str = "central"


def _observe(solver, step, tau, sig_fe, alpha, it, res):
    mat = solver.material
    em = solver.mean_strain()
    E = np.array([[em[0], em[2] / 2], [em[2] / 2, em[1]]])
    d1, d2 = directions(alpha)
    S = -np.array([[sig_fe[0], sig_fe[2]], [sig_fe[2], sig_fe[1]]])
    st = mat.fields()
    slip_el = st["slip"].any(axis=1)
    open_el = (st["open_A"] | st["open_B"]).any(axis=1)
    e1, e2 = -(d1 @ E @ d1), -(d2 @ E @ d2)
    return dict(step=step, tau=tau, sxx=sig_fe[0], syy=sig_fe[1], sxy=sig_fe[2],
                exx=em[0], eyy=em[1], gxy=em[2], sigma1=d1 @ S @ d1, sigma2=d2 @ S @ d2,
                eps1=e1, eps2=e2, gamma=e1 - e2, slid_fraction=float(slip_el.mean()),
                open_fraction=float(open_el.mean()), iterations=it, residual=res), slip_el


def follow(solver, stress_of, lam_end, ctl: StepControl, scale, alpha, on_step=None,
           to_failure=False, lam0=0.0, label="", tau_of=None, step0=0):
    """Drive the load parameter λ from lam0 to lam_end (or to failure) with
    adaptive steps; σ⁰ = stress_of(λ).  Returns a LoadHistory."""
    t0 = time.perf_counter()
    res = LoadHistory(label)
    lam = lam0
    dlam = ctl.initial_step * scale
    nel = solver.material.n_el
    first = np.full(nel, -1)
    step = 0
    while True:
        if not to_failure and lam >= lam_end - 1e-14 * scale:
            break
        if step >= ctl.max_steps:
            res.message = f"stopped: max_steps = {ctl.max_steps} reached"
            break
        d = dlam if to_failure else min(dlam, lam_end - lam)
        try:
            rec = solver.solve_step(stress_of(lam + d))
        except NewtonFailure as exc:
            solver.revert()
            res.cut_steps += 1
            dlam = 0.5 * d
            if to_failure and lam > 0 and dlam < ctl.failure_resolution * abs(tau_of(lam) if tau_of else lam):
                res.failure = dict(lam=lam, bracket=[lam, lam + d], reason=str(exc))
                res.message = f"limit load bracketed: no convergence beyond λ = {lam:.6g} ({exc})"
                break
            if dlam < ctl.min_step * scale:
                res.message = f"step below min_step at λ = {lam:.6g}: {exc}"
                if to_failure:
                    res.failure = dict(lam=lam, bracket=[lam, lam + d], reason=str(exc))
                break
            continue
        solver.commit()
        lam = lam + d
        step += 1
        res.newton_iterations += rec["iterations"]
        row, slip_el = _observe(solver, step0 + step, tau_of(lam) if tau_of else lam, stress_of(lam), alpha,
                                rec["iterations"], max(rec["residuals"][-1], 0.0))
        newly = (first < 0) & slip_el
        first[newly] = step0 + step
        res.rows.append(row)
        res.residual_log.append(list(rec["residuals"]))
        if on_step is not None:
            on_step(row, solver)
        if rec["iterations"] <= ctl.easy_iterations:
            dlam = min(d * ctl.grow, ctl.max_step * scale)
        else:
            dlam = d
    res.element_first_slip = first
    res.wall_time_s = time.perf_counter() - t0
    return res


def isotropic(solver, targets, ctl: StepControl, start=None, on_step=None):
    """Isotropic compression through a list of targets (kgf/cm²), each reached
    exactly; the state starts exactly at ``start`` (default targets[0]/100)."""
    targets = [float(t) for t in targets]
    s_start = targets[0] / 100.0 if start is None else float(start)
    solver.set_isotropic(s_start)
    out = LoadHistory("isotropic")
    lam = s_start
    for tgt in targets:
        scale = abs(tgt - lam) if tgt != lam else tgt
        r = follow(solver, lambda s: np.array([-s, -s, 0.0]), tgt, ctl, abs(tgt), 0.0, on_step=on_step,
                   lam0=lam, label="isotropic", tau_of=lambda s: 0.0, step0=len(out.rows)) if tgt > lam else None
        if tgt < lam:
            # unloading: parametrise by the decrease
            r = follow(solver, lambda d, l0=lam: np.array([-(l0 - d), -(l0 - d), 0.0]), lam - tgt, ctl,
                       abs(lam), 0.0, on_step=on_step, label="isotropic", tau_of=lambda d: 0.0,
                       step0=len(out.rows))
        if r is not None:
            _add_rows(out, r)
            if r.message:
                out.message = r.message
                break
        lam = tgt
    return out


def pure_shear(solver, sigma0, alpha, ctl: StepControl, tau_max=None, to_failure=True, on_step=None):
    """Isotropic consolidation to σ0 (set exactly), then τ at constant mean
    stress with σ1 at α from the vertical, to failure or to tau_max."""
    solver.set_isotropic(sigma0)
    Gmax = small_strain_shear_modulus(solver, sigma0, alpha)
    r = follow(solver, lambda t: principal_to_fe(sigma0 + t, sigma0 - t, alpha),
               tau_max if tau_max is not None else np.inf, ctl, sigma0, alpha, on_step=on_step,
               to_failure=to_failure and tau_max is None, label="pure-shear", tau_of=lambda t: t)
    if r.failure is not None:
        lam = r.failure["lam"]
        last = r.rows[-1] if r.rows else None
        r.failure = dict(tau=lam, ratio=lam / sigma0, gamma=last["gamma"] if last else 0.0,
                         slid_fraction=last["slid_fraction"] if last else 0.0,
                         opened=last["open_fraction"] if last else 0.0,
                         bracket=r.failure["bracket"], resolution=ctl.failure_resolution,
                         reason=r.failure["reason"])
    return r.as_(ShearHistory, G_max=Gmax)


# ---------------------------------------------------------------------------
# Paths of Chapters 8.3 and 9: biaxial, cyclic isotropic, cyclic shear, moduli
# ---------------------------------------------------------------------------
def _add_rows(out, r):
    """Add a leg's rows (already numbered globally through follow's step0),
    residual log, Newton counters and wall time to ``out``."""
    out.rows += r.rows
    out.residual_log += r.residual_log
    out.newton_iterations += r.newton_iterations
    out.cut_steps += r.cut_steps
    out.line_search_cuts += r.line_search_cuts
    out.wall_time_s += r.wall_time_s


def _append(out, r):
    """Add a leg (:func:`_add_rows`) and merge its elements' first slip."""
    _add_rows(out, r)
    if r.element_first_slip is not None:
        if out.element_first_slip is None:
            out.element_first_slip = r.element_first_slip.copy()
        else:
            new = (out.element_first_slip < 0) & (r.element_first_slip > 0)
            out.element_first_slip[new] = r.element_first_slip[new]


def leg(solver, s_from, s_to, ctl, alpha, steps=None, on_step=None, tau_from=0.0, tau_to=0.0, label="leg",
        to_failure=False, step0=0):
    """A straight leg in FE stress from s_from to s_to (λ ∈ [0, 1]); with
    ``steps`` the leg is taken in that many equal steps (cut when needed)."""
    s_from = np.asarray(s_from, dtype=float)
    s_to = np.asarray(s_to, dtype=float)
    c = ctl
    if steps is not None:
        c = StepControl(initial_step=1.0 / steps, max_step=1.0 / steps, min_step=ctl.min_step,
                        failure_resolution=ctl.failure_resolution, max_steps=ctl.max_steps, grow=1.0)
    return follow(solver, lambda l: s_from + l * (s_to - s_from), 1.0, c, 1.0, alpha, on_step=on_step,
                  label=label, tau_of=lambda l: tau_from + l * (tau_to - tau_from), to_failure=to_failure,
                  step0=step0)


def poisson_along(solver, r):
    """Poisson's ratio ν = −Δε2/Δε1 along a biaxial history r (strains from
    the isotropic start; NaN where Δε1 = 0), or None without steps."""
    if not r.rows:
        return None
    e0 = -hertz_strain(solver)
    d1 = r.array("eps1") - e0
    d2 = r.array("eps2") - e0
    return -d2 / np.where(d1 != 0, d1, np.nan)


def biaxial(solver, sigma0, alpha, ctl: StepControl, on_step=None):
    """σ2 = σ0 held, σ1 raised from σ0 to failure (report §8.3, Figs. 55–58).
    λ = σ1 − σ0; the history's tau is (σ1 − σ2)/2.  Adds Poisson's ratio
    ν = −Δε2/Δε1 along the path and the obliquity at failure."""
    solver.set_isotropic(sigma0)
    r = follow(solver, lambda l: principal_to_fe(sigma0 + l, sigma0, alpha), np.inf, ctl, sigma0, alpha,
               on_step=on_step, to_failure=True, label="biaxial", tau_of=lambda l: 0.5 * l)
    poisson = poisson_along(solver, r)
    if r.failure is not None:
        lam = r.failure["lam"]
        s1 = sigma0 + lam
        last = r.rows[-1] if r.rows else {}
        r.failure = dict(sigma1=s1, sigma2=sigma0, ratio=s1 / sigma0, tau=0.5 * lam,
                         obliquity=(s1 - sigma0) / (s1 + sigma0), gamma=last.get("gamma", 0.0),
                         slid_fraction=last.get("slid_fraction", 0.0), opened=last.get("open_fraction", 0.0),
                         bracket=r.failure["bracket"], reason=r.failure["reason"])
    return r.as_(BiaxialHistory, poisson=poisson)


def hertz_strain(solver):
    """FE strain εxx of the committed isotropic start (negative)."""
    return float(solver.material.initial_strain)


def cyclic_isotropic(solver, sigma0, amplitude, cycles, steps_per_cycle, ctl: StepControl, on_step=None):
    """σ0 → σ0 + Δσ → σ0 − Δσ → σ0 + Δσ …, ``cycles`` full cycles (report
    §9.1, Fig. 65).  Returns a CyclicIsotropicHistory with ``loop_closure``: the change
    of the mean volumetric strain over each full cycle, relative to the cycle's
    strain range (nonlinear elastic: 0 to solver tolerance)."""
    solver.set_isotropic(sigma0)
    out = CyclicIsotropicHistory("cyclic-isotropic")
    iso = lambda s: np.array([-s, -s, 0.0])
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    r = leg(solver, iso(sigma0), iso(sigma0 + amplitude), ctl, 0.0, steps=q, on_step=on_step,
            step0=len(out.rows))
    _append(out, r)
    marks = [len(out.rows) - 1]
    for k in range(cycles):
        for a, b in ((sigma0 + amplitude, sigma0 - amplitude), (sigma0 - amplitude, sigma0 + amplitude)):
            r = leg(solver, iso(a), iso(b), ctl, 0.0, steps=h, on_step=on_step, step0=len(out.rows))
            _append(out, r)
            if r.message:
                out.message = r.message
                return out
        marks.append(len(out.rows) - 1)
    ev = out.array("exx") + out.array("eyy")
    rng = max(np.ptp(ev), 1e-300)
    out.loop_closure = [float(abs(ev[marks[k + 1]] - ev[marks[k]]) / rng) for k in range(cycles)]
    return out


def cyclic_shear(solver, sigma0, alpha, tau_c, cycles, steps_per_cycle, ctl: StepControl, on_step=None):
    """Pure shear at constant mean stress cycling ±τ_c (report §9.2, Figs.
    66–69): 0 → τ_c, then ``cycles`` × (τ_c → −τ_c → τ_c).  Per cycle: loop
    area ΔW = ∮ τ dγ, γ_c = half the peak-to-peak γ, G_sec = τ_c/γ_c and the
    damping ratio λ = ΔW/(2π τ_c γ_c); G_max from a probe of 1e-4 σ0 at the
    start."""
    solver.set_isotropic(sigma0)
    Gmax = small_strain_shear_modulus(solver, sigma0, alpha)
    out = CyclicShearHistory("cyclic-shear")
    st = lambda t: principal_to_fe(sigma0 + t, sigma0 - t, alpha)
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    r = leg(solver, st(0.0), st(tau_c), ctl, alpha, steps=q, on_step=on_step, step0=len(out.rows),
            tau_from=0.0, tau_to=tau_c)
    _append(out, r)
    if r.message:
        out.message = r.message
        out.cycles = []
        out.G_max = Gmax
        return out
    marks = [len(out.rows) - 1]
    for k in range(cycles):
        for a, b in ((tau_c, -tau_c), (-tau_c, tau_c)):
            r = leg(solver, st(a), st(b), ctl, alpha, steps=h, on_step=on_step, step0=len(out.rows),
                    tau_from=a, tau_to=b)
            _append(out, r)
            if r.message:
                out.message = r.message
                break
        if out.message:
            break
        marks.append(len(out.rows) - 1)
    return loop_measures(out, marks, Gmax)


def loop_measures(out, marks, Gmax):
    """Per-cycle loop measures of a cyclic-shear history between the row
    indices ``marks`` (stress- or strain-controlled): loop area
    ΔW = ∮ τ dγ, τ_c and γ_c = half the peak-to-peak τ and γ,
    G_sec = τ_c/γ_c, damping λ = ΔW/(2π τ_c γ_c); sets ``cycles``,
    ``G_max`` and ``stable_from`` and returns ``out``."""
    tau = out.array("tau")
    gam = out.array("gamma")
    cyc = []
    for k in range(len(marks) - 1):
        sl = slice(marks[k], marks[k + 1] + 1)
        t, g = tau[sl], gam[sl]
        dW = float(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(g)))
        gc = 0.5 * float(g.max() - g.min())
        tc = 0.5 * float(t.max() - t.min())
        cyc.append(dict(cycle=k + 1, amplitude=tc, gamma_amplitude=gc, G_secant=tc / gc,
                        G_ratio=None if Gmax is None else (tc / gc) / Gmax, loop_area=dW, damping=dW / (2 * np.pi * tc * gc),
                        gamma_drift=float(g[-1] - g[0]), gamma_center=0.5 * float(g.max() + g.min())))
    for k in range(1, len(cyc)):
        cyc[k]["damping_change"] = abs(cyc[k]["damping"] - cyc[k - 1]["damping"]) / max(cyc[k]["damping"], 1e-300)
    out.cycles = cyc
    out.G_max = Gmax
    stable = [c["cycle"] for c in cyc[1:] if c.get("damping_change", 1.0) < 1e-3]
    out.stable_from = stable[0] if stable else None
    return out


def small_strain_shear_modulus(solver, sigma0, alpha, probe=1e-4):
    """G_max = τ/γ for a trial pure-shear increment τ = probe·σ0 from the
    committed state (reverted: history untouched)."""
    tau = probe * sigma0
    try:
        solver.solve_step(principal_to_fe(sigma0 + tau, sigma0 - tau, alpha))
    except NewtonFailure:
        solver.revert()
        return None                                   # reported as G_max = null
    row, _ = _observe_trial(solver, alpha)
    solver.revert()
    e = solver.mean_strain()
    E = np.array([[e[0], e[2] / 2], [e[2] / 2, e[1]]])
    d1, d2 = directions(alpha)
    g0 = -(d1 @ E @ d1) + (d2 @ E @ d2)
    return tau / (row - g0)


def _observe_trial(solver, alpha):
    em = solver.mean_strain("trial")
    E = np.array([[em[0], em[2] / 2], [em[2] / 2, em[1]]])
    d1, d2 = directions(alpha)
    e1, e2 = -(d1 @ E @ d1), -(d2 @ E @ d2)
    return e1 - e2, (e1, e2)


#: Probes of :func:`moduli`: the signs of the trial increments (Δσ1, Δσ2),
#: compression positive.  "load" raises the deviator σ1 − σ2 (+Δσ1, −Δσ2),
#: "unload" lowers it (−Δσ1, +Δσ2), "central" takes both.
PROBE_SIGNS = {"central": ((1, -1), (1, -1)), "load": ((1,), (-1,)), "unload": ((-1,), (1,))}


def moduli(solver, sigma0, ratios, probe, ctl: StepControl, alpha=0.0, on_step=None, probe_sign="central"):
    """Constrained moduli at stress ratios K = σ1/σ2, σ2 = σ0 held (report
    §9.3, Fig. 70): biaxial loading to each K in turn, then trial increments
    of σ1 alone and of σ2 alone (Δ = probe·σ2, each from the same committed
    state and reverted) give D11 = Δσ1/Δε1 and D22 = Δσ2/Δε2 (kgf/cm²).

    ``probe_sign`` (the sign refers to the deviator σ1 − σ2 the probe
    changes): "central" — +Δ and −Δ, central differences, mixing a loading
    response (contacts keep slipping) with an unloading one; "load" — the
    one-sided probe that raises σ1 − σ2 (+Δσ1 for D11, −Δσ2 for D22),
    against the committed state; "unload" — the one that lowers it (−Δσ1,
    +Δσ2): every contact reverses and the response is elastic (Mindlin's
    initial tangential stiffness), comparable with
    :func:`uniform_stress_moduli`."""
    if probe_sign not in PROBE_SIGNS:
        raise ValueError(f"probe_sign must be one of {', '.join(map(repr, PROBE_SIGNS))}, got {probe_sign!r}")
    signs = PROBE_SIGNS[probe_sign]
    solver.set_isotropic(sigma0)
    out = ModuliHistory("moduli", probe_sign=probe_sign)
    res = []
    s1 = sigma0
    d = probe * sigma0
    for K in sorted(ratios):
        tgt = K * sigma0
        if tgt > s1:
            r = leg(solver, principal_to_fe(s1, sigma0, alpha), principal_to_fe(tgt, sigma0, alpha), ctl, alpha,
                    on_step=on_step, tau_from=0.5 * (s1 - sigma0), tau_to=0.5 * (tgt - sigma0),
                    step0=len(out.rows))
            _append(out, r)
            if r.message:
                out.message = f"K = {K}: {r.message}"
                break
            s1 = tgt
        e = {}
        for comp, comp_signs in zip(("1", "2"), signs):
            for sg in comp_signs:
                ds1, ds2 = (sg * d, 0.0) if comp == "1" else (0.0, sg * d)
                solver.solve_step(principal_to_fe(s1 + ds1, sigma0 + ds2, alpha))
                e[comp + ("+" if sg > 0 else "-")] = _observe_trial(solver, alpha)[1]
                solver.revert()
        if probe_sign == "central":
            D11 = 2 * d / (e["1+"][0] - e["1-"][0])
            D22 = 2 * d / (e["2+"][1] - e["2-"][1])
        else:
            e0 = _principal_strains(solver.mean_strain(), alpha)
            g1, g2 = signs[0][0], signs[1][0]
            D11 = g1 * d / (e["1" + ("+" if g1 > 0 else "-")][0] - e0[0])
            D22 = g2 * d / (e["2" + ("+" if g2 > 0 else "-")][1] - e0[1])
        res.append(dict(K=K, sigma1=s1, sigma2=sigma0, D11=float(D11), D22=float(D22)))
    if res:
        base = [x for x in res if abs(x["K"] - 1.0) < 1e-12]
        b = base[0] if base else res[0]
        for x in res:
            x["D11_ratio"] = x["D11"] / b["D11"]
            x["D22_ratio"] = x["D22"] / b["D22"]
    out.moduli = res
    return out


def uniform_stress_moduli(beta, sigma0, ratios, alpha=0.0, material=None):
    """Elastic constrained moduli of a medium under uniform stress (the Reuss
    estimate), for comparison with the unloading probe of :func:`moduli`.

    Every element carries the applied stress σ1 = Kσ0 (at α from the
    vertical), σ2 = σ0, resolved in its axes; its elastic compliance is that
    of the sc array at those stresses (:func:`skfem_granular.arrays.sc_moduli`:
    Hertz normal stiffness, Mindlin's initial tangential stiffness in
    series, report Eqs. 19–21); the element compliances (global axes) are
    averaged over the elements, and D11 = 1/S_11,11, D22 = 1/S_22,22 in the
    principal axes (kgf/cm²).  Returns (D11, D22), arrays over ``ratios``."""
    from skfem_granular.packings.regular_arrays import sc_moduli
    from skfem_granular.materials import QUARTZ_1964
    material = QUARTZ_1964 if material is None else material
    d1, d2 = directions(alpha)
    u1 = np.array([d1[0] ** 2, d1[1] ** 2, d1[0] * d1[1]])   # unit σ1: (σxx, σyy, σxy)
    u2 = np.array([d2[0] ** 2, d2[1] ** 2, d2[0] * d2[1]])
    out1, out2 = [], []
    for K in ratios:
        S = -principal_to_fe(K * sigma0, sigma0, alpha)          # compression positive
        C = np.zeros((3, 3))
        for b in np.asarray(beta, dtype=float).ravel():
            c, s = np.cos(np.deg2rad(b)), np.sin(np.deg2rad(b))
            T = np.array([[c * c, s * s, 2 * c * s], [s * s, c * c, -2 * c * s],
                          [-c * s, c * s, c * c - s * s]])       # (σxx, σyy, σxy) → element axes
            s11, s22, _ = T @ S
            D, Gm = sc_moduli(np.array([s11, s22, s22]), material)
            C += T.T @ np.diag([1.0 / D[0], 1.0 / D[1], 1.0 / Gm[0, 1]]) @ T   # → (εxx, εyy, γxy)
        C /= np.size(beta)
        strain_along = lambda d, e: d[0] ** 2 * e[0] + d[1] ** 2 * e[1] + d[0] * d[1] * e[2]
        out1.append(1.0 / strain_along(d1, C @ u1))
        out2.append(1.0 / strain_along(d2, C @ u2))
    return np.array(out1), np.array(out2)


def _principal_strains(em, alpha):
    """(ε1, ε2), compression positive, of the FE mean strain (εxx, εyy, γxy)."""
    E = np.array([[em[0], em[2] / 2], [em[2] / 2, em[1]]])
    d1, d2 = directions(alpha)
    return -(d1 @ E @ d1), -(d2 @ E @ d2)
