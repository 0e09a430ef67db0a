"""Stick–slip events: a strain-controlled step of the aggregate that has no
quasi-static continuation of the report's law, completed by relaxation at
the prescribed strain to an exact equilibrium (report Chapter 8, the
Coulomb cap of §7.2, Eqs. 18–21).

Where the aggregate slides, the cap T = ±f N_weak couples the shear a point
can carry to its normal force, a non-associated law: the incremental problem
need not have a solution.  At such a state plain Newton fails for every step
size Δγ in the direction of the leg with a residual ∝ Δγ (and so does
stress control for every Δτ that raises |τ|), while the reverse step — elastic
unloading — converges: the quasi-static path ends there.  A stiff testing
machine shows it as a sudden stress drop at (nearly) fixed strain; the
elastic energy released is dissipated by sliding.

A regularised equilibrium accepted with its cap error (the corner retry of
:class:`skfem_granular.fe.newton.Solver` when its polish fails) is no
equilibrium of the report's law either: the overstress ε_c k_el e rides on
the slip e of the step and is gone when the state is integrated again at
its own strain, and from such a state no step of either law need converge.
So both are relaxed here: a step that fails below the stepping's
``min_step`` (:meth:`skfem_granular.fe.stepping.StrainControl.relax`) and,
in the corner retry, a strain-controlled step whose polish fails
(``Solver.relax_unpolished``, default).

:func:`relax_step` computes that drop.  From the step's start it takes
*relaxation substeps* at the step's target strain: each is an equilibrium
with the regularised cap ε_c (``T = ±(f N_weak + ε_c k_el e)``, e the slip
of the substep; :class:`skfem_granular.fe.cells.sc_array.ArrayElementMaterial`),
and is committed, so the cap's excess ε_c k_el e acts as a viscous overstress
on the slip rate of a pseudo-time and relaxes from substep to substep.
Once the slip of a substep falls (the event arrests: its cap error — the
largest ε_c k_el e/(f N_weak) — is below the previous substep's), and every
:data:`EXACT_EVERY` substeps, plain Newton (the report's cap) is tried from
the committed substep at the same target; the first that converges is the
step's solution, an equilibrium of the report's law to the Newton tolerance
(cap error 0).  The substeps in between are not equilibria of that law and
are not recorded as steps; the history shows the event as the one step
it completes (below ``min_step`` a step at nearly the same strain, with
the stress dropped).  ε_c adapts in :data:`RELAX_EPS_RANGE`.  If no exact
equilibrium is found within :data:`RELAX_SUBSTEPS` substeps, or a substep
does not converge at the largest ε_c, the
cells and the displacement are restored to the step's start (the cell's
``snapshot`` / ``restore``) and the step fails as before.

Only cells with a regularised cap (``cap_regularisation``, ``cap_error``)
and ``snapshot`` / ``restore`` take part (the 2-D sc array); under stress
control a step without continuation is the limit load and is not relaxed.
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe.newton import LinearConstraint, NewtonFailure

__all__ = ["relax_step", "can_relax", "RELAX_EPS_C", "RELAX_EPS_RANGE", "EASY_ITERATIONS", "RELAX_SUBSTEPS",
           "EXACT_EVERY"]

#: ε_c of the relaxation substeps (dimensionless, relative to the virgin
#: series stiffness): the first substep's, and the range it adapts in — a
#: substep that converges in at most :data:`EASY_ITERATIONS` Newton
#: iterations halves it (a smaller overstress lets the slip run faster: fewer
#: substeps), one that does not converge is retried with it four times
#: larger; the largest is that of the corner retry's continuation
#: (:data:`skfem_granular.fe.newton.CAP_CONTINUATION`).
RELAX_EPS_C = 0.03
RELAX_EPS_RANGE = (0.01, 0.1)
EASY_ITERATIONS = 5

#: Largest number of relaxation substeps of one event.
RELAX_SUBSTEPS = 200

#: Plain Newton is tried at least every this many substeps (and whenever
#: the slip of a substep has fallen).
EXACT_EVERY = 4


def can_relax(cell):
    """Whether ``cell`` has what the relaxation needs: a regularised cap
    and snapshot / restore of its committed state."""
    return all(hasattr(cell, k) for k in ("cap_regularisation", "cap_error", "snapshot", "restore"))


def relax_step(solver, f0, g, lam, constraint, line_search, eps_c=RELAX_EPS_C, eps_range=RELAX_EPS_RANGE,
               max_substeps=RELAX_SUBSTEPS):
    """The stick–slip event of a strain-controlled step whose plain Newton
    and corner retry failed (module docstring): relaxation substeps at the
    target of ``constraint`` (a :class:`~skfem_granular.fe.newton.LinearConstraint`)
    with the cap regularised by ε_c (from ``eps_c``, adapted in
    ``eps_range``), committed one by one, until plain Newton converges.

    Returns the record of that last solve (:meth:`Solver.newton`'s keys; a
    trial state the caller commits), with ``relaxation_substeps`` the
    substeps taken and ``failed_iterations`` the Newton iterations of the
    substeps and of the solves that failed; raises NewtonFailure with the
    cells and ``solver.u`` restored to the step's start."""
    mat = solver.material
    if not can_relax(mat):
        raise NewtonFailure(f"{type(mat).__name__} has no regularised cap with snapshot/restore: no relaxation")
    if not isinstance(constraint, LinearConstraint):
        raise NewtonFailure("relaxation needs a prescribed strain (a LinearConstraint)")
    lo, hi = (float(x) for x in eps_range)
    if not (0.0 < lo <= eps_c <= hi <= 0.1):
        raise ValueError(f"need 0 < eps_range[0] <= eps_c <= eps_range[1] <= 0.1, got {eps_c!r}, {eps_range!r}")
    snap, u0 = mat.snapshot(), solver.u.copy()
    spent, corners = 0, 0
    lam_k, prev, ce = lam, np.inf, np.inf
    k, tried = 0, True
    try:
        while True:
            if not tried and (ce < prev or k % EXACT_EVERY == 0):
                try:
                    rec = solver._solve(f0, g, lam_k, constraint, line_search, None, solver.max_iterations,
                                        stall=True)
                except NewtonFailure as exc:
                    spent += exc.iterations
                    corners += exc.corner_iterations
                else:
                    rec["relaxation_substeps"] = k
                    rec["failed_iterations"] = spent
                    rec["corner_iterations"] += corners
                    return rec
            tried = True
            if k == max_substeps:
                raise NewtonFailure(f"no equilibrium of the report's cap after {max_substeps} relaxation "
                                    f"substeps (last ε_c = {eps_c:g})", iterations=spent, corner_iterations=corners)
            try:
                rec = solver._regularised(eps_c, f0, g, lam_k, constraint, line_search, None)
            except NewtonFailure as exc:
                spent += exc.iterations
                corners += exc.corner_iterations
                if eps_c >= hi:
                    raise NewtonFailure(f"relaxation substep {k + 1} did not converge at ε_c = {eps_c:g}: {exc}",
                                        iterations=spent, corner_iterations=corners) from None
                eps_c = min(hi, 4.0 * eps_c)
                continue
            spent += rec["iterations"]
            corners += rec["corner_iterations"]
            solver.u_trial = rec["u"]
            solver.commit()
            k, tried = k + 1, False
            lam_k = rec["lam"]
            prev, ce = ce, rec["cap_error"]
            if rec["iterations"] <= EASY_ITERATIONS:
                eps_c = max(lo, 0.5 * eps_c)
    except NewtonFailure as exc:
        mat.revert()
        mat.restore(snap)
        solver.u = u0
        solver.u_trial = None
        exc.iterations = spent
        raise
