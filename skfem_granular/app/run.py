"""Run a scene: build the medium and mesh, follow each load path, write what
the scene asks for (report Chapters 7–8).

``run_scene(scene, out=None)`` takes a scene dict, a TOML path or a
:class:`~skfem_granular.scene.Scene` and returns a summary dict and, per run,
its history as numpy arrays.  Files are written only when an output
directory is given (``out`` or the scene's ``[output] dir`` when called from
the command line).  Units: kgf/cm², cm.

A run owns its directory ``<out>/<label>/``: before writing, it removes the
files a previous run wrote there (``history.csv``, ``history_units.json``,
``solution.pvd``, ``solution_NNNNN.vtu``, ``stress_map.png``:
:func:`skfem_granular.io.results.clear_run_dir`), so that a rerun never
leaves stale files beside its own; files of other names are kept.
``history.csv`` and the VTU series start at step 0, the consolidated
isotropic state (VTU file numbers are step numbers); the histories returned
in memory and the summary's ``steps`` count the load steps 1, 2, … only.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from skfem_granular.app.entry import RunFiles, run_entry
from skfem_granular.app.run3d import run_one_3d
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading import registry as paths
from skfem_granular.loading.history import HISTORY_COLUMNS, HISTORY_UNITS, observer
from skfem_granular.fe.media import build_mesh, check_mesh_memory, load_medium, random_medium
from skfem_granular.scene.schema import load_scene
from skfem_granular.figures.stress_map import stress_map_png, stress_ratio_fields
from skfem_granular.io.results import write_summary
from skfem_granular.scene.schema import default_scene

_FE = "FE signs: tension positive"
_CP = "compression positive (the shear: minus the FE shear of the element axes)"
#: The cell data of a run's VTU files: name → unit, sign, meaning (element
#: means over the integration points).  The element-axis stresses say their
#: sign in their names; the global fields are in FE signs.
VTU_CELL_FIELDS = {
    "beta": dict(unit="degrees", sign="", description="β, angle of the element's axis 1 from x"),
    "sigma11_axes_compression": dict(unit="kgf/cm²", sign=_CP, description="σ11 in the element axes"),
    "sigma22_axes_compression": dict(unit="kgf/cm²", sign=_CP, description="σ22 in the element axes"),
    "sigma12_axes_compression": dict(unit="kgf/cm²", sign=_CP, description="σ12 in the element axes"),
    "sigma_xx": dict(unit="kgf/cm²", sign=_FE, description="global stress σxx"),
    "sigma_yy": dict(unit="kgf/cm²", sign=_FE, description="global stress σyy"),
    "sigma_xy": dict(unit="kgf/cm²", sign=_FE, description="global stress σxy"),
    "eps_xx": dict(unit="-", sign=_FE, description="global strain εxx"),
    "eps_yy": dict(unit="-", sign=_FE, description="global strain εyy"),
    "gamma_xy": dict(unit="-", sign=_FE, description="global engineering shear strain γxy"),
    "N_A": dict(unit="kgf", sign="compression positive", description="normal force of contact A"),
    "N_B": dict(unit="kgf", sign="compression positive", description="normal force of contact B"),
    "slip": dict(unit="-", sign="", description="1: a point of the element slides"),
    "open": dict(unit="-", sign="", description="1: a contact of the element is open"),
}


def _medium(spec):
    """The Medium of a [medium] table; the scene's cells are [columns, rows],
    random_medium takes (n_rows, n_cols)."""
    if spec.name == "random":
        return random_medium(cells=(spec.n_rows, spec.n_cols), seed=spec.seed,
                             angles=None if spec.rule == "uniform" else list(spec.angles), rule=spec.rule)
    return load_medium(spec.name)


def _vtu_fields(solver, mm):
    st = solver.material.fields()
    mean = lambda a: np.asarray(a, dtype=float).mean(axis=1)
    sg = st["stress"]
    strain = st["strain"]
    cd = {
        "beta": mm.beta,
        # element-axis stresses compression positive (σ12 too: minus the FE shear), named so
        "sigma11_axes_compression": mean(st["sigma11"]), "sigma22_axes_compression": mean(st["sigma22"]),
        "sigma12_axes_compression": mean(-st["sigma12"]),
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
    """PNG of each element's stress against the applied stress resolved in
    its axes (σ11, σ22 as ratios, σ12 as (σ12 − applied)/τ), at the last
    converged step (pyvista off-screen if the viz extra is
    installed, else matplotlib)."""
    st = solver.material.fields()
    sax = np.stack([st["sigma11"].mean(axis=1), st["sigma22"].mean(axis=1),
                    -st["sigma12"].mean(axis=1)])            # compression positive
    applied = (-row["sxx"], -row["syy"], -row["sxy"])       # compression positive
    fields = stress_ratio_fields(mm.beta, sax, applied)
    p, backend = stress_map_png(path, mm.mesh.p.T, mm.mesh.t.T, fields, beta=mm.beta,
                                title=f"element stress against the applied stress resolved in its axes, step {row['step']}")
    return dict(path=str(p), backend=backend)


def run_one(run, out_dir=None, progress=None):
    """Follow one RunSpec through its path's registry entry
    (:mod:`skfem_granular.paths`); returns (summary entry, history dict of
    arrays).  The entry holds the common fields and exactly the fields the
    path declares.  A 3-D medium (``cells = [nx, ny, nz]``) runs in
    :func:`skfem_granular.app.run3d.run_one_3d`."""
    if run.medium.dim == 3:
        return run_one_3d(run, out_dir, progress=progress)
    t0 = time.perf_counter()
    path = paths.get(run.path)
    med = _medium(run.medium)
    mm = build_mesh(med, L=run.medium.L, subdivide=run.medium.subdivide)
    basis = mm.basis(reduced=(run.medium.integration == "reduced"))
    ld = run.loading
    mat = ArrayElementMaterial(mm.beta, basis.X.shape[1], material=run.material, law=run.contact.law,
                               law_options=run.contact.options, shear=path.shear)
    solver = Solver(basis, mat, mm.L, tol=ld.tol, max_iterations=ld.max_iterations,
                    linear_solver=ld.linear_solver)
    ctl = StepControl.of(ld)
    clock = path.clock(run) if path.clock is not None else (lambda row: float(row["step"]))

    def row0(sigma0):
        # step 0 of the files: the consolidated state the path has just set (committed)
        return observer(solver, run.alpha or 0.0)(0, 0.0, np.array([-sigma0, -sigma0, 0.0]),
                                                  {"iterations": 0, "residuals": [0.0]})[0]

    files = RunFiles(run, out_dir, basis, HISTORY_COLUMNS, HISTORY_UNITS, clock,
                     lambda solver_: _vtu_fields(solver_, mm)[0], row0, progress)
    files.attach(solver)
    rdir, on_step = files.rdir, files.on_step

    ctx = paths.PathContext(run=run, solver=solver, ctl=ctl, on_step=on_step, mesh=mm)
    try:
        res = path.run(ctx)
    finally:
        files.close()
    hist = {c: res.array(c) for c in HISTORY_COLUMNS} if res.rows else {c: np.zeros(0) for c in HISTORY_COLUMNS}
    wall = time.perf_counter() - t0                  # the computation; the stress map's render apart
    if rdir is not None and run.output.stress_map and res.rows:
        t1 = time.perf_counter()
        entry_map = _stress_map(solver, mm, res.rows[-1], rdir / "stress_map.png")
        entry_map["render_time_s"] = time.perf_counter() - t1
    else:
        entry_map = None
    # "ok": the run reached what its scene asked; "stopped": it ended early (reason: why)
    status, reason = path.outcome(ctx, res)
    entry = run_entry(run, ctx, res, status, reason, wall)
    # the mesh: [0, L]² in cells [columns, rows] × subdivide elements (cm)
    entry.update(domain=[mm.L, mm.L], element_size=[mm.L / (med.n_cols * mm.subdivide),
                                                    mm.L / (med.n_rows * mm.subdivide)])
    entry.update(path.summarize(ctx, res, hist))
    if rdir is not None:
        entry["dir"] = str(rdir)
        if path.files is not None:
            entry["files"] = [str(p) for p in path.files(rdir, entry, res)]
    if entry_map is not None:
        entry["stress_map"] = entry_map
    return entry, hist


def run_scene(scene=None, out=None, progress=None, on_result=None):
    """Run every path of a scene.

    scene : dict, path to a TOML file, Scene, or None for the built-in default
        (medium 2, σ0 = 1 kgf/cm², pure shear α = 0° to failure).
    out : output directory, or None to write nothing.
    on_result : called as ``on_result(summary, histories)`` once every run is
        known and summary.json is written, before the figures are drawn (the
        command line prints its result table there).
    Returns ``(summary, histories)``: the summary dict (also written as
    ``summary.json``) and {label: {column: array}}.  ``wall_time_s`` is the
    computation; drawing the figures is ``figure_time_s``.
    """
    sc = default_scene() if scene is None else load_scene(scene)
    t0 = time.perf_counter()
    runs = sc.runs()
    # a mesh too large for this machine is refused here, before anything is built or written
    check_mesh_memory(sc.medium.cells, sc.medium.subdivide, n_qp=sc.medium.n_qp)
    entries, hists = [], {}
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
    summary = dict(units="stress kgf/cm², length cm, strain dimensionless", scene=sc.to_dict(), runs=entries)
    for i, run in enumerate(runs):
        if out is not None:
            summary["in_progress"] = run.label          # an interrupted run says which one it was
            write_summary(Path(out) / "summary.json", summary)
        e, h = run_one(run, out, progress=progress)
        entries.append(e)
        hists[run.label] = h
        if out is not None and i < len(runs) - 1:      # after the last run: the final write below
            summary["wall_time_s"] = time.perf_counter() - t0
            write_summary(Path(out) / "summary.json", summary)
    summary["wall_time_s"] = time.perf_counter() - t0
    summary.pop("in_progress", None)
    if out is not None:
        write_summary(Path(out) / "summary.json", summary)
    if on_result is not None:
        on_result(summary, hists)
    if out is not None:
        figures = sc.path.figures
        if sc.output.plots and figures is not None:
            t1 = time.perf_counter()
            summary["figures"] = figures(Path(out), entries, hists)
            summary["figure_time_s"] = time.perf_counter() - t1
            write_summary(Path(out) / "summary.json", summary)
    return summary, hists
