"""The legs every load path is made of, under each control (report Chapter 8).

* :func:`stress_leg` — σ⁰ = stress_of(λ) from λ0 to λ_end, or to failure
  (stress control: the limit load is where no step converges);
* :func:`straight_leg` — a straight leg in FE stress, optionally in a fixed
  number of equal steps (cyclic paths);
* :func:`shear_under_strain` — a monotonic shear path (pure shear or
  biaxial) from the isotropic σ0 under strain or arc-length control,
  through and past the peak of τ;
* :func:`strain_leg` — a strain-controlled leg landing exactly on γ_to
  (cyclic shear at a prescribed strain amplitude).

All of them run the one stepping loop
(:func:`skfem_granular.fe.stepping.march`) with the path's observer.
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe.stepping import ArcLengthControl, StepControl, StrainControl, StressControl, march
from skfem_granular.loading.axes import gamma_weights, principal_to_fe, strain_vector
from skfem_granular.loading.failure import classify
from skfem_granular.loading.history import observer, small_strain_shear_modulus

__all__ = ["stress_leg", "straight_leg", "shear_start", "shear_under_strain", "strain_leg"]


def stress_leg(solver, stress_of, lam_end, ctl: StepControl, scale, alpha, on_step=None, to_failure=False,
               lam0=0.0, label="", tau_of=None, step0=0, observe=None):
    """Drive λ from lam0 to lam_end (or to failure) with adaptive steps;
    σ⁰ = stress_of(λ).  Returns a LoadHistory (``failure`` = {lam, bracket,
    reason} when a limit load was bracketed).  ``observe``: the history
    rows (default: the 2-D :func:`~skfem_granular.loading.history.observer`
    of the axes at α; a 3-D path passes
    :func:`~skfem_granular.loading.history3d.observer_3d`)."""
    control = StressControl(solver, stress_of, lam_end, scale, lam0=lam0, to_failure=to_failure, tau_of=tau_of)
    obs = observer(solver, alpha) if observe is None else observe
    return march(control, ctl, obs, on_step=on_step, step0=step0, label=label)


def straight_leg(solver, s_from, s_to, ctl, alpha, steps=None, on_step=None, tau_from=0.0, tau_to=0.0,
                 label="leg", to_failure=False, step0=0, observe=None):
    """A straight leg in FE stress from s_from to s_to (λ ∈ [0, 1]); with
    ``steps`` the leg is taken in that many equal steps (cut when needed).
    ``observe``: the history rows, as :func:`stress_leg`."""
    s_from = np.asarray(s_from, dtype=float)
    s_to = np.asarray(s_to, dtype=float)
    c = ctl if steps is None else ctl.fixed(steps)
    return stress_leg(solver, lambda lam: s_from + lam * (s_to - s_from), 1.0, c, 1.0, alpha, on_step=on_step,
                      label=label, tau_of=lambda lam: tau_from + lam * (tau_to - tau_from),
                      to_failure=to_failure, step0=step0, observe=observe)


def shear_start(solver, sigma0, alpha):
    """Set the isotropic σ0; returns (G_max, the γ scale σ0/G_max)."""
    solver.set_isotropic(sigma0)
    Gmax = small_strain_shear_modulus(solver, sigma0, alpha)
    return Gmax, sigma0 / (Gmax if Gmax else 1e3 * sigma0)


def shear_under_strain(solver, sigma0, alpha, ctl, g_dir, tau_of, gamma_max=None, on_step=None, mode="strain",
                       eig_every=1, stop_after_peak=2.0, label="pure-shear"):
    """σ⁰(λ) = σ0 isotropic + λ g_dir (FE stress) from the isotropic σ0
    under strain (or arc-length) control, to ``gamma_max`` or, without it,
    through the peak of τ to ``stop_after_peak`` × γ_peak.  Returns
    (history, G_max, failure record of :func:`classify`)."""
    Gmax, gref = shear_start(solver, sigma0, alpha)
    cls = StrainControl if mode == "strain" else ArcLengthControl
    control = cls(solver, principal_to_fe(sigma0, sigma0, alpha), g_dir, strain_vector(solver, gamma_weights(alpha)),
                  gref, tau_of=tau_of, gamma_end=gamma_max, stop_after_peak=stop_after_peak, eig_every=eig_every,
                  label=label)
    t0 = dict(solver.timing)
    r = march(control, ctl, observer(solver, alpha), on_step=on_step, label=label)
    fail = classify(r.stability, r.rows, sigma0)
    if fail is not None:
        fail["control"] = mode
        fail["reason"] = r.message or "path followed to its end"
        fail["eig_every"] = eig_every
        its = solver.timing["iterations"] - t0["iterations"]
        fail["newton_seconds_per_iteration"] = (solver.timing["seconds"] - t0["seconds"]) / max(its, 1)
    return r, Gmax, fail


def strain_leg(solver, control_from, gamma_to, steps, ctl, alpha, on_step=None, step0=0, label="cyclic-shear",
               observe=None, first=None):
    """A strain-controlled leg of the pure-shear load direction to γ = gamma_to
    in ``steps`` equal steps (``first``: a graded start from a first step of
    that Δγ, :class:`~skfem_granular.fe.stepping.StrainControl`), continuing ``control_from`` (a StrainControl:
    its λ and stability scale carry over).  ``observe``: the history rows, as
    :func:`stress_leg`.  Returns (history, the leg's control)."""
    c = control_from
    control = StrainControl(solver, c.s_base, c.g_fe, c.c, c.scale, tau_of=c.tau_of, lam0=c.lam, gamma_to=gamma_to,
                            fixed_steps=steps, eig_every=c.eig_every, label=label, first=first)
    control.K0_scale = c.K0_scale
    obs = observer(solver, alpha) if observe is None else observe
    return march(control, ctl, obs, on_step=on_step, step0=step0, label=label), control
