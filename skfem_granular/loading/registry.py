"""Load paths of the FE aggregate: one registry entry per path (report
Chapters 8–9).

An entry (:class:`LoadPath`) holds everything about its path:

* ``keys`` — the pydantic model of the scene's [loading] table for the path
  (its keys, their defaults and ranges, cross-key checks); a subclass of
  :class:`~skfem_granular.keys.Stepping` with ``path: Literal[name]``, so
  that :mod:`skfem_granular.scene` builds its discriminated union on
  ``loading.path`` from the registry;
* ``run`` — the runner, ``run(ctx: PathContext) -> LoadHistory`` (the load
  path functions of :mod:`skfem_granular.loading`);
* ``summary_fields`` and ``summary`` — the summary.json fields the path adds
  to each run's entry, and the function computing exactly those;
* ``figures`` — ``figures(out_dir, entries, histories) -> [paths]``;
* ``expand`` — the list-valued keys that make one run per value, and the
  label prefix of each; ``shear`` — whether elements carry tangential
  history (False: the path never shears).

Adding a path is adding one model and one :func:`register` call here (or
from outside: :func:`register` rebuilds the scene schema).  Conventions:
stress kgf/cm², compression positive; α = angle of σ1 from the vertical,
degrees; pure shear σ1 = σ0 + τ, σ2 = σ0 − τ.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Callable, Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.scene.keys import Stepping, boolean, choice, default_of, integer, key_error, real, values

__all__ = ["LoadPath", "PathContext", "REGISTRY", "register", "unregister", "on_change", "get", "names",
           "IsotropicLoading", "PureShearLoading", "BiaxialLoading", "CyclicIsotropicLoading",
           "CyclicShearLoading", "ModuliLoading"]

# ----------------------------------------------------------------- key types
_stress = real(gt=0.0, unit="kgf/cm²; tensile loads are not supported")
Sigma0 = values(_stress, unique=True, what="one run per value")
Alpha = values(real(ge=0.0, lt=180.0, unit="degrees"), unique=True, what="one run per value")
_cycles = integer(1, 100000)
_steps_per_cycle = integer(4, 10**6)


_CONTROL_DOC = ("what is prescribed: 'stress' — the load factor (failure: no step converges); 'strain' — "
                "γ = ε1 − ε2 of the mean strain, the load factor an unknown (through and past the peak); "
                "'arc-length' — Crisfield's cylindrical arc length in the displacement")
Control = choice("stress", "strain", "arc-length")
GammaMax = real(gt=0.0, lt=0.1, unit="γ = ε1 − ε2, dimensionless")


def _stress_only(model, path):
    """The check of paths that never shear: control must be 'stress'."""
    if model.control != "stress":
        raise key_error("control", f"must be 'stress' on the {path} path (strain and arc-length control "
                        f"prescribe the shear strain γ = ε1 − ε2, and this path does not shear), got "
                        f"{model.control!r}", "'stress'")
    return model


class _Controlled(Stepping):
    """The control keys of the shear paths (pure shear, biaxial, cyclic shear)."""
    control: Control = Field("stress", description=_CONTROL_DOC)
    gamma_max: GammaMax | None = Field(None, description="control = 'strain' or 'arc-length' on a monotonic path: "
                                                         "stop when γ = ε1 − ε2 (measured from the isotropic "
                                                         "start) reaches it (absent: at twice γ at the peak of τ)")

    @model_validator(mode="after")
    def _gamma_max_needs_control(self):
        if self.gamma_max is not None and self.control == "stress":
            raise key_error("gamma_max", "applies only with loading.control = 'strain' or 'arc-length' "
                            "(under stress control the path stops at failure or at the last target)")
        return self


def _fmt(x) -> str:
    return f"{x:g}"


# ------------------------------------------------------------------ context
@dataclass
class PathContext:
    """What a runner and a summary get: the run (a
    :class:`skfem_granular.scene.RunSpec`), the solver, the stepping, the
    per-step callback and the mesh (``mesh.beta``: element angles, degrees)."""
    run: Any
    solver: Any
    ctl: Any
    on_step: Callable | None
    mesh: Any


def _no_summary(ctx, res, hist):
    return {}


@dataclass(frozen=True)
class LoadPath:
    """One load path (see the module docstring)."""
    keys: type
    run: Callable
    summary_fields: tuple = ()
    summary: Callable = _no_summary
    figures: Callable | None = None
    expand: tuple = (("sigma0", "s"), ("alpha", "a"))
    label_tail: Callable | None = None       # extra label parts when nothing is expanded
    omit_default: tuple = ()                 # expanded keys left out of the label at their default
    shear: bool = True
    doc: str = ""

    @property
    def name(self) -> str:
        return default_of(self.keys, "path")

    def runs(self, loading):
        """[(label parts, {key: one value})] — one per combination of the
        expanded keys' values (first key outermost)."""
        keys = [(k, p) for k, p in self.expand if getattr(loading, k, None) is not None]
        combos = itertools.product(*[getattr(loading, k) for k, _ in keys])
        out = []
        for combo in combos:
            parts = [self.name]
            for (k, p), v in zip(keys, combo):
                if k in self.omit_default and [v] == default_of(self.keys, k):
                    continue
                parts.append(p + _fmt(v))
            if not keys and self.label_tail is not None:
                parts += self.label_tail(loading)
            out.append(("_".join(parts), {k: v for (k, _), v in zip(keys, combo)}))
        return out

    def summarize(self, ctx, res, hist) -> dict:
        """The declared summary fields, checked against the declaration."""
        d = self.summary(ctx, res, hist)
        if set(d) != set(self.summary_fields):
            raise RuntimeError(f"path {self.name!r}: summary returned {sorted(d)}, "
                               f"declared {sorted(self.summary_fields)}")
        return d


#: name → LoadPath, in registration order.
REGISTRY: dict[str, LoadPath] = {}
_listeners: list[Callable[[], None]] = []


def register(entry: LoadPath) -> LoadPath:
    """Add (or replace) a path; the scene schema is rebuilt to accept it."""
    REGISTRY[entry.name] = entry
    for fn in _listeners:
        fn()
    return entry


def on_change(fn: Callable[[], None]) -> None:
    """Call ``fn()`` whenever a path is registered or removed (the scene
    module rebuilds its [loading] union)."""
    _listeners.append(fn)


def unregister(name: str) -> None:
    """Remove a path (e.g. one registered by a test)."""
    REGISTRY.pop(name, None)
    for fn in _listeners:
        fn()


def get(name: str) -> LoadPath:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"loading.path must be one of {', '.join(map(repr, REGISTRY))}, got {name!r}") from None


def names() -> tuple:
    return tuple(REGISTRY)


# ================================================================ isotropic
class IsotropicLoading(Stepping):
    """Isotropic compression through ``targets`` in turn (Fig. 48)."""
    path: Literal["isotropic"] = "isotropic"
    targets: values(_stress, what="taken in order; a lower one unloads") = Field(
        description="isotropic stresses the medium is taken to in turn, kgf/cm² (Fig. 48: [3, 5])")
    start: _stress | None = Field(None, description="seating stress set exactly before the first target, "
                                                    "kgf/cm² (absent: targets[0]/100)")
    control: Control = Field("stress", description="must be 'stress' (the path does not shear)")

    @model_validator(mode="after")
    def _control(self):
        return _stress_only(self, "isotropic")


def _run_isotropic(ctx):
    from skfem_granular.loading.stress_paths import isotropic
    ld = ctx.run.loading
    return isotropic(ctx.solver, ld.targets, ctx.ctl, start=ld.start, on_step=ctx.on_step)


register(LoadPath(IsotropicLoading, _run_isotropic, expand=(), shear=False,
                  label_tail=lambda ld: ["t" + "-".join(_fmt(t) for t in ld.targets)],
                  doc="isotropic compression (Fig. 48)"))


# =============================================================== pure shear
class PureShearLoading(_Controlled):
    """Isotropic σ0, then τ at constant mean stress, σ1 at α from the vertical
    (Figs. 50–54)."""
    path: Literal["pure-shear"] = "pure-shear"
    sigma0: Sigma0 = Field(description="isotropic stress before shearing, kgf/cm²")
    alpha: Alpha = Field(description="angle of σ1 from the vertical, degrees")
    to_failure: boolean = Field(True, description="shear until failure (no step converges; bracketed to "
                                                  "failure_resolution); false: stop at the last target")
    targets: values(real(gt=0.0, lt=1.0, unit="τ/σ0; τ/σ0 >= 1 makes σ2 tensile"), increasing=True) | None = \
        Field(None, description="τ/σ0 levels the stepper lands on exactly; required when to_failure = false")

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


def _run_pure_shear(ctx):
    from skfem_granular.loading.stress_paths import pure_shear
    r, ld = ctx.run, ctx.run.loading
    if ld.control != "stress":
        from skfem_granular.loading.strain_control import strain_controlled_shear
        return strain_controlled_shear(ctx.solver, r.sigma0, r.alpha, ctx.ctl, kind="pure-shear",
                                       gamma_max=ld.gamma_max, control=ld.control, on_step=ctx.on_step)
    if ld.to_failure:
        return pure_shear(ctx.solver, r.sigma0, r.alpha, ctx.ctl, on_step=ctx.on_step)
    return pure_shear(ctx.solver, r.sigma0, r.alpha, ctx.ctl, tau_max=max(ld.targets) * r.sigma0,
                      to_failure=False, on_step=ctx.on_step)


def _summary_pure_shear(ctx, res, hist):
    from skfem_granular.loading.stress_paths import first_slip_prediction
    r = ctx.run
    out = dict(G_max=res.G_max, first_slip_tau_ratio=None, first_slip_uniform_prediction=None)
    if res.rows:
        slid = hist["slid_fraction"] > 0
        out["first_slip_tau_ratio"] = float(hist["tau"][slid][0] / r.sigma0) if np.any(slid) else None
        out["first_slip_uniform_prediction"] = first_slip_prediction(ctx.mesh.beta, r.alpha,
                                                                     r.material.friction)
    return out


def _figures_pure_shear(out, entries, hists):
    from skfem_granular.figures.aggregate import pure_shear_figures
    return pure_shear_figures(out, entries, hists)


register(LoadPath(PureShearLoading, _run_pure_shear,
                  summary_fields=("G_max", "first_slip_tau_ratio", "first_slip_uniform_prediction"),
                  summary=_summary_pure_shear, figures=_figures_pure_shear,
                  doc="pure shear at constant mean stress (Figs. 50–54)"))


# ================================================================== biaxial
class BiaxialLoading(_Controlled):
    """σ2 = σ0 held, σ1 raised to failure (§8.3, Figs. 55–58)."""
    path: Literal["biaxial"] = "biaxial"
    sigma0: Sigma0 = Field(description="σ2, held, kgf/cm²")
    alpha: Alpha = Field([0.0], description="angle of σ1 from the vertical, degrees (left out of the run "
                                            "label at its default)")
    to_failure: Literal[True] = Field(True, description="always true: the path runs to failure")


def _run_biaxial(ctx):
    from skfem_granular.loading.strain_control import strain_controlled_shear
    from skfem_granular.loading.stress_paths import biaxial
    ld = ctx.run.loading
    if ld.control != "stress":
        return strain_controlled_shear(ctx.solver, ctx.run.sigma0, ctx.run.alpha, ctx.ctl, kind="biaxial",
                                       gamma_max=ld.gamma_max, control=ld.control, on_step=ctx.on_step)
    return biaxial(ctx.solver, ctx.run.sigma0, ctx.run.alpha, ctx.ctl, on_step=ctx.on_step)


def _summary_biaxial(ctx, res, hist):
    nu = res.poisson
    if nu is None:
        return dict(poisson_ratio=None)
    s0 = ctx.run.sigma0
    f = res.failure or {}
    half = hist["sigma1"] <= s0 + 0.5 * (f.get("sigma1", hist["sigma1"].max()) - s0)
    return dict(poisson_ratio=dict(initial=float(nu[0]), mean_to_half_failure=float(np.nanmean(nu[half])),
                                   at_failure=float(nu[-1]), along=nu.tolist(),
                                   report="0.02-0.05 (medium 1, Figs. 55-58)"))


def _figures_biaxial(out, entries, hists):
    from skfem_granular.figures.aggregate import biaxial_figures
    return biaxial_figures(out, entries, hists)


register(LoadPath(BiaxialLoading, _run_biaxial, summary_fields=("poisson_ratio",), summary=_summary_biaxial,
                  figures=_figures_biaxial, omit_default=("alpha",),
                  doc="biaxial: σ2 held, σ1 to failure (§8.3)"))


# ======================================================== cyclic isotropic
class CyclicIsotropicLoading(Stepping):
    """σ0 → σ0 + Δσ → σ0 − Δσ → … (§9.1, Fig. 65)."""
    path: Literal["cyclic-isotropic"] = "cyclic-isotropic"
    sigma0: Sigma0 = Field(description="mean isotropic stress, kgf/cm²")
    amplitude: _stress = Field(description="Δσ of σ0 ± Δσ, kgf/cm² (< every sigma0)")
    cycles: _cycles = Field(3, description="number of full cycles")
    steps_per_cycle: _steps_per_cycle = Field(40, description="load steps per full cycle")
    control: Control = Field("stress", description="must be 'stress' (the path does not shear)")

    @model_validator(mode="after")
    def _compressive(self):
        _stress_only(self, "cyclic-isotropic")
        for s0 in self.sigma0:
            if not self.amplitude < s0:
                raise key_error("amplitude", f"must be < loading.sigma0 = {s0} (σ0 − Δσ must stay compressive), "
                                f"got {self.amplitude!r}", f"< {s0}")
        return self


def _run_cyclic_isotropic(ctx):
    from skfem_granular.loading.stress_paths import cyclic_isotropic
    ld = ctx.run.loading
    return cyclic_isotropic(ctx.solver, ctx.run.sigma0, ld.amplitude, ld.cycles, ld.steps_per_cycle, ctx.ctl,
                            on_step=ctx.on_step)


def _summary_cyclic_isotropic(ctx, res, hist):
    lc = res.loop_closure
    return dict(loop_closure=dict(per_cycle=lc, closed=bool(lc) and max(lc) < 1e-6,
                                  measure="|Δε_v| over a full cycle / ε_v range"))


def _figures_cyclic_isotropic(out, entries, hists):
    from skfem_granular.figures.aggregate import cyclic_isotropic_figures
    return cyclic_isotropic_figures(out, entries, hists)


register(LoadPath(CyclicIsotropicLoading, _run_cyclic_isotropic, summary_fields=("loop_closure",),
                  summary=_summary_cyclic_isotropic, figures=_figures_cyclic_isotropic, shear=False,
                  expand=(("sigma0", "s"),), doc="cyclic isotropic compression (§9.1)"))


# ============================================================ cyclic shear
class CyclicShearLoading(_Controlled):
    """Pure shear at constant mean stress cycling ±τ_c (§9.2, Figs. 66–69)."""
    path: Literal["cyclic-shear"] = "cyclic-shear"
    sigma0: Sigma0 = Field(description="mean stress, kgf/cm²")
    alpha: Alpha = Field(description="angle of σ1 from the vertical, degrees")
    amplitudes: values(real(gt=0.0), what="one run per value; τ_c < every sigma0, γ_c < 0.01") = Field(
        description="control = 'stress': shear stress amplitudes τ_c, kgf/cm²; control = 'strain': shear "
                    "strain amplitudes γ_c (dimensionless, from the isotropic start)")
    cycles: _cycles = Field(3, description="number of full cycles")
    steps_per_cycle: _steps_per_cycle = Field(40, description="load steps per full cycle")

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
                                    f"stay compressive), got {t!r}", f"< {s0}")
        return self


def _run_cyclic_shear(ctx):
    from skfem_granular.loading.stress_paths import cyclic_shear
    r, ld = ctx.run, ctx.run.loading
    if ld.control == "strain":
        from skfem_granular.loading.strain_control import cyclic_shear_strain
        return cyclic_shear_strain(ctx.solver, r.sigma0, r.alpha, ld.amplitudes[0], ld.cycles, ld.steps_per_cycle,
                                   ctx.ctl, on_step=ctx.on_step)
    return cyclic_shear(ctx.solver, r.sigma0, r.alpha, ld.amplitudes[0], ld.cycles, ld.steps_per_cycle, ctx.ctl,
                        on_step=ctx.on_step)


def _summary_cyclic_shear(ctx, res, hist):
    return dict(cycles=res.cycles, G_max=res.G_max, stable_from_cycle=res.stable_from)


def _figures_cyclic_shear(out, entries, hists):
    from skfem_granular.figures.aggregate import cyclic_shear_figures
    return cyclic_shear_figures(out, entries, hists)


register(LoadPath(CyclicShearLoading, _run_cyclic_shear, summary_fields=("cycles", "G_max", "stable_from_cycle"),
                  summary=_summary_cyclic_shear, figures=_figures_cyclic_shear,
                  expand=(("sigma0", "s"), ("alpha", "a"), ("amplitudes", "tc")),
                  doc="cyclic pure shear (§9.2)"))


# ================================================================== moduli
class ModuliLoading(Stepping):
    """Constrained moduli D11, D22 at stress ratios K = σ1/σ2 (§9.3, Fig. 70)."""
    path: Literal["moduli"] = "moduli"
    sigma0: Sigma0 = Field(description="σ2, held, kgf/cm²")
    ratios: values(real(ge=1.0, unit="K = σ1/σ2")) = Field(description="stress ratios K = σ1/σ2, "
                                                                      "visited in increasing order")
    probe: real(gt=0.0, le=0.2, unit="Δσ/σ2") = Field(0.01, description="probe increment Δσ relative to σ2")
    probe_sign: choice("central", "load", "unload") = Field(
        "central", description="'central': ±Δσ central differences; 'load': the one-sided probe raising "
                               "σ1 − σ2 (+Δσ1, −Δσ2); 'unload': the one lowering it (−Δσ1, +Δσ2: every "
                               "contact reverses, elastic)")
    alpha: Alpha = Field([0.0], description="angle of σ1 from the vertical, degrees (left out of the run "
                                            "label at its default)")
    control: Control = Field("stress", description="must be 'stress' (stress probes)")

    @model_validator(mode="after")
    def _control(self):
        return _stress_only(self, "moduli")


def _run_moduli(ctx):
    from skfem_granular.loading.stress_paths import moduli
    r, ld = ctx.run, ctx.run.loading
    return moduli(ctx.solver, r.sigma0, ld.ratios, ld.probe, ctx.ctl, alpha=r.alpha, on_step=ctx.on_step,
                  probe_sign=ld.probe_sign)


def _summary_moduli(ctx, res, hist):
    """The moduli per K, each with the uniform-stress elastic estimate of
    its ratio to K = 1 (what the unloading probe should give)."""
    from skfem_granular.loading.stress_paths import uniform_stress_moduli
    m = [dict(x) for x in res.moduli]
    if m:
        K = [1.0] + [x["K"] for x in m]
        D11, D22 = uniform_stress_moduli(ctx.mesh.beta, ctx.run.sigma0, K, ctx.run.alpha, ctx.run.material)
        for x, a, b in zip(m, D11[1:] / D11[0], D22[1:] / D22[0]):
            x["D11_ratio_uniform_stress"] = float(a)
            x["D22_ratio_uniform_stress"] = float(b)
    return dict(moduli=m)


def _figures_moduli(out, entries, hists):
    from skfem_granular.figures.aggregate import moduli_figures
    return moduli_figures(out, entries, hists)


register(LoadPath(ModuliLoading, _run_moduli, summary_fields=("moduli",), summary=_summary_moduli,
                  figures=_figures_moduli, omit_default=("alpha",), doc="constrained moduli (§9.3)"))
