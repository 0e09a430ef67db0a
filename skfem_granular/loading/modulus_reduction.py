"""Modulus-reduction and damping curves of the aggregate (report §9.2,
Figs. 68–69): strain-controlled cyclic pure shear at constant mean stress σ0
over a list of strain amplitudes γ_c, small to large, on one specimen —
keys, runner, the per-amplitude table, summary, figures.

The job is what a resonant-column (or cyclic simple-shear) test does: the
specimen is consolidated to σ0, G_max is measured by a small-strain probe,
and the strain amplitude is raised step by step on the same specimen, each
amplitude held for ``cycles`` full cycles; G_sec/G_max and the damping ratio
of each amplitude are those of its last cycle.

Per amplitude γ_c (after the previous one ended at its tip +γ_prev):
γ − γ_iso = +γ_prev → +γ_c (a quarter-cycle's ``steps_per_cycle/4`` steps),
then ``cycles`` × (+γ_c → −γ_c → +γ_c), γ = ε1 − ε2 measured from the
consolidated (isotropic) start along the axes at α; with ``max_cycles``,
one more cycle at a time while the amplitude is not ``stable`` (below), up
to ``max_cycles`` in all.  ``reversal_step``: every half cycle starts at a
step of that Δγ, each next one 1.5× larger up to the nominal
2γ_c/(steps_per_cycle/2) — the small steps where τ(γ) turns fastest, right
after a reversal, whose trapezoids would otherwise cut the loop's corners
once the nominal step exceeds the elastic range of the reversal.

Continuing on the specimen rather than restarting from the consolidated
state: a contact of the element is a Mindlin–Deresiewicz contact, whose memory of smaller loops
is erased by a larger one (Masing's rules, as the contact algorithm of the
report's Appendix C keeps them); the loop at
γ_c after the smaller amplitudes is the loop at γ_c from the virgin state,
as far as the contact forces return to the same state — so both give the
same curve where the history has no effect, and the continuation is both
what the laboratory test does and one run instead of one per amplitude.

Loop measures of a cycle (:func:`skfem_granular.loading.cyclic_shear.loops`):
τ_c and γ_c half the peak-to-peak τ and γ, G_sec = τ_c/γ_c, ΔW = ∮ τ dγ,
damping λ = ΔW/(2π τ_c γ_c).  Stabilisation: the relative changes of G_sec
and of λ between the last two cycles; an amplitude is ``stable`` when both
are below ``stable_tol`` (None with ``cycles = 1``).  The scatter of the loops: the
mean and the sample standard deviation of G_sec/G_max and of λ over the
cycles after the first (which starts from the previous amplitude's tip),
with at least two of them (``G_ratio_mean``, ``G_ratio_std``,
``damping_mean``, ``damping_std``; None with fewer than three cycles) —
above a few γ_t the loops of a sliding aggregate drift and scatter from
cycle to cycle by more than ``stable_tol``, and the spread says by how much.

An amplitude whose leg fails (no step converges above ``min_step``) is
recorded with status "stopped" and the stepping's message; with
``after_stop = "next"`` (default) the job goes on to the next amplitude
from the state it stopped in, with ``"stop"`` the remaining amplitudes are
recorded as "skipped".  Every requested amplitude has its row.

Units: stress and moduli kgf/cm², strain and damping dimensionless
(fractions), compression positive.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe.stepping import StepControl, StrainControl
from skfem_granular.figures.dynamic import plot_dynamic
from skfem_granular.key_types import Stepping, choice, integer, key_error, log_range_values, real
from skfem_granular.loading.axes import gamma_weights, principal_to_fe, strain_vector
from skfem_granular.loading.cyclic_shear import loops
from skfem_granular.loading.history import ModulusReductionHistory
from skfem_granular.loading.legs import shear_start, strain_leg
from skfem_granular.loading.registry import Alpha, LoadPath, Sigma0, StepsPerCycle, register
from skfem_granular.materials import KPA_PER_KGF_CM2
from skfem_granular.packings.dynamic_curves import sc_array_constants

__all__ = ["ModulusReductionLoading", "modulus_reduction", "TABLE_COLUMNS", "TABLE_NAME", "FIGURE_NAME",
           "write_table", "read_table", "curve_points"]

#: The per-amplitude table of a run, in its directory.
TABLE_NAME = "modulus_reduction.csv"
#: The figure of a scene's runs, in the output directory.
FIGURE_NAME = "modulus_reduction.png"
#: Columns of :data:`TABLE_NAME` (units: kgf/cm² for tau_c, G_sec, G_max, loop_area; the rest dimensionless).
TABLE_COLUMNS = ("gamma_c", "status", "G_sec", "G_ratio", "damping", "loop_area", "tau_c", "gamma_amplitude",
                 "G_max", "cycles", "cycles_done", "G_change", "damping_change", "stable", "G_ratio_mean",
                 "G_ratio_std", "damping_mean", "damping_std", "steps", "iterations", "cut_steps", "reason")

Amplitudes = log_range_values(gt=0.0, le=0.01, unit="γ_c, dimensionless", max_len=200,
                              what="visited in this order on one specimen")


class ModulusReductionLoading(Stepping):
    """G_sec/G_max and damping against the strain amplitude γ_c: strain-
    controlled cyclic pure shear at constant σ0, amplitudes raised on one
    specimen (§9.2, Figs. 68–69)."""
    path: Literal["modulus-reduction"] = "modulus-reduction"
    sigma0: Sigma0 = Field(description="mean stress σ0, held constant, kgf/cm²")
    alpha: Alpha = Field([0.0], description="angle of σ1 from the vertical, degrees (left out of the run "
                                            "label at its default)")
    amplitudes: Amplitudes = Field(
        description="shear strain amplitudes γ_c = ε1 − ε2 (from the consolidated start), increasing: a list "
                    "or a log range {from = 1e-6, to = 1e-2, per_decade = 3}; all of them in one run")
    cycles: integer(1, 1000) = Field(3, description="full cycles per amplitude; G_sec and damping from the "
                                                    "last, stabilisation from the change between the last two")
    steps_per_cycle: StepsPerCycle = Field(40, description="strain steps per full cycle")
    stable_tol: real(gt=0.0, lt=1.0) = Field(0.01, description="an amplitude is stable when G_sec and damping "
                                                               "change by less than this (relative) between "
                                                               "its last two cycles")
    max_cycles: integer(1, 1000) | None = Field(
        None, description="cycles until stable: after `cycles` cycles an amplitude that is not stable gets "
                          "more, up to this many in all (absent: exactly `cycles`)")
    reversal_step: real(gt=0.0, lt=0.01, unit="Δγ, dimensionless") | None = Field(
        None, description="a graded start of every half cycle: its first step's Δγ, the next ones 1.5 times "
                          "larger each up to the nominal step 2γ_c/(steps_per_cycle/2) (absent: equal steps)")
    after_stop: choice("next", "stop") = Field(
        "next", description="when an amplitude stops (no step converges): 'next' — go on to the next "
                            "amplitude from the state reached; 'stop' — record the rest as skipped")

    @model_validator(mode="after")
    def _cycles(self):
        if self.max_cycles is not None and self.max_cycles < self.cycles:
            raise key_error("max_cycles", f"must be >= loading.cycles = {self.cycles} (the cycles every amplitude "
                            f"gets), got {self.max_cycles!r}", f"integer in [{self.cycles}, 1000]")
        return self


def _rel(a, b):
    return abs(a - b) / max(abs(a), 1e-300)


def _amplitude_row(gc, cycles, Gmax, cyc, status, reason, steps, iterations, cut_steps, stable_tol):
    """One row of the table from the loop measures ``cyc`` of the amplitude's
    complete cycles (the last one's values; NaN without a complete cycle)."""
    nan = float("nan")
    last = cyc[-1] if cyc else None
    row = dict(gamma_c=float(gc), status=status, reason=reason, G_max=Gmax, cycles=cycles, cycles_done=len(cyc),
               steps=steps, iterations=iterations, cut_steps=cut_steps,
               G_sec=last["G_secant"] if last else nan,
               G_ratio=(last["G_ratio"] if last and last["G_ratio"] is not None else nan),
               damping=last["damping"] if last else nan, loop_area=last["loop_area"] if last else nan,
               tau_c=last["amplitude"] if last else nan, gamma_amplitude=last["gamma_amplitude"] if last else nan,
               G_change=None, damping_change=None, stable=None, loops=cyc)
    row["G_change"], row["damping_change"], row["stable"] = _changes(cyc, stable_tol)
    for key in ("G_ratio", "damping"):
        v = [c[key] for c in cyc[1:] if c[key] is not None]
        row[key + "_mean"] = float(np.mean(v)) if len(v) >= 2 else None
        row[key + "_std"] = float(np.std(v, ddof=1)) if len(v) >= 2 else None
    return row


def _changes(cyc, stable_tol):
    """(G_change, damping_change, stable) of the last two of the cycles'
    loop measures ``cyc`` (None, None, None with fewer than two)."""
    if len(cyc) < 2:
        return None, None, None
    dG = _rel(cyc[-1]["G_secant"], cyc[-2]["G_secant"])
    dl = _rel(cyc[-1]["damping"], cyc[-2]["damping"])
    return dG, dl, bool(dG < stable_tol and dl < stable_tol)


def modulus_reduction(solver, sigma0, alpha, amplitudes, cycles, steps_per_cycle, ctl: StepControl, on_step=None,
                      stable_tol=0.01, after_stop="next", max_cycles=None, reversal_step=None):
    """The modulus-reduction job (module docstring): σ0 (kgf/cm²) isotropic,
    G_max by the small-strain probe (τ = 1e-4 σ0,
    :func:`~skfem_granular.loading.history.small_strain_shear_modulus`), then
    each strain amplitude of ``amplitudes`` (increasing) for ``cycles``
    cycles in ``steps_per_cycle`` steps per cycle, on the same specimen —
    and, with ``max_cycles``, more cycles until the amplitude is stable
    (``stable_tol``) or has had ``max_cycles``.  ``reversal_step``: the first
    step's Δγ of every half cycle, the steps growing ×1.5 to the nominal.

    Returns a :class:`~skfem_granular.loading.history.ModulusReductionHistory`:
    every step's row, ``G_max`` and ``amplitudes`` — one dict per requested
    amplitude (:data:`TABLE_COLUMNS` and ``loops``, the measures of each of
    its complete cycles); ``message`` lists the amplitudes that stopped."""
    if after_stop not in ("next", "stop"):
        raise ValueError(f"after_stop must be 'next' or 'stop', got {after_stop!r}")
    amps = [float(a) for a in amplitudes]
    if not amps or any(not a > 0 for a in amps) or any(b <= a for a, b in zip(amps, amps[1:])):
        raise ValueError(f"amplitudes must be > 0 and strictly increasing, got {amps!r}")
    most = cycles if max_cycles is None else int(max_cycles)
    if most < cycles:
        raise ValueError(f"max_cycles must be >= cycles = {cycles}, got {max_cycles!r}")
    if reversal_step is not None and not reversal_step > 0:
        raise ValueError(f"reversal_step must be > 0 (a strain increment Δγ), got {reversal_step!r}")
    Gmax, gref = shear_start(solver, sigma0, alpha)
    c = StrainControl(solver, principal_to_fe(sigma0, sigma0, alpha), principal_to_fe(1.0, -1.0, alpha),
                      strain_vector(solver, gamma_weights(alpha)), gref, eig_every=0, label="modulus-reduction")
    g0 = c.gamma()
    out = ModulusReductionHistory("modulus-reduction", G_max=Gmax)
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    stopped = []
    for gc in amps:
        if stopped and after_stop == "stop":
            out.amplitudes.append(_amplitude_row(gc, cycles, Gmax, [], "skipped",
                                                 f"not run: γ_c = {stopped[0][0]:g} stopped (after_stop = 'stop')",
                                                 0, 0, 0, stable_tol))
            continue
        first, it0, cut0 = len(out.rows), out.newton_iterations, out.cut_steps
        marks, msg, cyc = [], "", []

        def leg(target, n, graded):
            nonlocal c
            r, c = strain_leg(solver, c, g0 + target, n, ctl, alpha, on_step=on_step, step0=len(out.rows),
                              label=f"modulus-reduction γ_c = {gc:g}", first=reversal_step if graded else None)
            out.add(r)
            return r.message

        msg = leg(gc, q, False)                # +γ_prev → +γ_c: no reversal
        if not msg:
            marks.append(len(out.rows) - 1)
        k = 0
        while not msg and (k < cycles or (k < most and not _changes(cyc, stable_tol)[2])):
            for b in (-gc, gc):
                msg = leg(b, h, True)
                if msg:
                    break
            if not msg:                        # at +γ_c: the end of a cycle
                marks.append(len(out.rows) - 1)
                k += 1
                cyc = loops(out.array("tau"), out.array("gamma"), marks, Gmax)
        status = "stopped" if msg else "ok"
        if msg:
            stopped.append((gc, msg))
        out.amplitudes.append(_amplitude_row(gc, cycles, Gmax, cyc, status, msg or None, len(out.rows) - first,
                                             out.newton_iterations - it0, out.cut_steps - cut0, stable_tol))
    if stopped:
        skipped = sum(r["status"] == "skipped" for r in out.amplitudes)
        out.message = (f"{len(stopped)} of {len(amps)} amplitudes stopped: "
                       + "; ".join(f"γ_c = {g:g}: {m}" for g, m in stopped)
                       + (f"; {skipped} skipped (after_stop = 'stop')" if skipped else ""))
    return out


# ------------------------------------------------------------------ table
def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float) and math.isnan(v):
        return ""
    return v


def write_table(path, rows) -> Path:
    """The per-amplitude table as CSV (:data:`TABLE_COLUMNS`; empty cells
    where a value is undefined: no complete cycle, or fewer than two)."""
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(TABLE_COLUMNS)
        for r in rows:
            w.writerow([_cell(r.get(k)) for k in TABLE_COLUMNS])
    return path


def read_table(path) -> list:
    """The rows of a :data:`TABLE_NAME` file as dicts (numbers as float,
    empty cells as None)."""
    out = []
    with open(path, newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            d = {}
            for k, v in r.items():
                if v == "":
                    d[k] = None
                elif k in ("status", "reason"):
                    d[k] = v
                elif k == "stable":
                    d[k] = v == "True"
                else:
                    d[k] = float(v)
            out.append(d)
    return out


def curve_points(rows):
    """(γ_c, G_sec/G_max, damping) arrays of the amplitudes that completed
    ("ok") and have G/G_max, in the table's order."""
    ok = [r for r in rows if r.get("status") == "ok" and r.get("G_ratio") is not None
          and np.isfinite(r["G_ratio"])]
    return (np.array([r["gamma_c"] for r in ok]), np.array([r["G_ratio"] for r in ok]),
            np.array([r["damping"] for r in ok]))


# ------------------------------------------------------------ registry hooks
def _run(ctx):
    r, ld = ctx.run, ctx.run.loading
    return modulus_reduction(ctx.solver, r.sigma0, r.alpha, ld.amplitudes, ld.cycles, ld.steps_per_cycle, ctx.ctl,
                             on_step=ctx.on_step, stable_tol=ld.stable_tol, after_stop=ld.after_stop,
                             max_cycles=ld.max_cycles, reversal_step=ld.reversal_step)


def _summary(ctx, res, hist):
    rows = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in res.amplitudes]
    return dict(G_max=res.G_max, modulus_reduction=rows,
                gamma_threshold_sc=sc_array_constants(ctx.run.sigma0, ctx.run.material)["gamma_t"],
                amplitudes_ok=sum(r["status"] == "ok" for r in rows),
                amplitudes_stopped=[r["gamma_c"] for r in rows if r["status"] != "ok"])


def _files(rdir, entry, res):
    return [write_table(Path(rdir) / TABLE_NAME, res.amplitudes)]


def _figures(out, entries, hists):
    """``modulus_reduction.png``: G/G_max and damping against γ_c (log x) of
    every run, beside Seed & Idriss (1970), Darendeli (2001) at the runs' σ0
    (kPa) and the sc array, with the sc threshold strain γ_t marked;
    amplitudes that stopped are drawn hollow (their last complete cycle) or
    as × at the bottom (none)."""
    if not entries:
        return []
    curves, s0s = [], []
    for i, e in enumerate(entries):
        rows = e.get("modulus_reduction") or []
        s0 = e["parameters"]["sigma0"]
        if s0 not in s0s:
            s0s.append(s0)
        g, G, D = curve_points(rows)
        col = f"C{i % 10}"
        curves.append(dict(label=f"{e['label']} (last cycle)", gamma=g, G_ratio=G, damping=D,
                           style=dict(marker="o", color=col, ms=4)))
        part = [r for r in rows if r["status"] != "ok" and r.get("G_ratio") is not None]
        if part:
            curves.append(dict(label=f"{e['label']}: stopped, last complete cycle",
                               gamma=[r["gamma_c"] for r in part], G_ratio=[r["G_ratio"] for r in part],
                               damping=[r["damping"] for r in part],
                               style=dict(marker="o", mfc="none", ls="none", color=col, ms=6)))
        none = [r["gamma_c"] for r in rows if r["status"] != "ok" and r.get("G_ratio") is None]
        if none:
            curves.append(dict(label=f"{e['label']}: stopped / skipped, no complete cycle", gamma=none,
                               G_ratio=[0.02] * len(none), damping=None,
                               style=dict(marker="x", ls="none", color=col, ms=7)))
    first = {}
    for e in entries:
        first.setdefault(e["parameters"]["sigma0"], e)
    thresholds = [(f"sc array γ_t (first sliding), σ0 = {s0:g} kgf/cm²", first[s0].get("gamma_threshold_sc"))
                  for s0 in s0s]
    p = plot_dynamic(Path(out) / FIGURE_NAME, curves, s0s[0] * KPA_PER_KGF_CM2,
                     darendeli_kpa=[s * KPA_PER_KGF_CM2 for s in s0s[1:]], thresholds=thresholds,
                     title="modulus reduction and damping of the aggregate (strain-controlled cyclic shear, "
                           f"σ0 = {', '.join(f'{s:g}' for s in s0s)} kgf/cm²; like Fig. 68)")
    return [str(p)]


register(LoadPath(ModulusReductionLoading, _run,
                  summary_fields=("G_max", "modulus_reduction", "gamma_threshold_sc", "amplitudes_ok",
                                  "amplitudes_stopped"),
                  summary=_summary, figures=_figures, files=_files, omit_default=("alpha",),
                  doc="modulus-reduction and damping curves (§9.2)"))
