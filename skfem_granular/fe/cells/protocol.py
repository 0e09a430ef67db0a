"""The cell-law protocol: what the FE core asks of the material at the
quadrature points (report Chapter 7).

A *cell* is the constitutive law of every quadrature point of a set of
elements — the role of an MGIS behaviour or an OpenSees nDMaterial, batched
over the whole mesh.  The core (:mod:`skfem_granular.fe.assembly`,
:class:`skfem_granular.fe.newton.Solver`) knows nothing else about it, so a
medium of different cell kinds on different elements
(:class:`~skfem_granular.fe.cells.mixed.MixedCell`) needs no change to the core.

Conventions at the boundary of a cell (those of the FE core):

* tension positive; units kgf/cm²;
* Voigt vectors of n_v = d(d+1)/2 components in the order of
  :mod:`skfem_granular.fe.voigt` (2-D: xx, yy, xy; 3-D: xx, yy, zz, yz, xz,
  xy), engineering shear γ in strains, tensor shear in stresses;
* per-point arrays are shaped (…, n_el, n_qp): strain and stress
  (n_v, n_el, n_qp), the tangent D (n_v, n_v, n_el, n_qp) with
  D[a, b] = ∂σ_a/∂ε_b.

State discipline (MFront/MGIS): a cell keeps a *committed* state and at most
one *trial* state.  :meth:`Cell.integrate` computes a trial from the committed
state and a total strain (calling it again replaces the trial);
:meth:`Cell.commit` accepts the trial; :meth:`Cell.revert` throws it away —
a failed Newton iteration or a cut step never touches committed history.
:meth:`Cell.integrate` raises RuntimeError when the law cannot be integrated
at that strain (the solver then reverts and cuts the step).

Optional member: a cell whose points are solved by an iteration of their own
with fallbacks (the 3-D sc array) may define ``point_solve_report() -> dict``,
what those fallbacks did in its committed states and their error bounds;
the run's summary.json carries it as ``point_solve`` (None without it);
and ``stress_error() -> ndarray`` (n_v, n_el, n_qp), a bound (kgf/cm², every
component) on the error of the last integrate's stress where it is not a
smooth function of the strain, from which the Newton solver takes the
residual floor it may converge at (:data:`skfem_granular.fe.newton.FLOOR_MAX`).
A cell with a regularised Coulomb cap (the 2-D sc array) has
``cap_regularisation`` (an attribute, ε_c, 0 for the report's law) and
``cap_error(which)``, used by the corner retry of
:class:`skfem_granular.fe.newton.Solver`; with ``snapshot()`` (a copy of
the committed state) and ``restore(snapshot)`` it also takes part in the
stick–slip events of :mod:`skfem_granular.fe.slip_events`.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

#: Keys of :meth:`Cell.history` and how a composite of cells combines them
#: ("max" over parts, "sum", or "mean" weighted by the parts' point counts).
HISTORY_KEYS = {
    "groups_max": "max",
    "groups_mean": "mean",
    "merges": "sum",
    "merge_error": "max",
    "merge_error_single": "max",
}


def empty_history():
    """The history of a cell without bounded history: every counter zero."""
    return dict(groups_max=0, groups_mean=0.0, merges=0, merge_error=0.0, merge_error_single=0.0)


@runtime_checkable
class Cell(Protocol):
    """The constitutive law at every quadrature point of n_el elements.

    Attributes
    ----------
    n_voigt : int
        Voigt components n_v of strain and stress (3 in 2-D, 6 in 3-D).
    n_el, n_qp : int
        Elements and quadrature points per element.
    initial_strain : float
        FE normal strain (negative) of the isotropic start set by
        :meth:`set_isotropic` (εxx = εyy (= εzz)).
    """

    n_voigt: int
    n_el: int
    n_qp: int
    initial_strain: float

    def set_isotropic(self, sigma0: float) -> np.ndarray:
        """Set the committed state exactly at the isotropic consolidation
        stress σ0 > 0 (kgf/cm², compression positive), clearing any trial and
        history.  Returns the FE strain (n_v, n_el, n_qp) of that state."""
        ...

    def integrate(self, strain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Trial state from the committed one at the total FE strain
        (n_v, n_el, n_qp).  Returns (stress (n_v, n_el, n_qp),
        consistent tangent D (n_v, n_v, n_el, n_qp)), FE signs."""
        ...

    def commit(self) -> None:
        """Accept the trial state (RuntimeError if there is none)."""
        ...

    def revert(self) -> None:
        """Throw the trial state away (no-op without one)."""
        ...

    def fields(self, which: str = "committed") -> dict:
        """Per-point arrays of the committed (``which="trial"``: trial)
        state by name, each (…, n_el, n_qp): at least ``strain`` and
        ``stress`` (n_v, n_el, n_qp); cells add their own."""
        ...

    def history(self, which: str = "committed") -> dict:
        """Bounded-history counters of the state, the keys of
        :data:`HISTORY_KEYS` (zeros, :func:`empty_history`, for a cell
        without such history)."""
        ...
