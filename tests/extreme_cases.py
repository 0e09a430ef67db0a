"""Stiff and extreme cases of the FE aggregate, with their invariant checks.

Every case either completes with finite results that keep their invariants
(scale-free ratios, closed forms, loop closure, energy >= 0, the Coulomb
limit in every element) or stops with a clear message saying why; none may
hang, crash or return NaN.

The cases are plain functions ``case_<name>() -> CaseResult`` listed in
:data:`CASES`; ``tests/test_extremes.py`` runs each one and asserts its checks,
and ``benchmarks/extremes_table.py`` runs the same functions and prints the
table (docs/accuracy.md).  They live beside the tests
(test cases are not part of the package); the benchmark puts tests/ on its
path.

Physics asserted (Hertz–Mindlin has no length or stress scale of its own:
forces go with σ, displacements with (σ/G)^{2/3}):

* τ_f/σ0 is the same for σ0 = 1e-4 … 1e3 kgf/cm² and E = 1e3 … 1e8 kgf/cm²,
  to the bisection bracket (≤ 2 × failure_resolution × τ_f);
* strains scale as (σ0/E)^{2/3};
* τ_f/σ0 ∝ f for small f; it grows with f and stays below 1 (σ2 ≥ 0);
* a uniform medium of one sc array at β = 0° sheared at α = 45° (or β = 45°
  at α = 0°) is loaded in pure shear along its axes: τ_f = f σ0 exactly;
  with β = α mod 90° there is no shear in the element axes and the load goes
  to σ2 → 0, τ → σ0;
* |σ12| ≤ f min(σ11, σ22) and σ11, σ22 ≥ 0 in every element, every step;
* cyclic loops dissipate (loop area ≥ 0), damping converges, no γ ratchet;
  cyclic isotropic loading closes (nonlinear elastic).
"""
from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field

import numpy as np

from skfem_granular.fe.newton import Solver
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import StepControl, pure_shear
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.fe.media import build_mesh, load_medium, random_medium
from skfem_granular.app.run import run_scene
from skfem_granular.loading.axes import first_slip_prediction

M1 = {"name": "medium1"}
M5 = {"name": "medium5"}
ALIGNED0 = {"name": "random", "cells": [4, 4], "rule": "list", "angles": [0.0]}
ALIGNED45 = {"name": "random", "cells": [4, 4], "rule": "list", "angles": [45.0]}
RES = 1e-3                      # failure_resolution (scene default)


# ---------------------------------------------------------------- plumbing
@dataclass
class Check:
    name: str
    value: object
    ok: bool
    limit: str = ""

    def __str__(self):
        v = f"{self.value:.4g}" if isinstance(self.value, (float, np.floating)) else str(self.value)
        return f"{self.name} = {v}{(' ' + self.limit) if self.limit else ''}{'' if self.ok else ' FAIL'}"


@dataclass
class CaseResult:
    outcome: str                       # "completed" | "stopped"
    message: str
    checks: list = field(default_factory=list)

    @property
    def ok(self):
        return all(c.ok for c in self.checks)

    def failed(self):
        return [str(c) for c in self.checks if not c.ok]


def _key(scene):
    return json.dumps(scene, sort_keys=True)


@functools.lru_cache(maxsize=None)
def _run_cached(key):
    return run_scene(json.loads(key))


def run(scene):
    """run_scene with a cache (the reference run is shared by many cases)."""
    return _run_cached(_key(scene))


def shear_scene(medium=M1, sigma0=1.0, alpha=0.0, material=None, **loading):
    sc = {"medium": dict(medium), "loading": dict(path="pure-shear", sigma0=sigma0, alpha=alpha, **loading)}
    if material:
        sc["material"] = dict(material)
    return sc


def finite_checks(summary, hists):
    """No NaN/inf anywhere in the histories, summaries and failure records."""
    out = []
    bad = []
    for e in summary["runs"]:
        h = hists[e["label"]]
        for k, v in h.items():
            if not np.all(np.isfinite(np.asarray(v, dtype=float))):
                bad.append(f"{e['label']}:{k}")
        if not np.isfinite(e["max_residual"]):
            bad.append(f"{e['label']}:max_residual")
        f = e["failure"]
        if f:
            for k, v in f.items():
                if isinstance(v, float) and not np.isfinite(v):
                    bad.append(f"{e['label']}:failure.{k}")
        for c in e.get("cycles") or []:
            for k, v in c.items():
                if isinstance(v, (float, np.floating)) and not np.isfinite(v):
                    bad.append(f"{e['label']}:cycle{c['cycle']}.{k}")
    out.append(Check("non-finite fields", len(bad), not bad, ",".join(bad[:3])))
    return out


def outcome(e):
    return "stopped" if e["failure"] is not None or e["message"] else "completed"


def bracket_width(f):
    return f["bracket"][1] - f["bracket"][0]


def monotone_checks(e, h):
    """Monotonic pure shear: the failure is bracketed to the resolution, the
    path is stable (dγ > 0 for dτ > 0: incremental work τ dγ ≥ 0) and τ < σ0
    (no tensile principal stress)."""
    s0 = e["parameters"]["sigma0"]
    f = e["failure"]
    out = []
    dg = np.diff(np.concatenate([[0.0], h["gamma"]]))
    out.append(Check("min dγ (monotone shear)", float(dg.min()) if dg.size else 0.0, bool(np.all(dg > 0))
                     , "> 0"))
    if f is not None:
        w = bracket_width(f)
        out.append(Check("bracket/τf", w / f["tau"], 0 < w <= 2 * RES * f["tau"] * (1 + 1e-9), f"≤ {2 * RES:g}"))
        out.append(Check("τf/σ0", f["ratio"], 0 < f["ratio"] < 1, "in (0, 1)"))
    out.append(Check("max τ/σ0 in history", float(h["tau"].max() / s0), bool(h["tau"].max() < s0), "< 1"))
    return out


# ------------------------------------------------------- low-level runner
def coulomb_run(medium, alpha, sigma0=1.0, material=QUARTZ_1964, tau_max=None, **ctl):
    """Pure shear through the low-level API, checking every committed state:
    |σ12| ≤ f min(σ11, σ22) (1 + 1e-9) and σ11, σ22 ≥ 0 in every element
    (compression positive, the element's axes).  Returns (PathResult,
    worst Coulomb ratio, most tensile σ/σ0, fraction of points ever open)."""
    if medium.get("name") == "random":
        med = random_medium(cells=tuple(medium["cells"]), seed=medium.get("seed", 0),
                            angles=list(medium["angles"]), rule=medium["rule"])
    else:
        med = load_medium(medium["name"])
    mm = build_mesh(med)
    b = mm.basis(reduced=True)
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1], material=material)
    sol = Solver(b, mat, mm.L, max_iterations=30)
    worst = dict(coulomb=0.0, tensile=np.inf, opened=0.0)
    f = material.friction

    def on_step(row, solver):
        st = solver.material.fields()
        s11, s22, s12 = st["sigma11"].ravel(), st["sigma22"].ravel(), st["sigma12"].ravel()
        smin = np.minimum(s11, s22)
        closed = smin > 0
        ratio = np.where(closed, np.abs(s12) / np.where(closed, f * smin, 1.0), np.where(s12 == 0, 0.0, np.inf))
        worst["coulomb"] = max(worst["coulomb"], float(ratio.max()))
        worst["tensile"] = min(worst["tensile"], float(smin.min()) / sigma0)
        worst["opened"] = max(worst["opened"], float((st["open_A"] | st["open_B"]).ravel().mean()))

    c = dict(initial_step=0.02, max_step=0.05, min_step=1e-5, failure_resolution=RES, max_steps=10000)
    c.update(ctl)
    r = pure_shear(sol, sigma0, alpha, StepControl(**c), tau_max=tau_max, to_failure=tau_max is None,
                   on_step=on_step)
    return r, mm, worst


def coulomb_checks(worst):
    return [Check("max |σ12|/(f min σii)", worst["coulomb"], worst["coulomb"] <= 1 + 1e-9, "≤ 1"),
            Check("min σii/σ0", worst["tensile"], worst["tensile"] >= 0.0, "≥ 0")]


def path_result_finite(r):
    cols = ["tau", "gamma", "sigma1", "sigma2", "eps1", "eps2", "slid_fraction", "residual"]
    bad = [c for c in cols if r.rows and not np.all(np.isfinite(r.array(c)))]
    return Check("non-finite fields", len(bad), not bad, ",".join(bad))


# ------------------------------------------------------------------- cases
def reference():
    """medium 1, σ0 = 1, α = 0, QUARTZ_1964 (f = 0.5, E = 295 182, ν = 0.15)."""
    s, h = run(shear_scene())
    return s["runs"][0], h[s["runs"][0]["label"]]


def case_sigma0_scale_free():
    """σ0 = 1e-4 … 1e3 kgf/cm² (one scene, a list of σ0): τ_f/σ0 identical to
    the bracket, γ_f ∝ σ0^{2/3}."""
    s0s = [1e-4, 1e-2, 1.0, 1e2, 1e3]
    s, h = run(shear_scene(sigma0=s0s))
    runs = s["runs"]
    checks = finite_checks(s, h)
    for e in runs:
        checks += [c for c in monotone_checks(e, h[e["label"]]) if c.name != "τf/σ0"]
    ok = all(e["failure"] is not None for e in runs)
    checks.append(Check("runs with a limit load", sum(e["failure"] is not None for e in runs), ok, f"of {len(runs)}"))
    if ok:
        r = np.array([e["failure"]["ratio"] for e in runs])
        w = max(bracket_width(e["failure"]) / e["parameters"]["sigma0"] for e in runs)
        checks.append(Check("spread of τf/σ0", float(np.ptp(r)), np.ptp(r) <= w, f"≤ bracket {w:.2g}"))
        g = np.array([e["failure"]["gamma"] for e in runs]) / np.array(s0s) ** (2 / 3)
        checks.append(Check("spread of γf/σ0^(2/3) (rel.)", float(np.ptp(g) / g.mean()), np.ptp(g) / g.mean() < 1e-6,
                            "< 1e-6"))
    return CaseResult("stopped", runs[0]["message"], checks)


def _material_case(material, sigma0=1.0, same_as_reference=True):
    s, h = run(shear_scene(sigma0=sigma0, material=material))
    e = s["runs"][0]
    hh = h[e["label"]]
    checks = finite_checks(s, h) + monotone_checks(e, hh)
    ref, href = reference()
    f = e["failure"]
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None and same_as_reference:
        w = max(bracket_width(f) / sigma0, bracket_width(ref["failure"]))
        d = abs(f["ratio"] - ref["failure"]["ratio"])
        checks.append(Check("|τf/σ0 − reference|", d, d <= w, f"≤ bracket {w:.2g}"))
        # γ ∝ (σ0/G)^(2/3) at the same τ/σ0 (the reference's E, ν)
        E = material.get("E", QUARTZ_1964.E)
        nu = material.get("nu", QUARTZ_1964.nu)
        if nu == QUARTZ_1964.nu:
            k = (sigma0 / E) ** (2 / 3) / (1.0 / QUARTZ_1964.E) ** (2 / 3)
            n = min(len(hh["gamma"]), len(href["gamma"]))
            same_path = np.allclose(hh["tau"][:n] / sigma0, href["tau"][:n], rtol=1e-12)
            if same_path:
                err = float(np.max(np.abs(hh["gamma"][:n] / k - href["gamma"][:n])) / href["gamma"][:n].max())
                checks.append(Check("γ/(σ0/E)^(2/3) vs reference (rel.)", err, err < 1e-6, "< 1e-6"))
    return CaseResult(outcome(e), e["message"], checks)


def case_E_1e3():
    return _material_case({"E": 1e3})


def case_E_1e8():
    return _material_case({"E": 1e8})


def case_E_1e3_sigma0_1e3():
    """σ0/E = 1: the small-strain theory still has no scale."""
    return _material_case({"E": 1e3}, sigma0=1e3)


def case_E_1e8_sigma0_1e_4():
    """σ0/E = 1e-12: strains ~1e-8, tolerances must not be absolute."""
    return _material_case({"E": 1e8}, sigma0=1e-4)


def case_nu_0():
    return _nu_case(0.0)


def case_nu_049():
    return _nu_case(0.49)


def _nu_case(nu):
    """ν changes H0 = 4Ga/(2 − ν) and so the strains, not the Coulomb limits:
    τ_f/σ0 finite, between the first-slip estimate and 1."""
    s, h = run(shear_scene(material={"nu": nu}))
    e = s["runs"][0]
    checks = finite_checks(s, h) + monotone_checks(e, h[e["label"]])
    f = e["failure"]
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        lo = e["first_slip_uniform_prediction"]
        checks.append(Check("τf/σ0 ≥ first-slip estimate", f["ratio"], f["ratio"] >= lo * (1 - 0.05),
                            f"≥ {lo:.3g}"))
    return CaseResult(outcome(e), e["message"], checks)


@functools.lru_cache(maxsize=None)
def _friction_run(fr):
    return coulomb_run(M1, 0.0, material=QUARTZ_1964.with_(friction=fr))


def _friction_case(fr, ratio_over_f=None):
    r, mm, worst = _friction_run(fr)
    checks = [path_result_finite(r)] + coulomb_checks(worst)
    f = r.failure
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        checks.append(Check("τf/σ0", f["ratio"], 0 < f["ratio"] < 1, "in (0, 1)"))
        pred = first_slip_prediction(mm.beta, 0.0, fr)
        checks.append(Check("τf/σ0 / first-slip estimate", f["ratio"] / pred, f["ratio"] >= 0.95 * pred, "≥ 0.95"))
        if ratio_over_f is not None:
            lo, hi = ratio_over_f
            q = f["ratio"] / fr
            checks.append(Check("(τf/σ0)/f", q, lo <= q <= hi, f"in [{lo}, {hi}]"))
    return CaseResult("stopped" if (f or r.message) else "completed", r.message, checks), f


def case_f_001():
    return _friction_case(0.01, (0.9, 1.5))[0]


def case_f_01():
    return _friction_case(0.1, (0.9, 1.5))[0]


def case_f_1():
    return _friction_case(1.0)[0]


def case_f_15():
    """f > 1: tension could in principle open contacts; the load path must
    complete or stop cleanly, τ_f/σ0 < 1."""
    return _friction_case(1.5)[0]


def case_f_monotone():
    """τ_f/σ0 grows with f (0.01, 0.1, 0.5, 1, 1.5) (cached runs)."""
    fs = (0.01, 0.1, 0.5, 1.0, 1.5)
    ratios = [_friction_run(fr)[0].failure["ratio"] for fr in fs]
    d = np.diff(ratios)
    msg = "τf/σ0 = " + ", ".join(f"{r:.4f} (f={fr})" for fr, r in zip(fs, ratios))
    return CaseResult("completed", msg, [Check("min Δ(τf/σ0) over increasing f", float(d.min()), bool(np.all(d > 0)),
                                            "> 0")])


def _aligned_closed_form(medium, alpha, fr=0.5):
    """One sc array everywhere, loaded in pure shear along its axes
    (σ11 = σ22 = σ0, |σ12| = τ): gross slip of every contact at τ = f σ0."""
    r, mm, worst = coulomb_run(medium, alpha, material=QUARTZ_1964.with_(friction=fr))
    checks = [path_result_finite(r)] + coulomb_checks(worst)
    f = r.failure
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        lo, hi = f["bracket"]
        checks.append(Check("τf/(fσ0) (closed form 1)", f["ratio"] / fr, lo <= fr <= hi * (1 + 1e-12),
                            f"bracket [{lo:.5g}, {hi:.5g}] ∋ {fr}"))
    return CaseResult("stopped" if (f or r.message) else "completed", r.message, checks)


def case_aligned0_alpha45():
    return _aligned_closed_form(ALIGNED0, 45.0)


def case_aligned45_alpha0():
    return _aligned_closed_form(ALIGNED45, 0.0)


def case_aligned45_alpha0_scene():
    """The same through run_scene (the G_max probe runs first)."""
    s, h = run(shear_scene(medium=ALIGNED45, alpha=0.0))
    e = s["runs"][0]
    checks = finite_checks(s, h) + monotone_checks(e, h[e["label"]])
    f = e["failure"]
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        lo, hi = f["bracket"]
        checks.append(Check("τf/(fσ0) (closed form 1)", f["ratio"] / 0.5, lo <= 0.5 <= hi, f"[{lo:.5g}, {hi:.5g}]"))
    return CaseResult(outcome(e), e["message"], checks)


def _no_axis_shear(medium, alpha):
    """No shear in the element axes: the array carries any τ < σ0; the load
    goes to σ2 → 0 and must stop with a message (limit load bracketed just
    below τ = σ0), not hang."""
    r, mm, worst = coulomb_run(medium, alpha)
    checks = [path_result_finite(r)] + coulomb_checks(worst)
    f = r.failure
    checks.append(Check("stopped with a message", bool(r.message), bool(r.message)))
    if f is not None:
        checks.append(Check("τ/σ0 at stop", f["ratio"], 0.99 <= f["ratio"] < 1.0, "in [0.99, 1)"))
    checks.append(Check("steps", r.steps, r.steps < 500, "< 500"))
    return CaseResult("stopped" if (f or r.message) else "completed", r.message, checks)


def case_aligned0_alpha0():
    return _no_axis_shear(ALIGNED0, 0.0)


def case_aligned45_alpha45():
    return _no_axis_shear(ALIGNED45, 45.0)


def _medium5(alpha):
    """Medium 5 (60 cells at 45°, 4 at 0°): nearly aligned."""
    r, mm, worst = coulomb_run(M5, alpha)
    checks = [path_result_finite(r)] + coulomb_checks(worst)
    f = r.failure
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        checks.append(Check("τf/σ0", f["ratio"], 0 < f["ratio"] < 1, "in (0, 1)"))
        w = f["bracket"][1] - f["bracket"][0]
        checks.append(Check("bracket/τf", w / f["tau"], w <= 2 * RES * f["tau"] * (1 + 1e-9), f"≤ {2 * RES:g}"))
    checks.append(Check("fraction ever open", worst["opened"], True, "(info)"))
    return CaseResult("stopped" if (f or r.message) else "completed", r.message, checks), f


def case_medium5_alpha0():
    res, f = _medium5(0.0)
    if f is not None:
        # 60 of 64 cells are sheared along their axes: close to (at most a
        # little under, the 4 others relieve nothing) f σ0
        res.checks.append(Check("τf/σ0 near fσ0", f["ratio"], 0.45 <= f["ratio"] <= 0.5 * (1 + 2 * RES), "≈ 0.5"))
    return res


def case_medium5_alpha45():
    return _medium5(45.0)[0]


def case_edge_of_contact():
    """Aligned medium (β = 0°) at α = 0° to τ = 0.995 σ0 (σ2 = 0.005 σ0): the
    contacts along σ2 are at the edge of opening; the path completes with
    finite results."""
    r, mm, worst = coulomb_run(ALIGNED0, 0.0, tau_max=0.995)
    checks = [path_result_finite(r)] + coulomb_checks(worst)
    reached = bool(r.rows) and abs(r.rows[-1]["tau"] - 0.995) < 1e-12
    checks.append(Check("reached τ/σ0 = 0.995", r.rows[-1]["tau"] if r.rows else 0.0, reached and not r.message))
    s2 = r.rows[-1]["sigma2"] if r.rows else np.nan
    checks.append(Check("σ2/σ0 at the end", s2, abs(s2 - 0.005) < 1e-9, "= 0.005"))
    return CaseResult("completed" if not r.message else "stopped", r.message, checks)


def case_medium5_opening():
    """Medium 5 at α = 45°: contacts open before the limit load (σ2 → 0 in
    the 0° cells' neighbours) — finite results, Coulomb kept, message."""
    res, f = _medium5(45.0)
    return res


def case_biaxial_medium1():
    """Biaxial (σ2 = σ0 held, σ1 raised) to failure: finite Poisson ratio,
    obliquity = (σ1 − σ2)/(σ1 + σ2) < 1."""
    s, h = run({"medium": M1, "loading": {"path": "biaxial", "sigma0": 1.0}})
    e = s["runs"][0]
    f = e["failure"]
    checks = finite_checks(s, h)
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        checks.append(Check("obliquity", f["obliquity"], 0 < f["obliquity"] < 1, "in (0, 1)"))
        nu = e["poisson_ratio"]["mean_to_half_failure"]
        checks.append(Check("Poisson ratio to half failure", nu, np.isfinite(nu) and -0.5 < nu < 0.5, "in (-0.5, 0.5)"))
    return CaseResult(outcome(e), e["message"], checks)


def case_biaxial_no_limit():
    """Biaxial along the axes of an aligned medium (β = 0°, α = 0°): no shear
    anywhere, no limit load — σ1 grows without bound; must stop at max_steps
    with a message (bounded here to 100 steps)."""
    s, h = run({"medium": ALIGNED0, "loading": {"path": "biaxial", "sigma0": 1.0, "alpha": 0.0,
                                                 "max_steps": 100}})
    e = s["runs"][0]
    checks = finite_checks(s, h)
    checks.append(Check("stopped with a message", e["message"][:30], bool(e["message"])))
    checks.append(Check("steps", e["steps"], e["steps"] <= 100, "≤ 100"))
    checks.append(Check("σ1/σ0 at stop", float(h[e["label"]]["sigma1"][-1]), True, "(info)"))
    return CaseResult(outcome(e), e["message"], checks)


def _step_case(**loading):
    s, h = run(shear_scene(**loading))
    e = s["runs"][0]
    checks = finite_checks(s, h) + monotone_checks(e, h[e["label"]])
    ref, _ = reference()
    f = e["failure"]
    checks.append(Check("limit load found", f is not None, f is not None))
    if f is not None:
        w = max(bracket_width(f), bracket_width(ref["failure"]))
        d = abs(f["ratio"] - ref["failure"]["ratio"])
        checks.append(Check("|τf/σ0 − reference|", d, d <= w, f"≤ bracket {w:.2g}"))
    checks.append(Check("steps", e["steps"], True, "(info)"))
    return CaseResult(outcome(e), e["message"], checks)


def case_initial_step_1e_5():
    return _step_case(initial_step=1e-5, max_steps=400)


def case_initial_step_1():
    """initial_step = max_step = 1 (τ = σ0 at once): cut until it converges."""
    return _step_case(initial_step=1.0, max_step=1.0)


def case_initial_step_1e_5_capped():
    """A tiny first step with max_steps = 10: stops at the cap with a message,
    no failure claimed, results finite."""
    s, h = run(shear_scene(initial_step=1e-5, max_steps=10))
    e = s["runs"][0]
    checks = finite_checks(s, h)
    checks.append(Check("message", e["message"][:40], "max_steps" in e["message"]))
    checks.append(Check("failure claimed", e["failure"] is not None, e["failure"] is None))
    checks.append(Check("steps", e["steps"], e["steps"] == 10, "= 10"))
    return CaseResult(outcome(e), e["message"], checks)


def _cyclic_shear_case(medium, cycles, steps_per_cycle):
    s, h = run({"medium": medium, "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": 45.0,
                                              "amplitudes": [0.3], "cycles": cycles,
                                              "steps_per_cycle": steps_per_cycle}})
    e = s["runs"][0]
    cyc = e["cycles"]
    checks = finite_checks(s, h)
    checks.append(Check("cycles done", len(cyc), len(cyc) == cycles and not e["message"], f"= {cycles}"))
    if cyc:
        areas = np.array([c["loop_area"] for c in cyc])
        D = np.array([c["damping"] for c in cyc])
        gc = cyc[-1]["gamma_amplitude"]
        checks.append(Check("min loop area (energy)", float(areas.min()), bool(np.all(areas >= 0)), "≥ 0"))
        late = np.abs(np.diff(D[1:])) / D[-1] if D.size > 2 else np.zeros(1)
        checks.append(Check("max |ΔD|/D per cycle after cycle 2", float(late.max()), late.max() < 1e-3, "< 1e-3"))
        tot = abs(D[-1] - D[1]) / D[-1]
        checks.append(Check("|D_last − D_2|/D", tot, tot < 0.02, "< 0.02"))
        dr = np.array([abs(c["gamma_drift"]) for c in cyc]) / gc
        checks.append(Check("max |γ drift|/γc, cycle 1", float(dr[0]), dr[0] < 0.05, "< 0.05"))
        if dr.size > 1:
            checks.append(Check("max |γ drift|/γc, cycles ≥ 2", float(dr[1:].max()), dr[1:].max() < 1e-3, "< 1e-3"))
        G = np.array([c["G_ratio"] for c in cyc])
        checks.append(Check("G/Gmax range", f"{G.min():.4f}–{G.max():.4f}", bool(np.all((G > 0) & (G <= 1 + 1e-9))),
                            "in (0, 1]"))
    return CaseResult(outcome(e), e["message"], checks)


SMALL_MIXED = {"name": "random", "cells": [2, 2], "rule": "balanced", "angles": [10.0, 30.0, 60.0, 80.0]}


def case_cyclic_shear_100_small():
    """100 cycles of τ_c = 0.3 σ0 on a 2 × 2 mixed medium, 8 steps a cycle."""
    return _cyclic_shear_case(SMALL_MIXED, 100, 8)


def case_cyclic_shear_100_medium1():
    """100 cycles of τ_c = 0.3 σ0 on medium 1, 16 steps a cycle (slow: the
    yield-cone history grows with every cycle, see the report)."""
    return _cyclic_shear_case(M1, 100, 16)


def case_cyclic_isotropic_100():
    """100 cycles of 3 ± 2 kgf/cm²: nonlinear elastic, every cycle closes."""
    s, h = run({"medium": M1, "loading": {"path": "cyclic-isotropic", "sigma0": 3.0, "amplitude": 2.0,
                                          "cycles": 100, "steps_per_cycle": 8}})
    e = s["runs"][0]
    lc = e["loop_closure"]["per_cycle"]
    checks = finite_checks(s, h)
    checks.append(Check("cycles done", len(lc), len(lc) == 100 and not e["message"], "= 100"))
    checks.append(Check("max loop closure", max(lc) if lc else np.nan, bool(lc) and max(lc) < 1e-9, "< 1e-9"))
    return CaseResult(outcome(e), e["message"], checks)


# name -> (function, slow).  slow: about 6 minutes (tests: marked ``slow``,
# run with ``python -m pytest -m slow``; benchmark: ``--slow``).
# Fixed in this change (formerly a strict xfail): pure shear along the axes of
# an aligned medium crashed — a round-off dN gave birth to a yield-cone group of
# slope ΔT/(f dN) → ∞ and the G_max probe's NewtonFailure escaped.  Now dN and
# dT at round-off level (1e-13 relative) are no change (yield_cone.ROUNDOFF) and
# the probe reports G_max = None instead of raising.
CASES = {
    "sigma0 1e-4..1e3 scale-free": (case_sigma0_scale_free, False),
    "E = 1e3": (case_E_1e3, False),
    "E = 1e8": (case_E_1e8, False),
    "E = 1e3, sigma0 = 1e3": (case_E_1e3_sigma0_1e3, False),
    "E = 1e8, sigma0 = 1e-4": (case_E_1e8_sigma0_1e_4, False),
    "nu = 0": (case_nu_0, False),
    "nu = 0.49": (case_nu_049, False),
    "f = 0.01": (case_f_001, False),
    "f = 0.1": (case_f_01, False),
    "f = 1.0": (case_f_1, False),
    "f = 1.5": (case_f_15, False),
    "tau_f grows with f": (case_f_monotone, False),
    "aligned 0deg, alpha 45 (closed form)": (case_aligned0_alpha45, False),
    "aligned 45deg, alpha 0 (closed form)": (case_aligned45_alpha0, False),
    "aligned 45deg, alpha 0, run_scene": (case_aligned45_alpha0_scene, False),
    "aligned 0deg, alpha 0 (sigma2 -> 0)": (case_aligned0_alpha0, False),
    "aligned 45deg, alpha 45 (sigma2 -> 0)": (case_aligned45_alpha45, False),
    "medium5, alpha 0": (case_medium5_alpha0, False),
    "medium5, alpha 45 (contacts open)": (case_medium5_opening, False),
    "edge of contact, tau = 0.995 sigma0": (case_edge_of_contact, False),
    "biaxial medium1": (case_biaxial_medium1, False),
    "biaxial without limit load": (case_biaxial_no_limit, False),
    "initial_step 1e-5": (case_initial_step_1e_5, False),
    "initial_step = max_step = 1": (case_initial_step_1, False),
    "initial_step 1e-5, max_steps 10": (case_initial_step_1e_5_capped, False),
    "cyclic-isotropic 100 cycles": (case_cyclic_isotropic_100, False),
    "cyclic-shear 100 cycles, 2x2 medium": (case_cyclic_shear_100_small, False),
    "cyclic-shear 100 cycles, medium1": (case_cyclic_shear_100_medium1, True),
}
