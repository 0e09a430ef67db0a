"""Strain and arc-length control of the FE aggregate: load paths followed
through and past the peak, and the peak found and classified (report
Chapter 8, §8.2 and §8.4 — failure in pure shear and biaxial loading).

Under stress control (:func:`skfem_granular.loading.follow`) the load factor
λ is prescribed and failure is where no step converges.  Here λ is an
unknown and one scalar constraint closes the system:

* **strain control** — the shear strain γ = ε1 − ε2 of the area-averaged
  strain along the principal axes at α (compression positive) is prescribed;
  γ = cᵀu is linear in the displacement, with c = ∫ Bᵀw dx / A (w the
  weights of ε1 − ε2 in (εxx, εyy, γxy)), so the constraint is exact;
* **arc-length** — Crisfield's cylindrical form ‖Δu‖² = Δs², the
  displacement increment from the committed state only (no load term: the
  load and the displacement have different units and the displacement part
  alone measures the deformation, which keeps growing through a peak of τ).

The applied FE stress is σ⁰(λ) = σ⁰₀ + λ g with σ⁰₀ = the isotropic start
and g the unit load direction (pure shear: Δσ1 = +1, Δσ2 = −1; biaxial:
Δσ1 = +1), so the mean stress stays σ0 in pure shear and σ2 stays σ0 in
biaxial loading, and the principal directions stay at α.  Newton on the
bordered system

    [ K    −g ] [Δu]     [ r ]
    [ cᵀ    0 ] [Δλ] = − [ h ],   r = f_int(u) − f(λ), h = cᵀu − γ_target,

solved with ONE factorisation of K_ff per iteration and two right-hand
sides (:func:`bordered_solve`): a = K⁻¹(−r), b = K⁻¹g, Δλ = −(h + cᵀa)/(cᵀb),
Δu = a + Δλ b.  The cost per iteration is that of stress control plus one
triangular solve pair and a few vector operations.

Stability along the path (every converged step, from the last iteration's
factorisation): the sign of det K_ff (signs of U's diagonal and the parities
of the row and column permutations of the LU), the eigenvalue of the
symmetric part (K + Kᵀ)/2 nearest zero (shift-invert Lanczos, every
``eig_every`` steps; its sign change is the loss of uniqueness, Hill's
criterion) and, where det K_ff changes sign, the critical mode ψ (left null
vector of K_ff by inverse iteration on the same LU): a limit point when
|ψ·g| / (‖ψ‖‖g‖) is not small (the load can do work on the mode: the load
factor passes a maximum), a bifurcation when it is (≈ 0: a new branch
splits off at the same load).  Units: stress kgf/cm², strain dimensionless.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as spla

from skfem_granular.fe.newton import NewtonFailure

__all__ = ["CONTROLS", "LinearSolve", "bordered_solve", "strain_vector", "gamma_weights", "ConstrainedPath",
           "stability", "det_sign", "BIFURCATION_THRESHOLD", "follow_constrained", "classify",
           "shear_strain_path", "cyclic_strain_legs"]

#: The values of the scene key ``[loading] control``.
CONTROLS = ("stress", "strain", "arc-length")

#: |ψ·g|/(‖ψ‖‖g‖) below this at a sign change of det K_ff: bifurcation
#: (the load is orthogonal to the critical mode), above: limit point.  A
#: smooth load direction of a mesh of n elements projects on a generic
#: unit vector by O(1/√n) ≈ 0.06 for n = 256, so 1e-2 separates "by
#: symmetry zero" from "generic".
BIFURCATION_THRESHOLD = 1e-2

#: Halvings of a Newton increment that does not lower the merit
#: (:meth:`ConstrainedPath.step`); the last trial is taken.
LINE_SEARCH_CUTS = 4


# ------------------------------------------------------------ linear solve
class LinearSolve:
    """One factorisation of K_ff and its solves: the single place the
    control module does linear algebra (to be pointed at the driver's
    selectable linear solver later).  ``solve(B)`` takes (n,) or (n, k);
    ``solve_t`` solves with K_ffᵀ; :meth:`det_sign` is sign(det K_ff)."""

    def __init__(self, K):
        self.K = K.tocsc()
        # SuperLU (its factors give sign(det K)), minimum-degree ordering as
        # the driver's default (docs/linear_solve.md)
        self.lu = spla.splu(self.K, permc_spec="MMD_AT_PLUS_A")

    def solve(self, rhs):
        return self.lu.solve(np.asarray(rhs, dtype=float))

    def solve_t(self, rhs):
        return self.lu.solve(np.asarray(rhs, dtype=float), trans="T")

    def det_sign(self):
        return det_sign(self.lu)


def _parity(perm):
    """+1/−1: the parity of a permutation (cycle decomposition, O(n))."""
    perm = np.asarray(perm)
    seen = np.zeros(perm.size, dtype=bool)
    transpositions = 0
    for i in range(perm.size):
        if seen[i]:
            continue
        j, length = i, 0
        while not seen[j]:
            seen[j] = True
            j = perm[j]
            length += 1
        transpositions += length - 1
    return -1 if transpositions % 2 else 1


def det_sign(lu):
    """sign(det A) of a SuperLU factorisation Pr A Pc = L U (L unit lower):
    sign(∏ diag U) · parity(Pr) · parity(Pc); 0 if a pivot is zero."""
    d = lu.U.diagonal()
    if np.any(d == 0):
        return 0
    s = -1 if np.count_nonzero(d < 0) % 2 else 1
    return s * _parity(lu.perm_r) * _parity(lu.perm_c)


def _solves(K, r, g):
    """One factorisation of K and the two-column solve a = K⁻¹(−r), b = K⁻¹g
    that both constraints need; returns (a, b, the LinearSolve)."""
    try:
        ls = LinearSolve(K)
        ab = ls.solve(np.column_stack([-r, g]))
    except RuntimeError:
        raise NewtonFailure("singular tangent K_ff (exactly singular pivot)") from None
    return ab[:, 0], ab[:, 1], ls


def bordered_solve(K, g, c, r, h):
    """Newton increment of the bordered system [K −g; cᵀ 0][Δu; Δλ] = −[r; h]
    with one factorisation of K and one two-column solve.  Returns
    (Δu, Δλ, the LinearSolve); raises NewtonFailure when K is singular or
    the constraint is parallel to K⁻¹g's null direction (cᵀK⁻¹g = 0)."""
    a, b, ls = _solves(K, r, g)
    cb = float(c @ b)
    if not np.isfinite(cb) or cb == 0.0 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise NewtonFailure("bordered system singular (cᵀK⁻¹g = 0)")
    dlam = -(h + float(c @ a)) / cb
    return a + dlam * b, dlam, ls


# --------------------------------------------------------- the constraint
def gamma_weights(alpha_deg):
    """w with γ = ε1 − ε2 = w·(εxx, εyy, γxy) (FE strain, tension positive;
    ε1, ε2 compression positive along d1 = (sin α, cos α), d2 ⟂ d1)."""
    a = np.deg2rad(alpha_deg)
    d1 = np.array([np.sin(a), np.cos(a)])
    d2 = np.array([np.cos(a), -np.sin(a)])
    w1 = np.array([d1[0] ** 2, d1[1] ** 2, d1[0] * d1[1]])
    w2 = np.array([d2[0] ** 2, d2[1] ** 2, d2[0] * d2[1]])
    return w2 - w1


def strain_vector(solver, w):
    """c with cᵀu = w·(area average of the FE strain): c = ∫ Bᵀw dx / A,
    the internal force of the uniform 'stress' w divided by the area."""
    asm = solver.asm
    sig = np.broadcast_to(np.asarray(w, dtype=float)[:, None, None], (3,) + asm.dx.shape)
    return asm.force(np.ascontiguousarray(sig)) / asm.area


# -------------------------------------------------------------- stability
def _inverse_iteration(solve, n, iterations=4, seed=0):
    x = np.random.default_rng(seed).standard_normal(n)
    x /= np.linalg.norm(x)
    for _ in range(iterations):
        y = solve(x)
        ny = np.linalg.norm(y)
        if not np.isfinite(ny) or ny == 0.0:
            break
        x = y / ny
    return x


def stability(solver, ls, g, eig=True, K0_scale=1.0):
    """Stability record of the state whose tangent ``ls`` factors: sign of
    det K_ff, the eigenvalue of (K+Kᵀ)/2 nearest zero (relative to
    ``K0_scale``; None when not computed) and the load's projection on the
    critical (left null) mode |ψ·g|/(‖ψ‖‖g‖)."""
    out = dict(det_sign=int(ls.det_sign()), eig_min=None, mode_load=None)
    psi = _inverse_iteration(ls.solve_t, g.size)
    out["mode_load"] = float(abs(psi @ g) / max(np.linalg.norm(g), 1e-300))
    if eig:
        Ks = 0.5 * (ls.K + ls.K.T).tocsc()
        try:
            val = spla.eigsh(Ks, k=1, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-6)[0]
            out["eig_min"] = float(val / K0_scale)
        except (RuntimeError, spla.ArpackNoConvergence):
            out["eig_min"] = None
    return out


# ---------------------------------------------------------------- the path
class ConstrainedPath:
    """Equilibrium under σ⁰(λ) = s_base + λ g_fe (FE stress) with λ unknown,
    closed by the strain or arc-length constraint.  ``tau_of(λ)`` maps λ to
    the history's τ; ``alpha`` fixes the principal axes of γ."""

    def __init__(self, solver, s_base, g_fe, alpha, tau_of=lambda l: l, eig_every=1):
        self.solver = solver
        self.alpha = float(alpha)
        self.s_base = np.asarray(s_base, dtype=float)
        self.g_fe = np.asarray(g_fe, dtype=float)
        self.f0 = solver.external(self.s_base)
        self.g = solver.external(self.g_fe)
        self.c = strain_vector(solver, gamma_weights(alpha))
        self.tau_of = tau_of
        self.lam = 0.0
        self.eig_every = int(eig_every)
        self.K0_scale = None
        self.timing = dict(iterations=0, seconds=0.0)
        self.gamma_scale = 1e-300      # γ scale of the constraint residual (set by the paths: σ0/G_max)

    def gamma(self, u=None):
        return float(self.c @ (self.solver.u if u is None else u))

    def stress(self, lam):
        return self.s_base + lam * self.g_fe

    def step(self, target, mode="strain", ds=None, du_prev=None):
        """Newton for the next equilibrium: mode "strain": γ = target;
        mode "arc-length": ‖u − u_c‖ = ds on the free dofs, the direction
        of the previous increment ``du_prev`` chosen at the predictor.
        Leaves a trial state (commit()/revert() on the solver); returns a
        record with λ, iterations, residuals, line-search cuts and the last
        LinearSolve.

        Each Newton increment is taken in full when it lowers the merit
        m = max(‖r‖/‖f‖, h_rel) (r the force residual; h_rel the
        constraint's, relative: |cᵀu − γ|/max(|γ|, γ_scale) under strain
        control, |‖Δu‖ − Δs|/Δs under arc length); otherwise it is halved up to ``LINE_SEARCH_CUTS``
        times (backtracking) and the last trial is taken.  Where contacts
        switch between stick and gross slip from one iterate to the next the
        tangent jumps and full Newton steps can cycle (seen past the peak:
        a period-3 cycle of residuals 1e-5…1e-4); a shortened step breaks the
        cycle.  While the full step lowers m (quadratic convergence) nothing
        changes and nothing extra is computed."""
        sol = self.solver
        fr = sol.free
        c = self.c[fr]
        g = self.g[fr]
        uc = sol.u.copy()
        lam = self.lam
        fnorm = max(float(np.linalg.norm(self.f0[fr]) + abs(lam) * np.linalg.norm(self.g[fr])), 1e-300)

        def evaluate(u, lam):
            try:
                sig, D = sol.material.integrate(sol.asm.strain(u))
            except RuntimeError as exc:
                sol.material.revert()
                raise NewtonFailure(f"material: {exc}") from None
            r = (sol.asm.force(sig) - self.f0 - lam * self.g)[fr]
            rn = float(np.linalg.norm(r) / fnorm)
            if mode == "strain":
                h = float(c @ u[fr]) - target
                hn = abs(h) / max(abs(target), self.gamma_scale)
            else:
                h = 0.0
                hn = abs(float(np.linalg.norm(u[fr] - uc[fr])) - ds) / ds if ds else 0.0
            if not np.isfinite(rn):
                sol.material.revert()
                raise NewtonFailure("residual is not finite")
            return r, h, rn, hn, D

        u = uc.copy()
        r, h, rn, hn, D = evaluate(u, lam)
        res = [max(rn, hn)]
        cuts = 0
        ls = None
        t0 = time.perf_counter()
        for it in range(sol.max_iterations + 1):
            if it > 0 and rn < sol.tol and hn < sol.tol:
                sol.u_trial = u
                self.timing["iterations"] += it
                self.timing["seconds"] += time.perf_counter() - t0
                return dict(lam=lam, iterations=it, residuals=res, ls=ls, u=u, D=D, line_search_cuts=cuts)
            if it == sol.max_iterations:
                break
            if it >= 3 and rn > 10 * res[1] and rn > 1e-3:
                sol.material.revert()
                raise NewtonFailure(f"diverging after {it} iterations (residual {rn:.3e})")
            K = sol.asm.stiffness(D, fr)
            if mode == "strain":
                du, dlam, ls = bordered_solve(K, g, c, r, h)
            else:
                du, dlam, ls = self._arc_increment(K, g, r, u[fr] - uc[fr], ds, du_prev, it)
            if not (np.all(np.isfinite(du)) and np.isfinite(dlam)):
                sol.material.revert()
                raise NewtonFailure("non-finite increment")
            merit, s = res[-1], 1.0
            for k in range(LINE_SEARCH_CUTS + 1):
                u_new = u.copy()
                u_new[fr] += s * du
                lam_new = lam + s * dlam
                r, h, rn, hn, D = evaluate(u_new, lam_new)
                if max(rn, hn) < merit or k == LINE_SEARCH_CUTS or it == 0:
                    break
                s *= 0.5
                cuts += 1
            u, lam = u_new, lam_new
            res.append(max(rn, hn))
        sol.material.revert()
        raise NewtonFailure(f"no convergence in {sol.max_iterations} iterations (residual {res[-1]:.3e}, "
                            f"{cuts} line-search cuts)")

    def _arc_increment(self, K, g, r, Du, ds, du_prev, it):
        """Crisfield's cylindrical arc length ‖Du + δu‖ = ds, δu = a + δλ b;
        the root keeping the increment closest to the previous one."""
        a, b, ls = _solves(K, r, g)
        if it == 0:
            # predictor: δλ = ±ds/‖b‖, the sign keeping the direction of the previous increment
            s = 1.0
            if du_prev is not None and float(b @ du_prev) < 0:
                s = -1.0
            dl = s * ds / max(np.linalg.norm(b), 1e-300)
            return a + dl * b, dl, ls
        q = Du + a
        A2, A1, A0 = b @ b, 2 * (q @ b), q @ q - ds * ds
        disc = A1 * A1 - 4 * A2 * A0
        if disc < 0:
            raise NewtonFailure("arc length: no real root (cut the step)")
        roots = [(-A1 + np.sqrt(disc)) / (2 * A2), (-A1 - np.sqrt(disc)) / (2 * A2)]
        best = max(roots, key=lambda x: float((q + x * b) @ Du))
        return a + best * b, best, ls


# ------------------------------------------------------------ the stepping
def follow_constrained(cp, ctl, scale, gamma_end=None, gamma_to=None, on_step=None, step0=0, mode="strain",
                       fixed_steps=None, stop_after_peak=2.0, label=""):
    """Step the constrained path with adaptive increments of γ (strain
    control; ``scale`` = the γ scale σ0/G_max, step keys are fractions of it)
    or of the arc length (arc-length control: the first step is
    strain-controlled and fixes ρ = ‖Δu‖/Δγ; later steps are Δs = ρ·Δγ).

    Stops when γ reaches ``gamma_to`` (a leg's end, landed on exactly;
    γ may decrease), or ``gamma_end`` (monotonic paths), or — with neither
    — once τ has passed its maximum and γ ≥ ``stop_after_peak`` × γ at the
    peak.  On monotonic paths a step in which τ turns from rising to falling
    is cut (from the committed state) until it is below
    ``failure_resolution`` × γ: every local maximum — the first is the
    stress-control limit — is sampled to that resolution.  A failed step reverts to the committed state (history included)
    and is cut in half; below ``min_step`` the path stops with a message.
    Returns a LoadHistory (rows as :func:`skfem_granular.loading.follow`)
    with the attribute ``stability``: one dict per step (det_sign, eig_min,
    mode_load, step, tau, gamma)."""
    from skfem_granular.loading.stress_paths import LoadHistory, _observe
    sol = cp.solver
    t0 = time.perf_counter()
    res = LoadHistory(label)
    res.stability = []
    nel = sol.material.n_el
    first = np.full(nel, -1)
    g0 = cp.gamma()
    sign = 1.0
    if gamma_to is not None:
        sign = 1.0 if gamma_to >= g0 else -1.0
    if fixed_steps is not None:
        span = abs(gamma_to - g0)
        d = span / fixed_steps
        dmax, grow = d, 1.0
    else:
        d = ctl.initial_step * scale
        dmax, grow = ctl.max_step * scale, ctl.grow
    dmin = ctl.min_step * scale
    if fixed_steps is not None:
        dmin = min(dmin, d * 1e-3)
    step = 0
    peak = None
    du_prev = None
    refine = fixed_steps is None and gamma_to is None
    rising = True
    rho = None                  # arc length per unit γ (‖Δu‖/Δγ of the first, strain-controlled step)
    while True:
        g = cp.gamma()
        if gamma_to is not None and sign * (gamma_to - g) <= 1e-12 * scale:
            break
        if gamma_end is not None and g >= gamma_end - 1e-12 * scale:
            break
        if gamma_to is None and gamma_end is None and peak is not None and res.rows[-1]["tau"] < peak[0] \
                and g >= stop_after_peak * peak[1]:
            break
        if step >= ctl.max_steps:
            res.message = f"stopped: max_steps = {ctl.max_steps} reached"
            break
        if mode != "strain" and gamma_to is None and res.rows and res.rows[-1]["tau"] < 0:
            res.message = (f"{label}: arc length turned back through τ = 0 (γ = {g:.6g}); stopped "
                           "(the predictor followed the unloading branch)")
            break
        dd = d
        if gamma_to is not None:
            dd = min(d, sign * (gamma_to - g))
        if gamma_end is not None:
            dd = min(d, gamma_end - g)
        try:
            if mode == "strain":
                rec = cp.step(g + sign * dd, mode="strain")
            elif rho is None:
                rec = cp.step(g + sign * dd, mode="strain")       # first step fixes ‖Δu‖/Δγ
            else:
                rec = cp.step(None, mode="arc-length", ds=dd * rho, du_prev=du_prev)
        except NewtonFailure as exc:
            sol.revert()
            res.cut_steps += 1
            d = 0.5 * dd
            if d < dmin:
                res.message = f"{label}: step below min_step at γ = {g:.6g}: {exc}"
                break
            continue
        tau_new = cp.tau_of(rec["lam"])
        if refine and rising and tau_new < cp.tau_of(cp.lam) and dd > ctl.failure_resolution * max(abs(g), scale):
            # τ turned down within this step: a local maximum lies inside it —
            # restore the committed state and cut the step until it is
            # below failure_resolution × γ (the peak is sampled to that)
            sol.revert()
            res.cut_steps += 1
            d = 0.5 * dd
            continue
        rising = tau_new >= cp.tau_of(cp.lam)
        du_prev = (rec["u"] - sol.u)[sol.free]
        if mode != "strain" and rho is None:
            rho = float(np.linalg.norm(du_prev)) / max(abs(cp.gamma(rec["u"]) - g), 1e-300)
        sol.commit()
        cp.lam = rec["lam"]
        step += 1
        res.newton_iterations += rec["iterations"]
        res.line_search_cuts += rec["line_search_cuts"]
        tau = cp.tau_of(cp.lam)
        row, slip_el = _observe(sol, step0 + step, tau, cp.stress(cp.lam), cp.alpha, rec["iterations"],
                                max(rec["residuals"][-1], 0.0))
        newly = (first < 0) & slip_el
        first[newly] = step0 + step
        res.rows.append(row)
        res.residual_log.append(list(rec["residuals"]))
        if rec["ls"] is not None:
            want_eig = cp.eig_every > 0 and (step % cp.eig_every == 0)
            if cp.K0_scale is None:
                cp.K0_scale = 1.0
                s0 = stability(sol, rec["ls"], cp.g[sol.free], eig=True)
                cp.K0_scale = abs(s0["eig_min"]) if s0["eig_min"] else 1.0
            st = stability(sol, rec["ls"], cp.g[sol.free], eig=want_eig, K0_scale=cp.K0_scale)
        else:
            st = dict(det_sign=None, eig_min=None, mode_load=None)
        st.update(step=step0 + step, tau=tau, gamma=row["gamma"])
        res.stability.append(st)
        if peak is None or tau > peak[0]:
            peak = (tau, row["gamma"], step0 + step)
        if on_step is not None:
            on_step(row, sol)
        if rec["iterations"] <= ctl.easy_iterations:
            d = min(dd * grow, dmax)
        else:
            d = dd
    res.element_first_slip = first
    res.wall_time_s = time.perf_counter() - t0
    return res


def classify(stab, rows, sigma0):
    """The failure record of a constrained path: the peak of τ on the
    followed path, where det K_ff first changed sign (the stress-control
    limit: no equilibrium under a prescribed τ beyond it) and whether that
    point is a limit point or a bifurcation."""
    if not rows:
        return None
    tau = np.array([r["tau"] for r in rows])
    gam = np.array([r["gamma"] for r in rows])
    i = int(np.argmax(tau))
    past = bool(i < len(rows) - 1 and tau[-1] < tau[i])
    out = dict(tau=float(tau[i]), ratio=float(tau[i] / sigma0), gamma=float(gam[i]), step=int(rows[i]["step"]),
               slid_fraction=rows[i]["slid_fraction"], opened=rows[i]["open_fraction"],
               found_by=("maximum of τ along the strain-controlled path, passed "
                         "(τ falls after it)" if past else
                         "largest τ reached; the path ended before τ fell (no peak passed)"),
               peak_passed=past)
    signs = [s["det_sign"] for s in stab]
    change = next((k for k in range(1, len(signs)) if signs[k] is not None and signs[k - 1] is not None
                   and signs[k] != signs[k - 1]), None)
    # the stress-control limit: the first local maximum of τ (beyond it no
    # equilibrium exists under a prescribed, still rising τ)
    j = next((k for k in range(len(tau) - 1) if tau[k + 1] < tau[k]), None)
    if j is not None:
        kind = None
        ml = None
        if change is not None:
            ml = stab[change]["mode_load"]
            kind = "bifurcation" if (ml or 0.0) < BIFURCATION_THRESHOLD else "limit point"
        out["stress_control_limit"] = dict(
            tau=float(tau[j]), ratio=float(tau[j] / sigma0), gamma=float(gam[j]), step=int(rows[j]["step"]),
            found_by="first local maximum of τ along the strain-controlled path (stress control finds no "
                     "equilibrium at a higher τ near it)",
            det_sign_change_gamma=None if change is None else [float(stab[change - 1]["gamma"]),
                                                               float(stab[change]["gamma"])],
            kind=kind, mode_load=ml, threshold=BIFURCATION_THRESHOLD)
    else:
        out["stress_control_limit"] = None
    eig = [(s["step"], s["eig_min"]) for s in stab if s["eig_min"] is not None]
    neg = [st for st, e in eig if e <= 0]
    out["uniqueness_lost_at_step"] = int(neg[0]) if neg else None
    out["eig_min_relative"] = [[int(st), float(e)] for st, e in eig]
    out["det_sign"] = [s["det_sign"] for s in stab]
    return out


# ----------------------------------------------------------------- paths
def _start(solver, sigma0, alpha):
    from skfem_granular.loading.stress_paths import small_strain_shear_modulus
    solver.set_isotropic(sigma0)
    Gmax = small_strain_shear_modulus(solver, sigma0, alpha)
    return Gmax, sigma0 / (Gmax if Gmax else 1e3 * sigma0)


def shear_strain_path(solver, sigma0, alpha, ctl, gamma_max=None, on_step=None, mode="strain", kind="pure-shear",
                      eig_every=1, stop_after_peak=2.0):
    """Pure shear (σ1 = σ0 + λ, σ2 = σ0 − λ, τ = λ) or biaxial (σ1 = σ0 + λ,
    σ2 = σ0, τ = λ/2) from the isotropic σ0 under strain (or arc-length)
    control, to ``gamma_max`` or, without it, through the peak of τ to
    ``stop_after_peak`` × γ_peak.  Returns (history, G_max, failure dict)."""
    from skfem_granular.loading.stress_paths import principal_to_fe
    Gmax, gref = _start(solver, sigma0, alpha)
    base = principal_to_fe(sigma0, sigma0, alpha)
    if kind == "pure-shear":
        gdir, tau_of = principal_to_fe(1.0, -1.0, alpha), (lambda l: l)
    else:
        gdir, tau_of = principal_to_fe(1.0, 0.0, alpha), (lambda l: 0.5 * l)
    cp = ConstrainedPath(solver, base, gdir, alpha, tau_of=tau_of, eig_every=eig_every)
    cp.gamma_scale = gref
    r = follow_constrained(cp, ctl, gref, gamma_end=gamma_max, on_step=on_step, mode=mode, label=kind,
                           stop_after_peak=stop_after_peak)
    fail = classify(r.stability, r.rows, sigma0)
    if fail is not None:
        fail["control"] = mode
        fail["lam"] = float(fail["tau"] if kind == "pure-shear" else 2 * fail["tau"])
        fail["reason"] = r.message or "path followed to its end"
        fail["eig_every"] = eig_every
        fail["newton_seconds_per_iteration"] = cp.timing["seconds"] / max(cp.timing["iterations"], 1)
    return r, Gmax, fail


def cyclic_strain_legs(solver, sigma0, alpha, gamma_c, cycles, steps_per_cycle, ctl, on_step=None):
    """Strain-controlled cyclic pure shear at constant mean stress: γ from the
    isotropic start 0 → γ_c, then ``cycles`` × (γ_c → −γ_c → γ_c), γ measured
    from the isotropic start.  Returns (history, marks, G_max): marks are
    the row indices closing each cycle (as the stress-controlled loop)."""
    from skfem_granular.loading.stress_paths import CyclicShearHistory, _append, principal_to_fe
    Gmax, gref = _start(solver, sigma0, alpha)
    cp = ConstrainedPath(solver, principal_to_fe(sigma0, sigma0, alpha), principal_to_fe(1.0, -1.0, alpha), alpha,
                         eig_every=0)
    cp.gamma_scale = gref
    g0 = cp.gamma()
    out = CyclicShearHistory("cyclic-shear")
    q = max(1, steps_per_cycle // 4)
    h = max(1, steps_per_cycle // 2)
    r = follow_constrained(cp, ctl, gref, gamma_to=g0 + gamma_c, fixed_steps=q, on_step=on_step,
                           step0=len(out.rows), label="cyclic-shear")
    _append(out, r)
    marks = [len(out.rows) - 1]
    if r.message:
        out.message = r.message
        return out, [], Gmax
    for k in range(cycles):
        for b in (-gamma_c, gamma_c):
            r = follow_constrained(cp, ctl, gref, gamma_to=g0 + b, fixed_steps=h, on_step=on_step,
                                   step0=len(out.rows), label="cyclic-shear")
            _append(out, r)
            if r.message:
                out.message = r.message
                return out, marks, Gmax
        marks.append(len(out.rows) - 1)
    return out, marks, Gmax


# ------------------------------------------------ the paths' entry points
def strain_controlled_shear(solver, sigma0, alpha, ctl: StepControl, kind="pure-shear", gamma_max=None,
                            control="strain", on_step=None):
    """Pure shear or biaxial loading under strain (or arc-length) control
    (:mod:`skfem_granular.control`): through and past the peak of τ.  The
    failure record is the peak on the followed path, classified."""
    from skfem_granular.loading.stress_paths import BiaxialHistory, ShearHistory, poisson_along
    mode = "strain" if control == "strain" else "arc-length"
    r, Gmax, fail = shear_strain_path(solver, sigma0, alpha, ctl, gamma_max=gamma_max, on_step=on_step,
                                      mode=mode, kind=kind)
    r.path = kind
    r.failure = fail
    if kind == "pure-shear":
        return r.as_(ShearHistory, G_max=Gmax)
    poisson = poisson_along(solver, r)
    if fail is not None:
        s1 = sigma0 + fail["lam"]
        fail.update(sigma1=s1, sigma2=sigma0, obliquity=(s1 - sigma0) / (s1 + sigma0))
        fail["ratio_tau"] = fail["ratio"]
        fail["ratio"] = s1 / sigma0
    return r.as_(BiaxialHistory, poisson=poisson)


def cyclic_shear_strain(solver, sigma0, alpha, gamma_c, cycles, steps_per_cycle, ctl: StepControl, on_step=None):
    """Cyclic pure shear at constant mean stress with the STRAIN amplitude
    γ_c prescribed (what resonant-column and cyclic simple-shear tests
    control): γ − γ_iso = 0 → γ_c → −γ_c → γ_c …; loop measures as
    :func:`~skfem_granular.loading.cyclic_shear`."""
    from skfem_granular.loading.stress_paths import loop_measures
    out, marks, Gmax = cyclic_strain_legs(solver, sigma0, alpha, gamma_c, cycles, steps_per_cycle, ctl,
                                          on_step=on_step)
    return loop_measures(out, marks, Gmax)
