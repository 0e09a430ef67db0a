"""Random media under strain control past the peak (issue target: random
32 × 32 media, 20 seeds × α = 0° and 45°, to 3 γ_peak, every run completes).

    python benchmarks/random_past_peak.py --seeds 0-19 --alphas 0,45        # 32 × 32, to 3 γ_peak
    python benchmarks/random_past_peak.py --cells 8 --seeds 0,1 --alphas 0

Per run, one JSON line as soon as it ends: the medium (``random_medium``,
β uniform, by seed), α, the peak τ/σ0 and γ at the peak, γ_end/γ_peak
(≥ the target ``--past`` when the run completed), steps, Newton
iterations, iterations of failed first attempts, the cap error, the
stick–slip events (count, largest stress drop, kgf/cm²), the message of
a run that stopped, and its CPU seconds; with ``--progress k`` also a
line (step, τ, γ, CPU s) every k steps while it runs.  Pure shear at
constant mean stress σ0 = 1 kgf/cm², the scene's default stepping and
``max_iterations`` (docs/scenes.md), the Solver's default linear solver.
Units kgf/cm², strain dimensionless.
"""
from __future__ import annotations

import argparse
import json
import time

from skfem_granular.fe.cells import ArrayElementMaterial
from skfem_granular.fe.media import build_mesh, random_medium
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.pure_shear import strain_controlled_pure_shear
from skfem_granular.scene import validate_scene

SIGMA0 = 1.0                 # kgf/cm²


def _ints(text):
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def run(n, seed, alpha, past, progress_every=0):
    sc = validate_scene({"medium": {"name": "random", "cells": [n, n], "seed": seed},
                         "loading": {"path": "pure-shear", "sigma0": SIGMA0, "alpha": alpha, "control": "strain"}})
    r0 = sc.runs()[0]
    ld = r0.loading
    mm = build_mesh(random_medium(cells=(n, n), seed=seed), L=r0.medium.L, subdivide=r0.medium.subdivide)
    basis = mm.basis(reduced=(r0.medium.integration == "reduced"))
    mat = ArrayElementMaterial(mm.beta, basis.X.shape[1], material=r0.material, law=r0.contact.law,
                               law_options=r0.contact.options)
    solver = Solver(basis, mat, mm.L, tol=ld.tol, max_iterations=ld.max_iterations, linear_solver=ld.linear_solver)
    t = time.process_time()

    def on_step(row, _solver):
        # a progress line every progress_every steps: an interrupted run keeps what it reached
        if progress_every and row["step"] % progress_every == 0:
            print(json.dumps(dict(progress=True, seed=seed, alpha=alpha, step=int(row["step"]),
                                  tau=float(row["tau"]), gamma=float(row["gamma"]),
                                  cpu_s=round(time.process_time() - t, 1))), flush=True)

    r = strain_controlled_pure_shear(solver, SIGMA0, alpha, StepControl.of(ld), stop_after_peak=past, eig_every=0,
                                     on_step=on_step)
    f = r.failure or {}
    g = r.array("gamma")
    return dict(cells=n, seed=seed, alpha=alpha, peak=f.get("tau"), gamma_peak=f.get("gamma"),
                end_over_peak=float(g[-1] / f["gamma"]) if f.get("gamma") else None,
                completed=not r.message, steps=r.steps, newton=r.newton_iterations,
                failed=r.retry_failed_iterations, cap_error=r.cap_error, slip_events=r.slip_events,
                slip_event_drop=r.slip_event_drop, message=(r.message or "")[:400],
                cpu_s=round(time.process_time() - t, 1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, default=32)
    ap.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 0,3,5")
    ap.add_argument("--alphas", default="0,45")
    ap.add_argument("--past", type=float, default=3.0, help="stop at this × γ at the peak")
    ap.add_argument("--progress", type=int, default=0, help="a progress line (step, τ, γ) every this many steps")
    args = ap.parse_args()
    alphas = [float(a) for a in args.alphas.split(",")]
    done = []
    for seed in _ints(args.seeds):
        for alpha in alphas:
            row = run(args.cells, seed, alpha, args.past, args.progress)
            done.append(row)
            print(json.dumps(row), flush=True)
    ok = sum(r["completed"] for r in done)
    print(f"completed {ok} of {len(done)} runs to {args.past:g} γ_peak", flush=True)


if __name__ == "__main__":
    main()
