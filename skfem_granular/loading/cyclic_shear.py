"""Cyclic pure shear at constant mean stress (report §9.2, Figs. 66–69):
±τ_c under stress control or ±γ_c under strain control — keys, runners,
loop measures (G_sec, damping), summary, figures, PVD clock (cycles elapsed).

Per cycle: loop area ΔW = ∮ τ dγ, τ_c and γ_c = half the peak-to-peak τ and
γ, G_sec = τ_c/γ_c and the damping ratio λ = ΔW/(2π τ_c γ_c); G_max from a
probe of 1e-4 σ0 at the start.  Stress kgf/cm², strain dimensionless.

The path runs on a 2-D medium (σ1 = σ0 + τ at α from the vertical, σ2 =
σ0 − τ, γ = ε1 − ε2) and on a 3-D box (σ1 = σ0 + τ at α from z in the x–z
plane, σ2 = σ0 along y, σ3 = σ0 − τ, γ = ε1 − ε3, the axes of
:mod:`skfem_granular.loading.axes3d`; the rows add τ, γ and the principal
values, the summary K_max): one loop logic, the stress map and the strain
weights of the dimension from :class:`ShearAxes`.
"""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe.stepping import StepControl, StrainControl
from skfem_granular.figures.aggregate import panels
from skfem_granular.figures.canvas import label, save
from skfem_granular.figures.dynamic import plot_dynamic
from skfem_granular.io.vtk import LoadClock, gamma_of_row, tau_of_row
from skfem_granular.loading.axes import gamma_weights, principal_to_fe, strain_vector
from skfem_granular.loading.axes3d import gamma_weights_3d, lode_stresses, principal_to_fe_3d
from skfem_granular.loading.history import CyclicShearHistory, small_strain_shear_modulus
from skfem_granular.loading.history3d import AXES3D_COLUMNS, CyclicShearHistory3D, observer_3d_axes, shear_modulus_3d, small_strain_moduli_3d
from skfem_granular.loading.legs import straight_leg, strain_leg
from skfem_granular.loading.registry import Alpha, Controlled, Cycles, LoadPath, Sigma0, StepsPerCycle, register
from skfem_granular.materials import KPA_PER_KGF_CM2
from skfem_granular.key_types import key_error, real, values

__all__ = ["CyclicShearLoading", "ShearAxes", "cyclic_shear", "cyclic_shear_strain", "loop_measures", "loops"]


class CyclicShearLoading(Controlled):
    """Pure shear at constant mean stress cycling ±τ_c (§9.2, Figs. 66–69)."""
    path: Literal["cyclic-shear"] = "cyclic-shear"
    sigma0: Sigma0 = Field(description="mean stress, kgf/cm²")
    alpha: Alpha = Field(description="angle of σ1 from the vertical, degrees")
    amplitudes: values(real(gt=0.0), what="one run per value; τ_c < every sigma0, γ_c < 0.01") = Field(
        description="control = 'stress': shear stress amplitudes τ_c, kgf/cm²; control = 'strain': shear "
                    "strain amplitudes γ_c (dimensionless, from the isotropic start)")
    cycles: Cycles = Field(3, description="number of full cycles")
    steps_per_cycle: StepsPerCycle = Field(40, description="load steps per full cycle")

    @model_validator(mode="after")
    def _compressive(self):
        if self.control == "arc-length":
            raise key_error("control", "must be 'stress' or 'strain' on the cyclic-shear path (its legs "
                            "reverse at prescribed amplitudes), got 'arc-length'", "'stress' | 'strain'")
        if self.gamma_max is not None:
            raise key_error("gamma_max", "does not apply to cyclic-shear (the legs end at the amplitudes)")
        if self.control == "strain":
            for i, t in enumerate(self.amplitudes):
                if not t < 0.01:
                    raise key_error(f"amplitudes[{i}]", "with loading.control = 'strain' are strain amplitudes "
                                    f"γ_c and must be < 0.01 (small strain), got {t!r}", "0 < γ_c < 0.01")
            return self
        for s0 in self.sigma0:
            for i, t in enumerate(self.amplitudes):
                if not t < s0:
                    raise key_error(f"amplitudes[{i}]", f"must be < loading.sigma0 = {s0} (σ2 = σ0 − τ_c must "
                                    f"stay compressive; σ3 on a 3-D box), got {t!r}", f"< {s0}")
        return self


def loops(tau, gamma, marks, Gmax):
    """Per-cycle loop measures of the rows between the indices ``marks``
    (one cycle from each mark to the next): a list of dicts with ``cycle``,
    ``amplitude`` τ_c and ``gamma_amplitude`` γ_c (half the peak-to-peak τ,
    kgf/cm², and γ), ``G_secant`` = τ_c/γ_c (kgf/cm²), ``G_ratio`` (over
    ``Gmax``; None without it), ``loop_area`` ΔW = ∮ τ dγ (kgf/cm², per unit
    volume; trapezoids over the steps), ``damping`` λ = ΔW/(2π τ_c γ_c),
    ``gamma_drift``, ``gamma_center`` and, from the second cycle on,
    ``damping_change`` (relative to the cycle before)."""
    tau = np.asarray(tau, dtype=float)
    gam = np.asarray(gamma, dtype=float)
    cyc = []
    for k in range(len(marks) - 1):
        sl = slice(marks[k], marks[k + 1] + 1)
        t, g = tau[sl], gam[sl]
        dW = float(np.sum(0.5 * (t[1:] + t[:-1]) * np.diff(g)))
        gc = 0.5 * float(g.max() - g.min())
        tc = 0.5 * float(t.max() - t.min())
        cyc.append(dict(cycle=k + 1, amplitude=tc, gamma_amplitude=gc, G_secant=tc / gc,
                        G_ratio=None if Gmax is None else (tc / gc) / Gmax, loop_area=dW,
                        damping=dW / (2 * np.pi * tc * gc),
                        gamma_drift=float(g[-1] - g[0]), gamma_center=0.5 * float(g.max() + g.min())))
    for k in range(1, len(cyc)):
        cyc[k]["damping_change"] = abs(cyc[k]["damping"] - cyc[k - 1]["damping"]) / max(cyc[k]["damping"], 1e-300)
    return cyc


def loop_measures(out, marks, Gmax):
    """Per-cycle loop measures (:func:`loops`) of a cyclic-shear history
    between the row indices ``marks`` (stress- or strain-controlled); sets
    ``cycles``, ``G_max`` and ``stable_from`` (the first cycle whose damping
    changes by < 1e-3 from the one before) and returns ``out``."""
    cyc = loops(out.array("tau"), out.array("gamma"), marks, Gmax) if out.rows else []
    out.cycles = cyc
    out.G_max = Gmax
    stable = [c["cycle"] for c in cyc[1:] if c.get("damping_change", 1.0) < 1e-3]
    out.stable_from = stable[0] if stable else None
    return out


class ShearAxes:
    """What the cyclic-shear path needs of the medium's dimension: the FE
    stress of the pure shear τ at the mean stress σ0 along the axes at α,
    the weights w of γ = w·(mean FE strain), the history rows, the
    small-strain moduli at the start and the history's type.

    * 2-D (:mod:`skfem_granular.loading.axes`): σ1 = σ0 + τ, σ2 = σ0 − τ,
      γ = ε1 − ε2, G_max by
      :func:`~skfem_granular.loading.history.small_strain_shear_modulus`;
    * 3-D (:mod:`skfem_granular.loading.axes3d`): the Lode stresses at b =
      1/2, σ1 = σ0 + τ along d1 (at α from z in the x–z plane), σ2 = σ0
      along y, σ3 = σ0 − τ along d3; γ = ε1 − ε3; G_max the shear modulus at
      α (:func:`~skfem_granular.loading.history3d.shear_modulus_3d`) and
      K_max (:func:`~skfem_granular.loading.history3d.small_strain_moduli_3d`).

    Stress kgf/cm², compression positive (the FE stress tension positive)."""

    def __init__(self, solver, alpha):
        self.solver, self.alpha = solver, alpha
        self.dim = 2 if solver.material.n_voigt == 3 else 3

    def stress(self, sigma0, tau):
        """FE stress of σ1 = σ0 + τ, σ3 (σ2 in 2-D) = σ0 − τ at α."""
        if self.dim == 2:
            return principal_to_fe(sigma0 + tau, sigma0 - tau, self.alpha)
        return principal_to_fe_3d(*lode_stresses(sigma0, tau, 0.5), self.alpha)

    def weights(self):
        return gamma_weights(self.alpha) if self.dim == 2 else gamma_weights_3d(self.alpha)

    def observer(self):
        """The rows' observer (None in 2-D: the legs' default at α)."""
        return None if self.dim == 2 else observer_3d_axes(self.solver, self.alpha)

    def start(self, sigma0):
        """Set the isotropic σ0 and probe it; returns (G_max, the empty history)."""
        solver = self.solver
        solver.set_isotropic(sigma0)
        if self.dim == 2:
            return small_strain_shear_modulus(solver, sigma0, self.alpha), CyclicShearHistory("cyclic-shear")
        G = shear_modulus_3d(solver, sigma0, self.alpha)
        K = small_strain_moduli_3d(solver, sigma0)[1]
        return G, CyclicShearHistory3D("cyclic-shear", K_max=K, moduli_p=float(sigma0))


def cyclic_shear(solver, sigma0, alpha, tau_c, cycles, steps_per_cycle, ctl: StepControl, on_step=None):
    """Stress control: 0 → τ_c, then ``cycles`` × (τ_c → −τ_c → τ_c), on a
    2-D medium or a 3-D box (the solver's cell says which; :class:`ShearAxes`)."""
    ax = ShearAxes(solver, alpha)
    Gmax, out = ax.start(sigma0)
    obs = ax.observer()
    st = lambda t: ax.stress(sigma0, t)
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    r = straight_leg(solver, st(0.0), st(tau_c), ctl, alpha, steps=q, on_step=on_step, step0=len(out.rows),
                     tau_from=0.0, tau_to=tau_c, observe=obs)
    out.add(r)
    if r.message:
        out.message = r.message
        out.cycles = []
        out.G_max = Gmax
        return out
    marks = [len(out.rows) - 1]
    for k in range(cycles):
        for a, b in ((tau_c, -tau_c), (-tau_c, tau_c)):
            r = straight_leg(solver, st(a), st(b), ctl, alpha, steps=h, on_step=on_step, step0=len(out.rows),
                             tau_from=a, tau_to=b, observe=obs)
            out.add(r)
            if r.message:
                out.message = r.message
                break
        if out.message:
            break
        marks.append(len(out.rows) - 1)
    return loop_measures(out, marks, Gmax)


def cyclic_shear_strain(solver, sigma0, alpha, gamma_c, cycles, steps_per_cycle, ctl: StepControl, on_step=None):
    """Strain control (what resonant-column and cyclic simple-shear tests
    prescribe): γ − γ_iso = 0 → γ_c → −γ_c → γ_c …, γ measured from the
    isotropic start (γ = ε1 − ε2 in 2-D, ε1 − ε3 in 3-D); loop measures as
    :func:`cyclic_shear`."""
    ax = ShearAxes(solver, alpha)
    Gmax, out = ax.start(sigma0)
    gref = sigma0 / (Gmax if Gmax else 1e3 * sigma0)
    obs = ax.observer()
    c = StrainControl(solver, ax.stress(sigma0, 0.0), ax.stress(0.0, 1.0), strain_vector(solver, ax.weights()),
                      gref, eig_every=0, label="cyclic-shear")
    g0 = c.gamma()
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    r, c = strain_leg(solver, c, g0 + gamma_c, q, ctl, alpha, on_step=on_step, step0=len(out.rows), observe=obs)
    out.add(r)
    marks = [len(out.rows) - 1]
    if r.message:
        out.message = r.message
        return loop_measures(out, [], Gmax)
    for k in range(cycles):
        for b in (-gamma_c, gamma_c):
            r, c = strain_leg(solver, c, g0 + b, h, ctl, alpha, on_step=on_step, step0=len(out.rows), observe=obs)
            out.add(r)
            if r.message:
                out.message = r.message
                return loop_measures(out, marks, Gmax)
        marks.append(len(out.rows) - 1)
    return loop_measures(out, marks, Gmax)


def _run(ctx):
    r, ld = ctx.run, ctx.run.loading
    run = cyclic_shear_strain if ld.control == "strain" else cyclic_shear
    return run(ctx.solver, r.sigma0, r.alpha, ld.amplitudes[0], ld.cycles, ld.steps_per_cycle, ctx.ctl,
               on_step=ctx.on_step)


def _summary(ctx, res, hist):
    return dict(cycles=res.cycles, G_max=res.G_max, stable_from_cycle=res.stable_from)


def _figures(out, entries, hists):
    fig, (a,) = panels(1)
    for e in entries:
        h = hists[e["label"]]
        a.plot(h["gamma"], h["tau"], lw=0.8, label=e["label"])
    minor = "3" if entries and entries[0].get("dimension") == 3 else "2"
    label(a, f"γ = ε1 − ε{minor}", f"τ = (σ1 − σ{minor})/2 (kgf/cm²)",
          title="cyclic shear at constant mean stress (like Figs. 66–67)", legend=7)
    p1 = save(fig, out / "cyclic_shear_loops.png")
    # dynamic properties of the last cycle of each amplitude
    g, G, D = [], [], []
    for e in entries:
        if e.get("cycles"):
            c = e["cycles"][-1]
            g.append(c["gamma_amplitude"])
            G.append(c["G_ratio"])
            D.append(c["damping"])
    paths = [str(p1)]
    if g:
        o = np.argsort(g)
        g, G, D = np.array(g)[o], np.array(G)[o], np.array(D)[o]
        p2 = out / "dynamic_properties.png"
        s0 = entries[0]["parameters"]["sigma0"]
        plot_dynamic(p2, [dict(label="aggregate (last cycle)", gamma=g, G_ratio=G, damping=D, style="o-")],
                     mean_stress_kpa=s0 * KPA_PER_KGF_CM2)
        paths.append(str(p2))
    return paths


def _clock(run):
    """Cycles elapsed: the measure τ (stress control) or γ (strain control),
    scale 4 × the amplitude (the first quarter cycle ends at 0.25)."""
    measure = gamma_of_row if run.loading.control == "strain" else tau_of_row
    return LoadClock(measure, 4.0 * run.loading.amplitudes[0])


register(LoadPath(CyclicShearLoading, _run, summary_fields=("cycles", "G_max", "stable_from_cycle"),
                  summary=_summary, figures=_figures, clock=_clock,
                  expand=(("sigma0", "s"), ("alpha", "a"), ("amplitudes", "tc")), dims=(2, 3),
                  columns_3d=tuple(AXES3D_COLUMNS), doc="cyclic pure shear (§9.2)"))
