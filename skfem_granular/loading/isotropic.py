"""Isotropic compression through a list of targets (report §8.1, Fig. 48):
keys, runner, PVD clock — for a 2-D medium and a 3-D box alike (a 3-D run
records the rows of :mod:`skfem_granular.loading.history3d` and probes the
small-strain moduli G_max, K_max at the last target).  Stress kgf/cm²,
compression positive."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from skfem_granular.fe import voigt
from skfem_granular.fe.stepping import LoadHistory, StepControl
from skfem_granular.io.vtk import LoadClock, mean_stress_of_row
from skfem_granular.loading.history3d import History3D, observer_3d, small_strain_moduli_3d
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


def isotropic(solver, targets, ctl: StepControl, start=None, on_step=None, observe=None):
    """Isotropic compression through a list of targets (kgf/cm²), each reached
    exactly; the state starts exactly at ``start`` (default targets[0]/100).
    The dimension (the FE stress −s δ_ij) follows from the solver's cell;
    ``observe``: the history rows (default the 2-D observer)."""
    kron = voigt.kronecker(2 if solver.material.n_voigt == 3 else 3)
    targets = [float(t) for t in targets]
    s_start = targets[0] / 100.0 if start is None else float(start)
    solver.set_isotropic(s_start)
    out = LoadHistory("isotropic")
    lam = s_start
    for tgt in targets:
        r = None
        if tgt > lam:
            r = stress_leg(solver, lambda s: 0.0 - s * kron, tgt, ctl, abs(tgt), 0.0, on_step=on_step,
                           lam0=lam, label="isotropic", tau_of=lambda s: 0.0, step0=len(out.rows),
                           observe=observe)
        elif tgt < lam:
            # unloading: parametrise by the decrease
            r = stress_leg(solver, lambda d, l0=lam: 0.0 - (l0 - d) * kron, lam - tgt, ctl,
                           abs(lam), 0.0, on_step=on_step, label="isotropic", tau_of=lambda d: 0.0,
                           step0=len(out.rows), observe=observe)
        if r is not None:
            out.add(r, first_slip=False)
            if r.message:
                out.message = r.message
                break
        lam = tgt
    return out


def isotropic_3d(solver, targets, ctl: StepControl, start=None, on_step=None):
    """:func:`isotropic` of a 3-D box, then G_max and K_max
    (:func:`~skfem_granular.loading.history3d.small_strain_moduli_3d`) at
    the last target when it was reached (None otherwise)."""
    r = isotropic(solver, targets, ctl, start=start, on_step=on_step, observe=observer_3d(solver))
    G = K = p = None
    if not r.message:
        p = float(targets[-1])
        G, K = small_strain_moduli_3d(solver, p)
    return r.as_(History3D, G_max=G, K_max=K, moduli_p=p)


def _run(ctx):
    ld = ctx.run.loading
    if ctx.dim == 3:
        return isotropic_3d(ctx.solver, ld.targets, ctx.ctl, start=ld.start, on_step=ctx.on_step)
    return isotropic(ctx.solver, ld.targets, ctx.ctl, start=ld.start, on_step=ctx.on_step)


register(LoadPath(IsotropicLoading, _run, expand=(), shear=False, dims=(2, 3),
                  label_tail=lambda ld: ["t" + "-".join(fmt(t) for t in ld.targets)],
                  clock=lambda run: LoadClock(mean_stress_of_row),
                  doc="isotropic compression (Fig. 48)"))
