"""Biaxial loading (report §8.3, Figs. 55–58): σ2 = σ0 held, σ1 raised from σ0
to failure, under stress, strain or arc-length control — keys, runners,
Poisson's ratio along the path, summary fields, figures, PVD clock.

λ = σ1 − σ0; the history's τ is (σ1 − σ2)/2 = λ/2.  Stress kgf/cm²,
compression positive.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from skfem_granular.fe.stepping import StepControl
from skfem_granular.figures.aggregate import panels
from skfem_granular.figures.canvas import label, save
from skfem_granular.io.vtk import LoadClock, tau_of_row
from skfem_granular.loading.axes import principal_to_fe
from skfem_granular.loading.history import BiaxialHistory, hertz_strain
from skfem_granular.loading.legs import shear_under_strain, stress_leg
from skfem_granular.loading.registry import Alpha, Controlled, LoadPath, Sigma0, register

__all__ = ["BiaxialLoading", "biaxial", "strain_controlled_biaxial", "poisson_along"]


class BiaxialLoading(Controlled):
    """σ2 = σ0 held, σ1 raised to failure (§8.3, Figs. 55–58)."""
    path: Literal["biaxial"] = "biaxial"
    sigma0: Sigma0 = Field(description="σ2, held, kgf/cm²")
    alpha: Alpha = Field([0.0], description="angle of σ1 from the vertical, degrees (left out of the run "
                                            "label at its default)")
    to_failure: Literal[True] = Field(True, description="always true: the path runs to failure")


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
    """Stress control: σ2 = σ0 held, σ1 raised from σ0 to failure; adds
    Poisson's ratio along the path and the obliquity at failure."""
    solver.set_isotropic(sigma0)
    r = stress_leg(solver, lambda lam: principal_to_fe(sigma0 + lam, sigma0, alpha), np.inf, ctl, sigma0, alpha,
                   on_step=on_step, to_failure=True, label="biaxial", tau_of=lambda lam: 0.5 * lam)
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


def strain_controlled_biaxial(solver, sigma0, alpha, ctl: StepControl, gamma_max=None, control="strain",
                              on_step=None):
    """Strain (or arc-length) control of the biaxial path, through and past
    the peak; the failure record (the peak, classified) with σ1, σ2, the
    obliquity and ratio = σ1/σ2."""
    mode = "strain" if control == "strain" else "arc-length"
    r, _, fail = shear_under_strain(solver, sigma0, alpha, ctl, principal_to_fe(1.0, 0.0, alpha),
                                    lambda lam: 0.5 * lam, gamma_max=gamma_max, on_step=on_step, mode=mode,
                                    label="biaxial")
    r.path = "biaxial"
    r.failure = fail
    poisson = poisson_along(solver, r)
    if fail is not None:
        fail["lam"] = float(2 * fail["tau"])
        s1 = sigma0 + fail["lam"]
        fail.update(sigma1=s1, sigma2=sigma0, obliquity=(s1 - sigma0) / (s1 + sigma0))
        fail["ratio_tau"] = fail["ratio"]
        fail["ratio"] = s1 / sigma0
    return r.as_(BiaxialHistory, poisson=poisson)


def _run(ctx):
    ld = ctx.run.loading
    if ld.control != "stress":
        return strain_controlled_biaxial(ctx.solver, ctx.run.sigma0, ctx.run.alpha, ctx.ctl, gamma_max=ld.gamma_max,
                                         control=ld.control, on_step=ctx.on_step)
    return biaxial(ctx.solver, ctx.run.sigma0, ctx.run.alpha, ctx.ctl, on_step=ctx.on_step)


def _summary(ctx, res, hist):
    nu = res.poisson
    if nu is None:
        return dict(poisson_ratio=None)
    s0 = ctx.run.sigma0
    f = res.failure or {}
    half = hist["sigma1"] <= s0 + 0.5 * (f.get("sigma1", hist["sigma1"].max()) - s0)
    return dict(poisson_ratio=dict(initial=float(nu[0]), mean_to_half_failure=float(np.nanmean(nu[half])),
                                   at_failure=float(nu[-1]), along=nu.tolist(),
                                   report="0.02-0.05 (medium 1, Figs. 55-58)"))


def _figures(out, entries, hists):
    out = Path(out)
    fig, (a, b) = panels(2)
    for e in entries:
        h = hists[e["label"]]
        r = h["sigma1"] / h["sigma2"]
        a.plot(h["eps1"] - h["eps1"][0] * 0, r, label=f"{e['label']} ε1")
        a.plot(h["eps2"], r, "--", label=f"{e['label']} ε2")
        nu = e.get("poisson_ratio", {}).get("along")
        if nu:
            b.plot(r, nu, label=e["label"])
    label(a, "principal strain (compression +)", "σ1/σ2", title="biaxial, σ2 held (like Figs. 55, 58)", legend=7)
    b.axhspan(0.02, 0.05, color="0.85", label="report 0.02–0.05")
    label(b, "σ1/σ2", "ν = −Δε2/Δε1", legend=7)
    p = save(fig, out / "biaxial.png")
    return [str(p)]


register(LoadPath(BiaxialLoading, _run, summary_fields=("poisson_ratio",), summary=_summary,
                  figures=_figures, omit_default=("alpha",), clock=lambda run: LoadClock(tau_of_row, run.sigma0),
                  doc="biaxial: σ2 held, σ1 to failure (§8.3)"))
