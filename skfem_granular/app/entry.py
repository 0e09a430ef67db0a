"""The summary entry every run has (2-D and 3-D runs alike,
:mod:`skfem_granular.app.run`, :mod:`skfem_granular.app.run3d`): the run's
parameters, outcome and failure record, the solver's counters and the
committed tangential history.  Units: kgf/cm², cm."""
from __future__ import annotations

__all__ = ["run_entry"]


def run_entry(run, ctx, res, status, reason, wall):
    """The fields of a run's summary entry that every run has, 2-D or 3-D:
    its parameters, outcome, failure record, the solver's counters and the
    committed tangential history (``ctx``: the run's PathContext)."""
    solver, mm = ctx.solver, ctx.mesh
    return dict(label=run.label, status=status, reason=reason, parameters=run.to_dict(), failure=res.failure,
                wall_time_s=wall,
                steps=res.steps, newton_iterations=res.newton_iterations, cut_steps=res.cut_steps,
                line_search_cuts=res.line_search_cuts, linear_solver=solver.linear_solver,
                # stick–slip corners (fe.newton): iterations in which some point changed
                # state, steps solved with the regularised cap and its largest error
                corner_iterations=res.corner_iterations, corner_retries=res.corner_retries,
                retry_failed_iterations=res.retry_failed_iterations, cap_error=res.cap_error,
                max_residual=res.max_residual, message=res.message, n_elements=mm.n_elements,
                element_first_slip=res.element_first_slip.tolist() if res.element_first_slip is not None else None,
                newton_residuals=res.residual_log,
                # tangential history of the committed state: groups per
                # contact, merges and the merge error (relative, in δ)
                history=solver.material.history())
