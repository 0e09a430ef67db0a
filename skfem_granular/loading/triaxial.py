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

Failure under stress control is the limit load: the last λ at which a step
converged, bracketed to ``failure_resolution`` × q (the step beyond it does
not converge).  Under strain control the axial strain ε_z (measured from
the isotropic start; its magnitude −Δε_z in extension) is prescribed and λ
is an unknown (the bordered Newton of :class:`~skfem_granular.fe.stepping.StrainControl`):
the path goes to ``strain_max`` or through the peak of q to twice the
strain at the peak, and the failure is the peak of q (sampled to
``failure_resolution`` × the strain).  Before the deviator is applied the small-strain moduli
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

from skfem_granular.fe.stepping import StepControl, StrainControl, march
from skfem_granular.io.vtk import LoadClock
from skfem_granular.key_types import Stepping, choice, key_error, real
from skfem_granular.loading.axes import strain_vector
from skfem_granular.loading.history3d import History3D, isotropic_stress, observer_3d, small_strain_moduli_3d
from skfem_granular.loading.legs import stress_leg
from skfem_granular.loading.registry import LoadPath, Sigma0, register

__all__ = ["TriaxialLoading", "triaxial", "strain_controlled_triaxial", "triaxial_stress", "mobilised_friction_angle", "MODES"]

#: The triaxial modes: the sign of the change of σz.
MODES = ("compression", "extension")


class TriaxialLoading(Stepping):
    """σ0 held on x and y, σz raised (compression) or lowered (extension) to
    failure, on a 3-D box (``[medium] cells = [nx, ny, nz]``)."""
    path: Literal["triaxial"] = "triaxial"
    sigma0: Sigma0 = Field(description="σ0: the isotropic start and the lateral stress σx = σy, held, kgf/cm²")
    mode: choice(*MODES) = Field("compression", description="'compression': σz = σ1 raised from σ0; "
                                                            "'extension': σz = σ3 lowered from σ0")
    control: choice("stress", "strain") = Field(
        "stress", description="'stress': λ prescribed, failure where no step converges; 'strain': the axial "
                              "strain ε_z prescribed (from the isotropic start), λ an unknown, through the "
                              "peak of q")
    strain_max: real(gt=0.0, lt=0.1, unit="axial strain from the isotropic start") | None = Field(
        None, description="control = 'strain': stop when |Δε_z| reaches it (absent: at twice |Δε_z| at the "
                          "peak of q)")
    to_failure: Literal[True] = Field(True, description="always true: the path runs to failure")

    @model_validator(mode="after")
    def _strain_max(self):
        if self.strain_max is not None and self.control != "strain":
            raise key_error("strain_max", "applies only with loading.control = 'strain'", "absent")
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
        last = r.rows[-1] if r.rows else {}
        r.failure = dict(_failure(sigma0, float(r.failure["lam"]), mode, last), control="stress",
                         bracket=r.failure["bracket"], reason=r.failure["reason"])
    return r.as_(History3D, G_max=G, K_max=K, moduli_p=sigma0)


def _failure(sigma0, q, mode, row):
    s1, s3 = (sigma0 + q, sigma0) if mode == "compression" else (sigma0, sigma0 - q)
    p = (s1 + 2 * s3) / 3.0 if mode == "compression" else (2 * s1 + s3) / 3.0
    return dict(q=q, p=p, eta=q / p, phi=mobilised_friction_angle(q / p, mode), sigma1=s1, sigma3=s3, mode=mode,
                eps_z=row.get("eps_z"), eps_vol=row.get("eps_vol"), slid_fraction=row.get("slid_fraction", 0.0),
                opened=row.get("open_fraction", 0.0))


def strain_controlled_triaxial(solver, sigma0, mode, ctl: StepControl, strain_max=None, on_step=None):
    """Strain control of the triaxial path: |Δε_z| from the isotropic σ0
    prescribed (compression: ε_z raised, extension: lowered), λ = q an
    unknown, to ``strain_max`` or through the peak of q to twice |Δε_z| at
    the peak.  ``failure``: the largest q of the path with p, η, φ, σ1, σ3
    and the strains there; ``peak`` says whether q fell after it (a peak
    inside the path) or the path ended first (e.g. a perfectly plastic
    plateau on which no step converges: then the run stops with its
    message and q is the plateau approached from below)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(map(repr, MODES))}, got {mode!r}")
    sigma0 = float(sigma0)
    solver.set_isotropic(sigma0)
    G, K = small_strain_moduli_3d(solver, sigma0)
    sgn = 1.0 if mode == "compression" else -1.0
    w = np.zeros(6)
    w[2] = -sgn                                    # cᵀu = −ε_zz (compression), +ε_zz (extension)
    c = strain_vector(solver, w)
    g_fe = np.zeros(6)
    g_fe[2] = -sgn                                 # λ raises (lowers) the compression σz
    control = StrainControl(solver, isotropic_stress(sigma0), g_fe, c, sigma0 / (G if G else 1e3 * sigma0),
                            tau_of=lambda lam: lam, gamma_end=strain_max, eig_every=0, label="triaxial",
                            origin=float(c @ solver.u), load_key="q", strain_key=None)
    r = march(control, ctl, observer_3d(solver), on_step=on_step, label="triaxial")
    q = r.array("q") if r.rows else np.zeros(0)
    k = int(np.argmax(q)) if q.size else -1
    if k >= 0:
        r.failure = dict(_failure(sigma0, float(q[k]), mode, r.rows[k]), control="strain", step=r.rows[k]["step"],
                         peak=k < q.size - 1, reason=r.message or "path followed past the peak of q")
    return r.as_(History3D, G_max=G, K_max=K, moduli_p=sigma0)


def _run(ctx):
    ld = ctx.run.loading
    if ld.control == "strain":
        return strain_controlled_triaxial(ctx.solver, ctx.run.sigma0, ld.mode, ctx.ctl, strain_max=ld.strain_max,
                                          on_step=ctx.on_step)
    return triaxial(ctx.solver, ctx.run.sigma0, ld.mode, ctx.ctl, on_step=ctx.on_step)


register(LoadPath(TriaxialLoading, _run, expand=(("sigma0", "s"),), dims=(3,),
                  clock=lambda run: LoadClock(lambda row: float(row["q"]), run.sigma0),
                  doc="triaxial compression or extension of a 3-D box to failure"))
