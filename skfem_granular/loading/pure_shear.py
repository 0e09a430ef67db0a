"""Pure shear at constant mean stress (report §8.2, Figs. 50–54): keys,
runners under stress, strain and arc-length control, summary fields,
figures and PVD clock.

Isotropic consolidation to σ0 (set exactly), then σ1 = σ0 + τ, σ2 = σ0 − τ
with σ1 at α from the vertical.  Under stress control τ is prescribed and
failure is where no step converges (bracketed to ``failure_resolution``);
under strain control γ = ε1 − ε2 is prescribed and the path runs through
and past the peak of τ.  Stress kgf/cm², compression positive.

On a 3-D medium (``[medium] cells = [nx, ny, nz]``) the path is the 3-D
pure shear of :mod:`skfem_granular.loading.pure_shear_3d` (τ = (σ1 − σ3)/2
at constant p, σ1 at α from z, the intermediate stress set by the key
``b``, one run per value, default 0.5; stress or strain control); ``b`` is
refused on a 2-D medium, ``control = "arc-length"`` on a 3-D one.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from skfem_granular.fe.stepping import StepControl
from skfem_granular.figures.aggregate import plot_shear_curves
from skfem_granular.io.vtk import LoadClock, tau_of_row
from skfem_granular.loading.axes import first_slip_prediction, principal_to_fe
from skfem_granular.loading.history import ShearHistory, small_strain_shear_modulus
from skfem_granular.loading.legs import shear_under_strain, stress_leg
from skfem_granular.loading.history3d import AXES3D_COLUMNS
from skfem_granular.loading.pure_shear_3d import B_DEFAULT, figures_3d, run_3d, summary_3d
from skfem_granular.loading.registry import Alpha, Controlled, LoadPath, Sigma0, register
from skfem_granular.key_types import boolean, key_error, real, values

__all__ = ["PureShearLoading", "pure_shear", "strain_controlled_pure_shear"]


class PureShearLoading(Controlled):
    """Isotropic σ0, then τ at constant mean stress, σ1 at α from the vertical
    (Figs. 50–54)."""
    # the cross-key checks of _targets_needed, as JSON Schema (skfem-granular schema)
    model_config = ConfigDict(json_schema_extra={"allOf": [
        {"if": {"required": ["control"], "properties": {"control": {"enum": ["strain", "arc-length"]}}},
         "then": {"propertyNames": {"not": {"const": "targets"}}, "properties": {"to_failure": {"const": True}}},
         "else": {"if": {"required": ["to_failure"], "properties": {"to_failure": {"const": False}}},
                  "then": {"required": ["targets"]}}}]})
    path: Literal["pure-shear"] = "pure-shear"
    sigma0: Sigma0 = Field(description="isotropic stress before shearing, kgf/cm²")
    alpha: Alpha = Field(description="angle of σ1 from the vertical, degrees")
    to_failure: boolean = Field(True, description="shear until failure (no step converges; bracketed to "
                                                  "failure_resolution); false: stop at the last target")
    targets: values(real(gt=0.0, lt=1.0, unit="τ/σ0; τ/σ0 >= 1 makes σ2 tensile"), increasing=True) | None = \
        Field(None, description="τ/σ0 levels the stepper lands on exactly; required when to_failure = false")
    b: values(real(ge=0.0, le=1.0, unit="b = (σ2 − σ3)/(σ1 − σ3)"), unique=True, what="one run per value") | None = \
        Field(None, description="3-D media only: the intermediate-stress parameter b = (σ2 − σ3)/(σ1 − σ3), "
                                "held at constant mean stress (0: axisymmetric compression, 0.5: σ2 = σ0, 1: "
                                "axisymmetric extension); absent on a 3-D medium: [0.5]")

    @model_validator(mode="after")
    def _targets_needed(self):
        if self.control != "stress":
            if self.targets is not None:
                raise key_error("targets", "are τ/σ0 levels of stress control; with loading.control = "
                                f"{self.control!r} stop the path with gamma_max instead")
            if not self.to_failure:
                raise key_error("to_failure", "must be true with loading.control = "
                                f"{self.control!r} (the path runs through the peak; stop it with gamma_max)")
            return self
        if not self.to_failure and self.targets is None:
            raise key_error("targets", "is required when loading.to_failure = false (the run stops at the "
                            "last target)")
        return self


def pure_shear(solver, sigma0, alpha, ctl: StepControl, tau_max=None, to_failure=True, on_step=None):
    """Stress control: isotropic consolidation to σ0 (set exactly), then τ at
    constant mean stress with σ1 at α from the vertical, to failure or to
    tau_max.  Returns a ShearHistory (failure: τ, τ/σ0, γ, the bracket)."""
    solver.set_isotropic(sigma0)
    Gmax = small_strain_shear_modulus(solver, sigma0, alpha)
    r = stress_leg(solver, lambda t: principal_to_fe(sigma0 + t, sigma0 - t, alpha),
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


def strain_controlled_pure_shear(solver, sigma0, alpha, ctl: StepControl, gamma_max=None, control="strain",
                                 on_step=None, eig_every=1, stop_after_peak=2.0):
    """Strain (or arc-length) control: γ = ε1 − ε2 prescribed, τ = λ an
    unknown, through and past the peak of τ (to ``gamma_max`` or
    ``stop_after_peak`` × γ_peak).  The failure record is the peak on the
    followed path, classified (:func:`skfem_granular.loading.failure.classify`)."""
    mode = "strain" if control == "strain" else "arc-length"
    r, Gmax, fail = shear_under_strain(solver, sigma0, alpha, ctl, principal_to_fe(1.0, -1.0, alpha),
                                       lambda lam: lam, gamma_max=gamma_max, on_step=on_step, mode=mode,
                                       eig_every=eig_every, stop_after_peak=stop_after_peak, label="pure-shear")
    if fail is not None:
        fail["lam"] = float(fail["tau"])
    r.path = "pure-shear"
    r.failure = fail
    return r.as_(ShearHistory, G_max=Gmax)


def _for_medium(ld, dim):
    """The keys by dimension: ``b`` only on a 3-D medium (default
    :data:`~skfem_granular.loading.pure_shear_3d.B_DEFAULT` there),
    arc-length control only on a 2-D one."""
    if dim == 2:
        if ld.b is not None:
            raise key_error("loading.b", f"applies only to a 3-D medium (medium.cells = [nx, ny, nz]), got "
                            f"b = {list(ld.b)!r} on a 2-D medium (2-D pure shear has σ1, σ2 only)",
                            "absent in 2-D; in 3-D numbers in [0, 1]")
        return ld
    if ld.control == "arc-length":
        raise key_error("loading.control", "the 3-D pure-shear path runs under 'stress' or 'strain' control, got "
                        "'arc-length'", "'stress' | 'strain' in 3-D")
    return ld if ld.b is not None else ld.model_copy(update={"b": list(B_DEFAULT)})


def _run(ctx):
    if ctx.dim == 3:
        return run_3d(ctx)
    r, ld = ctx.run, ctx.run.loading
    if ld.control != "stress":
        return strain_controlled_pure_shear(ctx.solver, r.sigma0, r.alpha, ctx.ctl, gamma_max=ld.gamma_max,
                                            control=ld.control, on_step=ctx.on_step)
    if ld.to_failure:
        return pure_shear(ctx.solver, r.sigma0, r.alpha, ctx.ctl, on_step=ctx.on_step)
    return pure_shear(ctx.solver, r.sigma0, r.alpha, ctx.ctl, tau_max=max(ld.targets) * r.sigma0,
                      to_failure=False, on_step=ctx.on_step)


def _summary(ctx, res, hist):
    if ctx.dim == 3:
        return summary_3d(ctx, res, hist)
    r = ctx.run
    out = dict(G_max=res.G_max, first_slip_tau_ratio=None, first_slip_uniform_prediction=None)
    if res.rows:
        slid = hist["slid_fraction"] > 0
        out["first_slip_tau_ratio"] = float(hist["tau"][slid][0] / r.sigma0) if np.any(slid) else None
        out["first_slip_uniform_prediction"] = first_slip_prediction(ctx.mesh.beta, r.alpha,
                                                                     r.material.friction)
    return out


def _figures(out, entries, hists):
    """shear_curves.png: (σ1 − σ2) against γ of every run (like Fig. 50),
    failure marked.  The secant G/G_max of a monotonic run is not drawn here
    (it is the cyclic paths' dynamic_properties.png); from Python it is
    :func:`skfem_granular.figures.dynamic.plot_dynamic` on the history's
    ``tau / gamma / G_max``.  3-D runs: the figures of
    :func:`~skfem_granular.loading.pure_shear_3d.figures_3d` (the b-sweep)."""
    if entries and entries[0].get("dimension") == 3:
        return figures_3d(out, entries, hists)
    out = Path(out)
    curves = []
    for e in entries:
        h = hists[e["label"]]
        fail = e.get("failure")
        curves.append(dict(label=e["label"], gamma=h["gamma"], q=h["sigma1"] - h["sigma2"],
                           failure=None if not fail else {"gamma": fail["gamma"], "tau": fail["tau"]}))
    p1 = out / "shear_curves.png"
    plot_shear_curves(p1, curves, title="pure shear at constant mean stress (like Fig. 50)")
    return [str(p1)]


register(LoadPath(PureShearLoading, _run,
                  summary_fields=("G_max", "first_slip_tau_ratio", "first_slip_uniform_prediction"),
                  summary=_summary, figures=_figures, clock=lambda run: LoadClock(tau_of_row, run.sigma0),
                  expand=(("sigma0", "s"), ("alpha", "a"), ("b", "b")), dims=(2, 3), for_medium=_for_medium,
                  columns_3d=tuple(AXES3D_COLUMNS), doc="pure shear at constant mean stress (Figs. 50–54; in 3-D with b)"))
