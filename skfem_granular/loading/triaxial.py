"""Triaxial loading of a 3-D box of cubic arrays to failure (the 3-D
counterpart of the biaxial path of report §8.3; the array law §5.1,
Eqs. 18–21): keys, runner, summary fields, PVD clock.

Conventions (stress kgf/cm², compression positive; z is the axis of the
test, x and y the lateral axes):

* ``mode = "compression"``: σx = σy = σ3 = σ0 held, σz = σ1 = σ0 + λ raised;
  q = σ1 − σ3 = λ, p = (σ1 + 2σ3)/3 = σ0 + λ/3, η = q/p, and the mobilised
  friction angle sin φ = (σ1 − σ3)/(σ1 + σ3) = 3η/(6 + η);
* ``mode = "extension"``: σx = σy = σ1 = σ0 held, σz = σ3 = σ0 − λ lowered
  (λ < σ0: σz stays compressive); q = σ1 − σ3 = λ, p = (2σ1 + σ3)/3 =
  σ0 − λ/3, sin φ = (σ1 − σ3)/(σ1 + σ3) = 3η/(6 − η).

Failure is the limit load under stress control: the last λ at which a step
converged, bracketed to ``failure_resolution`` × q (the step beyond it does
not converge).  Before the deviator is applied the small-strain moduli
G_max and K_max of the box at σ0 are probed
(:func:`~skfem_granular.loading.history3d.small_strain_moduli_3d`).

Closed form: a box whose arrays all have one orientation is homogeneous,
and every array carries the applied stress.  Rotated 45° about y, the axes
1, 3 of the array lie at 45° between x and z: σ11 = σ33 = (σx + σz)/2,
σ13 = ±(σz − σx)/2, σ22 = σy, so contacts 1 and 3 carry |T| = 4R²|σ13|
under N = 4R²σ11 and slide together when |σ13| = f σ11 (Eq. 9), i.e.
sin φ = f in both modes: σ1/σ3 = (1 + f)/(1 − f).  With the axes along
x, y, z (no rotation) no contact carries shear and the box never fails
under these paths (the stress is carried by the normal forces alone).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe.stepping import StepControl
from skfem_granular.io.vtk import LoadClock
from skfem_granular.key_types import Stepping, choice, key_error
from skfem_granular.loading.history3d import History3D, isotropic_stress, observer_3d, small_strain_moduli_3d
from skfem_granular.loading.legs import stress_leg
from skfem_granular.loading.registry import LoadPath, Sigma0, register

__all__ = ["TriaxialLoading", "triaxial", "triaxial_stress", "mobilised_friction_angle", "MODES"]

#: The triaxial modes: the sign of the change of σz.
MODES = ("compression", "extension")


class TriaxialLoading(Stepping):
    """σ0 held on x and y, σz raised (compression) or lowered (extension) to
    failure, on a 3-D box (``[medium] cells = [nx, ny, nz]``)."""
    path: Literal["triaxial"] = "triaxial"
    sigma0: Sigma0 = Field(description="σ0: the isotropic start and the lateral stress σx = σy, held, kgf/cm²")
    mode: choice(*MODES) = Field("compression", description="'compression': σz = σ1 raised from σ0; "
                                                            "'extension': σz = σ3 lowered from σ0")
    control: choice("stress") = Field("stress", description="must be 'stress' (the limit load is where no "
                                                            "step converges)")
    to_failure: Literal[True] = Field(True, description="always true: the path runs to failure")

    @model_validator(mode="after")
    def _stress(self):
        if self.control != "stress":   # pragma: no cover - the choice refuses it first
            raise key_error("control", "must be 'stress' on the triaxial path", "'stress'")
        return self


def triaxial_stress(sigma0, lam, mode):
    """FE stress (6,) of the triaxial path at λ (kgf/cm²; tension positive)."""
    s = isotropic_stress(sigma0)
    s[2] = -(sigma0 + lam) if mode == "compression" else -(sigma0 - lam)
    return s


def mobilised_friction_angle(eta, mode):
    """φ (degrees) of the stress ratio η = q/p: asin(3η/(6 + η)) in
    compression, asin(3η/(6 − η)) in extension."""
    x = 3.0 * eta / (6.0 + eta if mode == "compression" else 6.0 - eta)
    return math.degrees(math.asin(min(max(x, -1.0), 1.0)))


def triaxial(solver, sigma0, mode, ctl: StepControl, on_step=None):
    """Stress control from the isotropic σ0 to failure (module docstring);
    returns a :class:`~skfem_granular.loading.history3d.History3D` whose
    ``failure`` holds q, p, eta, phi (degrees), σ1, σ3, the strains at the
    last converged step, the bracket of λ and why the next step failed."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(map(repr, MODES))}, got {mode!r}")
    sigma0 = float(sigma0)
    solver.set_isotropic(sigma0)
    G, K = small_strain_moduli_3d(solver, sigma0)
    r = stress_leg(solver, lambda lam: triaxial_stress(sigma0, lam, mode), np.inf, ctl, sigma0, 0.0,
                   on_step=on_step, to_failure=True, label="triaxial", tau_of=lambda lam: lam,
                   observe=observer_3d(solver))
    if r.failure is not None:
        q = float(r.failure["lam"])
        s1, s3 = (sigma0 + q, sigma0) if mode == "compression" else (sigma0, sigma0 - q)
        p = (s1 + 2 * s3) / 3.0 if mode == "compression" else (2 * s1 + s3) / 3.0
        last = r.rows[-1] if r.rows else {}
        r.failure = dict(q=q, p=p, eta=q / p, phi=mobilised_friction_angle(q / p, mode), sigma1=s1, sigma3=s3,
                         mode=mode, eps_z=last.get("eps_z"), eps_vol=last.get("eps_vol"),
                         slid_fraction=last.get("slid_fraction", 0.0), opened=last.get("open_fraction", 0.0),
                         bracket=r.failure["bracket"], reason=r.failure["reason"])
    return r.as_(History3D, G_max=G, K_max=K, moduli_p=sigma0)


def _run(ctx):
    return triaxial(ctx.solver, ctx.run.sigma0, ctx.run.loading.mode, ctx.ctl, on_step=ctx.on_step)


register(LoadPath(TriaxialLoading, _run, expand=(("sigma0", "s"),), dims=(3,),
                  clock=lambda run: LoadClock(lambda row: float(row["q"]), run.sigma0),
                  doc="triaxial compression or extension of a 3-D box to failure"))
