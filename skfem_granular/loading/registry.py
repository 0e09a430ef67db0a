"""The registry of the FE aggregate's load paths (report Chapters 8–9), and
the [loading] key types the paths share.

Each load path is one module of this package (isotropic, pure_shear,
biaxial, cyclic_isotropic, cyclic_shear, moduli, modulus_reduction, triaxial,
anisotropic_moduli) that defines its keys, its
runners for every control, its summary fields, its figures and its PVD
clock, and registers one entry (:class:`LoadPath`):

* ``keys`` — the pydantic model of the scene's [loading] table for the path
  (its keys, their defaults and ranges, cross-key checks); a subclass of
  :class:`~skfem_granular.keys.Stepping` with ``path: Literal[name]``, so
  that :mod:`skfem_granular.scene` builds its discriminated union on
  ``loading.path`` from the registry;
* ``run`` — the runner, ``run(ctx: PathContext) -> LoadHistory``, for every
  control the path accepts;
* ``summary_fields`` and ``summary`` — the summary.json fields the path adds
  to each run's entry, and the function computing exactly those;
* ``figures`` — ``figures(out_dir, entries, histories) -> [paths]``;
* ``files`` — ``files(run_dir, entry, result) -> [paths]``: the path's own
  files of one run beside its history (e.g. a table), written when the run
  has an output directory (listed in the entry's ``files``);
* ``clock`` — ``clock(run) -> LoadClock``: the PVD time of the run's steps;
* ``outcome`` — ``outcome(ctx, res) -> (status, reason)``: whether the run
  reached what its scene asked ("ok", reason None) or ended early
  ("stopped", why); default :func:`reached`;
* ``expand`` — the list-valued keys that make one run per value, and the
  label prefix of each; ``shear`` — whether elements carry tangential
  history (False: the path never shears); ``dims`` — the dimensions of
  the media the path runs on ((2,): 2-D only; a 3-D medium, ``[medium]
  cells = [nx, ny, nz]``, needs 3 in it); ``columns_3d`` — the history
  columns a 3-D run of the path appends to the 3-D rows (names of
  :data:`~skfem_granular.loading.history3d.AXES3D_COLUMNS`: the path's
  principal axes at α); ``for_medium`` — ``for_medium(loading, dim) ->
  loading``: the [loading] table on a medium of dimension ``dim`` (a key
  that applies on one dimension only refused on the other, with a key error
  naming ``loading.<key>``; a default that depends on the dimension filled
  in); None: the table as it is.

Adding a path is adding one module with one :func:`register` call (listed
in :data:`BUILTIN`, or from outside: :func:`register` rebuilds the scene
schema).  Conventions:
stress kgf/cm², compression positive; α = angle of σ1 from the vertical,
degrees; pure shear σ1 = σ0 + τ, σ2 = σ0 − τ.
"""
from __future__ import annotations

import importlib
import itertools
from dataclasses import dataclass
from typing import Any, Callable

from pydantic import Field, model_validator

from skfem_granular.key_types import Stepping, choice, default_of, integer, key_error, real, values

__all__ = ["LoadPath", "PathContext", "reached", "REGISTRY", "BUILTIN", "register", "unregister", "on_change", "get", "names",
           "Stress", "Sigma0", "Alpha", "Cycles", "StepsPerCycle", "Control", "GammaMax", "Controlled",
           "stress_only", "fmt"]

# ----------------------------------------------------------------- key types
Stress = real(gt=0.0, unit="kgf/cm²; tensile loads are not supported")
Sigma0 = values(Stress, unique=True, what="one run per value")
Alpha = values(real(ge=0.0, lt=180.0, unit="degrees"), unique=True, what="one run per value")
Cycles = integer(1, 100000)
StepsPerCycle = integer(4, 10**6)


_CONTROL_DOC = ("what is prescribed: 'stress' — the load factor (failure: no step converges); 'strain' — "
                "γ = ε1 − ε2 of the mean strain, the load factor an unknown (through and past the peak); "
                "'arc-length' — Crisfield's cylindrical arc length in the displacement")
Control = choice("stress", "strain", "arc-length")
GammaMax = real(gt=0.0, lt=0.1, unit="γ = ε1 − ε2, dimensionless")


def stress_only(model, path):
    """The check of paths that never shear: control must be 'stress'."""
    if model.control != "stress":
        raise key_error("control", f"must be 'stress' on the {path} path (strain and arc-length control "
                        f"prescribe the shear strain γ = ε1 − ε2, and this path does not shear), got "
                        f"{model.control!r}", "'stress'")
    return model


class Controlled(Stepping):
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


def fmt(x) -> str:
    """A value in a run label: ``1.5``; a sequence (a stress state) ``0.7-1-1.4``."""
    if isinstance(x, (list, tuple)):
        return "-".join(fmt(v) for v in x)
    return f"{x:g}"


# ------------------------------------------------------------------ context
@dataclass
class PathContext:
    """What a runner and a summary get: the run (a
    :class:`skfem_granular.scene.RunSpec`), the solver, the stepping, the
    per-step callback, the mesh (``mesh.beta``: element angles, degrees, in
    2-D; ``mesh.rotations`` in 3-D) and the dimension of the medium (2 or 3)."""
    run: Any
    solver: Any
    ctl: Any
    on_step: Callable | None
    mesh: Any
    dim: int = 2


def _no_summary(ctx, res, hist):
    return {}


def reached(ctx, res):
    """The default outcome of a run: ``("ok", None)`` when it reached what its
    scene asked, else ``("stopped", reason)``.

    The stepping loop leaves the history's ``message`` empty when a path
    ended where it was sent (the last target, ``gamma_max``, the peak followed
    to ``stop_after_peak`` × γ_peak, every cycle, ratio and target) and sets
    it when the path ended early (a step below ``min_step``, ``max_steps``,
    the arc length turning back): the message is the reason.  A
    stress-controlled path sent to failure (``to_failure``) ends by design
    where no step converges: it is "ok" when it bracketed a limit load
    beyond λ = 0, "stopped" otherwise (``max_steps``, no step converged)."""
    ld = ctx.run.loading
    if getattr(ld, "control", "stress") == "stress" and getattr(ld, "to_failure", False):
        bracket = (res.failure or {}).get("bracket")
        if bracket and bracket[0] > 0:
            return "ok", None
        return "stopped", res.message or "no limit load bracketed"
    return ("stopped", res.message) if res.message else ("ok", None)


@dataclass(frozen=True)
class LoadPath:
    """One load path (see the module docstring)."""
    keys: type
    run: Callable
    summary_fields: tuple = ()
    summary: Callable = _no_summary
    figures: Callable | None = None
    files: Callable | None = None            # files(run_dir, entry, result) -> [paths]: the run's own tables
    clock: Callable | None = None            # clock(run) -> LoadClock (PVD time); None: the step number
    expand: tuple = (("sigma0", "s"), ("alpha", "a"))
    outcome: Callable = reached             # outcome(ctx, res) -> ("ok", None) | ("stopped", reason)
    label_tail: Callable | None = None       # extra label parts when nothing is expanded
    omit_default: tuple = ()                 # expanded keys left out of the label at their default
    shear: bool = True
    doc: str = ""
    dims: tuple = (2,)                       # the medium dimensions the path runs on (2-D, 3-D)
    columns_3d: tuple = ()                   # history columns a 3-D run appends (history3d.AXES3D_COLUMNS)
    for_medium: Callable | None = None       # for_medium(loading, dim) -> loading (dimension-dependent keys)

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
                parts.append(p + fmt(v))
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


#: The modules of the built-in paths, registered in this order on import.
BUILTIN = ("isotropic", "pure_shear", "biaxial", "cyclic_isotropic", "cyclic_shear", "moduli", "modulus_reduction",
           "triaxial", "anisotropic_moduli")

for _m in BUILTIN:
    importlib.import_module(f"skfem_granular.loading.{_m}")
