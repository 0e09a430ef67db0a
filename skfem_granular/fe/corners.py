"""Stick–slip corners of the aggregate's response inside one Newton solve
(report Chapter 8: failure; the element law of §7.2, Eqs. 18–21).

A quadrature point of the sc-array cell is in one of a few *states*: both
contacts sticking, the weak contact in gross slip (T = ±f N_weak: dT/dγ12 = 0,
dT/dN_weak = ±f), a contact open.  The response σ(ε) of a point is smooth
inside a state and only continuous across the boundary between two of them:
a point in gross slip that unloads has the elastic (sticking) stiffness, one
that keeps loading has none.  Past the peak of the aggregate a band of points
slides; with zero shear stiffness at all of them the tangent has mechanisms,
and Newton on the tangent of whichever state an iterate fell in can jump
between the two states and cycle.  :meth:`skfem_granular.fe.newton.Solver.newton`
then retries the step with a regularised cap (see there).

:class:`StateWatch` follows the states of the accepted iterates of one
Newton solve: ``corner_iterations`` counts the iterations in which some point
changed state, ``changes`` the points × iterations, ``cycling`` the points
that changed at least twice.  States come from the cell's trial ``fields``:
``slip`` (0, or the sign of gross slip) and ``open_A`` / ``open_B`` where the
cell has them (the sc array); a cell without ``slip`` (linear elastic) has
one state and no corners.
"""
from __future__ import annotations

import numpy as np

__all__ = ["StateWatch", "state_codes"]


def state_codes(cell, which="trial"):
    """Integer state per point (n_el, n_qp) of a cell's trial (or committed)
    state: slip sign (−1, 0, 1) + 4·open_A + 8·open_B; None for a cell
    without a ``slip`` field (one state, no corners)."""
    f = cell.fields(which)
    if "slip" not in f:
        return None
    code = np.asarray(f["slip"]).astype(np.int64)
    if "open_A" in f:
        code = code + 4 * np.asarray(f["open_A"], dtype=np.int64) + 8 * np.asarray(f["open_B"], dtype=np.int64)
    return code


class StateWatch:
    """State changes of one Newton solve, from the codes of its start
    (:func:`state_codes`; None: a cell without states)."""

    def __init__(self, codes):
        self.codes = None if codes is None else codes.copy()
        self.count = None if codes is None else np.zeros(codes.shape, dtype=np.int64)
        self.changes = 0
        self.corner_iterations = 0

    def update(self, codes):
        """The codes of the next accepted iterate; returns how many points
        changed state."""
        if codes is None or self.codes is None:
            return 0
        changed = codes != self.codes
        n = int(np.count_nonzero(changed))
        if n:
            self.count[changed] += 1
            self.changes += n
            self.corner_iterations += 1
            self.codes = codes.copy()
        return n

    @property
    def cycling(self):
        """Points that changed state at least twice."""
        return 0 if self.count is None else int(np.count_nonzero(self.count >= 2))
