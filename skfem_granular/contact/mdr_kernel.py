"""Compiled kernel of the MDR contact law for tangential forces on one line,
and in the plane for force paths (the reference law of :mod:`.mdr`: Popov &
Heß's row of Coulomb springs under the profile x²/R* of two spheres; report
§4.1 for the contact, §7.2 for the element's two contacts in series,
Eqs. 62–63).

This is the integration of the mdr law wherever the tangential force keeps one
direction — every contact of the FE element (T = 4R²σ12) and every 1-D force
path.  It computes exactly what the numpy law of :mod:`.mdr` computes on such
paths (which stays the test reference): the same spring grid, the same
displacement substep, the same force substep (a Newton iteration on δ, here
safeguarded by a bracket), the same compliances.

One line of tangential force
----------------------------
With T = (T, 0) every spring's tangential displacement is a scalar u_j.  A
displacement substep (α0, δ0) → (α1, δ1) at the spring x_j (x_j = x_max
(j + ½)/S, gap α − x_j²/R*) is

* in contact before and after: u_t = u_j + Δδ;
* touching down within the substep: u_t = (1 − θ_j) Δδ, θ_j the fraction of
  the substep at which α passes x_j²/R*;
* out of contact after: u = 0;

then the Coulomb return u = clip(u_t, −L_j, L_j) with L_j = f p_j/(G* w),
p_j the spring's normal force (rescaled so that Σ p_j is the Hertz N).  The
tangential force is T = G* w Σ u_j.  Springs are sorted by x, so the springs
in contact are the first n(α) of them; Σ_j (α − x_j²/R*) over them has a
closed form, and a substep costs one pass over the springs in contact.

Analytic derivatives
--------------------
The same pass accumulates, at fixed structure (which springs stick, which
slide; θ held fixed, as the numpy law's complex step does), the derivatives
of T with respect to δ1 and α1:

    ∂T/∂δ1 = G* w Σ_stick w_j,      w_j = 1 (old) or 1 − θ_j (new spring),
    ∂T/∂α1 = G* w Σ_slide sign(u_t) ∂L_j/∂α1,

∂L_j/∂α1 = (f E*/G*) (∂s/∂α1 · p̂_j + s), s = N(α1)/(E* w Σ p̂),
p̂_j = α1 − x_j²/R*.  The leg's compliances are those of the numpy law's
``line_leg`` / ``line_dN``: ∂δ/∂T = 1/(∂T/∂δ), ∂δ/∂N = −(∂T/∂α)/(∂T/∂δ)/k_N,
of the displacement substep from the leg's start to its end.

Storage per contact: u (S,) (valid for the springs in contact; the others are
zero by definition and never read) and sc (8,) = N, α, T, δ, x_max, slip flag,
∂δ/∂T and ∂δ/∂N of the last leg (the next step's predictor).

The plane
---------
Force paths with T turning in its plane (:func:`force_legs_plane`): each
spring's displacement is a 2-vector with the circular limit |u_j| ≤ L_j
(radial return), the force substep a 2 × 2 Newton with the exact Jacobian
at fixed structure (stick: w_j I; sliding: w_j L_j/|u_t| (I − e eᵀ)) — the
numpy law's substeps, which neglect the micro-slip coupling of the two
tangential directions (see :mod:`.mdr`).  No derivatives are carried: the
element never turns T.

Units: kgf, cm.  Compression positive (law signs).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from skfem_granular.contact.kernel import _jit, run_chunks  # noqa: F401  (run_chunks: MDRLaw calls it from here)

#: Columns of the scalar state sc (n, 8).
SC_N, SC_ALPHA, SC_T, SC_DELTA, SC_XMAX, SC_SLIP, SC_CT, SC_CN = range(8)
SC_WIDTH = 8
#: Entries of the parameter vector (:func:`params`).
(P_S, P_ESTAR, P_GSTAR, P_RSTAR, P_F, P_HK, P_CB, P_G4, P_TWO_NU, P_TOL, P_MAXIT) = range(11)
#: Error codes of the kernels (out[:, 6] of :func:`series_shear`, flags of :func:`force_legs`).
ERR_GRID = 1          # a contact grew beyond its spring grid
ERR_NEWTON = 2        # the force substep's Newton for δ did not converge
#: A compliance standing for "no stiffness" (every spring sliding), as the numpy law's 1/1e-300.
HUGE = 1e300


def params(Estar, Gstar, Rstar, f, hk, cB, G, nu, springs, newton_tol, max_newton):
    """The parameter vector of the kernels (float64): springs S, E*, G*, R*
    (cm), f, Hertz k (N = k α^{3/2}, kgf/cm^{3/2}), cB (a³ = cB N, cm³/kgf),
    4G (kgf/cm²), 2 − ν, the force substep's Newton tolerance and iteration cap."""
    p = np.zeros(11)
    p[P_S] = springs
    p[P_ESTAR] = Estar
    p[P_GSTAR] = Gstar
    p[P_RSTAR] = Rstar
    p[P_F] = f
    p[P_HK] = hk
    p[P_CB] = cB
    p[P_G4] = 4.0 * G
    p[P_TWO_NU] = 2.0 - nu
    p[P_TOL] = newton_tol
    p[P_MAXIT] = max_newton
    return p


# ------------------------------------------------------------- Hertz
@njit(**_jit)
def _approach(N, hk):
    """α(N) = (N/k)^{2/3} for N > 0, else 0 (cm)."""
    return (N / hk) ** (2.0 / 3.0) if N > 0.0 else 0.0


@njit(**_jit)
def _hforce(alpha, hk):
    """N(α) = k α^{3/2} for α > 0, else 0 (kgf)."""
    return hk * alpha * np.sqrt(alpha) if alpha > 0.0 else 0.0


@njit(**_jit)
def _hstiff(alpha, hk):
    """dN/dα = (3/2) k α^{1/2} (kgf/cm), 0 for α ≤ 0."""
    return 1.5 * hk * np.sqrt(alpha) if alpha > 0.0 else 0.0


@njit(**_jit)
def _H0(N, p):
    """H0 = 4Ga/(2 − ν), a = (cB N)^{1/3} (kgf/cm)."""
    a = (p[P_CB] * N) ** (1.0 / 3.0) if N > 0.0 else 0.0
    return p[P_G4] * a / p[P_TWO_NU]


# ------------------------------------------------------------- the grid
@njit(**_jit)
def _gsq(j, xmax, S, Rstar):
    """x_j²/R* of spring j (x_j = x_max (j + ½)/S), as the numpy law rounds it."""
    x = xmax * ((j + 0.5) / S)
    return x * x / Rstar


@njit(**_jit)
def n_contact(alpha, xmax, S, Rstar):
    """Number of springs in contact at approach α: the first n with
    α − x_j²/R* > 0 (the gap decreases along the grid)."""
    if not alpha > 0.0:
        return 0
    j = int(np.ceil(S * np.sqrt(alpha * Rstar) / xmax - 0.5))
    if j < 0:
        j = 0
    if j > S:
        j = S
    while j < S and alpha - _gsq(j, xmax, S, Rstar) > 0.0:
        j += 1
    while j > 0 and not alpha - _gsq(j - 1, xmax, S, Rstar) > 0.0:
        j -= 1
    return j


@njit(**_jit)
def n_contacts(alpha, xmax, S, Rstar, out):
    """n_contact of every contact (arrays (n,)) into out."""
    for i in range(alpha.shape[0]):
        out[i] = n_contact(alpha[i], xmax[i], S, Rstar)
    return 0


# ------------------------------------------------ the displacement substep
@njit(**_jit)
def disp_substep(u0, n0, a0, d0, u1, write, a1, d1, xmax, p):
    """One displacement substep of one contact's springs (line case) from
    (u0 valid for j < n0, α0, δ0) to (α1, δ1).  With ``write`` the new
    spring displacements go to u1[j], j < n1 (u1 may be u0: in place).

    Returns (T, n1, ∂T/∂δ1, ∂T/∂α1, slip, err): err 0, or ERR_GRID when the
    contact radius at α1 exceeds the grid x_max (1 + 1e-9)."""
    S = int(p[P_S])
    Estar = p[P_ESTAR]
    Gstar = p[P_GSTAR]
    Rstar = p[P_RSTAR]
    f = p[P_F]
    err = 0
    if a1 > 0.0 and np.sqrt(a1 * Rstar) > xmax * (1 + 1e-9):
        err = ERR_GRID
    n1 = n_contact(a1, xmax, S, Rstar)
    w = 2.0 * xmax / S
    # Σ_j<n1 (α1 − x_j²/R*) in closed form: Σ (j + ½)² = n(4n² − 1)/12
    nn = float(n1)
    sum_gp = nn * a1 - xmax * xmax / (S * S * Rstar) * nn * (4.0 * nn * nn - 1.0) / 12.0
    tot = Estar * w * sum_gp
    Nex = _hforce(a1, p[P_HK])
    if tot > 0.0:
        scale = Nex / tot
        dscale = (_hstiff(a1, p[P_HK]) - scale * Estar * w * nn) / tot
    else:
        scale = 0.0
        dscale = 0.0
    cL = f * scale * Estar / Gstar
    cLa = f * Estar / Gstar
    dd = d1 - d0
    da = a1 - a0
    da_safe = da if abs(da) > 0.0 else 1.0
    usum = 0.0
    stick_w = 0.0
    slide_a = 0.0
    nstick = 0
    for j in range(n1):
        gsq = _gsq(j, xmax, S, Rstar)
        gp = a1 - gsq
        L = cL * gp
        if j < n0:
            wt = 1.0
            ut = u0[j] + dd
        else:
            th = (gsq - a0) / da_safe
            if th < 0.0:
                th = 0.0
            elif th > 1.0:
                th = 1.0
            wt = 1.0 - th
            ut = wt * dd
        un = abs(ut)
        if un > L:
            u = ut * (L / un)
            sg = 1.0 if ut > 0.0 else -1.0
            slide_a += sg * cLa * (dscale * gp + scale)
        else:
            u = ut
            stick_w += wt
            nstick += 1
        if write:
            u1[j] = u
        usum += u
    k = Gstar * w
    slip = n1 > 0 and nstick == 0
    return k * usum, n1, k * stick_w, k * slide_a, slip, err


# ----------------------------------------------------- the force substep
@njit(**_jit)
def force_substep(u0, N0, a0, T0, d0, u1, N1, T1, xmax, p, dguess, use_guess):
    """One force substep of one contact (line case) to (N1, T1): α1 from
    Hertz and δ1 from a Newton iteration on the springs (safeguarded by the
    bracket of δ, T(δ) being nondecreasing), the springs written to u1.

    The iteration is the numpy law's: start δ0 + (T1 − T0)/H0 (or ``dguess``
    with ``use_guess``), converged when |T − T1| < newton_tol f N1 or the step
    is below 1e-13 (|δ| + fN1/H0); the state returned is evaluated at the last
    iterate.  Returns (α1, δ1, slip, ∂T/∂δ1, ∂T/∂α1, err)."""
    if not N1 > 0.0:
        return 0.0, d0, False, 0.0, 0.0, 0
    a1 = _approach(N1, p[P_HK])
    S = int(p[P_S])
    n0 = n_contact(a0, xmax, S, p[P_RSTAR])
    H0 = _H0(N1, p)
    fN = p[P_F] * N1
    tol = p[P_TOL]
    maxit = int(p[P_MAXIT])
    d = d0 + (T1 - T0) / H0
    if use_guess:
        d = dguess
    lo = -np.inf
    hi = np.inf
    conv = False
    Jd = 0.0
    Ja = 0.0
    slip = False
    for it in range(maxit):
        T, _, Jd, Ja, slip, err = disp_substep(u0, n0, a0, d0, u1, True, a1, d, xmax, p)
        if err != 0:
            return a1, d, slip, Jd, Ja, err
        if conv:
            break
        r = T - T1
        J = Jd + 1e-12 * H0
        step = r / J
        dn = d - step
        if abs(r) / fN < tol:
            # converged on the residual: the last Newton step, unguarded
            d = dn
            conv = True
            continue
        if r < 0.0:
            lo = d
        else:
            hi = d
        if (dn < lo or dn > hi) and lo > -np.inf and hi < np.inf:
            dn = 0.5 * (lo + hi)
            step = d - dn
        d = dn
        dscale = abs(d) + fN / H0
        conv = abs(step) < 1e-13 * dscale
    if not conv:
        return a1, d, slip, Jd, Ja, ERR_NEWTON
    return a1, d, slip, Jd, Ja, 0


@njit(**_jit)
def leg(u0, sc0, u1, sc1, N1, T1, k, p, scratch):
    """The leg of one contact from (u0, sc0) to (N1, T1) in k equal force
    substeps, into (u1, sc1) (u1 may not be u0; ``scratch`` (S,): the springs
    at the start of a substep after the first), with the compliances of the
    numpy law's line interface in sc1[SC_CT], sc1[SC_CN].  Returns err."""
    xmax = sc0[SC_XMAX]
    Nc = sc0[SC_N]
    Tc = sc0[SC_T]
    N = Nc
    a = sc0[SC_ALPHA]
    T = Tc
    d = sc0[SC_DELTA]
    src = u0
    Jd = 0.0
    Ja = 0.0
    slip = False
    S = int(p[P_S])
    Rstar = p[P_RSTAR]
    for j in range(1, k + 1):
        w = j / k
        Nj = Nc + w * (N1 - Nc)
        Tj = Tc + w * (T1 - Tc)
        if j > 1:
            # the Newton passes read the substep's start: keep it apart from u1
            for q in range(n_contact(a, xmax, S, Rstar)):
                scratch[q] = u1[q]
            src = scratch
        a1, d1, slip, Jd, Ja, err = force_substep(src, N, a, T, d, u1, Nj, Tj, xmax, p, 0.0, False)
        if err != 0:
            return err
        N = _hforce(a1, p[P_HK])
        a = a1
        T = Tj if Nj > 0.0 else 0.0
        d = d1
    if k > 1:
        # the compliances: the displacement substep from the leg's start to its end
        n0 = n_contact(sc0[SC_ALPHA], xmax, S, Rstar)
        _, _, Jd, Ja, _, _ = disp_substep(u0, n0, sc0[SC_ALPHA], sc0[SC_DELTA], u1, False, a, d, xmax, p)
    _store_scalars(sc1, N, a, T, d, xmax, slip, Jd, Ja, p)
    return 0


@njit(**_jit)
def _store_scalars(sc1, N, a, T, d, xmax, slip, Jd, Ja, p):
    sc1[SC_N] = N
    sc1[SC_ALPHA] = a
    sc1[SC_T] = T
    sc1[SC_DELTA] = d
    sc1[SC_XMAX] = xmax
    sc1[SC_SLIP] = 1.0 if slip else 0.0
    sc1[SC_CT] = 1.0 / Jd if Jd > 0.0 else HUGE
    kN = _hstiff(a, p[P_HK])
    sc1[SC_CN] = -Ja / (Jd if Jd > 0.0 else 1e-300) / (kN if kN > 0.0 else 1.0)


@njit(**_jit)
def force_legs(u, sc, N1, T1, k, p, tu, tsc, flags, i0, i1):
    """Force legs of contacts i0 ≤ i < i1 from (u, sc) to (N1, T1) in k
    substeps, into (tu, tsc); springs out of contact are zeroed.  flags[i]:
    the error code (0 ok).  Returns the number of failed contacts."""
    S = u.shape[1]
    scratch = np.empty(S)
    bad = 0
    for i in range(i0, i1):
        e = leg(u[i], sc[i], tu[i], tsc[i], N1[i], T1[i], k, p, scratch)
        flags[i] = e
        if e != 0:
            bad += 1
            continue
        n1 = n_contact(tsc[i, SC_ALPHA], tsc[i, SC_XMAX], S, p[P_RSTAR])
        for j in range(n1, S):
            tu[i, j] = 0.0
    return bad


# ------------------------------------------------ two contacts in series
@njit(**_jit)
def _leg_at(i, u, sc, tu, tsc, N1, T, p, k, warm, scratch):
    """Leg of contact i (committed u, sc → trial tu, tsc) to (N1, T); with
    k = 1 the Newton for δ starts from the last leg of this point moved by
    its compliance (``warm`` = [T, δ, ∂δ/∂T, valid]).  Returns (δ, ∂δ/∂T, err)."""
    if k == 1 and warm[3] > 0.0 and N1 > 0.0:
        s0 = sc[i]
        xmax = s0[SC_XMAX]
        guess = warm[1] + warm[2] * (T - warm[0])
        a1, d1, slip, Jd, Ja, err = force_substep(u[i], s0[SC_N], s0[SC_ALPHA], s0[SC_T], s0[SC_DELTA], tu[i],
                                                  N1, T, xmax, p, guess, True)
        if err == 0:
            _store_scalars(tsc[i], _hforce(a1, p[P_HK]), a1, T, d1, xmax, slip, Jd, Ja, p)
    else:
        err = leg(u[i], sc[i], tu[i], tsc[i], N1, T, k, p, scratch)
    if err == 0:
        warm[0] = T
        warm[1] = tsc[i, SC_DELTA]
        warm[2] = tsc[i, SC_CT]
        warm[3] = 1.0 if tsc[i, SC_CT] < 1e299 else 0.0
    return tsc[i, SC_DELTA], tsc[i, SC_CT], err


@njit(**_jit)
def _g(i, A, B, tA, tB, nA, nB, T, tgt, p, k, wA, wB, scratch):
    """g(T) = δ_A(T) + δ_B(T) − target and g'(T), both legs stored in the
    trial arrays.  Returns (g, g', err)."""
    dA, cA, eA = _leg_at(i, A[0], A[1], tA[0], tA[1], nA, T, p, k, wA, scratch)
    if eA != 0:
        return 0.0, 0.0, eA
    dB, cB, eB = _leg_at(i, B[0], B[1], tB[0], tB[1], nB, T, p, k, wB, scratch)
    if eB != 0:
        return 0.0, 0.0, eB
    return dA + dB - tgt, cA + cB, 0


@njit(**_jit)
def _gross_slip(i, tu, tsc, sgn, delta, p):
    """The weak contact in gross slip (its leg to ±Tmax stored): the
    displacement substep at the same α to δ (the numpy law's
    ``line_gross_slip``); no predictor from a sliding state."""
    s = tsc[i]
    xmax = s[SC_XMAX]
    a = s[SC_ALPHA]
    n0 = n_contact(a, xmax, int(p[P_S]), p[P_RSTAR])
    T, _, _, _, slip, err = disp_substep(tu[i], n0, a, s[SC_DELTA], tu[i], True, a, delta, xmax, p)
    s[SC_N] = _hforce(a, p[P_HK])
    s[SC_T] = T
    s[SC_DELTA] = delta
    s[SC_SLIP] = 1.0 if slip else 0.0
    s[SC_CT] = 0.0
    s[SC_CN] = 0.0
    return err


@njit(**_jit)
def series_shear(A, B, NA, NB, target, k, p, root_tol, tA, tB, out, i0, i1):
    """Two mdr contacts in series carrying one tangential force (the
    sc-array element, report §7.2, Eqs. 62–63): per point solve
    δ_A(T) + δ_B(T) = target for T in [−f N_weak, f N_weak] (δ_A + δ_B
    increases with T) by Newton safeguarded by bisection on the bracket,
    each point until it converges; past the bracket the weak contact slides
    (T = ±f N_weak) and the strong one sits at that force; an open contact
    carries no shear and takes the kinematics.  The contract of the yield-cone
    kernel's ``series_shear`` (:mod:`.kernel`).

    A, B, tA, tB: tuples (u (n, S), sc (n, 8)) of committed and trial
    arrays.  out (n, 8): T, slip (0/±1), dT/dtarget, dT/dN_A, dT/dN_B,
    iterations, error code, open flag bits (1: A, 2: B).  Points
    i0 ≤ i < i1; releases the GIL (run with ``run_chunks``)."""
    f = p[P_F]
    csca = A[1]
    cscb = B[1]
    wA = np.zeros(4)
    wB = np.zeros(4)
    scratch = np.empty(A[0].shape[1])
    for i in range(i0, i1):
        nA = NA[i] if NA[i] > 0.0 else 0.0
        nB = NB[i] if NB[i] > 0.0 else 0.0
        openA = not NA[i] > 0.0
        openB = not NB[i] > 0.0
        tgt = target[i]
        for s in range(8):
            out[i, s] = 0.0
        out[i, 7] = (1.0 if openA else 0.0) + (2.0 if openB else 0.0)
        wA[3] = 0.0
        wB[3] = 0.0
        if openA or openB:
            eA = leg(A[0][i], csca[i], tA[0][i], tA[1][i], nA, 0.0, k, p, scratch)
            eB = leg(B[0][i], cscb[i], tB[0][i], tB[1][i], nB, 0.0, k, p, scratch)
            if eA != 0 or eB != 0:
                out[i, 6] = eA if eA != 0 else eB
            elif openA:
                tA[1][i, SC_DELTA] = tgt - tB[1][i, SC_DELTA]
            else:
                tB[1][i, SC_DELTA] = tgt - tA[1][i, SC_DELTA]
            continue
        slip = 0.0
        it = 0
        Nw = min(nA, nB)
        Tmax = f * Nw * (1.0 - 1e-12)
        scale = Tmax if Tmax > 1e-300 else 1e-300
        lo_T = -Tmax
        hi_T = Tmax
        known_lo = False
        known_hi = False
        # predictor: the committed force moved by the committed compliances
        T = csca[i, SC_T]
        cc0 = csca[i, SC_CT] + cscb[i, SC_CT]
        if csca[i, SC_N] > 0.0 and cscb[i, SC_N] > 0.0 and cc0 > 0.0 and cc0 < 1e299:
            rhs = (tgt - csca[i, SC_DELTA] - cscb[i, SC_DELTA] - csca[i, SC_CN] * (nA - csca[i, SC_N])
                   - cscb[i, SC_CN] * (nB - cscb[i, SC_N]))
            T = T + rhs / cc0
        lim = Tmax * (1.0 - 1e-9)
        if not (T <= lim):
            T = lim
        if not (T >= -lim):
            T = -lim
        err = 0
        while it < 200:
            it += 1
            g, cc, err = _g(i, A, B, tA, tB, nA, nB, T, tgt, p, k, wA, wB, scratch)
            if err != 0:
                break
            if g == 0.0:
                break
            if g < 0.0:
                lo_T = T
                known_lo = True
            else:
                hi_T = T
                known_hi = True
            Tn = T - g / cc if (cc > 0.0 and cc < 1e299) else np.nan
            # converged: the evaluated point is the answer (its states are stored)
            if abs(Tn - T) <= root_tol * scale:
                break
            # a bracket end Newton wants to pass and that is not yet known
            for e in range(2):
                end = Tmax if e == 0 else -Tmax
                want = (not known_hi and Tn >= Tmax) if e == 0 else (not known_lo and Tn <= -Tmax)
                if want and slip == 0.0:
                    ge, _, err = _g(i, A, B, tA, tB, nA, nB, end, tgt, p, k, wA, wB, scratch)
                    if err != 0:
                        break
                    if (ge <= 0.0) if e == 0 else (ge >= 0.0):
                        slip = 1.0 if e == 0 else -1.0
                        T = end
                    elif e == 0:
                        known_hi = True
                    else:
                        known_lo = True
            if slip != 0.0 or err != 0:
                break
            if not (Tn > lo_T and Tn < hi_T):
                Tn = 0.5 * (lo_T + hi_T)
            if hi_T - lo_T <= root_tol * scale:
                # the bracket is below the tolerance: evaluate its midpoint last
                g, cc, err = _g(i, A, B, tA, tB, nA, nB, Tn, tgt, p, k, wA, wB, scratch)
                T = Tn
                break
            T = Tn
        out[i, 5] = it
        if err != 0:
            out[i, 6] = err
            continue
        tscA = tA[1]
        tscB = tB[1]
        if slip == 0.0:
            cA = tscA[i, SC_CT]
            cB = tscB[i, SC_CT]
            cc = cA + cB
            out[i, 0] = T
            out[i, 2] = 1.0 / cc
            out[i, 3] = -tscA[i, SC_CN] / cc
            out[i, 4] = -tscB[i, SC_CN] / cc
        else:
            # gross slip of the weak contact at T = ±f N_weak (both legs to
            # ±Tmax are stored); the weak one takes the rest of the target
            if nA <= nB:
                err = _gross_slip(i, tA[0], tscA, slip, tgt - tscB[i, SC_DELTA], p)
                out[i, 3] = slip * f
            else:
                err = _gross_slip(i, tB[0], tscB, slip, tgt - tscA[i, SC_DELTA], p)
                out[i, 4] = slip * f
            if err != 0:
                out[i, 6] = err
            out[i, 0] = slip * f * Nw
            out[i, 1] = slip


# ------------------------------------------------ the plane case (paths)
#: Columns of the plane state's scalars sc2 (n, 8).
P2_N, P2_ALPHA, P2_TX, P2_TY, P2_DX, P2_DY, P2_XMAX, P2_SLIP = range(8)


@njit(**_jit)
def disp_substep_plane(u0, n0, a0, d0x, d0y, u1, write, a1, d1x, d1y, xmax, p, J):
    """The displacement substep of :func:`disp_substep` with T turning in
    its plane: each spring's tangential displacement is a 2-vector u_j (S, 2)
    with the circular Coulomb limit |u_j| ≤ L_j (radial return, as the numpy
    law).  J (2, 2) receives ∂T/∂δ1 at fixed structure (stick: w_j I;
    sliding: w_j L_j/|u_t| (I − e eᵀ)).  Returns (Tx, Ty, n1, slip, err)."""
    S = int(p[P_S])
    Estar = p[P_ESTAR]
    Gstar = p[P_GSTAR]
    Rstar = p[P_RSTAR]
    f = p[P_F]
    err = 0
    if a1 > 0.0 and np.sqrt(a1 * Rstar) > xmax * (1 + 1e-9):
        err = ERR_GRID
    n1 = n_contact(a1, xmax, S, Rstar)
    w = 2.0 * xmax / S
    nn = float(n1)
    sum_gp = nn * a1 - xmax * xmax / (S * S * Rstar) * nn * (4.0 * nn * nn - 1.0) / 12.0
    tot = Estar * w * sum_gp
    Nex = _hforce(a1, p[P_HK])
    scale = Nex / tot if tot > 0.0 else 0.0
    cL = f * scale * Estar / Gstar
    ddx = d1x - d0x
    ddy = d1y - d0y
    da = a1 - a0
    da_safe = da if abs(da) > 0.0 else 1.0
    sx = 0.0
    sy = 0.0
    jxx = 0.0
    jxy = 0.0
    jyy = 0.0
    nstick = 0
    for j in range(n1):
        gsq = _gsq(j, xmax, S, Rstar)
        L = cL * (a1 - gsq)
        if j < n0:
            wt = 1.0
            utx = u0[j, 0] + ddx
            uty = u0[j, 1] + ddy
        else:
            th = (gsq - a0) / da_safe
            if th < 0.0:
                th = 0.0
            elif th > 1.0:
                th = 1.0
            wt = 1.0 - th
            utx = wt * ddx
            uty = wt * ddy
        un = np.sqrt(utx * utx + uty * uty)
        if un > L:
            fac = L / un
            ux = utx * fac
            uy = uty * fac
            ex = utx / un
            ey = uty / un
            c = wt * fac
            jxx += c * (1.0 - ex * ex)
            jxy -= c * ex * ey
            jyy += c * (1.0 - ey * ey)
        else:
            ux = utx
            uy = uty
            jxx += wt
            jyy += wt
            nstick += 1
        if write:
            u1[j, 0] = ux
            u1[j, 1] = uy
        sx += ux
        sy += uy
    k = Gstar * w
    J[0, 0] = k * jxx
    J[0, 1] = k * jxy
    J[1, 0] = k * jxy
    J[1, 1] = k * jyy
    return k * sx, k * sy, n1, n1 > 0 and nstick == 0, err


@njit(**_jit)
def force_substep_plane(u0, a0, T0x, T0y, d0x, d0y, u1, N1, T1x, T1y, xmax, p, J):
    """The force substep of :func:`force_substep` in the plane: α1 from
    Hertz, δ1 (2) from Newton on the springs with their 2 × 2 Jacobian (the
    numpy law's start and convergence test).  Returns (α1, δ1x, δ1y, slip, err)."""
    if not N1 > 0.0:
        return 0.0, d0x, d0y, False, 0
    a1 = _approach(N1, p[P_HK])
    S = int(p[P_S])
    n0 = n_contact(a0, xmax, S, p[P_RSTAR])
    H0 = _H0(N1, p)
    fN = p[P_F] * N1
    tol = p[P_TOL]
    maxit = int(p[P_MAXIT])
    dx = d0x + (T1x - T0x) / H0
    dy = d0y + (T1y - T0y) / H0
    conv = False
    slip = False
    for it in range(maxit):
        Tx, Ty, _, slip, err = disp_substep_plane(u0, n0, a0, d0x, d0y, u1, True, a1, dx, dy, xmax, p, J)
        if err != 0:
            return a1, dx, dy, slip, err
        if conv:
            break
        rx = Tx - T1x
        ry = Ty - T1y
        a = J[0, 0] + 1e-12 * H0
        b = J[0, 1]
        d = J[1, 1] + 1e-12 * H0
        det = a * d - b * b
        sx = (d * rx - b * ry) / det
        sy = (a * ry - b * rx) / det
        dx -= sx
        dy -= sy
        dscale = np.sqrt(dx * dx + dy * dy) + fN / H0
        conv = np.sqrt(rx * rx + ry * ry) / fN < tol or np.sqrt(sx * sx + sy * sy) < 1e-13 * dscale
    if not conv:
        return a1, dx, dy, slip, ERR_NEWTON
    return a1, dx, dy, slip, 0


@njit(**_jit)
def force_legs_plane(u, sc, N1, T1, k, p, tu, tsc, flags, i0, i1):
    """Force legs in the plane of contacts i0 ≤ i < i1 from (u (n, S, 2),
    sc (n, 8): N, α, Tx, Ty, δx, δy, x_max, slip) to (N1 (n,), T1 (n, 2)) in k
    equal substeps, into (tu, tsc) (tu zero beyond the springs in contact on
    entry).  flags[i]: the error code.  Returns the number of failures."""
    S = u.shape[1]
    scratch = np.empty((S, 2))
    J = np.empty((2, 2))
    bad = 0
    for i in range(i0, i1):
        xmax = sc[i, P2_XMAX]
        Nc = sc[i, P2_N]
        Tcx = sc[i, P2_TX]
        Tcy = sc[i, P2_TY]
        a = sc[i, P2_ALPHA]
        Tx = Tcx
        Ty = Tcy
        dx = sc[i, P2_DX]
        dy = sc[i, P2_DY]
        src = u[i]
        slip = False
        e = 0
        for j in range(1, k + 1):
            w = j / k
            Nj = Nc + w * (N1[i] - Nc)
            Tjx = Tcx + w * (T1[i, 0] - Tcx)
            Tjy = Tcy + w * (T1[i, 1] - Tcy)
            if j > 1:
                for q in range(n_contact(a, xmax, S, p[P_RSTAR])):
                    scratch[q, 0] = tu[i, q, 0]
                    scratch[q, 1] = tu[i, q, 1]
                src = scratch
            a1, dx, dy, slip, e = force_substep_plane(src, a, Tx, Ty, dx, dy, tu[i], Nj, Tjx, Tjy, xmax, p, J)
            if e != 0:
                break
            n_old = n_contact(a, xmax, S, p[P_RSTAR])
            n_new = n_contact(a1, xmax, S, p[P_RSTAR])
            for q in range(n_new, n_old):
                tu[i, q, 0] = 0.0
                tu[i, q, 1] = 0.0
            a = a1
            closed = Nj > 0.0
            Tx = Tjx if closed else 0.0
            Ty = Tjy if closed else 0.0
        flags[i] = e
        if e != 0:
            bad += 1
            continue
        tsc[i, P2_N] = _hforce(a, p[P_HK])
        tsc[i, P2_ALPHA] = a
        tsc[i, P2_TX] = Tx
        tsc[i, P2_TY] = Ty
        tsc[i, P2_DX] = dx
        tsc[i, P2_DY] = dy
        tsc[i, P2_XMAX] = xmax
        tsc[i, P2_SLIP] = 1.0 if slip else 0.0
    return bad
