"""Run a scene: build the medium and mesh, follow each load path, write what
the scene asks for (report Chapters 7–8).

``run_scene(scene, out=None)`` takes a scene dict, a TOML path or a
:class:`~skfem_granular.scene.Scene` and returns a summary dict and, per run,
its history as numpy arrays.  Files are written only when an output
directory is given (``out`` or the scene's ``[output] dir`` when called from
the command line).  Units: kgf/cm², cm.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from .element import ArrayElementMaterial
from .driver import Solver
from .loading import (HISTORY_COLUMNS, StepControl, biaxial, cyclic_isotropic, cyclic_shear, isotropic, moduli,
                      pure_shear)
from .media import build_mesh, load_medium, random_medium
from .scene import load_scene

HISTORY_UNITS_LINE = ("# units: stress kgf/cm², strain dimensionless; sxx syy sxy exx eyy gxy: applied "
                      "stress and mean strain, FE signs (tension positive); sigma1 sigma2 eps1 eps2 gamma tau: "
                      "compression positive; gamma = eps1 - eps2; 1 kgf/cm² = 14.2233 psi = 98.0665 kPa")


def _medium(spec):
    if spec.name == "random":
        return random_medium(cells=tuple(spec.cells), seed=spec.seed,
                             angles=None if spec.rule == "uniform" else list(spec.angles), rule=spec.rule)
    return load_medium(spec.name)


def first_slip_prediction(beta, alpha, f):
    """Uniform-stress estimate of the first slip, τ/σ0 = min over elements of
    f/(|sin θ| + f|cos θ|), θ = 2(β − φ1), φ1 = 90° − α the angle of σ1 from x."""
    th = np.deg2rad(2.0 * (np.asarray(beta, dtype=float) - (90.0 - alpha)))
    r = f / (np.abs(np.sin(th)) + f * np.abs(np.cos(th)))
    return float(np.min(r))


def _vtu_fields(solver, mm):
    st = solver.material.fields()
    mean = lambda a: np.asarray(a, dtype=float).mean(axis=1)
    sg = st["stress"]
    strain = st["strain"]
    cd = {
        "beta": mm.beta,
        # element-axis stresses compression positive (σ12 too: minus the FE shear)
        "sigma11_axes": mean(st["sigma11"]), "sigma22_axes": mean(st["sigma22"]),
        "sigma12_axes": mean(-st["sigma12"]),
        "sigma_xx": mean(sg[0]), "sigma_yy": mean(sg[1]), "sigma_xy": mean(sg[2]),
        "eps_xx": strain[0].mean(axis=1), "eps_yy": strain[1].mean(axis=1), "gamma_xy": strain[2].mean(axis=1),
        "N_A": mean(st["N_A"]), "N_B": mean(st["N_B"]),
        "slip": st["slip"].any(axis=1), "open": (st["open_A"] | st["open_B"]).any(axis=1),
    }
    b = solver.asm.basis
    u = solver.u
    nd = b.nodal_dofs
    disp = np.stack([u[nd[0]], u[nd[1]]], axis=1)
    return cd, {"displacement": disp}


def _stress_map(solver, mm, row, path):
    """PNG of each element's stress over the applied stress resolved in its
    axes, at the last converged step (pyvista off-screen if the viz extra is
    installed, else matplotlib)."""
    from .viz import stress_map_png, stress_ratio_fields
    st = solver.material.fields()
    sax = np.stack([st["sigma11"].mean(axis=1), st["sigma22"].mean(axis=1),
                    -st["sigma12"].mean(axis=1)])            # compression positive
    applied = (-row["sxx"], -row["syy"], -row["sxy"])       # compression positive
    fields = stress_ratio_fields(mm.beta, sax, applied)
    p, backend = stress_map_png(path, mm.mesh.p.T, mm.mesh.t.T, fields, beta=mm.beta,
                                title=f"element stress / applied stress resolved in its axes, step {row['step']}")
    return dict(path=str(p), backend=backend)


def run_one(run, out_dir=None, progress=None):
    """Follow one RunSpec; returns (summary entry, history dict of arrays)."""
    t0 = time.perf_counter()
    med = _medium(run.medium)
    mm = build_mesh(med, L=run.medium.L, subdivide=run.medium.subdivide)
    basis = mm.basis(reduced=(run.medium.integration == "reduced"))
    ld = run.loading
    shear = ld.path not in ("isotropic", "cyclic-isotropic")
    mat = ArrayElementMaterial(mm.beta, basis.X.shape[1], material=run.material, law=run.contact.law,
                               law_options=run.contact.options, shear=shear)
    solver = Solver(basis, mat, mm.L, tol=ld.tol, max_iterations=ld.max_iterations)
    ctl = StepControl(initial_step=ld.initial_step, max_step=ld.max_step, min_step=ld.min_step,
                      failure_resolution=ld.failure_resolution, max_steps=ld.max_steps)
    writer = pvd = None
    rdir = None
    if out_dir is not None:
        from .output import HistoryWriter, LoadClock, SolutionWriter
        rdir = Path(out_dir) / run.label
        rdir.mkdir(parents=True, exist_ok=True)
        writer = HistoryWriter(rdir / "history.csv", columns=HISTORY_COLUMNS, units=HISTORY_UNITS_LINE)
        if run.output.vtu:
            pvd = SolutionWriter(rdir, basis, basename="solution", every=run.output.every)
            amp = ld.extra.get("amplitude", (ld.extra.get("amplitudes") or [None])[0])
            clock = LoadClock(ld.path, run.sigma0, amplitude=amp)

    def on_step(row, solver_):
        if writer is not None:
            writer.write(row)
        if pvd is not None:
            pvd.write(row["step"], clock(row), lambda: _vtu_fields(solver_, mm)[0], solver_.u)
        if progress is not None:
            progress(run.label, row)

    try:
        if ld.path == "isotropic":
            res = isotropic(solver, ld.targets, ctl, start=ld.extra.get("start"), on_step=on_step)
        elif ld.path == "pure-shear":
            if ld.to_failure:
                res = pure_shear(solver, run.sigma0, run.alpha, ctl, on_step=on_step)
            else:
                res = pure_shear(solver, run.sigma0, run.alpha, ctl, tau_max=max(ld.targets) * run.sigma0,
                                 to_failure=False, on_step=on_step)
        elif ld.path == "biaxial":
            res = biaxial(solver, run.sigma0, run.alpha or 0.0, ctl, on_step=on_step)
        elif ld.path == "cyclic-isotropic":
            x = ld.extra
            res = cyclic_isotropic(solver, run.sigma0, x["amplitude"], x["cycles"], x["steps_per_cycle"], ctl,
                                   on_step=on_step)
        elif ld.path == "cyclic-shear":
            x = ld.extra
            res = cyclic_shear(solver, run.sigma0, run.alpha, x["amplitudes"][0], x["cycles"], x["steps_per_cycle"],
                               ctl, on_step=on_step)
        elif ld.path == "moduli":
            x = ld.extra
            res = moduli(solver, run.sigma0, x["ratios"], x["probe"], ctl, alpha=run.alpha or 0.0, on_step=on_step)
        else:
            raise ValueError(f"loading.path {ld.path!r} is not implemented by this version")
    finally:
        if writer is not None:
            writer.close()
        if pvd is not None:
            pvd.close()
    if rdir is not None and run.output.stress_map and res.rows:
        entry_map = _stress_map(solver, mm, res.rows[-1], rdir / "stress_map.png")
    else:
        entry_map = None
    hist = {c: res.array(c) for c in HISTORY_COLUMNS} if res.rows else {c: np.zeros(0) for c in HISTORY_COLUMNS}
    wall = time.perf_counter() - t0
    entry = dict(label=run.label, parameters=run.to_dict(), failure=res.failure, wall_time_s=wall,
                 steps=res.steps, newton_iterations=res.newton_iterations, cut_steps=res.cut_steps,
                 max_residual=res.max_residual, message=res.message, n_elements=mm.n_elements,
                 element_first_slip=res.element_first_slip.tolist() if res.element_first_slip is not None else None,
                 newton_residuals=res.residual_log)
    if ld.path == "biaxial" and getattr(res, "poisson", None) is not None:
        nu = res.poisson
        f = res.failure or {}
        half = hist["sigma1"] <= run.sigma0 + 0.5 * (f.get("sigma1", hist["sigma1"].max()) - run.sigma0)
        entry["poisson_ratio"] = dict(initial=float(nu[0]), mean_to_half_failure=float(np.nanmean(nu[half])),
                                      at_failure=float(nu[-1]), along=nu.tolist(),
                                      report="0.02-0.05 (medium 1, Figs. 55-58)")
    if ld.path == "cyclic-isotropic":
        lc = getattr(res, "loop_closure", [])
        entry["loop_closure"] = dict(per_cycle=lc, closed=bool(lc) and max(lc) < 1e-6,
                                     measure="|Δε_v| over a full cycle / ε_v range")
    if ld.path == "cyclic-shear":
        entry["cycles"] = getattr(res, "cycles", [])
        entry["G_max"] = getattr(res, "G_max", None)
        entry["stable_from_cycle"] = getattr(res, "stable_from", None)
    if ld.path == "moduli":
        entry["moduli"] = getattr(res, "moduli", [])
    if ld.path == "pure-shear":
        entry["G_max"] = getattr(res, "G_max", None)
    if shear and res.rows and ld.path == "pure-shear":
        slid = hist["slid_fraction"] > 0
        entry["first_slip_tau_ratio"] = float(hist["tau"][slid][0] / run.sigma0) if np.any(slid) else None
        entry["first_slip_uniform_prediction"] = first_slip_prediction(mm.beta, run.alpha, run.material.friction)
    if rdir is not None:
        entry["dir"] = str(rdir)
    if entry_map is not None:
        entry["stress_map"] = entry_map
    return entry, hist


def run_scene(scene=None, out=None, progress=None):
    """Run every path of a scene.

    scene : dict, path to a TOML file, Scene, or None for the built-in default
        (medium 2, σ0 = 1 kgf/cm², pure shear α = 0° to failure).
    out : output directory, or None to write nothing.
    Returns ``(summary, histories)``: the summary dict (also written as
    ``summary.json``) and {label: {column: array}}.
    """
    from .scene import default_scene
    sc = default_scene() if scene is None else load_scene(scene)
    t0 = time.perf_counter()
    runs = sc.runs()
    entries, hists = [], {}
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
    summary = dict(units="stress kgf/cm², length cm, strain dimensionless", scene=sc.to_dict(), runs=entries)
    for run in runs:
        if out is not None:
            from .output import write_summary
            summary["in_progress"] = run.label          # an interrupted run says which one it was
            write_summary(Path(out) / "summary.json", summary)
        e, h = run_one(run, out, progress=progress)
        entries.append(e)
        hists[run.label] = h
        if out is not None:
            from .output import write_summary
            summary["wall_time_s"] = time.perf_counter() - t0
            write_summary(Path(out) / "summary.json", summary)
    summary["wall_time_s"] = time.perf_counter() - t0
    summary.pop("in_progress", None)
    if out is not None:
        from .output import write_summary, plot_shear_curves
        write_summary(Path(out) / "summary.json", summary)
        if sc.output.plots and sc.loading.path not in ("isotropic", "pure-shear"):
            from .plots import path_figures
            summary["figures"] = path_figures(Path(out), sc.loading.path, entries, hists)
        if sc.output.plots and sc.loading.path == "pure-shear":
            curves = []
            for e in entries:
                h = hists[e["label"]]
                fail = e.get("failure")
                curves.append(dict(label=e["label"], gamma=h["gamma"], q=h["sigma1"] - h["sigma2"],
                                   failure=None if not fail else {"gamma": fail["gamma"], "tau": fail["tau"]}))
            plot_shear_curves(Path(out) / "shear_curves.png", curves,
                              title="pure shear at constant mean stress (like Fig. 50)")
            from .dynamic import plot_dynamic
            dyn = []
            for e in entries:
                h = hists[e["label"]]
                if e.get("G_max") and h["gamma"].size:
                    dyn.append(dict(label=f"{e['label']} (monotonic)", gamma=h["gamma"],
                                    G_ratio=(h["tau"] / h["gamma"]) / e["G_max"], damping=None, style="-"))
            if dyn:
                s0 = entries[0]["parameters"]["sigma0"]
                plot_dynamic(Path(out) / "dynamic_properties.png", dyn, mean_stress_kpa=s0 * 98.0665)
    return summary, hists
