"""Cyclic isotropic compression σ0 → σ0 + Δσ → σ0 − Δσ → … (report §9.1,
Fig. 65): keys, runner, loop closure, summary, figures, PVD clock (cycles
elapsed).  Stress kgf/cm², compression positive."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe.stepping import StepControl
from skfem_granular.figures.aggregate import panels
from skfem_granular.figures.canvas import label, save
from skfem_granular.io.vtk import LoadClock, mean_stress_of_row
from skfem_granular.loading.history import CyclicIsotropicHistory
from skfem_granular.loading.legs import straight_leg
from skfem_granular.loading.registry import (Control, Cycles, LoadPath, Sigma0, StepsPerCycle, Stress, register,
                                             stress_only)
from skfem_granular.key_types import Stepping, key_error

__all__ = ["CyclicIsotropicLoading", "cyclic_isotropic"]


class CyclicIsotropicLoading(Stepping):
    """σ0 → σ0 + Δσ → σ0 − Δσ → … (§9.1, Fig. 65)."""
    path: Literal["cyclic-isotropic"] = "cyclic-isotropic"
    sigma0: Sigma0 = Field(description="mean isotropic stress, kgf/cm²")
    amplitude: Stress = Field(description="Δσ of σ0 ± Δσ, kgf/cm² (< every sigma0)")
    cycles: Cycles = Field(3, description="number of full cycles")
    steps_per_cycle: StepsPerCycle = Field(40, description="load steps per full cycle")
    control: Control = Field("stress", description="must be 'stress' (the path does not shear)")

    @model_validator(mode="after")
    def _compressive(self):
        stress_only(self, "cyclic-isotropic")
        for s0 in self.sigma0:
            if not self.amplitude < s0:
                raise key_error("amplitude", f"must be < loading.sigma0 = {s0} (σ0 − Δσ must stay compressive), "
                                f"got {self.amplitude!r}", f"< {s0}")
        return self


def cyclic_isotropic(solver, sigma0, amplitude, cycles, steps_per_cycle, ctl: StepControl, on_step=None):
    """σ0 → σ0 + Δσ → σ0 − Δσ → σ0 + Δσ …, ``cycles`` full cycles.  Returns a
    CyclicIsotropicHistory with ``loop_closure``: the change of the mean
    volumetric strain over each full cycle, relative to the cycle's strain
    range (nonlinear elastic: 0 to solver tolerance)."""
    solver.set_isotropic(sigma0)
    out = CyclicIsotropicHistory("cyclic-isotropic")
    iso = lambda s: np.array([-s, -s, 0.0])
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    r = straight_leg(solver, iso(sigma0), iso(sigma0 + amplitude), ctl, 0.0, steps=q, on_step=on_step,
                     step0=len(out.rows))
    out.add(r)
    marks = [len(out.rows) - 1]
    for k in range(cycles):
        for a, b in ((sigma0 + amplitude, sigma0 - amplitude), (sigma0 - amplitude, sigma0 + amplitude)):
            r = straight_leg(solver, iso(a), iso(b), ctl, 0.0, steps=h, on_step=on_step, step0=len(out.rows))
            out.add(r)
            if r.message:
                out.message = r.message
                return out
        marks.append(len(out.rows) - 1)
    ev = out.array("exx") + out.array("eyy")
    rng = max(np.ptp(ev), 1e-300)
    out.loop_closure = [float(abs(ev[marks[k + 1]] - ev[marks[k]]) / rng) for k in range(cycles)]
    return out


def _run(ctx):
    ld = ctx.run.loading
    return cyclic_isotropic(ctx.solver, ctx.run.sigma0, ld.amplitude, ld.cycles, ld.steps_per_cycle, ctx.ctl,
                            on_step=ctx.on_step)


def _summary(ctx, res, hist):
    lc = res.loop_closure
    return dict(loop_closure=dict(per_cycle=lc, closed=bool(lc) and max(lc) < 1e-6,
                                  measure="|Δε_v| over a full cycle / ε_v range"))


def _figures(out, entries, hists):
    fig, (a,) = panels(1)
    for e in entries:
        h = hists[e["label"]]
        a.plot(-(h["exx"] + h["eyy"]), h["sigma1"], label=e["label"])
    label(a, "volumetric strain ε_v (compression +)", "σ (kgf/cm²)", title="cyclic isotropic compression (like Fig. 65)", legend=7)
    p = save(fig, out / "cyclic_isotropic.png")
    return [str(p)]


register(LoadPath(CyclicIsotropicLoading, _run, summary_fields=("loop_closure",), summary=_summary,
                  figures=_figures, shear=False, expand=(("sigma0", "s"),),
                  clock=lambda run: LoadClock(mean_stress_of_row, 4.0 * run.loading.amplitude, start=run.sigma0),
                  doc="cyclic isotropic compression (§9.1)"))
