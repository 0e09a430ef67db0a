"""Building blocks of the scene schema: key types that carry their range, the
project's error type, and the stepping keys every load path shares.

Each helper returns an ``Annotated`` type holding both the pydantic
constraint (what is checked) and an :class:`Allowed` marker (the range as
text, for error messages, :func:`skfem_granular.scene.schema_text` and
docs/scenes.md) built from the same arguments, so the two cannot disagree.
Models derive from :class:`Table`: unknown keys are errors, types are strict
(no "1" for 1, no 1 for true, no 1.5 for an integer), NaN and ±inf are
rejected.
"""
from __future__ import annotations

import math
import typing
from collections.abc import Mapping
from typing import Annotated, Any, Callable, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

__all__ = ["SceneError", "Allowed", "Table", "key_error", "allowed_of", "real", "integer", "boolean",
           "choice", "text", "values", "log_range_values", "log_range", "Stepping", "default_of",
           "LINEAR_SOLVERS"]


class SceneError(ValueError):
    """A scene that does not validate.  ``str()`` is one line per problem,
    ``key: message (allowed: …)``; :attr:`problems` holds them as
    ``(key, message, allowed)`` tuples."""

    def __init__(self, message: str, problems=()):
        super().__init__(message)
        self.problems = list(problems)


class Allowed:
    """Marker in ``Annotated`` metadata: the allowed values as text (or a
    callable giving it, for ranges known only at run time, e.g. the media
    found in meshes/)."""

    def __init__(self, text: str | Callable[[], str]):
        self._text = text

    @property
    def text(self) -> str:
        return self._text() if callable(self._text) else self._text

    def __repr__(self):
        return f"Allowed({self.text!r})"


class Table(BaseModel):
    """Base of every scene table: unknown keys rejected, strict types,
    finite numbers, immutable."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True,
                              validate_default=False)


def key_error(key: str, message: str, allowed: str | None = None) -> PydanticCustomError:
    """An error for a cross-key check: ``key`` is relative to the table the
    validator belongs to (``"targets"``, ``"targets[1]"``)."""
    return PydanticCustomError("scene_key", "{message}", {"message": message, "key": key,
                                                           "allowed": allowed or ""})


def allowed_of(annotation) -> str:
    """The :class:`Allowed` text of an annotation (``Optional`` unwrapped),
    or a plain type name."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        for m in annotation.__metadata__:
            if isinstance(m, Allowed):
                return m.text
        return allowed_of(typing.get_args(annotation)[0])
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return allowed_of(args[0])
    if origin is Literal:
        return " | ".join(("true" if a else "false") if isinstance(a, bool) else repr(a)
                          for a in typing.get_args(annotation))
    names = {str: "string", int: "integer", float: "number", bool: "true | false"}
    return names.get(annotation, getattr(annotation, "__name__", str(annotation)))


def _fmt(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _interval(gt=None, ge=None, lt=None, le=None) -> str:
    lo = ("(" + _fmt(gt)) if gt is not None else ("[" + _fmt(ge)) if ge is not None else None
    hi = (_fmt(lt) + ")") if lt is not None else (_fmt(le) + "]") if le is not None else None
    if lo and hi:
        return f"in {lo}, {hi}"
    if gt is not None:
        return f"> {_fmt(gt)}"
    if ge is not None:
        return f">= {_fmt(ge)}"
    if lt is not None:
        return f"< {_fmt(lt)}"
    if le is not None:
        return f"<= {_fmt(le)}"
    return "any finite number"


def real(*, gt=None, ge=None, lt=None, le=None, unit: str = ""):
    """A finite real number (an integer is accepted) in an interval."""
    txt = "number " + _interval(gt, ge, lt, le) + (f" ({unit})" if unit else "")
    return Annotated[float, Field(gt=gt, ge=ge, lt=lt, le=le), Allowed(txt)]


def integer(lo: int, hi: int | None = None):
    """An integer in [lo, hi] (not a bool, not a float)."""
    txt = f"integer in [{lo}, {hi}]" if hi is not None else f"integer >= {lo}"
    return Annotated[int, Field(ge=lo, le=hi), Allowed(txt)]


boolean = Annotated[bool, Allowed("true | false")]


def choice(*options: str):
    """One of fixed strings."""
    return Annotated[Literal[options], Allowed(" | ".join(repr(o) for o in options))]


def text():
    """A non-empty string (not only blanks)."""
    return Annotated[str, Field(pattern=r"\S"), Allowed("non-empty string")]


def _promote(scalar_ok: bool, as_tuple: bool):
    def before(v):
        if isinstance(v, tuple):
            v = list(v)
        elif scalar_ok and not isinstance(v, (list, dict, str)):
            v = [v]
        return tuple(v) if as_tuple and isinstance(v, list) else v
    return before


def _list_checks(unique: bool, increasing: bool):
    def after(v):
        if increasing and any(b <= a for a, b in zip(v, v[1:])):
            raise key_error("", f"must be strictly increasing, got {list(v)!r}")
        if unique and len(set(v)) != len(v):
            raise key_error("", f"has repeated values: {list(v)!r}")
        return v
    return after


def values(item, *, scalar_ok: bool = True, min_len: int = 1, max_len: int | None = None,
           unique: bool = False, increasing: bool = False, as_tuple: bool = False, what: str = ""):
    """A list of ``item`` (a bare scalar promoted to a one-entry list when
    ``scalar_ok``); stored as a tuple when ``as_tuple``."""
    n = (f"{min_len}" if max_len == min_len else f"{min_len} or more" if max_len is None
         else f"{min_len} … {max_len}")
    txt = (("a number or " if scalar_ok else "") + f"a list ({n} entries) of " + allowed_of(item)
           + (", no repeats" if unique else "") + (", increasing" if increasing else "")
           + (f"; {what}" if what else ""))
    base = tuple[item, ...] if as_tuple else list[item]
    return Annotated[base, BeforeValidator(_promote(scalar_ok, as_tuple)),
                     Field(min_length=min_len, max_length=max_len),
                     AfterValidator(_list_checks(unique, increasing)), Allowed(txt),
                     _ArraySchema(scalar_ok, unique)]


class _ArraySchema:
    """JSON Schema of :func:`values`: length as minItems/maxItems (pydantic
    writes minLength/maxLength for tuples), uniqueItems, and anyOf [item,
    array] when a bare scalar is accepted."""

    def __init__(self, scalar_ok: bool, unique: bool):
        self.scalar_ok, self.unique = scalar_ok, unique

    def __get_pydantic_json_schema__(self, core_schema, handler):
        s = dict(handler(core_schema))
        for a, b in (("minLength", "minItems"), ("maxLength", "maxItems")):
            if a in s:
                s[b] = s.pop(a)
        if self.unique:
            s["uniqueItems"] = True
        return {"anyOf": [s["items"], s]} if self.scalar_ok and "items" in s else s


#: The keys of a log range (:func:`log_range_values`) and the per_decade bounds.
LOG_RANGE_KEYS = ("from", "to", "per_decade")
PER_DECADE = (1, 100)


def log_range(lo: float, hi: float, per_decade: int) -> list:
    """The log-spaced values lo·10^(k/per_decade), k = 0, 1, …, up to hi:
    ``hi`` itself is the last value when it lies on the grid (within 1e-9
    decades: from = 1e-6, to = 1e-2, per_decade = 3 gives 13 values, 1e-6 …
    1e-2), else the last grid value below it.  Values are rounded to 12
    significant digits (1e-05, not 1.0000000000000002e-05)."""
    n = per_decade * (math.log10(hi) - math.log10(lo))
    k_max = int(math.floor(n + 1e-9))
    out = [float(f"{lo * 10.0 ** (k / per_decade):.12g}") for k in range(k_max + 1)]
    if abs(n - k_max) < 1e-9:
        out[-1] = float(hi)
    out[0] = float(lo)
    return out


def _log_range_before(gt, le, max_len):
    """Before-validator: a table {from, to, per_decade} → its list of values
    (:func:`log_range`), with errors naming the table's key."""
    rng = _interval(gt=gt, le=le)

    def before(v):
        if not isinstance(v, Mapping):
            return v
        unknown = [k for k in v if k not in LOG_RANGE_KEYS]
        if unknown:
            raise key_error(str(unknown[0]), f"unknown key {unknown[0]!r} of a log range (its keys: from, "
                            "to, per_decade)", "from, to, per_decade")
        for k in LOG_RANGE_KEYS:
            if k not in v:
                raise key_error(k, "is required in a log range {from = a, to = b, per_decade = n}",
                                rng if k != "per_decade" else f"integer in [{PER_DECADE[0]}, {PER_DECADE[1]}]")
        for k in ("from", "to"):
            x = v[k]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) \
                    or not (x > gt and x <= le):
                raise key_error(k, f"must be a number {rng}, got {x!r}", rng)
        pd = v["per_decade"]
        if isinstance(pd, bool) or not isinstance(pd, int) or not PER_DECADE[0] <= pd <= PER_DECADE[1]:
            raise key_error("per_decade", f"must be an integer in [{PER_DECADE[0]}, {PER_DECADE[1]}] (values "
                            f"per decade), got {pd!r}", f"integer in [{PER_DECADE[0]}, {PER_DECADE[1]}]")
        if not v["to"] > v["from"]:
            raise key_error("to", f"must be > from = {v['from']!r}, got {v['to']!r}", f"> {v['from']!r}")
        out = log_range(float(v["from"]), float(v["to"]), pd)
        if len(out) > max_len:
            raise key_error("per_decade", f"gives {len(out)} values from {v['from']!r} to {v['to']!r}, "
                            f"more than {max_len}", f"at most {max_len} values")
        return out
    return before


class _LogRangeSchema:
    """JSON Schema of :func:`log_range_values`: anyOf [the list (or number),
    the log-range table]."""

    def __init__(self, gt, le):
        self.gt, self.le = gt, le

    def __get_pydantic_json_schema__(self, core_schema, handler):
        s = dict(handler(core_schema))
        num = {"type": "number", "exclusiveMinimum": self.gt, "maximum": self.le}
        table = {"type": "object", "additionalProperties": False, "required": list(LOG_RANGE_KEYS),
                 "properties": {"from": num, "to": num,
                                "per_decade": {"type": "integer", "minimum": PER_DECADE[0],
                                               "maximum": PER_DECADE[1]}}}
        alts = s.pop("anyOf", None) or [{k: s.pop(k) for k in list(s) if k not in ("description", "title")}]
        return {**s, "anyOf": [*alts, table]}


def log_range_values(*, gt: float, le: float, unit: str = "", max_len: int = 200, what: str = ""):
    """An increasing list of numbers in (gt, le] — a list, a bare number, or
    the compact log range ``{from = a, to = b, per_decade = n}``
    (:func:`log_range`; n an integer in [1, 100], a < b); stored as the list."""
    item = real(gt=gt, le=le, unit=unit)
    txt = (f"a number, a list (1 … {max_len} entries, increasing) of {allowed_of(item)}, or a log range "
           f"{{from = a, to = b, per_decade = n}}: a·10^(k/n) up to b, a < b, n an integer in "
           f"[{PER_DECADE[0]}, {PER_DECADE[1]}]" + (f"; {what}" if what else ""))
    return Annotated[list[item], BeforeValidator(_promote(True, False)),
                     BeforeValidator(_log_range_before(gt, le, max_len)),
                     Field(min_length=1, max_length=max_len), AfterValidator(_list_checks(True, True)),
                     Allowed(txt), _ArraySchema(True, True), _LogRangeSchema(gt, le)]


_step = real(gt=0.0, le=1.0)


#: The values of ``[loading] linear_solver`` and what each does (the solvers
#: themselves: :mod:`skfem_granular.fe.linear_solve`; docs/linear_solve.md).
LINEAR_SOLVERS = {
    "auto": "splu up to 10 000 free DOFs (skfem_granular.fe.linear_solve.AUTO_ND_DOFS), splu-nd above; "
            "in 3-D amg above AUTO_AMG_DOFS_3D",
    "splu": "SuperLU (scipy), minimum-degree ordering of AᵀA + A (MMD_AT_PLUS_A)",
    "splu-nd": "SuperLU of P K Pᵀ, P a geometric nested dissection of the node graph (once per pattern), "
               "natural column order, symmetric mode, diagonal pivot threshold 0.01",
    "splu-colamd": "SuperLU with scipy's default COLAMD ordering (the driver's solver before issue 9)",
    "pardiso": "Intel MKL PARDISO through pypardiso, ordering and symbolic analysis once per pattern",
    "gmres": "GMRES on the consistent tangent, preconditioned by the SuperLU factors of an earlier "
             "tangent; refactored when GMRES needs more than krylov_maxiter iterations",
    "bicgstab": "BiCGSTAB, otherwise as gmres",
    "amg": "BiCGSTAB preconditioned by smoothed-aggregation AMG (pyamg) of the symmetric part with the "
           "rigid-body modes; the hierarchy reused across iterations and steps, rebuilt when the "
           "iteration rate doubles; det K for the stability monitors by one splu-nd factorisation per "
           "converged step",
}


class Stepping(Table):
    """[loading] keys every path has: the adaptive load stepping and Newton
    (report Chapter 8).  Step sizes are fractions of the leg's load scale:
    Δτ/σ0 in shear legs, Δσ/σ_target in isotropic legs, Δλ of a leg's
    parameter λ ∈ [0, 1] otherwise."""

    initial_step: _step = Field(0.02, description="first load step, fraction of the leg's load scale")
    min_step: _step = Field(1e-5, description="smallest step before giving up (fraction of the load scale)")
    max_step: _step = Field(0.05, description="largest step (fraction of the load scale)")
    max_steps: integer(1, 10**7) = Field(
        10000, description="cap on accepted steps per leg of the path (a monotonic path is one leg; a cyclic path "
                           "one leg per quarter or half cycle, the modulus-reduction path per half cycle of each "
                           "amplitude)")
    tol: real(gt=0.0, lt=1e-2) = Field(1e-8, description="Newton: relative residual of a converged step")
    max_iterations: integer(1, 1000) = Field(30, description="Newton iterations per load step")
    easy_iterations: integer(1, 1000) = Field(
        4, description="a step converged in at most this many Newton iterations makes the next one 1.5 times "
                       "larger (up to max_step)")
    failure_resolution: real(gt=0.0, le=0.1) = Field(
        1e-3, description="relative bracket on the limit load (τ_f) when bisecting failure")
    linear_solver: choice(*LINEAR_SOLVERS) = Field(
        "auto", description="linear solver of every Newton iteration (docs/linear_solve.md): 'auto' = "
                            "SuperLU (minimum degree) up to 10 000 free DOFs, SuperLU on a nested-dissection "
                            "ordering above (in 3-D: AMG + BiCGSTAB above 10 000); 'pardiso' only with the "
                            "pardiso extra")

    @model_validator(mode="after")
    def _step_order(self):
        if self.min_step > self.initial_step:
            raise key_error("min_step", "must satisfy min_step <= initial_step <= max_step, got "
                            f"min_step = {self.min_step!r} > initial_step = {self.initial_step!r}",
                            "min_step <= initial_step <= max_step")
        if self.initial_step > self.max_step:
            raise key_error("max_step", "must satisfy min_step <= initial_step <= max_step, got "
                            f"initial_step = {self.initial_step!r} > max_step = {self.max_step!r}",
                            "min_step <= initial_step <= max_step")
        return self


def default_of(model: type[BaseModel], key: str) -> Any:
    """The schema default of ``model.key`` (the one place defaults live)."""
    return model.model_fields[key].get_default(call_default_factory=True)
