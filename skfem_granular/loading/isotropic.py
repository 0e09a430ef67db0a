"""Isotropic compression through a list of targets (report §8.1, Fig. 48):
keys, runner, PVD clock.  Stress kgf/cm², compression positive."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe.stepping import LoadHistory, StepControl
from skfem_granular.io.vtk import LoadClock, mean_stress_of_row
from skfem_granular.loading.legs import stress_leg
from skfem_granular.loading.registry import Control, LoadPath, Stress, fmt, register, stress_only
from skfem_granular.key_types import Stepping, values

__all__ = ["IsotropicLoading", "isotropic"]


class IsotropicLoading(Stepping):
    """Isotropic compression through ``targets`` in turn (Fig. 48)."""
    path: Literal["isotropic"] = "isotropic"
    targets: values(Stress, what="taken in order; a lower one unloads") = Field(
        description="isotropic stresses the medium is taken to in turn, kgf/cm² (Fig. 48: [3, 5])")
    start: Stress | None = Field(None, description="seating stress set exactly before the first target, "
                                                   "kgf/cm² (absent: targets[0]/100)")
    control: Control = Field("stress", description="must be 'stress' (the path does not shear)")

    @model_validator(mode="after")
    def _control(self):
        return stress_only(self, "isotropic")


def isotropic(solver, targets, ctl: StepControl, start=None, on_step=None):
    """Isotropic compression through a list of targets (kgf/cm²), each reached
    exactly; the state starts exactly at ``start`` (default targets[0]/100)."""
    targets = [float(t) for t in targets]
    s_start = targets[0] / 100.0 if start is None else float(start)
    solver.set_isotropic(s_start)
    out = LoadHistory("isotropic")
    lam = s_start
    for tgt in targets:
        r = None
        if tgt > lam:
            r = stress_leg(solver, lambda s: np.array([-s, -s, 0.0]), tgt, ctl, abs(tgt), 0.0, on_step=on_step,
                           lam0=lam, label="isotropic", tau_of=lambda s: 0.0, step0=len(out.rows))
        elif tgt < lam:
            # unloading: parametrise by the decrease
            r = stress_leg(solver, lambda d, l0=lam: np.array([-(l0 - d), -(l0 - d), 0.0]), lam - tgt, ctl,
                           abs(lam), 0.0, on_step=on_step, label="isotropic", tau_of=lambda d: 0.0,
                           step0=len(out.rows))
        if r is not None:
            out.add(r, first_slip=False)
            if r.message:
                out.message = r.message
                break
        lam = tgt
    return out


def _run(ctx):
    ld = ctx.run.loading
    return isotropic(ctx.solver, ld.targets, ctx.ctl, start=ld.start, on_step=ctx.on_step)


register(LoadPath(IsotropicLoading, _run, expand=(), shear=False,
                  label_tail=lambda ld: ["t" + "-".join(fmt(t) for t in ld.targets)],
                  clock=lambda run: LoadClock(mean_stress_of_row),
                  doc="isotropic compression (Fig. 48)"))
