"""Run one scene run on a 3-D box of cubic arrays (``[medium] cells = [nx,
ny, nz]``): the box (:mod:`skfem_granular.fe.media3d`), the 3-D sc-array
cell (:mod:`skfem_granular.fe.cells.sc_array_3d`, report §5.1, Eqs. 18–21)
and the one Solver, following a path registered for 3-D (``LoadPath.dims``).

Files as a 2-D run's (:mod:`skfem_granular.app.run`): ``history.csv`` with
the 3-D columns of :mod:`skfem_granular.loading.history3d` and its units
sidecar, step 0 the consolidated isotropic start; with ``[output] vtu``, a
PVD of hex20 VTU files whose cell data are :data:`VTU_CELL_FIELDS_3D`.  The
summary entry adds ``G_max`` and ``K_max`` (kgf/cm², the small-strain
moduli of the box at the mean stress ``moduli_p``) and the box; a path
along principal axes at α appends its ``columns_3d`` to the history
(:data:`~skfem_granular.loading.history3d.AXES3D_COLUMNS`).  With an output
directory, every 3-D run records its stress-uniformity view
(:mod:`skfem_granular.figures.stress_histogram`): the entry's
``stress_uniformity`` holds the statistics of the element/applied ratios of
σ1 and τ at the step of the largest load and at the last step, and with
``[output] plots`` the histograms are drawn to ``stress_histogram.png`` in
the run's directory.  Units kgf, cm, kgf/cm².
"""
from __future__ import annotations

import time

import numpy as np

from skfem_granular.app.entry import RunFiles, run_entry
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.stepping import StepControl
from skfem_granular.figures.stress_histogram import UniformityRecorder, stress_histogram_png
from skfem_granular.io.vtk import orientation_cell_data, voigt_cell_data
from skfem_granular.loading import registry as paths
from skfem_granular.loading.history3d import (AXES3D_UNITS, HISTORY3D_COLUMNS, HISTORY3D_UNITS, isotropic_stress,
                                              observer_3d, observer_3d_axes)

__all__ = ["run_one_3d", "VTU_CELL_FIELDS_3D", "medium_3d", "STRESS_HISTOGRAM_PNG"]

_FE = "FE signs: tension positive"
#: The cell data of a 3-D run's VTU files (element means over the Gauss points).
VTU_CELL_FIELDS_3D = {
    **{f"sigma_{c}": dict(unit="kgf/cm²", sign=_FE, description=f"global stress σ{c}")
       for c in ("xx", "yy", "zz", "yz", "xz", "xy")},
    **{n: dict(unit="-", sign=_FE, description=f"global strain {n} (engineering shear)")
       for n in ("eps_xx", "eps_yy", "eps_zz", "gamma_yz", "gamma_xz", "gamma_xy")},
    **{f"N_{i}": dict(unit="kgf", sign="compression positive", description=f"normal force of contact {i} "
                      f"(along the array's axis {i})") for i in (1, 2, 3)},
    "slip": dict(unit="-", sign="", description="1: a contact of the element slides"),
    "open": dict(unit="-", sign="", description="1: a contact of the element is open"),
    "orientation": dict(unit="-", sign="", description="Q of the element's array, row by row (9 components)"),
    **{f"axis_{i}": dict(unit="-", sign="", description=f"the array's axis {i} (a vector)") for i in (1, 2, 3)},
}

#: The file of the stress-uniformity histograms in a 3-D run's directory.
STRESS_HISTOGRAM_PNG = "stress_histogram.png"


def medium_3d(spec):
    """The Medium3D of a [medium] table with three cells."""
    return random_medium_3d(cells=spec.cells, seed=spec.seed, orientations=spec.orientations)


def _vtu_fields(solver, mm):
    st = solver.material.fields()
    cd = voigt_cell_data(st["stress"], st["strain"])
    for i in range(3):
        cd[f"N_{i + 1}"] = st["N"][i].mean(axis=1)
    cd["slip"] = st["slip"].any(axis=(0, 2)).astype(float)
    cd["open"] = st["open"].any(axis=(0, 2)).astype(float)
    cd.update(orientation_cell_data(mm.rotations))
    return cd


def run_one_3d(run, out_dir=None, progress=None):
    """Follow one RunSpec of a 3-D medium through its path; returns (summary
    entry, history dict of arrays), as :func:`skfem_granular.app.run.run_one`."""
    t0 = time.perf_counter()
    path = paths.get(run.path)
    if 3 not in path.dims:           # the scene refuses it; a RunSpec built by hand may not
        raise ValueError(f"loading.path {run.path!r} does not run on a 3-D medium")
    med = medium_3d(run.medium)
    mm = build_mesh_3d(med, L=run.medium.L, subdivide=run.medium.subdivide)
    basis = mm.basis(reduced=(run.medium.integration == "reduced"))
    ld = run.loading
    mat = ArrayElementMaterial3D(mm.rotations, basis.X.shape[1], material=run.material,
                                 law_options=run.contact.options)
    solver = Solver(basis, mat, mm.L, tol=ld.tol, max_iterations=ld.max_iterations,
                    linear_solver=ld.linear_solver)
    ctl = StepControl.of(ld)
    clock = path.clock(run) if path.clock is not None else (lambda row: float(row["step"]))

    extra = list(path.columns_3d)
    columns = HISTORY3D_COLUMNS + extra
    units = {**HISTORY3D_UNITS, **{c: AXES3D_UNITS[c] for c in extra}}

    def row0(sigma0):
        # step 0 of the files: the consolidated state
        obs = observer_3d_axes(solver, run.alpha or 0.0) if extra else observer_3d(solver)
        return obs(0, 0.0, isotropic_stress(sigma0), {"iterations": 0, "residuals": [0.0]})[0]

    files = RunFiles(run, out_dir, basis, columns, units, clock,
                     lambda solver_: _vtu_fields(solver_, mm), row0, progress)
    files.attach(solver)
    rdir, on_step = files.rdir, files.on_step
    uniform = None
    if rdir is not None:
        uniform = UniformityRecorder()

        def on_step(row, solver_, _write=files.on_step):
            _write(row, solver_)
            uniform.record(row["step"], [row[f"s{c}"] for c in ("xx", "yy", "zz", "yz", "xz", "xy")],
                           solver_.material.fields()["stress"], solver_.asm.dx)
    ctx = paths.PathContext(run=run, solver=solver, ctl=ctl, on_step=on_step, mesh=mm, dim=3)
    try:
        res = path.run(ctx)
    finally:
        files.close()
    hist = {c: (res.array(c) if res.rows else np.zeros(0)) for c in columns}
    wall = time.perf_counter() - t0
    status, reason = path.outcome(ctx, res)
    entry = run_entry(run, ctx, res, status, reason, wall)
    n = med.cells
    # the box: [0, L]³ in cells [nx, ny, nz] × subdivide hex20 elements (cm)
    entry.update(dimension=3, domain=[mm.L] * 3, element_size=[mm.L / (c * mm.subdivide) for c in n],
                 G_max=getattr(res, "G_max", None), K_max=getattr(res, "K_max", None),
                 moduli_p=getattr(res, "moduli_p", None))
    entry.update(path.summarize(ctx, res, hist))
    if uniform is not None:
        entry["stress_uniformity"] = uniform.summary()
        if run.output.plots and uniform.last is not None:
            t1 = time.perf_counter()
            png = stress_histogram_png(rdir / STRESS_HISTOGRAM_PNG, uniform,
                                       title=f"{run.label}: element stress against the applied stress")
            entry["stress_uniformity"].update(figure=str(png), render_time_s=time.perf_counter() - t1)
    if rdir is not None:
        entry["dir"] = str(rdir)
        if path.files is not None:
            entry["files"] = [str(p) for p in path.files(rdir, entry, res)]
    return entry, hist
