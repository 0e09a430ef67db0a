"""What every run has, 2-D and 3-D alike (:mod:`skfem_granular.app.run`,
:mod:`skfem_granular.app.run3d`): the files it writes as it goes
(:class:`RunFiles`) and its summary entry (:func:`run_entry`: the run's
parameters, outcome and failure record, the solver's counters and the
committed tangential history).  Units: kgf/cm², cm."""
from __future__ import annotations

from pathlib import Path

from skfem_granular.io.results import HistoryWriter, clear_run_dir
from skfem_granular.io.vtk import SolutionWriter

__all__ = ["run_entry", "RunFiles"]


class RunFiles:
    """The files of one run under ``<out_dir>/<run.label>/`` (none without
    ``out_dir``), written as the run goes so an interrupted run keeps what
    it computed: ``history.csv`` (``columns``, ``units``: the sidecar) and,
    with ``[output] vtu``, the PVD series of ``basis`` at the path's clock.
    A previous run's files there are removed first (``clear_run_dir``).

    ``vtu_fields(solver)``: the cell data of a VTU file; ``row0(sigma0)``:
    the history row of the consolidated state (step 0), written once per run
    when the solver reports it (:attr:`on_isotropic`); ``progress(label,
    row)``: called at every step."""

    def __init__(self, run, out_dir, basis, columns, units, clock, vtu_fields, row0, progress=None):
        self.label, self.clock, self.vtu_fields, self.row0 = run.label, clock, vtu_fields, row0
        self.progress = progress
        self.rdir = self.writer = self.pvd = None
        self._started = False
        if out_dir is not None:
            self.rdir = Path(out_dir) / run.label
            self.rdir.mkdir(parents=True, exist_ok=True)
            clear_run_dir(self.rdir, basename="solution")      # a rerun replaces its files, keeps others
            self.writer = HistoryWriter(self.rdir / "history.csv", columns=columns, units=units)
            if run.output.vtu:
                self.pvd = SolutionWriter(self.rdir, basis, basename="solution", every=run.output.every)

    def write(self, row, solver):
        if self.writer is not None:
            self.writer.write(row)
        if self.pvd is not None:
            self.pvd.write(row["step"], self.clock(row), lambda: self.vtu_fields(solver), solver.u)

    def on_step(self, row, solver):
        self.write(row, solver)
        if self.progress is not None:
            self.progress(self.label, row)

    def attach(self, solver):
        """Write step 0 when ``solver`` sets the consolidated state (once per
        run, even if a path sets it again); nothing without files."""
        if self.rdir is None:
            return

        def on_isotropic(sigma0):
            if self._started:
                return
            self._started = True
            self.write(self.row0(sigma0), solver)
        solver.on_isotropic = on_isotropic

    def close(self):
        if self.writer is not None:
            self.writer.close()
        if self.pvd is not None:
            self.pvd.close()


def run_entry(run, ctx, res, status, reason, wall):
    """The fields of a run's summary entry that every run has, 2-D or 3-D:
    its parameters, outcome, failure record, the solver's counters and the
    committed tangential history (``ctx``: the run's PathContext)."""
    solver, mm = ctx.solver, ctx.mesh
    return dict(label=run.label, status=status, reason=reason, parameters=run.to_dict(), failure=res.failure,
                wall_time_s=wall,
                steps=res.steps, newton_iterations=res.newton_iterations, cut_steps=res.cut_steps,
                line_search_cuts=res.line_search_cuts, linear_solver=solver.linear_solver,
                # the linear solver's counters over the run: factorisations, solves, Krylov
                # iterations; for "amg" hierarchy builds, direct fallbacks, LU-preconditioned solves
                linear_stats=dict(solver.linear.stats),
                # stick–slip corners (fe.newton): iterations in which some point changed
                # state, steps solved with the regularised cap and its largest error, those
                # of them polished to the report's cap and those that needed the continuation
                corner_iterations=res.corner_iterations, corner_retries=res.corner_retries,
                retry_failed_iterations=res.retry_failed_iterations, cap_error=res.cap_error,
                retries_polished=res.retries_polished, retries_continued=res.retries_continued,
                # steps accepted at the cells' residual floor (a 3-D cell's fallbacks bound
                # how far the residual can fall, fe.newton.FLOOR_MAX) and the largest floor
                floor_steps=res.floor_steps, residual_floor=res.residual_floor,
                # strain-controlled steps without quasi-static continuation, completed as
                # stick–slip events (fe.slip_events): count, substeps, largest stress drop
                slip_events=res.slip_events, relaxation_substeps=res.relaxation_substeps,
                slip_event_drop=res.slip_event_drop,
                max_residual=res.max_residual, message=res.message, n_elements=mm.n_elements,
                element_first_slip=res.element_first_slip.tolist() if res.element_first_slip is not None else None,
                newton_residuals=res.residual_log,
                # the attempts that failed and were cut (their iterations are not in
                # newton_iterations): step tried, its size, iterations, residuals, reason
                failed_iterations=res.failed_iterations, failed_solves=res.failed_solves,
                # tangential history of the committed state: groups per
                # contact, merges and the merge error (relative, in δ)
                history=solver.material.history(),
                # a cell with a point solve of its own (the 3-D sc array): its
                # fallbacks in the committed states and their error bounds
                point_solve=point_solve_report(solver.material))


def point_solve_report(cell):
    """The cell's ``point_solve_report()`` (the optional member of the cell
    protocol, :mod:`skfem_granular.fe.cells.protocol`), or None for a cell
    without one."""
    report = getattr(cell, "point_solve_report", None)
    return report() if callable(report) else None
