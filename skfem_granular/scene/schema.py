"""Scenes: a run of the FE aggregate described as data (TOML), never as code.

A scene is a TOML file (or an equivalent dict) with up to five tables —
``[material]``, ``[medium]``, ``[contact]``, ``[loading]``, ``[output]`` —
and an optional ``title``.  The format is a set of pydantic models (this
module, and the per-path [loading] models of :mod:`skfem_granular.paths`):
they are the single source of every key, default and range, of
:func:`schema_text`, of :func:`json_schema` (``skfem-granular schema``, for
editors) and of docs/scenes.md.  Unknown tables and keys, wrong types and
out-of-range values raise :class:`~skfem_granular.keys.SceneError` (a
ValueError) whose message is one line per problem,
``key.path: message (allowed: …)``, e.g. ``loading.alpha[2]``.

* ``[loading]`` is a discriminated union on ``path`` (one model per
  registered load path); without ``path`` the given keys overlay the default
  loading (pure shear, σ0 = 1 kgf/cm², α = 0°, to failure).
* ``[contact]`` is a union on ``law`` (the names of the contact-law
  registry, "yield-cone" or "mdr"), each law accepting its own options with
  the law's own bounds.
* ``[medium] name`` is one of the media found in meshes/ (every
  ``mediumN.toml`` there, see meshes/README.md) or ``"random"``;
  ``cells = [columns, rows]`` (random media only); ``cells = [nx, ny, nz]``
  (three entries) is a 3-D box of cubic arrays on hex20 elements
  (:mod:`skfem_granular.fe.media3d`) with ``orientations`` "random" or
  "icosahedral"; a 3-D medium runs only the paths registered for it
  (``LoadPath.dims``: "isotropic", "triaxial", "cyclic-shear").

Conventions: stress in kgf/cm², compression positive; α is the angle
between σ1 and the vertical axis, degrees; pure shear at constant mean
stress σ1 = σ0 + τ, σ2 = σ0 − τ.
"""
from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Union, get_args, get_origin

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as _toml

from pydantic import Field, PrivateAttr, ValidationError, field_validator, model_validator

from skfem_granular.loading import registry as _paths
from skfem_granular.contact import law as _law, mdr as _mdr, law_registry as _laws, yield_cone as _yc
from skfem_granular.contact.mdr import MDRLaw
from skfem_granular.contact.yield_cone import YieldConeLaw
from skfem_granular.key_types import (Allowed, SceneError, Stepping, Table, allowed_of, boolean, choice, default_of, integer, key_error, real, text, values)
from skfem_granular.materials import Material, QUARTZ_1964, QUARTZ_TABLE3
from skfem_granular.fe.media import REPORT_ANGLES, available_media, load_medium
from skfem_granular.fe.orientations import ORIENTATION_SAMPLERS

__all__ = [
    "DEFAULT_SCENE", "DEFAULT_LOADING", "default_scene", "load_scene", "loads_scene", "validate_scene",
    "Scene", "RunSpec", "MaterialTable", "MediumTable", "YieldConeContact", "MDRContact", "OutputTable",
    "SceneError", "LAWS", "MATERIAL_PRESETS", "RANDOM_ONLY", "media_names", "path_names",
    "schema_text", "schema_markdown", "json_schema", "SWEEP_KEYS",
]

#: Material presets.
MATERIAL_PRESETS = {"QUARTZ_1964": QUARTZ_1964, "QUARTZ_TABLE3": QUARTZ_TABLE3}
#: Keys of [medium] that only apply to name = "random".
RANDOM_ONLY = ("cells", "seed", "rule", "angles", "orientations")
#: Keys of [medium] that apply only to a 2-D (``cells = [columns, rows]``) medium.
ONLY_2D = ("rule", "angles")
#: Keys of [medium] that apply only to a 3-D (``cells = [nx, ny, nz]``) medium.
ONLY_3D = ("orientations",)
#: The orientation samplers of a 3-D medium (:data:`skfem_granular.fe.orientations.ORIENTATION_SAMPLERS`).
ORIENTATIONS = tuple(ORIENTATION_SAMPLERS)


def media_names() -> tuple:
    """Media a scene may name: every ``*.toml`` in meshes/ (discovered when
    called, so a new mediumN.toml there is usable at once) and "random"."""
    return tuple(m for m in available_media() if m != "random") + ("random",)


def path_names() -> tuple:
    """The registered load paths (:data:`skfem_granular.paths.REGISTRY`)."""
    return _paths.names()


# ================================================================ material
class MaterialTable(Table):
    """[material]: the sphere material.  A preset, with E, nu, friction
    overriding it; after validation every value is filled in."""
    preset: choice(*MATERIAL_PRESETS) = Field("QUARTZ_1964", description="base material; E, nu, friction "
                                                                        "override it")
    E: real(gt=0.0, unit="kgf/cm²") | None = Field(None, description="Young's modulus of the spheres, kgf/cm² "
                                                                     "(absent: the preset's)")
    nu: real(gt=-1.0, lt=0.5) | None = Field(None, description="Poisson's ratio (absent: the preset's)")
    friction: real(gt=0.0) | None = Field(None, description="friction coefficient f of the contacts (absent: "
                                                            "the preset's); f = 0 is refused: no frictional "
                                                            "strength, outside the small-strain model")
    name: text() | None = Field(None, description="label (absent: the preset's name, or 'custom' if "
                                                  "E, nu or friction is given)")

    @field_validator("friction", mode="before")
    @classmethod
    def _frictional(cls, v):
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v == 0:
            raise key_error("", "f = 0 means no frictional strength: every contact slides at any tangential "
                            "force, the aggregate has no shear strength beyond the contact geometry, and "
                            "failure comes at strains (γ_f ≈ 0.35) where the small-strain model does not "
                            "apply; give f > 0 (quartz: 0.5)", "number > 0")
        return v

    @model_validator(mode="after")
    def _fill(self):
        base = MATERIAL_PRESETS[self.preset]
        changed = any(getattr(self, k) is not None for k in ("E", "nu", "friction"))
        for k in ("E", "nu", "friction"):
            if getattr(self, k) is None:
                object.__setattr__(self, k, getattr(base, k))
        if self.name is None:
            object.__setattr__(self, "name", "custom" if changed else base.name)
        return self

    def resolve(self) -> Material:
        """The :class:`~skfem_granular.materials.Material`."""
        return Material(E=self.E, nu=self.nu, friction=self.friction, name=self.name)

    def to_dict(self) -> dict:
        return self.model_dump()


# ================================================================== medium
class _MediaEnum:
    """JSON Schema enum of the media found in meshes/ when the schema is made."""

    def __get_pydantic_json_schema__(self, core_schema, handler):
        s = handler(core_schema)
        s["enum"] = list(media_names())
        return s


_media_allowed = Allowed(lambda: " | ".join(repr(m) for m in media_names()))


class MediumTable(Table):
    """[medium]: a medium of meshes/ (Appendix D) or a random one.

    ``cells`` is [columns, rows] of medium elements (filled in from the file
    for named media); ``subdivide`` splits each medium element into
    subdivide × subdivide quad8 elements; ``L`` is the side of the square
    medium (cm); ``integration`` "reduced" (2×2) or "full" (3×3).

    ``cells = [nx, ny, nz]`` (random only) is a 3-D box ``[0, L]³`` of cubic
    arrays, each cell ``subdivide³`` hex20 elements (2×2×2 or 3×3×3 Gauss
    points), with ``orientations`` drawn by "random" (uniform in SO(3)) or
    "icosahedral" (the 60 rotations of the icosahedral group equally often)
    from ``seed``; ``rule`` and ``angles`` are 2-D keys."""
    name: Annotated[str, _media_allowed, _MediaEnum()] = Field(
        "medium2", description="a medium of meshes/ (Appendix D: medium1 … medium5) or 'random'")
    subdivide: integer(1, 64) = Field(1, description="FE elements per medium element edge")
    L: real(gt=0.0, unit="cm") = Field(1.0, description="side of the square medium, cm (results do not "
                                                        "depend on it)")
    integration: choice("reduced", "full") = Field("reduced", description="'reduced' = 2×2 Gauss (CPE8R, the "
                                                                         "report), 'full' = 3×3")
    cells: values(integer(1, 1000), scalar_ok=False, min_len=2, max_len=3, as_tuple=True,
                  what="[columns, rows] (2-D) or [nx, ny, nz] (3-D box)") | None = Field(
        None, description="random only (required): [columns, rows] of medium elements, or [nx, ny, nz] "
                          "cubic-array cells of a 3-D box")
    seed: integer(0) = Field(0, description="random only: seed of numpy.random.default_rng")
    rule: choice("uniform", "list", "balanced") | None = Field(
        None, description="random only: 'uniform' β ~ U[0°, 90°), 'list' β drawn from angles, 'balanced' "
                          "every listed angle equally often (absent: 'list' if angles are given, else "
                          "'uniform')")
    angles: values(real(ge=0.0, lt=180.0, unit="degrees"), scalar_ok=False, as_tuple=True) | None = Field(
        None, description="random only, rules 'list' and 'balanced': the β values, degrees (absent: "
                          "10, 20, …, 80, the report's)")
    orientations: choice(*ORIENTATIONS) | None = Field(
        None, description="3-D only (cells = [nx, ny, nz]): orientations of the cells' arrays, 'random' "
                          "(uniform in SO(3)) or 'icosahedral' (the 60 icosahedral rotations equally often) "
                          "(absent: 'random')")

    @field_validator("name")
    @classmethod
    def _known(cls, v):
        if v not in media_names():
            raise key_error("", f"unknown medium {v!r}")
        return v

    @model_validator(mode="after")
    def _resolve(self):
        if self.name != "random":
            for k in RANDOM_ONLY:
                if k in self.model_fields_set:
                    raise key_error(k, f"applies only to medium.name = 'random' (medium {self.name!r} is "
                                    f"fixed by meshes/{self.name}.toml)", "absent for a named medium")
            n_rows, n_cols = load_medium(self.name).shape
            object.__setattr__(self, "cells", (n_cols, n_rows))
            return self
        if self.cells is None:
            raise key_error("cells", "is required for medium.name = 'random'")
        if len(self.cells) == 3:
            for k in ONLY_2D:
                if k in self.model_fields_set:
                    raise key_error(k, f"applies only to a 2-D medium (cells = [columns, rows]); the 3-D box "
                                    f"cells = {list(self.cells)} takes medium.orientations", "absent in 3-D")
            object.__setattr__(self, "orientations", self.orientations or "random")
            return self
        if self.orientations is not None:
            raise key_error("orientations", "applies only to a 3-D medium (cells = [nx, ny, nz]); a 2-D "
                            "medium takes medium.rule and medium.angles", "absent in 2-D")
        rule = self.rule or ("list" if self.angles is not None else "uniform")
        if rule == "uniform" and self.angles is not None:
            raise key_error("angles", "applies only to medium.rule = 'list' or 'balanced'",
                            "absent for rule 'uniform'")
        angles = self.angles
        if rule != "uniform" and angles is None:
            angles = tuple(REPORT_ANGLES)
        if rule == "balanced" and (self.cells[0] * self.cells[1]) % len(angles):
            raise key_error("angles", f"rule 'balanced' needs the number of cells ({self.cells[0]} × "
                            f"{self.cells[1]}) to be a multiple of the number of angles ({len(angles)})")
        object.__setattr__(self, "rule", rule)
        object.__setattr__(self, "angles", angles)
        return self

    @property
    def quadrature_order(self) -> int:
        """Gauss points per direction: 2 (reduced) or 3 (full)."""
        return 2 if self.integration == "reduced" else 3

    @property
    def dim(self) -> int:
        """2 for a medium of [columns, rows], 3 for a box of [nx, ny, nz]."""
        return len(self.cells)

    @property
    def n_qp(self) -> int:
        """Gauss points per element: quadrature_order ** dim."""
        return self.quadrature_order ** self.dim

    @property
    def n_rows(self) -> int:
        return self.cells[1]

    @property
    def n_cols(self) -> int:
        return self.cells[0]

    def to_dict(self) -> dict:
        d = {"name": self.name, "subdivide": self.subdivide, "L": self.L, "integration": self.integration}
        if self.name == "random" and self.dim == 3:
            d.update(cells=list(self.cells), seed=self.seed, orientations=self.orientations)
        elif self.name == "random":
            d.update(cells=list(self.cells), seed=self.seed, rule=self.rule)
            if self.angles is not None:
                d["angles"] = list(self.angles)
        return d


# ================================================================= contact
# The law names come from the contact-law registry and every bound from the
# law's own constants, so a value this table accepts the law accepts.
_LAW_TEXT = "contact law: " + " or ".join(repr(n) for n in _laws.names())


class _ContactOptions(Table):
    substeps: integer(*_law.SUBSTEPS) | None = Field(None, description="substeps of the contact force map per "
                                                                       "load step (absent: 1)")
    newton_tol: real(gt=_law.NEWTON_TOL[0], lt=_law.NEWTON_TOL[1]) | None = Field(
        None, description="the law's local Newton tolerance (absent: the law's)")
    max_newton: integer(*_law.MAX_NEWTON) | None = Field(None, description="the law's local Newton iteration cap "
                                                                           "(absent: the law's)")

    @property
    def options(self) -> dict:
        """The options given (keyword arguments of the law), without ``law``."""
        return {k: getattr(self, k) for k in type(self).model_fields
                if k != "law" and getattr(self, k) is not None}

    def to_dict(self) -> dict:
        return {"law": self.law, **self.options}


class YieldConeContact(_ContactOptions):
    """[contact] law = "yield-cone": nested yield cones (Mindlin–Deresiewicz)."""
    law: Literal[_laws.name_of(YieldConeLaw)] = Field(_laws.name_of(YieldConeLaw), description=_LAW_TEXT)
    max_groups: integer(*_yc.MAX_GROUPS) | None = Field(None, description="cap on yield-circle groups of the "
                                                                          "numpy law (absent: none)")
    capacity: integer(*_yc.CAPACITY) | None = Field(None, description="groups kept per contact by the compiled "
                                                                      "kernel; beyond it the cheapest are merged, "
                                                                      "counted (absent: 32; docs/history.md)")
    merge_tol: real(ge=_yc.MERGE_TOL[0], lt=_yc.MERGE_TOL[1]) | None = Field(
        None, description="merge breakpoints whose error (relative, in δ) is at most this "
                          "(absent: 1e-8; docs/history.md)")


class MDRContact(_ContactOptions):
    """[contact] law = "mdr": the spring (method of dimensionality reduction) law."""
    law: Literal[_laws.name_of(MDRLaw)] = Field(_laws.name_of(MDRLaw), description=_LAW_TEXT)
    springs: integer(*_mdr.SPRINGS) | None = Field(None, description="springs per contact (absent: 2000)")
    grid_factor: real(ge=_mdr.GRID_FACTOR[0], lt=_mdr.GRID_FACTOR[1]) | None = Field(
        None, description="the spring grid covers normal forces up to grid_factor × the initial one "
                          "(absent: 4)")


#: The [contact] table of each law, by the law's registered name.
_CONTACTS = {m.model_fields["law"].default: m for m in (YieldConeContact, MDRContact)}
#: Contact laws: the registry's names.
LAWS = _laws.names()
Contact = Annotated[Union[YieldConeContact, MDRContact], Field(discriminator="law")]


# ================================================================== output
class OutputTable(Table):
    """[output]: where and what to write."""
    dir: text() = Field("out", description="output directory (relative to the working directory)")
    vtu: boolean = Field(False, description="write a PVD collection of VTU files")
    every: integer(1) = Field(1, description="write a VTU every N accepted steps")
    plots: boolean = Field(True, description="write the path's figures (PNG)")
    stress_map: boolean = Field(False, description="write the element stress map of the last step")

    def to_dict(self) -> dict:
        return self.model_dump()


# =================================================================== scene
#: The default [loading] table: pure shear at σ0 = 1 kgf/cm², α = 0°, to failure.
DEFAULT_LOADING = {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0}
_DEFAULT_CONTACT = {"law": default_of(YieldConeContact, "law")}


def _loading_union():
    models = tuple(e.keys for e in _paths.REGISTRY.values())
    return Annotated[Union[models], Field(discriminator="path")] if len(models) > 1 else models[0]


class Scene(Table):
    """A validated scene.  Build with :func:`load_scene`, :func:`validate_scene`
    or :func:`default_scene`."""
    title: str | None = Field(None, description="free text, copied to summary.json")
    material: MaterialTable = Field(MaterialTable(), description="the sphere material")
    medium: MediumTable = Field(MediumTable(), description="the medium")
    contact: Contact = Field(_DEFAULT_CONTACT, validate_default=True, description="the contact law")
    loading: _loading_union() = Field(DEFAULT_LOADING, validate_default=True,
                                      description="the load path (one table per loading.path)")
    output: OutputTable = Field(OutputTable(), description="what to write")
    _source: str | None = PrivateAttr(None)

    @model_validator(mode="before")
    @classmethod
    def _table_defaults(cls, data):
        if not isinstance(data, Mapping):
            return data
        data = dict(data)
        ld = data.get("loading")
        if isinstance(ld, Mapping) and "path" not in ld:
            data["loading"] = {**DEFAULT_LOADING, **ld}        # no path: overlay the default loading
        c = data.get("contact")
        if isinstance(c, Mapping) and "law" not in c:
            data["contact"] = {**_DEFAULT_CONTACT, **c}
        return data

    def __eq__(self, other):
        return type(other) is type(self) and all(getattr(self, k) == getattr(other, k)
                                                 for k in type(self).model_fields)

    __hash__ = None

    @model_validator(mode="after")
    def _dimension(self):
        """The path must run on the medium's dimension; 2-D outputs refused in 3-D."""
        dim = self.medium.dim
        entry = self.path
        if dim not in entry.dims:
            ok = [n for n, e in _paths.REGISTRY.items() if dim in e.dims]
            raise key_error("loading.path", f"the {entry.name!r} path runs on a "
                            f"{' or '.join(f'{d}-D' for d in entry.dims)} medium, and medium.cells = "
                            f"{list(self.medium.cells)} is {dim}-D", " | ".join(map(repr, ok)))
        if entry.for_medium is not None:
            object.__setattr__(self, "loading", entry.for_medium(self.loading, dim))
        if dim == 3 and self.contact.law != _laws.name_of(YieldConeLaw):
            raise key_error("contact.law", f"a 3-D medium's arrays follow the {_laws.name_of(YieldConeLaw)!r} "
                            f"law only, got {self.contact.law!r}", repr(_laws.name_of(YieldConeLaw)))
        if dim == 3 and self.output.stress_map:
            raise key_error("output.stress_map", "the element stress map is drawn for 2-D media only "
                            f"(medium.cells = {list(self.medium.cells)} is 3-D)", "false in 3-D")
        return self

    @property
    def source(self) -> str | None:
        """Where the scene came from (file name, "<default>"), or None."""
        return self._source

    @property
    def path(self):
        """The registry entry of the load path."""
        return _paths.get(self.loading.path)

    def runs(self) -> list:
        """One :class:`RunSpec` per combination of the path's list-valued keys
        (σ0 outer, then α, then e.g. amplitudes).

        Labels: ``"pure-shear_s1_a22.5"``; ``"isotropic_t3-5"`` (targets);
        ``"cyclic-shear_s1_a45_tc0.2"``."""
        entry = self.path
        mat = self.material.resolve()
        out = []
        for label, one in entry.runs(self.loading):
            sub = self.loading.model_copy(update={k: [v] for k, v in one.items()})
            out.append(RunSpec(index=len(out), label=label, sigma0=one.get("sigma0"), alpha=one.get("alpha"),
                               material=mat, medium=self.medium, contact=self.contact, loading=sub,
                               output=self.output))
        return out

    def to_dict(self) -> dict:
        """Plain dict (TOML-compatible: no None) that :func:`load_scene` turns
        back into an equal scene."""
        d = {"material": self.material.to_dict(), "medium": self.medium.to_dict(),
             "contact": self.contact.to_dict(), "loading": loading_to_dict(self.loading),
             "output": self.output.to_dict()}
        return {"title": self.title, **d} if self.title is not None else d


def _rebuild_scene():
    Scene.model_fields["loading"].annotation = _loading_union()
    Scene.model_rebuild(force=True)


_paths.on_change(_rebuild_scene)


def loading_to_dict(ld) -> dict:
    """A [loading] model as a plain dict: path first, single σ0 and α as
    numbers, absent keys left out."""
    d = ld.model_dump(exclude_none=True)
    d = {"path": d.pop("path"), **d}
    for k in ("sigma0", "alpha", "b"):
        if k in d and len(d[k]) == 1:
            d[k] = d[k][0]
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@dataclass(frozen=True)
class RunSpec:
    """One run of a scene: a single σ0 and α (None when the path has none);
    ``loading`` is the scene's [loading] narrowed to these values."""

    index: int
    label: str
    sigma0: float | None
    alpha: float | None
    material: Material
    medium: MediumTable
    contact: Any
    loading: Stepping
    output: OutputTable

    @property
    def path(self) -> str:
        return self.loading.path

    def to_dict(self) -> dict:
        """Parameters of this run, for summary.json."""
        m = self.material
        return {"index": self.index, "label": self.label, "path": self.path,
                "sigma0": self.sigma0, "alpha": self.alpha,
                "material": {"E": m.E, "nu": m.nu, "friction": m.friction, "name": m.name},
                "medium": self.medium.to_dict(), "contact": self.contact.to_dict(),
                "loading": loading_to_dict(self.loading)}


# ============================================================ errors
def _field_allowed(fi) -> str:
    return next((m.text for m in fi.metadata if isinstance(m, Allowed)), None) or allowed_of(fi.annotation)


def _members(fi) -> dict:
    """{tag: model} of a discriminated-union field, {} for any other."""
    if fi is None or not isinstance(fi.discriminator, str):
        return {}
    ann = fi.annotation
    ann = get_args(ann)[0] if get_origin(ann) is Annotated else ann
    return {default_of(m, fi.discriminator): m for m in get_args(ann)}


def _walk(loc):
    """Follow a pydantic error location through the models: (the key as the
    scene spells it, the last field named or None, the table holding the last
    name, ``" for loading.path = …"`` when it passed a union's tag, that
    union's {tag: model})."""
    key, fi, holder, model, tag, union = "", None, Scene, Scene, "", {}
    for x in loc:
        if isinstance(x, int):
            key += f"[{x}]"
        elif model is None and x in _members(fi):      # the union's tag: it names the model, not a key
            union = _members(fi)
            tag, model = f" for {key}.{fi.discriminator} = {x!r}", union[x]
        else:
            key = f"{key}.{x}" if key else x
            holder, fi = model, model.model_fields.get(x) if model is not None else None
            ann = fi.annotation if fi is not None else None
            model = ann if isinstance(ann, type) and issubclass(ann, Table) else None
    return key, fi, holder, tag, union


def _type_name(v):
    return type(v).__name__


def _short(v):
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _problem(err) -> tuple:
    """(key, message, allowed) of one pydantic error."""
    typ, ctx, inp = err["type"], err.get("ctx") or {}, err.get("input")
    loc = tuple(err["loc"])
    if typ == "scene_key":      # key_error: its key is relative to the table the validator checks
        loc += tuple(int(p) if p.isdigit() else p for p in re.findall(r"\w+", ctx["key"]))
    key, fi, holder, tag, union = _walk(loc)
    allowed = _field_allowed(fi) if fi is not None else ""
    if typ == "extra_forbidden":
        other = tag if any(loc[-1] in m.model_fields for m in union.values()) else ""
        return key, f"unknown key {key!r}{other}", ", ".join(sorted(holder.model_fields))
    if typ == "missing":
        return key, f"{key} is required{tag}", allowed
    if typ.startswith("union_tag_"):
        key = f"{key}.{fi.discriminator}"
        return key, f"{key} must be one of the registered values, got {ctx.get('tag')!r}", \
            " | ".join(map(repr, _members(fi)))
    if typ in ("model_attributes_type", "model_type", "dict_type"):
        return key, f"{key} must be a table ([{key}]), got {_short(inp)} ({_type_name(inp)})", "a table"
    if typ == "scene_key":
        return key, f"{key}: {ctx['message']}", ctx["allowed"] or allowed
    return key, f"{key}: {err['msg'][0].lower()}{err['msg'][1:]}, got {_short(inp)}", allowed


def _translate(exc: ValidationError, where: str = "") -> SceneError:
    errs = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")   # typos first
    problems = [_problem(e) for e in errs]
    lines = [f"{m} (allowed: {a})" if a else m for _, m, a in problems]
    if where:
        lines[0] = f"{where}: {lines[0]}"
    return SceneError("\n".join(lines), problems)


# ============================================================ loading
_TABLES = ("material", "medium", "contact", "loading", "output")


def validate_scene(data: Mapping, source: str | None = None) -> Scene:
    """Validate a plain dict (the parsed TOML) into a :class:`Scene`; raises
    :class:`SceneError` naming every bad key and its allowed values."""
    where = f" ({source})" if source else ""
    if not isinstance(data, Mapping):
        raise SceneError(f"a scene must be a table (dict){where}, got {_type_name(data)}")
    if not data:
        raise SceneError(f"the scene{where} is empty; give at least one table "
                         f"({', '.join(_TABLES)}) or use default_scene()")
    try:
        sc = Scene.model_validate(dict(data))
    except ValidationError as exc:
        raise _translate(exc, source or "") from None
    sc._source = source
    return sc


def loads_scene(text: str, name: str = "<string>") -> Scene:
    """Parse a scene from TOML text (``name`` is used in error messages)."""
    try:
        data = _toml.loads(text)
    except _toml.TOMLDecodeError as exc:
        raise SceneError(f"{name}: TOML syntax error: {exc}") from None
    if not data and not text.strip():
        raise SceneError(f"scene file {name} is empty")
    return validate_scene(data, source=name)


def load_scene(source) -> Scene:
    """Load and validate a scene.

    ``source`` is a path (str or os.PathLike) to a ``.toml`` file, a dict
    with the same tables, or a Scene.  Raises :class:`SceneError` (a
    ValueError) naming the key (or the file, for I/O and TOML syntax errors).
    """
    if isinstance(source, Scene):
        return source
    if isinstance(source, Mapping):
        return validate_scene(source)
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if isinstance(source, str) and ("\n" in source or "=" in source) and not p.exists():
            raise SceneError("load_scene takes a path to a .toml file or a dict, "
                             "not TOML text (use loads_scene for text)")
        if p.suffix.lower() != ".toml":
            raise SceneError(f"scene file {str(p)!r} must be a .toml file (scenes are data, not code)")
        try:
            raw = p.read_bytes()
        except OSError as exc:
            raise SceneError(f"cannot read scene file {str(p)!r}: {exc.strerror or exc}") from None
        try:
            text_ = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise SceneError(f"scene file {str(p)!r} is not UTF-8 text: {exc}") from None
        return loads_scene(text_, name=str(p))
    raise SceneError(f"load_scene takes a path to a .toml file or a dict (a table), got {_type_name(source)}")


#: The built-in scene: medium 2, isotropic 1 kgf/cm² then pure shear at
#: α = 0° to failure, yield-cone law, QUARTZ_1964, output in "out", no VTU.
DEFAULT_SCENE: dict = {
    "material": {"preset": "QUARTZ_1964"},
    "medium": {"name": "medium2"},
    "contact": {"law": "yield-cone"},
    "loading": dict(DEFAULT_LOADING, to_failure=True),
    "output": {"dir": "out", "vtu": False},
}


def default_scene() -> Scene:
    """The built-in scene :data:`DEFAULT_SCENE`."""
    return validate_scene(DEFAULT_SCENE, source="<default>")


# ============================================================ schema views
def _default_text(fi) -> str:
    if fi.is_required():
        return "required"
    v = fi.get_default(call_default_factory=True)
    if v is None:
        return "—"
    if isinstance(v, Table):
        return "(table)"
    if isinstance(v, list) and len(v) == 1:
        v = v[0]
    return json.dumps(v, ensure_ascii=False) if isinstance(v, (str, bool)) else repr(v)


def _rows(model, skip=()):
    for k, fi in model.model_fields.items():
        if k in skip:
            continue
        yield k, _default_text(fi), _field_allowed(fi), fi.description or ""


def _sections(static=False):
    """(title, note, rows) of every table of the schema, in file order.
    ``static``: the media as a rule, not the files found now (for docs that
    must not change when a medium is dropped into meshes/)."""
    medium = list(_rows(MediumTable))
    if static:
        medium = [(k, d, "the name of any meshes/*.toml (shipped: 'medium1' … 'medium5') | 'random'"
                   if k == "name" else a, doc) for k, d, a, doc in medium]
    out = [("(top level)", "", [r for r in _rows(Scene) if r[0] == "title"]),
           ("[material]", "", list(_rows(MaterialTable))),
           ("[medium]", "", medium)]
    common = tuple(_ContactOptions.model_fields)
    rows = [(k, d, " | ".join(map(repr, LAWS)) if k == "law" else a, doc)      # law: every law, not
            for k, d, a, doc in _rows(YieldConeContact, skip=("max_groups",))]  # this model's tag
    out.append(("[contact]", "keys of every law", rows[-1:] + rows[:-1]))
    for law, m in _CONTACTS.items():
        out.append((f"[contact] law = {law!r}", "its own options",
                    [r for r in _rows(m) if r[0] not in common and r[0] != "law"]))
    out.append(("[loading]", "keys of every path (stepping and Newton)",
                [("path", json.dumps(DEFAULT_LOADING["path"]), " | ".join(repr(p) for p in path_names()),
                  "the load path; without it the keys given overlay the default loading "
                  f"{json.dumps(DEFAULT_LOADING)}")] + list(_rows(Stepping))))
    for name, e in _paths.REGISTRY.items():
        note = (e.doc + "; " if e.doc else "") + \
            ("one run per value of " + ", ".join(k for k, _ in e.expand) if e.expand else "a single run")
        out.append((f"[loading] path = {name!r}", note,
                    [r for r in _rows(e.keys) if r[0] not in Stepping.model_fields and r[0] != "path"]))
    out.append(("[output]", "", list(_rows(OutputTable))))
    return out


def schema_text() -> str:
    """Every key with its default, allowed values and meaning (plain text)."""
    lines = []
    for title, note, rows in _sections():
        lines.append(title + (f"   ({note})" if note else ""))
        for k, d, a, doc in rows:
            lines.append(f"  {k:<20} default {d:<14} {a}  — {doc}")
    return "\n".join(lines)


def schema_markdown() -> str:
    """The same as :func:`schema_text`, as Markdown tables (docs/scenes.md;
    media described by rule, so the page holds when a medium is added)."""
    out = []
    for title, note, rows in _sections(static=True):
        out.append(f"### `{title}`" + (f" — {note}" if note else ""))
        out.append("")
        out.append("| key | default | allowed | meaning |")
        out.append("|---|---|---|---|")
        for k, d, a, doc in rows:
            cell = lambda s: s.replace("|", "\\|")
            out.append(f"| `{k}` | `{cell(d)}` | {cell(a)} | {cell(doc)} |")
        out.append("")
    return "\n".join(out)


#: Keys a sweep scene may hold as a list of values, one run per value
#: (:data:`skfem_granular.app.sweep.SWEEP_KEYS`, docs/sweeps.md; a test keeps
#: the two equal).  The JSON Schema accepts the lists, since a scene file may
#: be a sweep scene; ``skfem-granular run`` rejects them at the keys that take
#: one value (medium.*, material.*), with a hint to use ``sweep``.
SWEEP_KEYS = ("medium.name", "medium.cells", "medium.seed", "material.E", "material.nu",
              "material.friction", "loading.sigma0", "loading.alpha", "loading.amplitudes")
_META = ("default", "description", "title")


def _sweep_list(prop: dict) -> dict:
    """``prop`` (a key of one value) or a non-empty list of such values."""
    one = {k: v for k, v in prop.items() if k not in _META}
    alts = [a for a in one.get("anyOf", [one]) if a.get("type") != "null"]
    item = alts[0] if len(alts) == 1 else {"anyOf": alts}
    return {**{k: prop[k] for k in _META if k in prop},
            "anyOf": [item, {"type": "array", "minItems": 1, "items": item}]}


def _forbid(keys) -> dict:
    """Keys that must be absent (an error naming the key: 'cells' should not
    be valid under {'enum': [...]})."""
    return {"propertyNames": {"not": {"enum": list(keys)}}}


def _tagged(prop: dict, tag: str, refs: dict, untagged: str) -> dict:
    """A discriminated union as if/then on the tag (one model's errors, each
    naming its key, instead of 'not valid under any of the given schemas');
    without the tag, ``untagged`` (the model the validator overlays)."""
    out = {k: v for k, v in prop.items() if k != "oneOf"}
    out.update(type="object", properties={tag: {"enum": list(refs)}})
    out["allOf"] = [{"if": {"required": [tag], "properties": {tag: {"const": t}}}, "then": {"$ref": r}}
                    for t, r in refs.items()] + [{"if": {"not": {"required": [tag]}},
                                                  "then": {"$ref": untagged}}]
    return out


def json_schema() -> dict:
    """JSON Schema (draft 2020-12) of a scene file, for editors (e.g. with
    the Even Better TOML extension); ``skfem-granular schema`` prints it.

    It accepts and rejects what :func:`validate_scene` does (and, for a sweep
    scene, what ``skfem-granular sweep`` does), except the checks that
    compare two values of the scene (``targets`` increasing, ``min_step <=
    initial_step <= max_step``, ``amplitude`` below σ0, a balanced rule's
    cell count, the 2-D or 3-D keys and paths by the number of ``cells``)
    and NaN, which JSON Schema cannot express.  ``integer`` is a
    TOML integer: ``subdivide = 2.0`` is a float and rejected."""
    s = Scene.model_json_schema()
    defs = s["$defs"]
    # [loading] and [contact]: if/then on the tag; without it, the default model
    # with the keys the validator fills in (DEFAULT_LOADING) no longer required
    ld, ct = s["properties"]["loading"], s["properties"]["contact"]
    default_path = DEFAULT_LOADING["path"]
    name = ld["discriminator"]["mapping"][default_path].rsplit("/", 1)[1]
    overlay = dict(defs[name], title=name + "Overlay",
                   required=[k for k in defs[name].get("required", []) if k not in DEFAULT_LOADING])
    if not overlay["required"]:
        overlay.pop("required")
    defs[name + "Overlay"] = overlay
    s["properties"]["loading"] = _tagged(ld, "path", ld["discriminator"]["mapping"],
                                         f"#/$defs/{name}Overlay")
    law = _DEFAULT_CONTACT["law"]
    s["properties"]["contact"] = _tagged(ct, "law", ct["discriminator"]["mapping"],
                                         ct["discriminator"]["mapping"][law])
    # sweep scenes: lists at the sweep keys (those of [loading] are lists already)
    for dotted in SWEEP_KEYS:
        table, key = dotted.split(".")
        if table == "loading":
            continue
        props = defs[type(Scene.model_fields[table].default).__name__]["properties"]
        props[key] = _sweep_list(props[key])
    # [medium]: a random medium needs cells; a named one takes none of the random keys
    med = defs["MediumTable"]
    is_random = {"anyOf": [{"const": "random"}, {"type": "array", "contains": {"const": "random"}}]}
    med["allOf"] = [
        {"if": {"required": ["name"], "properties": {"name": is_random}},
         "then": {"required": ["cells"]}, "else": _forbid(RANDOM_ONLY)},
        {"if": {"required": ["rule"], "properties": {"rule": {"const": "uniform"}}},
         "then": _forbid(["angles"])},
    ]
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "skfem-granular scene",
            **{k: v for k, v in s.items() if k != "title"}}
