"""Static equilibrium of the aggregate and the one Newton–Raphson loop that
finds it, under every control (report Chapters 7–8).

The discrete problem (:class:`Solver`): internal force f_int(u) = ∫ Bᵀσ(ε(u)) dx
from the cells (:mod:`skfem_granular.fe.cells`, the cell protocol), the
applied load f(λ) = f0 + λ g (boundary tractions of the macroscopic FE
stress σ⁰(λ) = σ⁰_base + λ Δσ⁰), and the statically determinate supports.
One Newton loop (:meth:`Solver.newton`) serves every control; what is
prescribed is a *constraint* object that closes the system:

* :class:`LoadControl` — λ given (stress control): Δu = K⁻¹(−r);
* :class:`LinearConstraint` — cᵀu = target with λ unknown (strain control:
  c measures γ = ε1 − ε2 of the mean strain): the bordered system
  [K −g; cᵀ 0][Δu; Δλ] = −[r; h] with one factorisation of K and the two
  columns a = K⁻¹(−r), b = K⁻¹g: Δλ = −(h + cᵀa)/(cᵀb), Δu = a + Δλ b;
* :class:`ArcLength` — Crisfield's cylindrical arc length ‖u − u_c‖ = Δs on
  the free DOFs, λ unknown (the root keeping the increment closest to the
  previous one; the predictor's sign follows the previous increment).

Each iteration: strain of the iterate → the cells' stress and consistent
tangent (``integrate``) → residual r = f_int − f(λ) → tangent K_ff assembled
into its fixed CSR pattern → one factorisation by the run's linear solver
(:class:`~skfem_granular.fe.linear_solve.LinearSolver`, whatever its name) →
the constraint's increment → optionally a backtracking line search on the
merit max(‖r‖/‖f‖, h_rel) → the next iterate; a trial iterate the cells
cannot integrate (a point solve that does not converge) or with a
non-finite residual is halved as a rising merit is, also on the first
iteration (the halvings count as ``line_search_cuts``).  Converged: ‖r‖/‖f‖ < tol and
h_rel < tol after at least one iteration (and, under load control, a
relative increment below ``tol_u`` or ‖r‖/‖f‖ < 10⁻³ tol).  A cell that
states a bound on the error of its stress (``stress_error()``, the optional
member of the cell protocol: the 3-D sc array's points taken at a backward
error or on a band's edge, whose stress is not a smooth function of the
strain) sets a residual floor, floor = ‖∫|B|ᵀ s dx‖/‖f‖ on the free DOFs:
once an iteration no longer divides the residual by 10, ‖r‖/‖f‖ below
min(floor, :data:`FLOOR_MAX`) is converged too (and tol_u is raised to the
same), the iterate then being an equilibrium of the error-free law to
within residual + floor; the record carries ``floor`` and ``at_floor``
(1 when the residual was above tol).  A failed
integration (of the start, or of the last trial of a line search), a
non-finite residual there, a singular tangent, divergence or the
iteration cap raise :class:`NewtonFailure` with the cells reverted to their
committed state; success leaves a trial state that the caller commits or
reverts (integrate / commit / revert of the cell protocol).

Stick–slip corners (:mod:`skfem_granular.fe.corners`): every iteration
records which quadrature points changed state (stick / gross slip / open);
``corner_iterations`` counts the iterations in which some did.  A step whose
plain Newton solve does not converge (iteration cap, stall, divergence) is
solved again from the same start with the Coulomb cap of the cells
regularised (``Solver.cap_regularisation``: ε_c = 1e-3, then 1e-2; in gross slip
T = ±(f N_weak + ε_c k_el e), e the excess slip, k_el the virgin series
stiffness; :mod:`skfem_granular.fe.cells.sc_array`): sliding points keep a
small shear stiffness, which removes the zero-stiffness mechanisms of a
sliding band on which Newton cycles.  The regularised equilibrium is
accepted when its cap error — the largest ε_c k_el e / (f N_weak) over the
points — is at most ``cap_error_max``; the record carries it (``cap_error``).
Under strain and arc-length control, when no ε_c of the list gives such an
equilibrium, the retry continues in ε_c (``Solver.cap_continuation``): a
larger ε_c (3e-2, then 0.1) from the step's start, or the smallest ε_c that
converged above the bound, then ε_c lowered step by step (by at most
:data:`CAP_STEP_DOWN`, aiming at 0.9 × the bound since the cap error is
nearly ∝ ε_c; a failed step is retried shorter), each solve started from the
previous regularised equilibrium, until the cap error is within the bound.
Every retried step is then polished: plain Newton from the regularised
equilibrium (:meth:`Solver._polish`).  When it converges the step is an
equilibrium of the report's cap (cap error 0, ``polished``); when it does
not, under strain control the step is relaxed at its strain to an
equilibrium of the report's cap (a stick–slip event,
:mod:`skfem_granular.fe.slip_events`; ``polished`` too, and
``relaxation_substeps`` > 0), and only where that fails — and under
arc-length control — the regularised equilibrium is
kept with its cap error (≤ the bound); under stress control (the load
prescribed, its limit the output) the step fails, so limit loads are never
raised by the regularisation (nor is the continuation used there: it would
move the limit of the default scene).
A strain-controlled step that fails even below the stepping's ``min_step``
has no quasi-static continuation of the report's law; the stepping
completes it as a stick–slip event (:mod:`skfem_granular.fe.slip_events`,
relaxation at the step's strain to an exact equilibrium).

Signs: tension positive (FE convention).  Units kgf/cm², cm.
"""
from __future__ import annotations

import time

import numpy as np

from skfem_granular.fe.assembly import (Assembler, dof_components, support_dofs, traction_vectors,
                                        uniform_strain_displacement)
from skfem_granular.fe.corners import StateWatch, state_codes
from skfem_granular.fe.linear_solve import LinearSolver, SingularTangent

__all__ = ["NewtonFailure", "Solver", "LoadControl", "LinearConstraint", "ArcLength", "LINE_SEARCH_CUTS",
           "CAP_REGULARISATION", "CAP_ERROR_MAX", "CORNER_RETRY_ITERATIONS", "CAP_CONTINUATION", "CAP_STEP_DOWN",
           "CAP_STEP_DOWN_MIN", "CAP_STEP_DOWN_LEVELS", "FLOOR_MAX", "STALL_FACTOR", "PROGRESS_WINDOW",
           "PROGRESS_FACTOR"]

#: Halvings of a Newton increment that does not lower the merit (stress,
#: strain and arc-length control); the last trial is taken.
LINE_SEARCH_CUTS = 4

#: A Newton loop under load control (stress control, with or without line
#: search) or without line search stalls when the best residual of its last
#: ``stall_window`` iterations is not below this fraction of the best one
#: before them: the step fails there instead of at the iteration cap (under
#: strain and arc-length control the line search can still break a cycle
#: through the constraint, and no stall is declared).
STALL_FACTOR = 0.5

#: Under strain and arc-length control (line search on, no stall test) a
#: Newton loop fails once the best residual of its last ``PROGRESS_WINDOW``
#: iterations is not below ``PROGRESS_FACTOR`` × the best before them: a loop
#: that cycles (the regularised cap's solves at a stick–slip corner repeat a
#: period of 3–5 iterates to 6 digits) or wanders makes no progress, and at the
#: rate a loop needs to reach ``tol`` within its cap (10⁻⁶ in 60: 0.79 a step)
#: ten iterations divide the residual by 10, not by 1.1.
PROGRESS_WINDOW = 10
PROGRESS_FACTOR = 0.9

#: The largest residual floor a Newton solve may be accepted at (relative,
#: as ``tol``): a cell with a ``stress_error()`` (the 3-D sc array, whose
#: fallback points are taken at a backward error or on a band's edge) bounds
#: how far the residual can fall at an iterate; a solve is converged when
#: ‖r‖/‖f‖ is below max(tol, min(floor, FLOOR_MAX)) once an iteration no longer
#: divides the residual by 10, floor = ‖∫|B|ᵀ s dx‖/‖f‖
#: on the free DOFs (s: that bound), and its record carries the floor.
FLOOR_MAX = 1e-6

#: Regularisations ε_c of the Coulomb cap tried in turn by the corner retry
#: of a step: the shear stiffness of a point in gross slip, relative to its
#: virgin series stiffness (dimensionless).
CAP_REGULARISATION = (1e-3, 1e-2)

#: Largest cap error (ε_c k_el e / (f N_weak), relative to the cap) of an
#: accepted regularised step; a larger one is a failed step.
CAP_ERROR_MAX = 1e-3

#: The corner retry may take this many times ``max_iterations``.
CORNER_RETRY_ITERATIONS = 2

#: Continuation in ε_c of the corner retry: when no ε_c of
#: :data:`CAP_REGULARISATION` gives an equilibrium within the cap error
#: bound, these larger ε_c are tried from the step's start until one
#: converges (dimensionless, each in (0, 0.1]) …
CAP_CONTINUATION = (3e-2, 1e-1)

#: … and ε_c is then lowered, each solve from the previous regularised
#: equilibrium, until the cap error is within the bound: to the ε_c at which
#: the cap error (nearly ∝ ε_c) would be 0.9 × the bound, but by at most this
#: factor; a step that fails is retried from the same equilibrium with the
#: square root of its factor …
CAP_STEP_DOWN = 3.0

#: … down to this factor …
CAP_STEP_DOWN_MIN = 1.1

#: … in at most this many solves.
CAP_STEP_DOWN_LEVELS = 8


class NewtonFailure(RuntimeError):
    """A load step whose Newton iteration did not converge.  ``retryable``:
    it ran out of iterations, stalled or diverged (not a failed
    integration or a singular tangent); ``iterations``, ``corner_iterations``:
    what the failed solve spent (a corner retry's: all its attempts');
    ``residuals``: the merit of its start and of every iteration (a corner
    retry's: of its first, plain, attempt; empty when it failed before its
    first iteration)."""

    def __init__(self, message, retryable=False, iterations=0, corner_iterations=0, residuals=()):
        super().__init__(message)
        self.retryable = retryable
        self.iterations = iterations
        self.corner_iterations = corner_iterations
        self.residuals = list(residuals)


class _Infeasible(NewtonFailure):
    """An iterate the cells cannot integrate, or a non-finite residual: the
    line search backtracks from it (:meth:`Solver._solve`)."""


# ------------------------------------------------------------ constraints
class LoadControl:
    """λ prescribed (stress control): the increment is K⁻¹(−r); convergence
    also asks for a small relative displacement increment."""

    needs_small_increment = True
    #: the prescribed load's limit is the output: a step is accepted only as
    #: an equilibrium of the report's Coulomb cap (the corner retry's
    #: regularised solution is polished, :meth:`Solver._polish`)
    exact_limit = True

    def residual(self, u_free, Du):
        return 0.0, 0.0

    def increment(self, linear, r, h, g, Du, it, rtol):
        return linear.solve(-r, rtol=rtol), 0.0


class LinearConstraint:
    """cᵀu = target with λ unknown; h_rel = |cᵀu − target| / max(|target|,
    scale) (``scale``: the constraint's natural size, σ0/G_max for γ)."""

    needs_small_increment = False
    exact_limit = False          # λ is an unknown: a regularised step carries its cap error

    def __init__(self, c, target, scale=1e-300):
        self.c = c
        self.target = float(target)
        self.scale = float(scale)

    def residual(self, u_free, Du):
        h = float(self.c @ u_free) - self.target
        return h, abs(h) / max(abs(self.target), self.scale)

    def increment(self, linear, r, h, g, Du, it, rtol):
        a, b = _two_columns(linear, r, g, rtol)
        cb = float(self.c @ b)
        if not np.isfinite(cb) or cb == 0.0:
            raise NewtonFailure("bordered system singular (cᵀK⁻¹g = 0)")
        dlam = -(h + float(self.c @ a)) / cb
        return a + dlam * b, dlam


class ArcLength:
    """‖u − u_c‖ = ds on the free DOFs (Crisfield's cylindrical form, no
    load term), λ unknown; ``du_prev`` orients the predictor."""

    needs_small_increment = False
    exact_limit = False          # λ is an unknown: a regularised step carries its cap error

    def __init__(self, ds, du_prev=None):
        self.ds = float(ds)
        self.du_prev = du_prev

    def residual(self, u_free, Du):
        return 0.0, abs(float(np.linalg.norm(Du)) - self.ds) / self.ds

    def increment(self, linear, r, h, g, Du, it, rtol):
        a, b = _two_columns(linear, r, g, rtol)
        ds = self.ds
        if it == 0:
            # predictor: δλ = ±ds/‖b‖, the sign keeping the direction of the previous increment
            s = -1.0 if (self.du_prev is not None and float(b @ self.du_prev) < 0) else 1.0
            dl = s * ds / max(np.linalg.norm(b), 1e-300)
            return a + dl * b, dl
        q = Du + a
        A2, A1, A0 = b @ b, 2 * (q @ b), q @ q - ds * ds
        disc = A1 * A1 - 4 * A2 * A0
        if disc < 0:
            raise NewtonFailure("arc length: no real root (cut the step)")
        roots = [(-A1 + np.sqrt(disc)) / (2 * A2), (-A1 - np.sqrt(disc)) / (2 * A2)]
        best = max(roots, key=lambda x: float((q + x * b) @ Du))
        return a + best * b, best


def _chained(prev, rec):
    """The record of a regularised solve ``rec`` started from the
    regularised equilibrium ``prev`` (continuation in ε_c): the iterations,
    corner iterations and line-search cuts of both."""
    for k in ("iterations", "corner_iterations", "line_search_cuts"):
        rec[k] += prev[k]
    return rec


def _two_columns(linear, r, g, rtol):
    """a = K⁻¹(−r), b = K⁻¹g from the factorisation already taken."""
    ab = linear.solve(np.column_stack([-r, g]), rtol=rtol)
    a, b = ab[:, 0], ab[:, 1]
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise NewtonFailure("bordered system singular (non-finite K⁻¹g)")
    return a, b


# ---------------------------------------------------------------- problem
class Solver:
    """Static equilibrium of the aggregate under boundary tractions.

    Holds the committed displacement ``u``; :meth:`newton` runs the one
    Newton loop for a load f(λ) = f0 + λ g and a constraint and, on success,
    leaves a trial state that the caller commits (:meth:`commit`) or throws
    away (:meth:`revert`).  :meth:`solve_step` is stress control (λ = 0,
    f0 = the load of the given FE stress).

    ``material`` is any cell of the cell protocol (n_voigt, set_isotropic,
    integrate, commit, revert, fields, history); the dimension and the
    Voigt size follow from the basis.  ``linear_solver``: one of
    :data:`~skfem_granular.fe.linear_solve.LINEAR_SOLVERS`; an unknown name
    is a ValueError listing them; after construction ``linear_solver`` holds
    the solver actually used (e.g. "splu", "gmres+splu": what "auto"
    resolved to), reported in each run's summary.  ``stall_window``: a
    Newton loop under load control or without line search fails once the best residual of its
    last ``stall_window`` iterations is not below :data:`STALL_FACTOR` × the
    best before them, and under strain or arc-length control (line search,
    no stall test) once it makes no progress (:data:`PROGRESS_WINDOW`,
    :data:`PROGRESS_FACTOR`) (None: only divergence and ``max_iterations``
    end it).
    ``corner_retry``: solve a step whose plain Newton fails again with
    the regularised cap (module docstring), for cells that have one
    (attribute ``cap_regularisation``); ``cap_regularisation``: the ε_c tried
    in turn, each in (0, 0.1]; ``cap_error_max`` in (0, 0.1]: the largest
    accepted cap error; ``cap_continuation``: the larger ε_c (each in
    (0, 0.1]) from which the continuation in ε_c starts when none of
    ``cap_regularisation`` gives an equilibrium within the bound (empty: no
    continuation).  ``relax_unpolished``: under strain control, a retried
    step whose polish fails is relaxed at its strain to an equilibrium of the
    report's cap (:mod:`skfem_granular.fe.slip_events`) instead of being
    accepted with its cap error (kept only when the relaxation fails).
    """

    def __init__(self, basis, material, L, tol=1e-8, tol_u=1e-8, max_iterations=25,
                 linear_solver="auto", stall_window=5, corner_retry=True, cap_regularisation=CAP_REGULARISATION,
                 cap_error_max=CAP_ERROR_MAX, cap_continuation=CAP_CONTINUATION, floor_max=FLOOR_MAX,
                 relax_unpolished=True):
        self.asm = Assembler(basis)
        self.material = material
        self.L = float(L)
        self.F = traction_vectors(basis.mesh, basis.elem)
        fixed = support_dofs(basis, self.L)
        self.free = np.setdiff1d(np.arange(basis.N), fixed)
        self.linear = LinearSolver(linear_solver, n=self.free.size, coords=basis.doflocs[:, self.free],
                                   components=dof_components(basis)[self.free])
        self.linear_solver = self.linear.name       # what "auto" resolved to
        self.doflocs = basis.doflocs
        self.tol = float(tol)
        self.tol_u = float(tol_u)
        self.max_iterations = int(max_iterations)
        self.u = np.zeros(basis.N)
        self.u_trial = None
        self.last_tangent = None                    # K_ff of the last Newton iteration (stability monitors)
        self.timing = dict(iterations=0, seconds=0.0)
        if stall_window is not None and (isinstance(stall_window, bool) or not isinstance(stall_window, int)
                                         or stall_window < 1):
            raise ValueError(f"stall_window must be None or an integer >= 1, got {stall_window!r}")
        self.stall_window = stall_window
        if isinstance(floor_max, bool) or not isinstance(floor_max, (int, float)) or not 0.0 <= floor_max <= 1e-4:
            raise ValueError(f"floor_max must be a number in [0, 1e-4] (0: no residual floor), got {floor_max!r}")
        self.floor_max = float(floor_max)
        self.on_isotropic = None                    # callback(σ0) after set_isotropic (a run's step 0)
        regs = (cap_regularisation,) if isinstance(cap_regularisation, (int, float)) else tuple(cap_regularisation)
        cont = (cap_continuation,) if isinstance(cap_continuation, (int, float)) else tuple(cap_continuation)
        for name, v in ([("cap_regularisation", r) for r in regs] + [("cap_continuation", r) for r in cont]
                        + [("cap_error_max", cap_error_max)]):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0.0 < v <= 0.1):
                raise ValueError(f"{name} must be a number (or a sequence of numbers) in (0, 0.1], got {v!r}")
        if not regs:
            raise ValueError("cap_regularisation must name at least one ε_c in (0, 0.1]")
        self.corner_retry = bool(corner_retry)
        self.cap_regularisation = tuple(float(r) for r in regs)
        self.cap_error_max = float(cap_error_max)
        self.cap_continuation = tuple(float(r) for r in cont)
        self.relax_unpolished = bool(relax_unpolished)

    def set_isotropic(self, sigma0):
        """Exact initial state under isotropic compression σ0 (kgf/cm²):
        uniform strain, u = ε·x (corner at the origin stays put).  The state
        is committed; then ``on_isotropic(σ0)`` is called if set (the
        application writes a run's step 0 from it)."""
        eps = self.material.set_isotropic(sigma0)
        self.u = uniform_strain_displacement(self.asm.basis, eps[:, 0, 0])
        if self.on_isotropic is not None:
            self.on_isotropic(sigma0)
        return self.u

    def external(self, sig0):
        """Load vector of the FE stress σ⁰ in Voigt order (tension positive):
        Σ_k σ⁰_k F_k over the n_v unit-traction vectors."""
        return sum(s * F for s, F in zip(np.asarray(sig0, dtype=float), self.F))

    # ------------------------------------------------------------ Newton
    def solve_step(self, sig0, u0=None, line_search=0):
        """Stress control: Newton for the FE stress σ⁰ (``line_search``:
        halvings per iteration, as in :meth:`newton`).  Returns the record
        of :meth:`newton`; raises NewtonFailure when it does not converge."""
        return self.newton(self.external(sig0), None, 0.0, LoadControl(), line_search=line_search, u0=u0)

    def newton(self, f0, g, lam, constraint, line_search=0, u0=None):
        """The Newton loop: equilibrium under f(λ) = f0 + λ g closed by
        ``constraint`` (see the module docstring), from the committed state
        (or ``u0``) and the load factor ``lam``.  ``line_search``: halvings
        allowed per iteration (0: full steps).  Returns a record dict:
        lam, iterations, residuals (merit per iteration), du (relative
        increments), line_search_cuts, corner_iterations (iterations in which
        some point changed stick/slip/open state), corner_retries (0 or 1:
        solved by the regularised retry), cap_error (0 unless retried and
        not polished), eps_c (the ε_c of an accepted regularised solution, 0
        otherwise), polished (0 or 1: a retried step polished to an
        equilibrium of the report's cap), continued (0 or 1: the retry
        needed the continuation in ε_c), failed_iterations (of the attempts
        that did not lead to the accepted solution), linear (solver
        counters), u, D.  ``iterations`` are those of the solves that lead
        to the accepted solution (a retried step: the regularised solves of
        its continuation and the polish); a retried step's corner iterations
        include the failed attempts'."""
        try:
            return self._solve(f0, g, lam, constraint, line_search, u0, self.max_iterations)
        except NewtonFailure as exc:
            if not (exc.retryable and self.corner_retry and hasattr(self.material, "cap_regularisation")):
                raise
            first = exc
        return self._corner_retry(f0, g, lam, constraint, line_search, u0, first)

    def _regularised(self, eps_c, f0, g, lam, constraint, line_search, u0):
        """One solve with the cells' cap regularised by ``eps_c``, from ``u0``
        (None: the committed state) and ``lam``: its record with ``cap_error``
        and ``eps_c``, or NewtonFailure."""
        mat = self.material
        mat.cap_regularisation = eps_c
        try:
            rec = self._solve(f0, g, lam, constraint, line_search, u0, CORNER_RETRY_ITERATIONS * self.max_iterations)
            rec["cap_error"] = float(mat.cap_error("trial"))
        finally:
            mat.cap_regularisation = 0.0
        rec["eps_c"] = eps_c
        return rec

    def _corner_retry(self, f0, g, lam, constraint, line_search, u0, first):
        """The corner retry of a step whose plain Newton solve ``first``
        failed (module docstring): the ε_c of ``cap_regularisation`` in turn
        from the step's start, then — when none converges within the bound,
        under strain and arc-length control (λ an unknown) — the
        continuation in ε_c: the larger ε_c of ``cap_continuation`` from
        the start until one converges, then ε_c lowered by at most
        :data:`CAP_STEP_DOWN` at a time (shorter steps after a failed one),
        each solve from the previous regularised equilibrium, until the cap
        error is at most ``cap_error_max``.  The solution is then
        polished by plain Newton (:meth:`_polish`): an equilibrium of the
        report's cap (T = ±f N_weak in gross slip, §7.2, Eqs. 18–21; cap
        error 0) when that converges; otherwise, under
        stress control the step fails, under strain and arc-length control
        the regularised equilibrium is accepted with its cap error (≤ the
        bound)."""
        spent, corners, why = first.iterations, first.corner_iterations, []
        args = (f0, g, lam, constraint, line_search, u0)

        def failed(eps_c, exc):
            nonlocal spent, corners
            spent += exc.iterations
            corners += exc.corner_iterations
            why.append(f"ε_c = {eps_c:g}: {exc}")

        rec, over, continued = None, None, 0
        for eps_c in self.cap_regularisation:
            try:
                rec = self._regularised(eps_c, *args)
            except NewtonFailure as exc:
                failed(eps_c, exc)
                continue
            if rec["cap_error"] <= self.cap_error_max:
                if over is not None:              # not needed as a start: spent
                    spent += over["iterations"]
                    corners += over["corner_iterations"]
                    over = None
                break
            why.append(f"ε_c = {eps_c:g}: cap error {rec['cap_error']:.2e} > {self.cap_error_max:.0e}")
            if over is None:
                over = rec                # the continuation steps down from the smallest such ε_c
            else:
                spent += rec["iterations"]
                corners += rec["corner_iterations"]
            rec = None
        if rec is None and self.cap_continuation and not constraint.exact_limit:
            continued = 1
            rec = over
            for eps_c in self.cap_continuation if rec is None else ():
                try:
                    rec = self._regularised(eps_c, *args)
                    break
                except NewtonFailure as exc:
                    failed(eps_c, exc)
            factor = CAP_STEP_DOWN
            for _ in range(CAP_STEP_DOWN_LEVELS):
                if rec is None or rec["cap_error"] <= self.cap_error_max or factor < CAP_STEP_DOWN_MIN:
                    break
                # the cap error is nearly ∝ ε_c: aim at 0.9 × the bound, by at most ÷ factor
                eps_c = rec["eps_c"] * max(1.0 / factor, 0.9 * self.cap_error_max / rec["cap_error"])
                try:
                    nxt = self._regularised(eps_c, f0, g, rec["lam"], constraint, line_search, rec["u"])
                except NewtonFailure as exc:
                    failed(eps_c, exc)
                    factor = min(factor, rec["eps_c"] / eps_c) ** 0.5     # a shorter step from the same start
                    continue
                rec = _chained(rec, nxt)
        if rec is None:
            if over is not None:                  # not used as a start (no continuation): spent
                spent += over["iterations"]
                corners += over["corner_iterations"]
            self.material.revert()
            raise NewtonFailure(f"{first} (then with the regularised cap, {'; '.join(why)})", iterations=spent,
                                corner_iterations=corners, residuals=first.residuals)
        within = rec["cap_error"] <= self.cap_error_max
        try:
            out = self._polish(f0, g, constraint, line_search, rec)
            out["polished"] = 1
        except NewtonFailure as exc:
            if constraint.exact_limit or not within:
                raise NewtonFailure(f"{first} (then with the regularised cap, {'; '.join(why)}; a regularised "
                                    f"equilibrium at ε_c = {rec['eps_c']:g}, cap error {rec['cap_error']:.1e}, "
                                    f"but none of the report's cap from it: {exc})",
                                    iterations=spent + rec["iterations"] + exc.iterations,
                                    corner_iterations=corners + rec["corner_iterations"] + exc.corner_iterations,
                                    residuals=first.residuals) from None
            spent += exc.iterations
            corners += exc.corner_iterations
            out = self._relaxed(f0, g, lam, constraint, line_search, rec) if self.relax_unpolished else None
            if out is None:
                out = self._restore(rec)
            else:
                spent += rec["iterations"] + out["failed_iterations"]
                out["polished"] = 1
        out["failed_iterations"] = spent
        out["corner_iterations"] += corners
        out["corner_retries"] = 1
        out["continued"] = continued
        return out

    def _relaxed(self, f0, g, lam, constraint, line_search, rec):
        """A retried strain-controlled step whose regularised equilibrium
        ``rec`` the polish did not bring to the report's cap, relaxed at its
        strain to an equilibrium of that cap instead
        (:func:`skfem_granular.fe.slip_events.relax_step`, from the step's
        start): that record, or None (the cells back at the step's start)
        when the constraint is not a prescribed strain, the cells cannot
        relax or no exact equilibrium is found."""
        from skfem_granular.fe import slip_events          # it builds on this module
        try:       # relax_step itself refuses a constraint or a cell it cannot relax
            return slip_events.relax_step(self, f0, g, lam, constraint, line_search)
        except NewtonFailure:
            return None

    def _polish(self, f0, g, constraint, line_search, rec):
        """Plain Newton (the report's cap) from a regularised equilibrium
        ``rec``: the exact equilibrium it leads to (cap error 0), or
        NewtonFailure.  Where the load is prescribed (stress control:
        ``constraint.exact_limit``) its output is the limit load itself: a
        regularised cap carries up to ``cap_error_max`` more than the
        Coulomb cap, so accepting it would move the limit up by as much (an
        aligned medium reached 1.0009 f σ0 against the exact f σ0); there the
        regularised solution is only the start.  Under strain and arc-length
        control the polish ends at the stall test (it converges in a few
        iterations from a nearby equilibrium or not at all) and a failed
        polish leaves the regularised equilibrium (:meth:`_restore`)."""
        out = self._solve(f0, g, rec["lam"], constraint, line_search, rec["u"], self.max_iterations,
                          stall=True)
        out["iterations"] += rec["iterations"]
        out["corner_iterations"] += rec["corner_iterations"]
        out["line_search_cuts"] += rec["line_search_cuts"]
        return out

    def _restore(self, rec):
        """The trial state of the regularised equilibrium ``rec`` again after
        a failed polish (integrated from the committed state at its strain
        with its ε_c; the tangent of that state factored for the stability
        monitors)."""
        mat = self.material
        mat.cap_regularisation = rec["eps_c"]
        try:
            _, D = mat.integrate(self.asm.strain(rec["u"]))
        finally:
            mat.cap_regularisation = 0.0
        K = self.asm.stiffness(D, self.free)
        self.last_tangent = K
        self.linear.factor(K)
        self.u_trial = rec["u"]
        rec["D"] = D
        return rec

    def _solve(self, f0, g, lam, constraint, line_search, u0, max_iterations, stall=False):
        """One Newton solve of :meth:`newton` with at most ``max_iterations``
        (``stall``: the stall test under every control)."""
        fr = self.free
        mat = self.material
        gf = None if g is None else g[fr]
        scale_g = 0.0 if g is None else abs(lam) * np.linalg.norm(gf)
        fnorm = max(float(np.linalg.norm(f0[fr]) + scale_g), 1e-300)
        uc = self.u
        u = (uc if u0 is None else u0).copy()

        def evaluate(u, lam):
            # no revert here: a line search backtracks from an infeasible trial
            # with the cells' trial state (and a 3-D cell's kept fallbacks) intact
            try:
                sig, D = mat.integrate(self.asm.strain(u))
            except RuntimeError as exc:
                raise _Infeasible(f"material: {exc}") from None
            fi = self.asm.force(sig)
            r = (fi - f0 if g is None else fi - f0 - lam * g)[fr]
            rn = float(np.linalg.norm(r) / fnorm)
            h, hn = constraint.residual(u[fr], u[fr] - uc[fr])
            if not np.isfinite(rn):
                raise _Infeasible("residual is not finite")
            return r, rn, h, hn, D

        bound = getattr(mat, "stress_error", None)
        bound = bound if callable(bound) and self.floor_max > 0 else None

        def floor():
            # the residual floor of the last evaluated iterate (the current one)
            return float(np.linalg.norm(self.asm.force_bound(bound())[fr]) / fnorm)

        t0 = time.perf_counter()
        st0 = dict(self.linear.stats)
        try:
            r, rn, h, hn, D = evaluate(u, lam)
        except _Infeasible:
            mat.revert()
            raise
        watch = StateWatch(state_codes(mat))
        res = [max(rn, hn)]
        it = 0

        def fail(message):
            mat.revert()
            return NewtonFailure(message, retryable=True, iterations=it, corner_iterations=watch.corner_iterations,
                                 residuals=res)

        du_norms = []
        cuts = 0
        for it in range(max_iterations + 1):
            # the cells' floor (FLOOR_MAX): below it, once an iteration no
            # longer divides the residual by 10, the residual is not resolved
            fl = 0.0
            if bound is not None and it > 0 and rn < self.floor_max and rn > 0.1 * res[-2]:
                fl = min(floor(), self.floor_max)
            if rn < max(self.tol, fl) and hn < self.tol and (it > 0 or rn == 0.0):
                small = (not constraint.needs_small_increment or not du_norms
                         or du_norms[-1] < max(self.tol_u, fl) or rn < 1e-3 * self.tol)
                if small:
                    self.u_trial = u
                    self.timing["iterations"] += it
                    self.timing["seconds"] += time.perf_counter() - t0
                    st = {k: v - st0[k] for k, v in self.linear.stats.items()}
                    return dict(lam=lam, iterations=it, residuals=res, du=du_norms, line_search_cuts=cuts,
                                corner_iterations=watch.corner_iterations, corner_retries=0, cap_error=0.0,
                                eps_c=0.0, polished=0, continued=0, failed_iterations=0,
                                floor=fl, at_floor=int(rn >= self.tol), relaxation_substeps=0, linear=st,
                                u=u, D=D)
            if it == max_iterations:
                break
            if it >= 3 and rn > 10 * res[1] and rn > 1e-3:
                raise fail(f"diverging after {it} iterations (residual {rn:.3e}, first {res[1]:.3e})")
            w = self.stall_window
            stall_test = stall or not line_search or constraint.needs_small_increment
            if w and stall_test and it >= 2 * w and min(res[-w:]) > STALL_FACTOR * min(res[:-w]):
                raise fail(f"stalled after {it} iterations (residual {rn:.3e}: the best of the last {w} "
                                    f"is not below {STALL_FACTOR} × the best before)")
            p = PROGRESS_WINDOW
            if w and not stall_test and it >= 2 * p and min(res[-p:]) > PROGRESS_FACTOR * min(res[:-p]):
                raise fail(f"no progress after {it} iterations (residual {rn:.3e}: the best of the last {p} "
                           f"is not below {PROGRESS_FACTOR} × the best before)")
            if not np.all(np.isfinite(D)):
                # a cell's tangent with NaN/inf (a diverging iterate): fail as a
                # singular tangent does, before a factorisation meets it
                mat.revert()
                bad = int(np.sum(~np.all(np.isfinite(D.reshape(-1, *D.shape[2:])), axis=0)))
                raise NewtonFailure(f"material tangent not finite at {bad} of {D[0, 0].size} points "
                                    f"(iteration {it})")
            K = self.asm.stiffness(D, fr)
            self.last_tangent = K
            try:
                self.linear.factor(K)
                # inexact Newton with forcing term η = min(1e-3, rn) keeps the
                # convergence quadratic (direct solvers ignore it)
                du, dlam = constraint.increment(self.linear, r, h, gf, u[fr] - uc[fr], it,
                                                rtol=min(1e-3, max(rn, 1e-12)))
            except SingularTangent:
                mat.revert()
                raise NewtonFailure("singular tangent (limit load reached?)") from None
            except NewtonFailure:
                mat.revert()
                raise
            if not (np.all(np.isfinite(du)) and np.isfinite(dlam)):
                mat.revert()
                raise NewtonFailure("singular tangent (limit load reached?)")
            merit, s = res[-1], 1.0
            for k in range(line_search + 1):
                u_new = u.copy()
                u_new[fr] += s * du
                lam_new = lam + s * dlam
                try:
                    r, rn, h, hn, D = evaluate(u_new, lam_new)
                except _Infeasible as exc:
                    # an iterate the cells cannot integrate (a point solve
                    # that does not converge) or a non-finite residual:
                    # backtrack as from a rising merit, also on the first
                    # iteration; the last trial's failure fails the step
                    if k == line_search:
                        mat.revert()
                        exc.iterations, exc.corner_iterations, exc.residuals = it, watch.corner_iterations, list(res)
                        raise
                    s *= 0.5
                    cuts += 1
                    continue
                if max(rn, hn) < merit or k == line_search or it == 0:
                    break
                s *= 0.5
                cuts += 1
            u, lam = u_new, lam_new
            watch.update(state_codes(mat))
            res.append(max(rn, hn))
            du_norms.append(float(s * np.linalg.norm(du) / max(np.linalg.norm(u[fr] - uc[fr]), 1e-300)))
        tail = f", {cuts} line-search cuts" if line_search else ""
        raise fail(f"no convergence in {max_iterations} iterations (residual {res[-1]:.3e}{tail})")

    # -------------------------------------------------------------- state
    def commit(self):
        self.u = self.u_trial
        self.u_trial = None
        self.material.commit()

    def revert(self):
        self.u_trial = None
        self.material.revert()

    def mean_strain(self, which="committed"):
        """Volume-averaged FE strain (Voigt) of the committed (or trial) state."""
        return self.asm.average(self.material.fields(which)["strain"])
