"""Compiled per-contact kernel of the yield-cone law for a tangential force
turning in its plane (report §4.1, Eqs. 9–17; Appendix C, subroutine CONTACT).

The force drive and the displacement drive of
:class:`skfem_granular.contact.yield_cone.YieldConeLaw` (``force_step``,
``displacement_step``, hence ``follow_force_path``,
``follow_displacement_path`` and the ``contact`` subcommand) run here.  The
vectorised numpy law of :mod:`.yield_cone` (``backend="numpy"``) is the
reference the tests compare with: this kernel is the same algorithm, written
per contact, and agrees with it to round-off when no merge is made.
:mod:`.kernel` is the special case of a tangential force on one line (the FE
element).

The plane algorithm
-------------------
The stack of groups of :mod:`.yield_cone`: in group g the circles of radius
K ∈ [lo_g, hi_g] have centres C(K) = Q_g − K m_g, Q and m 2-vectors
(|m| ≤ 1; index 0 outermost).  A force substep (N0, T0) → (N1, T1):

1. shift (Eq. 17 with the cone semi-angle of Eq. 10): lo, hi += f dN,
   Q += f dN m; circles of negative radius vanish; with dN > 0 the cones whose
   apexes lie on the leg are born: a group [0, f dN], Q = T1,
   m = (T1 − T0)/(f dN);
2. drag (Mróz's rule): the circle K of a group is dragged by T1 iff
   |T1 − C(K)| > K, i.e. K < K*, K* the positive root of
   (1 − |m|²) K² − 2 (u·m) K − |u|² = 0, u = T1 − Q (closed form; |m| = 1:
   K* = −|u|²/(2 u·m)).  The dragged circles become one family tangent at
   T1 whose normal is that of the largest dragged circle;
3. displacement (Eq. 12 with the compliance density of Eq. 16 corrected, see
   docs/conventions.md): dδ = ∫ dT / H0 along the leg
   + Σ_groups [F0] u − [F1] (m' − m), F0, F1 the primitives of
   φ(K) = (1/(3 H0 fN)) (1 − K/fN)^(−4/3) and of K φ(K).

Analytic derivatives
--------------------
Forward mode written out by hand, as in :mod:`.kernel`, along ``nd``
directions at once (the last axis of every derivative array).  The force
drive uses three seeds, ∂/∂Tx1, ∂/∂Ty1, ∂/∂N1 of the end of the leg, giving
∂δ/∂(T, N) (n, 2, 3) in one pass through all substeps.  New in the plane:
the derivative of the unit normal of the dragged family,
d(v/|v|) = (dv − v̂ (v̂·dv))/|v|, and of the drag radius,
dK* = w·(du + K* dm)/(A K* − B), w = u + K* m (implicit derivative of the
quadratic; the tangent case |m| = 1 differentiates K* = −|u|²/(2 u·m) with
|m| fixed, as the numpy law does).

Displacement drive: per substep N1 = Hertz(α1) (explicit), T1 by Newton on
δ(T1) = δ1 with the 2×2 Jacobian ∂δ/∂T1 from two extra derivative directions,
guarded: a step that would leave the Coulomb disc |T| ≤ fN is shortened to go
half way from |T| to the rim (the compliance is singular there), and a step
is halved while it does not reduce |δ(T) − δ1|; gross
slip when δ1 lies beyond δ at the limit fN·e along the trial direction
e = (T0 + H0 (δ1 − δ0))/|…| (Eqs. 62–63 inverted; then T = fN e, every circle
tangent at T).  Newton converges when its step is below ``newton_tol``·fN
and the residual below 1e-8 fN/H0; when instead its iterates creep onto the
rim (δ1 out of reach inside the disc although not beyond along the trial
direction — the numpy law's unguarded Newton cycles there) the contact
slips along the direction of the last iterate, held fixed in the tangent.
The last evaluation carries five directions — the three seeds ∂/∂α1,
∂/∂δx1, ∂/∂δy1 of the leg end with T1 held, and ∂/∂Tx1, ∂/∂Ty1 — and
the implicit function theorem gives dT1 = J⁻¹ (dδ1 − ∂δ/∂seed|_T), which is
folded into the state's derivatives so they carry through the next substep:
the consistent tangent (n, 3, 3), rows (N, Tx, Ty), columns (α, δx, δy), of
the whole sub-stepped update.

Bounded history
---------------
As in :mod:`.kernel`: a merge removes one breakpoint b of the (now planar)
piecewise-linear curve of centres C(K) between its neighbours a < b < c and
replaces the two groups by the chord from C(a) to C(c).  The chord differs
from the stored curve by a vector e(K), zero at a and c, |e(K)| triangular
with its largest value |e_b| at b, |e_b| the 2-D distance of C(b) from the
chord.  The merge error is, with the same W as in :mod:`.kernel`,

    |e_b| (fN/H0) [W(y_a, y_b)/(b − a) + W(y_c, y_b)/(c − b)] / (3fN/(2H0)),

a relative error in δ.  The argument for it in the plane: the drag of a
circle of radius K by the force point T moves its centre C to the nearest
point of the closed disc of radius K about T — the metric projection onto a
convex set, which in the Euclidean plane as on the line does not expand
distances, |P(x) − P(y)| ≤ |x − y|; so after any later path the merged and
the unmerged centres of a circle stay within |e(K)| of each other, and δ,
which moves by ∫ φ ΔC dK, differs by at most ∫ φ |e(K)| dK after one drag
(firm non-expansiveness of the projection: |(P(x) − P(y)) − (x − y)| ≤
|x − y|).  It does not carry over to the law as implemented in the plane,
for two reasons stated rather than hidden: (i) a long sequence of drags
whose direction turns can rotate the difference of two centres without
shrinking it (worst case: twice the bound; on one line the projection is
also monotone and the factor is 1, as in :mod:`.kernel`); (ii) the law gives
every circle of a dragged set the normal of the *largest* dragged circle
(:mod:`.yield_cone`), which is not continuous in the stored curve: when a
merge moves that circle into another group the inner circles jump.
Measured (docs/kernel.md): after merging random plane histories down to 3
groups, 31 of 200 contacts deviate on later random plane legs by more than
the recorded bound, the worst by 21×, whatever the substeps.  In the plane
the recorded error is therefore an estimate; it is a proven bound for
histories and paths along a line of any direction
(tests/test_kernel_plane.py).  ``capacity`` and ``merge_tol`` act as in
:mod:`.kernel`; merges are counted and their errors summed per contact.

Units: kgf, cm, kgf/cm².  Compression positive (law signs).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from skfem_granular.contact.kernel import (_jit, _F, _W, _compliance_average, announce_compile,  # noqa: F401
                                           run_chunks, ROUNDOFF)

#: Rows of the per-direction scratch array of :func:`substep`.
_NTMP = 16
#: Error codes of the drives (returned per contact in ``flag``).
OK, OVERFLOW, NO_CONVERGENCE = 0, 1, 2


@njit(**_jit)
def _kstar(ux, uy, mx, my):
    """Drag radius K* of the family C(K) = Q − K m for the point Q + u
    (|u + K m| > K ⇔ K < K*) and its partials ∂K*/∂u (2), ∂K*/∂m (2): the
    numpy law's ``_drag_radius`` (same branches and thresholds)."""
    A = 1.0 - (mx * mx + my * my)
    B = ux * mx + uy * my
    C = ux * ux + uy * uy
    if A > 1e-12:
        disc = math.sqrt(B * B + A * C)
        if B >= 0.0:
            K = (B + disc) / A
        else:
            den = disc - B
            K = C / den if den > 0.0 else C
        D = A * K - B
        if not D > 0.0:
            return K, 0.0, 0.0, 0.0, 0.0
        wx = ux + K * mx
        wy = uy + K * my
        return K, wx / D, wy / D, K * wx / D, K * wy / D
    if A < -1e-12:          # |m| > 1: a newborn group with u = 0: all dragged
        return np.inf, 0.0, 0.0, 0.0, 0.0
    if B < 0.0:             # |m| = 1 (tangent family): K* = −|u|²/(2 u·m)
        K = -C / (2.0 * B)
        return K, -(ux + K * mx) / B, -(uy + K * my) / B, -K * ux / B, -K * uy / B
    if C > 0.0:
        return np.inf, 0.0, 0.0, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0, 0.0


@njit(**_jit)
def substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc, N1, dN1, T1x, T1y, dT1, tmp, f, cH):
    """One force substep of one contact to (N1, T1), in place.

    Q, m (W, 2), lo, hi (W,): the groups (index 0 outermost); dQ, dm
    (W, 2, nd), dlo, dhi (W, nd) their derivatives along nd directions;
    sc = [N, Tx, Ty, δx, δy, slip] and dsc (5, nd) the derivatives of N, Tx,
    Ty, δx, δy.  dN1 (nd,), dT1 (2, nd): the derivatives of the targets
    (dT1 is overwritten where T1 is scaled back into the Coulomb disc); tmp
    (_NTMP, nd) scratch.  Returns the new number of groups (−1: storage
    full).  No allocation.  Forces kgf, lengths cm."""
    W = lo.shape[0]
    nd = dsc.shape[1]
    N = sc[0]
    Tx = sc[1]
    Ty = sc[2]
    if not N1 > 0.0:
        # open: no force, history reset, δ unchanged
        sc[0] = 0.0
        sc[1] = 0.0
        sc[2] = 0.0
        sc[5] = 0.0
        for d in range(nd):
            dsc[0, d] = 0.0
            dsc[1, d] = 0.0
            dsc[2, d] = 0.0
        return 0
    fN1 = f * N1
    # keep T inside the failure circle
    Tm = math.sqrt(T1x * T1x + T1y * T1y)
    cap = fN1 * (1.0 - 1e-13)
    if Tm > cap:
        s_ = cap / Tm
        for d in range(nd):
            dTm = (T1x * dT1[0, d] + T1y * dT1[1, d]) / Tm
            ds = f * (1.0 - 1e-13) * dN1[d] / Tm - cap * dTm / (Tm * Tm)
            dT1[0, d] = s_ * dT1[0, d] + T1x * ds
            dT1[1, d] = s_ * dT1[1, d] + T1y * ds
        T1x *= s_
        T1y *= s_
    # a tangential move at round-off level is no move (value only)
    if math.sqrt((T1x - Tx) ** 2 + (T1y - Ty) ** 2) <= ROUNDOFF * fN1:
        T1x = Tx
        T1y = Ty
    closed0 = N > 0.0
    N0 = N if closed0 else 0.0
    el, el0, el1 = _compliance_average(N0, N1, cH)
    dlx = T1x - Tx
    dly = T1y - Ty
    # tmp rows: 0 dsh, 1 dKsq, 2 dKact, 3-4 dm_new, 5 dinvH0, 6 dfN, 7-8 dδ of the drag,
    # 9 dN0, 10-11 dv, 12-13 dm_born
    for d in range(nd):
        tmp[9, d] = dsc[0, d] if closed0 else 0.0
        tmp[0, d] = f * (dN1[d] - tmp[9, d])
        tmp[7, d] = 0.0
        tmp[8, d] = 0.0
    # ---- rule 1: shift
    dNv = N1 - N0
    sh = f * dNv
    if abs(dNv) <= ROUNDOFF * abs(N0):
        sh = 0.0
    for g in range(ng):
        lo[g] += sh
        hi[g] += sh
        Q[g, 0] += sh * m[g, 0]
        Q[g, 1] += sh * m[g, 1]
        for d in range(nd):
            dsh = tmp[0, d]
            dlo[g, d] += dsh
            dhi[g, d] += dsh
            dQ[g, 0, d] += dsh * m[g, 0] + sh * dm[g, 0, d]
            dQ[g, 1, d] += dsh * m[g, 1] + sh * dm[g, 1, d]
        if lo[g] < 0.0:
            lo[g] = 0.0
            for d in range(nd):
                dlo[g, d] = 0.0
    k = 0
    for g in range(ng):
        if hi[g] > 0.0:
            k += 1
    ng = k
    if sh > 0.0:
        mbx = (T1x - Tx) / sh
        mby = (T1y - Ty) / sh
        top = ng - 1
        scale = max(math.sqrt(T1x * T1x + T1y * T1y), fN1) + 1e-300
        same = False
        if ng > 0:
            same = (math.sqrt((Q[top, 0] - T1x) ** 2 + (Q[top, 1] - T1y) ** 2) <= 1e-13 * scale
                    and math.sqrt((m[top, 0] - mbx) ** 2 + (m[top, 1] - mby) ** 2) <= 1e-12)
        if same:
            lo[top] = 0.0
            for d in range(nd):
                dlo[top, d] = 0.0
        else:
            if ng >= W:
                return -1
            Q[ng, 0] = T1x
            Q[ng, 1] = T1y
            m[ng, 0] = mbx
            m[ng, 1] = mby
            lo[ng] = 0.0
            hi[ng] = sh
            for d in range(nd):
                dQ[ng, 0, d] = dT1[0, d]
                dQ[ng, 1, d] = dT1[1, d]
                dm[ng, 0, d] = (dT1[0, d] - dsc[1, d] - mbx * tmp[0, d]) / sh
                dm[ng, 1, d] = (dT1[1, d] - dsc[2, d] - mby * tmp[0, d]) / sh
                dlo[ng, d] = 0.0
                dhi[ng, d] = tmp[0, d]
            ng += 1
    # ---- rules 2, 3: drag at N1 and the displacement
    invH0 = cH * N1 ** (-1.0 / 3.0)
    ddx = 0.0
    ddy = 0.0
    gross = False
    if ng > 0:
        q = -1
        for g in range(ng - 1, -1, -1):
            Ks = _kstar(T1x - Q[g, 0], T1y - Q[g, 1], m[g, 0], m[g, 1])[0]
            if not Ks >= hi[g]:
                q = g
                break
        partial = False
        Ksq = 0.0
        if q >= 0:
            Ksq, kux, kuy, kmx, kmy = _kstar(T1x - Q[q, 0], T1y - Q[q, 1], m[q, 0], m[q, 1])
            partial = Ksq > lo[q]
            if partial:
                for d in range(nd):
                    tmp[1, d] = (kux * (dT1[0, d] - dQ[q, 0, d]) + kuy * (dT1[1, d] - dQ[q, 1, d])
                                 + kmx * dm[q, 0, d] + kmy * dm[q, 1, d])
        gross = q < 0
        dragged = partial or gross or (q + 1 < ng)
        if dragged:
            if partial:
                j = q
                Kact = Ksq
                for d in range(nd):
                    tmp[2, d] = tmp[1, d]
            else:
                j = 0 if gross else q + 1
                Kact = hi[j]
                for d in range(nd):
                    tmp[2, d] = dhi[j, d]
            vx = T1x - (Q[j, 0] - Kact * m[j, 0])
            vy = T1y - (Q[j, 1] - Kact * m[j, 1])
            vn = math.sqrt(vx * vx + vy * vy)
            if vn > 1e-300:
                mnx = vx / vn
                mny = vy / vn
                for d in range(nd):
                    dvx = dT1[0, d] - dQ[j, 0, d] + tmp[2, d] * m[j, 0] + Kact * dm[j, 0, d]
                    dvy = dT1[1, d] - dQ[j, 1, d] + tmp[2, d] * m[j, 1] + Kact * dm[j, 1, d]
                    pr = mnx * dvx + mny * dvy
                    tmp[3, d] = (dvx - mnx * pr) / vn
                    tmp[4, d] = (dvy - mny * pr) / vn
            else:
                mnx = m[j, 0]
                mny = m[j, 1]
                for d in range(nd):
                    tmp[3, d] = dm[j, 0, d]
                    tmp[4, d] = dm[j, 1, d]
            for d in range(nd):
                tmp[5, d] = -invH0 / (3.0 * N1) * dN1[d]
                tmp[6, d] = f * dN1[d]
            g0 = q if q >= 0 else 0
            for g in range(g0, ng):
                if g > q:
                    up = hi[g]
                elif partial:
                    up = Ksq
                else:
                    continue
                a = lo[g]
                ux = T1x - Q[g, 0]
                uy = T1y - Q[g, 1]
                dmgx = mnx - m[g, 0]
                dmgy = mny - m[g, 1]
                F0a, F1a, F0a_K, F0a_i, F0a_f, F1a_K, F1a_i, F1a_f = _F(a, invH0, fN1)
                F0b, F1b, F0b_K, F0b_i, F0b_f, F1b_K, F1b_i, F1b_f = _F(up, invH0, fN1)
                dF0 = F0b - F0a
                dF1 = F1b - F1a
                ddx += dF0 * ux - dF1 * dmgx
                ddy += dF0 * uy - dF1 * dmgy
                for d in range(nd):
                    dup = dhi[g, d] if g > q else tmp[1, d]
                    ddF0 = (F0b_K * dup - F0a_K * dlo[g, d] + (F0b_i - F0a_i) * tmp[5, d]
                            + (F0b_f - F0a_f) * tmp[6, d])
                    ddF1 = (F1b_K * dup - F1a_K * dlo[g, d] + (F1b_i - F1a_i) * tmp[5, d]
                            + (F1b_f - F1a_f) * tmp[6, d])
                    tmp[7, d] += (ddF0 * ux + dF0 * (dT1[0, d] - dQ[g, 0, d]) - ddF1 * dmgx
                                  - dF1 * (tmp[3, d] - dm[g, 0, d]))
                    tmp[8, d] += (ddF0 * uy + dF0 * (dT1[1, d] - dQ[g, 1, d]) - ddF1 * dmgy
                                  - dF1 * (tmp[4, d] - dm[g, 1, d]))
            # the stack: pop fully dragged groups, trim the partial one, push
            newng = 0 if gross else q + 1
            if partial:
                lo[q] = Ksq
                for d in range(nd):
                    dlo[q, d] = tmp[1, d]
            if newng >= W:
                return -1
            Q[newng, 0] = T1x
            Q[newng, 1] = T1y
            m[newng, 0] = mnx
            m[newng, 1] = mny
            lo[newng] = 0.0
            hi[newng] = Kact
            for d in range(nd):
                dQ[newng, 0, d] = dT1[0, d]
                dQ[newng, 1, d] = dT1[1, d]
                dm[newng, 0, d] = tmp[3, d]
                dm[newng, 1, d] = tmp[4, d]
                dlo[newng, d] = 0.0
                dhi[newng, d] = tmp[2, d]
            ng = newng + 1
    # elastic part along the leg (exact for H0 ∝ N^(1/3))
    sc[3] += ddx + el * dlx
    sc[4] += ddy + el * dly
    for d in range(nd):
        de = el0 * tmp[9, d] + el1 * dN1[d]
        dsc[3, d] += tmp[7, d] + de * dlx + el * (dT1[0, d] - dsc[1, d])
        dsc[4, d] += tmp[8, d] + de * dly + el * (dT1[1, d] - dsc[2, d])
        dsc[0, d] = dN1[d]
        dsc[1, d] = dT1[0, d]
        dsc[2, d] = dT1[1, d]
    sc[0] = N1
    sc[1] = T1x
    sc[2] = T1y
    sc[5] = 1.0 if gross else 0.0
    return ng


# ------------------------------------------------------- bounded history
@njit(**_jit)
def _chord(Q, m, lo, hi, g):
    """(a, b, c, |e_b|) of the breakpoint between group g (outer, [b, c])
    and g + 1 (inner, [a, b]): |e_b| the distance in the plane of C(b) from
    the chord C(a)–C(c)."""
    a = lo[g + 1]
    b = hi[g + 1]
    c = hi[g]
    if c - a <= 0.0:
        return a, b, c, 0.0
    ex = 0.0
    ey = 0.0
    for k in range(2):
        Ca = Q[g + 1, k] - a * m[g + 1, k]
        Cb = Q[g + 1, k] - b * m[g + 1, k]
        Cc = Q[g, k] - c * m[g, k]
        r = Cb - (Ca + (Cc - Ca) * (b - a) / (c - a))
        if k == 0:
            ex = r
        else:
            ey = r
    return a, b, c, math.sqrt(ex * ex + ey * ey)


@njit(**_jit)
def merge_error(Q, m, lo, hi, g, fN):
    """Relative merge error (in δ, per 3fN/(2H0)) of removing the breakpoint
    between group g (outer, [b, c]) and g + 1 (inner, [a, b]); |e_b| is the
    distance in the plane of C(b) from the chord."""
    a, b, c, e = _chord(Q, m, lo, hi, g)
    if e == 0.0:
        return 0.0
    ya = max(1.0 - a / fN, 0.0)
    yb = max(1.0 - b / fN, 1e-300)
    yc = max(1.0 - c / fN, 0.0)
    s = 0.0
    if b - a > 0.0:
        s += max(_W(ya, yb), 0.0) / (b - a)
    if c - b > 0.0:
        s += max(_W(yc, yb), 0.0) / (c - b)
    return (2.0 / 3.0) * e * s


@njit(**_jit)
def _merge_error_floor(Q, m, lo, hi, g, fN):
    """A lower bound of :func:`merge_error` without its powers: φ(K) ≥ φ(0)
    = 1/(3 H0 fN) and ∫|e| dK = |e_b| (c − a)/2 give |e_b| (c − a)/(9 fN²)."""
    a, b, c, e = _chord(Q, m, lo, hi, g)
    return e * (c - a) / (9.0 * fN * fN)


@njit(**_jit)
def _do_merge(Q, m, lo, hi, g, ng):
    """Replace groups g and g + 1 by the chord over [lo_{g+1}, hi_g]."""
    a = lo[g + 1]
    c = hi[g]
    for k in range(2):
        Ca = Q[g + 1, k] - a * m[g + 1, k]
        Cc = Q[g, k] - c * m[g, k]
        mm = (Ca - Cc) / (c - a) if c - a > 0.0 else m[g, k]
        Q[g, k] = Ca + a * mm
        m[g, k] = mm
    lo[g] = a
    for k in range(g + 1, ng - 1):
        Q[k, 0] = Q[k + 1, 0]
        Q[k, 1] = Q[k + 1, 1]
        m[k, 0] = m[k + 1, 0]
        m[k, 1] = m[k + 1, 1]
        lo[k] = lo[k + 1]
        hi[k] = hi[k + 1]
    return ng - 1


@njit(**_jit)
def bound_history(Q, m, lo, hi, ng, N, f, capacity, tol, stats):
    """Merge breakpoints with error ≤ tol, then the cheapest ones until
    ng ≤ capacity.  stats[0] += merges, stats[1] += their errors,
    stats[2] = max(stats[2], largest single error).  Returns ng.  (The
    same merges as :func:`.kernel.bound_history`; within capacity the
    breakpoints whose error floor exceeds tol are skipped unevaluated.)"""
    if ng < 2 or not N > 0.0:
        return ng
    fN = f * N
    while ng >= 2:
        best = -1
        berr = np.inf
        over = ng > capacity
        for g in range(ng - 1):
            # within capacity only a breakpoint whose error may be ≤ tol
            # matters (margins for the round-off of the evaluated error)
            if not over and 0.5 * _merge_error_floor(Q, m, lo, hi, g, fN) > tol + 1e-14:
                continue
            e = merge_error(Q, m, lo, hi, g, fN)
            if e < berr:
                berr = e
                best = g
        if berr <= tol or ng > capacity:
            ng = _do_merge(Q, m, lo, hi, best, ng)
            stats[0] += 1.0
            stats[1] += berr
            if berr > stats[2]:
                stats[2] = berr
        else:
            break
    return ng


# ------------------------------------------------------------ storage
@njit(**_jit)
def _scratch(W, nd):
    """Work arrays of one contact (groups of width W, derivatives along nd
    directions), allocated once per range of contacts."""
    return (np.empty((W, 2)), np.empty((W, 2)), np.empty(W), np.empty(W), np.empty((W, 2, nd)),
            np.empty((W, 2, nd)), np.empty((W, nd)), np.empty((W, nd)), np.empty(6), np.empty((5, nd)))


@njit(**_jit)
def _load(i, C, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc):
    """Contact i of the committed arrays C into the work arrays, derivatives
    zero.  Returns ng."""
    cQ, cm, clo, chi, cng, cN, cT, cD, cslip, cst = C
    ng = cng[i]
    nd = dsc.shape[1]
    for g in range(ng):
        for k in range(2):
            Q[g, k] = cQ[i, g, k]
            m[g, k] = cm[i, g, k]
            for d in range(nd):
                dQ[g, k, d] = 0.0
                dm[g, k, d] = 0.0
        lo[g] = clo[i, g]
        hi[g] = chi[i, g]
        for d in range(nd):
            dlo[g, d] = 0.0
            dhi[g, d] = 0.0
    sc[0] = cN[i]
    sc[1] = cT[i, 0]
    sc[2] = cT[i, 1]
    sc[3] = cD[i, 0]
    sc[4] = cD[i, 1]
    sc[5] = 1.0 if cslip[i] else 0.0
    for r in range(5):
        for d in range(nd):
            dsc[r, d] = 0.0
    return ng


@njit(**_jit)
def _store(i, Q, m, lo, hi, ng, sc, O):
    """Contact i of the work arrays into the arrays O (slots at or past ng
    are not written: the caller allocates O zeroed)."""
    oQ, om, olo, ohi, ong, oN, oT, oD, oslip, ost = O
    for g in range(ng):
        for k in range(2):
            oQ[i, g, k] = Q[g, k]
            om[i, g, k] = m[g, k]
        olo[i, g] = lo[g]
        ohi[i, g] = hi[g]
    ong[i] = ng
    oN[i] = sc[0]
    oT[i, 0] = sc[1]
    oT[i, 1] = sc[2]
    oD[i, 0] = sc[3]
    oD[i, 1] = sc[4]
    oslip[i] = sc[5] > 0.5


@njit(**_jit)
def _copy(ng, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc, Q2, m2, lo2, hi2, dQ2, dm2, dlo2, dhi2, sc2, dsc2):
    """Copy the work state (values and derivatives) of ng groups."""
    nd = dsc.shape[1]
    for g in range(ng):
        for k in range(2):
            Q2[g, k] = Q[g, k]
            m2[g, k] = m[g, k]
            for d in range(nd):
                dQ2[g, k, d] = dQ[g, k, d]
                dm2[g, k, d] = dm[g, k, d]
        lo2[g] = lo[g]
        hi2[g] = hi[g]
        for d in range(nd):
            dlo2[g, d] = dlo[g, d]
            dhi2[g, d] = dhi[g, d]
    for r in range(6):
        sc2[r] = sc[r]
    for r in range(5):
        for d in range(nd):
            dsc2[r, d] = dsc[r, d]


# ------------------------------------------------------------ force drive
@njit(**_jit)
def force_legs(C, N1, T1, k, f, cH, capacity, tol, O, derivs, flag, i0, i1):
    """Force legs of the contacts i0 ≤ i < i1 from the committed arrays C to
    (N1 (n,), T1 (n, 2)) in k equal substeps, into the arrays O, with the
    history bounded after the leg.  C, O: tuples (Q (n, W, 2), m (n, W, 2),
    lo, hi (n, W), ng (n,), N (n,), T (n, 2), δ (n, 2), slip (n,) bool,
    st (n, 3): merges, sum and largest of their errors).  derivs (n, 2, 3):
    ∂δ/∂(Tx1, Ty1, N1).  flag (n,): 0, or 1 where the storage overflowed.
    The width W of O (≥ that of C) is the work storage: the largest ng of
    C plus 2k + 2 suffices.  Returns the number of flagged contacts.
    Releases the GIL
    (:func:`.kernel.run_chunks` runs ranges in threads)."""
    nd = 3
    Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc = _scratch(O[2].shape[1], nd)
    tmp = np.empty((_NTMP, nd))
    dN1 = np.zeros(nd)
    dT1 = np.zeros((2, nd))
    cst = C[9]
    ost = O[9]
    bad = 0
    for i in range(i0, i1):
        ng = _load(i, C, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
        N0 = sc[0]
        T0x = sc[1]
        T0y = sc[2]
        for s in range(3):
            ost[i, s] = cst[i, s]
        flag[i] = 0
        for j in range(1, k + 1):
            w = j / k
            for d in range(nd):
                dN1[d] = w if d == 2 else 0.0
                dT1[0, d] = w if d == 0 else 0.0
                dT1[1, d] = w if d == 1 else 0.0
            ng = substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc, N0 + w * (N1[i] - N0), dN1,
                         T0x + w * (T1[i, 0] - T0x), T0y + w * (T1[i, 1] - T0y), dT1, tmp, f, cH)
            if ng < 0:
                break
        if ng < 0:
            flag[i] = OVERFLOW
            bad += 1
            continue
        ng = bound_history(Q, m, lo, hi, ng, sc[0], f, capacity, tol, ost[i])
        _store(i, Q, m, lo, hi, ng, sc, O)
        for c in range(2):
            for d in range(3):
                derivs[i, c, d] = dsc[3 + c, d]
    return bad


# ------------------------------------------------------ displacement drive
@njit(**_jit)
def _solve2(a, b, c, d, rx, ry):
    det = a * d - b * c
    return (d * rx - b * ry) / det, (a * ry - c * rx) / det


@njit(**_jit)
def _gross_slip(Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc, Nj, dNj, f, ex, ey, tmp, djx, djy, w):
    """Contact in gross slip at T = fN e carrying δ = (djx, djy): every
    circle tangent at T (one group Q = T, m = e, K ∈ [0, fN]).  dNj (3,):
    dN along the three seeds; tmp[10:12, :3] de; w the weight of the leg
    end in this substep's δ target."""
    nd = dsc.shape[1]
    fN = f * Nj
    for d in range(3):
        dex = tmp[10, d]
        dey = tmp[11, d]
        dfN = f * dNj[d]
        dsc[0, d] = dNj[d]
        dsc[1, d] = dfN * ex + fN * dex
        dsc[2, d] = dfN * ey + fN * dey
        dsc[3, d] = w if d == 1 else 0.0
        dsc[4, d] = w if d == 2 else 0.0
        dQ[0, 0, d] = dsc[1, d]
        dQ[0, 1, d] = dsc[2, d]
        dm[0, 0, d] = dex
        dm[0, 1, d] = dey
        dlo[0, d] = 0.0
        dhi[0, d] = dfN
    for d in range(3, nd):
        for r in range(5):
            dsc[r, d] = 0.0
        dQ[0, 0, d] = 0.0
        dQ[0, 1, d] = 0.0
        dm[0, 0, d] = 0.0
        dm[0, 1, d] = 0.0
        dlo[0, d] = 0.0
        dhi[0, d] = 0.0
    Q[0, 0] = fN * ex
    Q[0, 1] = fN * ey
    m[0, 0] = ex
    m[0, 1] = ey
    lo[0] = 0.0
    hi[0] = fN
    sc[0] = Nj
    sc[1] = fN * ex
    sc[2] = fN * ey
    sc[3] = djx
    sc[4] = djy
    sc[5] = 1.0


@njit(**_jit)
def displacement_legs(C, alpha0, alpha1, delta1, k, f, cH, kH, newton_tol, max_newton, capacity, tol, O, D, flag,
                      i0, i1):
    """Displacement legs of the contacts i0 ≤ i < i1 from the committed
    arrays C (approach α0 (n,), cm) to (α1 (n,), δ1 (n, 2), cm) in k equal
    substeps, into the arrays O (layout of :func:`force_legs`; the approach
    is the caller's: α1).  Per
    substep N = kH α^(3/2) (Hertz, kgf; 0 for α ≤ 0: open, T = 0, δ taken)
    and T by Newton on δ(T) = δ1 inside the Coulomb disc, or gross slip
    T = fN e.  D (n, 3, 3): the consistent tangent, rows (N, Tx, Ty),
    columns (α1, δx1, δy1).  flag (n,): 0, 1 storage overflow, 2 Newton did
    not converge in max_newton iterations.  Returns the number flagged."""
    nd = 5
    W = O[2].shape[1]
    Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc = _scratch(W, nd)
    Qb, mb, lob, hib, dQb, dmb, dlob, dhib, scb, dscb = _scratch(W, nd)
    tmp = np.empty((_NTMP, nd))
    dN1 = np.zeros(nd)
    dT1 = np.zeros((2, nd))
    dNj = np.zeros(3)
    cst = C[9]
    ost = O[9]
    bad = 0
    for i in range(i0, i1):
        flag[i] = 0
        ng = _load(i, C, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
        for s in range(3):
            ost[i, s] = cst[i, s]
        a0 = alpha0[i]
        d0x = sc[3]
        d0y = sc[4]
        for j in range(1, k + 1):
            w = j / k
            aj = a0 + w * (alpha1[i] - a0)
            if aj > 0.0:
                Nj = kH * aj * math.sqrt(aj)
                dNa = 1.5 * kH * math.sqrt(aj) * w
            else:
                Nj = 0.0
                dNa = 0.0
            djx = d0x + w * (delta1[i, 0] - d0x)
            djy = d0y + w * (delta1[i, 1] - d0y)
            dNj[0] = dNa
            dNj[1] = 0.0
            dNj[2] = 0.0
            if not Nj > 0.0:
                for d in range(nd):
                    dN1[d] = 0.0
                    dT1[0, d] = 0.0
                    dT1[1, d] = 0.0
                ng = substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc, 0.0, dN1, 0.0, 0.0, dT1, tmp, f, cH)
                sc[3] = djx
                sc[4] = djy
                for d in range(nd):
                    dsc[3, d] = w if d == 1 else 0.0
                    dsc[4, d] = w if d == 2 else 0.0
                continue
            fN = f * Nj
            H0 = Nj ** (1.0 / 3.0) / cH
            ttx = sc[1] + H0 * (djx - sc[3])
            tty = sc[2] + H0 * (djy - sc[4])
            tn = math.sqrt(ttx * ttx + tty * tty)
            if tn > 0.0:
                ex = ttx / tn
                ey = tty / tn
            else:
                ex = 1.0
                ey = 0.0
            # gross slip test: δ at the limit along e
            _copy(ng, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc, Qb, mb, lob, hib, dQb, dmb, dlob, dhib, scb, dscb)
            for d in range(nd):
                dN1[d] = 0.0
                dT1[0, d] = 0.0
                dT1[1, d] = 0.0
            lim = fN * (1.0 - 1e-10)
            ngb = substep(Qb, mb, lob, hib, dQb, dmb, dlob, dhib, ng, scb, dscb, Nj, dN1, lim * ex, lim * ey,
                          dT1, tmp, f, cH)
            if ngb < 0:
                ng = -1
                break
            beyond = (djx - scb[3]) * ex + (djy - scb[4]) * ey >= 0.0
            if beyond:
                # gross slip along the trial direction (its rotation with δ
                # and, through H0(N), with α is part of the tangent)
                for d in range(3):
                    dH0 = H0 * dNj[d] / (3.0 * Nj)
                    dttx = dsc[1, d] + dH0 * (djx - sc[3]) + H0 * ((w if d == 1 else 0.0) - dsc[3, d])
                    dtty = dsc[2, d] + dH0 * (djy - sc[4]) + H0 * ((w if d == 2 else 0.0) - dsc[4, d])
                    if tn > 0.0:
                        pr = ex * dttx + ey * dtty
                        tmp[10, d] = (dttx - ex * pr) / tn
                        tmp[11, d] = (dtty - ey * pr) / tn
                    else:
                        tmp[10, d] = 0.0
                        tmp[11, d] = 0.0
                _gross_slip(Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc, Nj, dNj, f, ex, ey, tmp, djx, djy, w)
                ng = 1
                continue
            # Newton for T inside the disc
            t0 = min(tn, fN * 0.999)
            Tx = t0 * ex
            Ty = t0 * ey
            capn = fN * (1.0 - 1e-12)
            conv = False
            rim = False
            tnn = 0.0
            rprev = np.inf
            halvings = 0
            sx = 0.0
            sy = 0.0
            Tpx = Tx
            Tpy = Ty
            ngb = 0
            for it in range(max_newton):
                _copy(ng, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc, Qb, mb, lob, hib, dQb, dmb, dlob, dhib, scb,
                      dscb)
                for d in range(nd):
                    dN1[d] = 0.0
                    dT1[0, d] = 1.0 if d == 3 else 0.0
                    dT1[1, d] = 1.0 if d == 4 else 0.0
                ngb = substep(Qb, mb, lob, hib, dQb, dmb, dlob, dhib, ng, scb, dscb, Nj, dN1, Tx, Ty, dT1, tmp,
                              f, cH)
                if ngb < 0:
                    break
                rx = scb[3] - djx
                ry = scb[4] - djy
                rn = math.sqrt(rx * rx + ry * ry)
                if rn > rprev and it > 0 and halvings < 30:
                    # guard: the last step made the residual grow; halve it
                    sx *= 0.5
                    sy *= 0.5
                    Tx = Tpx - sx
                    Ty = Tpy - sy
                    halvings += 1
                    continue
                halvings = 0
                rprev = rn
                sx, sy = _solve2(dscb[3, 3], dscb[3, 4], dscb[4, 3], dscb[4, 4], rx, ry)
                Tpx = Tx
                Tpy = Ty
                Tx = Tx - sx
                Ty = Ty - sy
                tnn = math.sqrt(Tx * Tx + Ty * Ty)
                if tnn > capn:
                    # guard: a step leaving the disc goes half way to its rim
                    # along the step (the compliance is singular on the rim)
                    tp = math.sqrt(Tpx * Tpx + Tpy * Tpy)
                    target = max(0.5 * (tp + capn), tp)
                    bq = -(Tpx * sx + Tpy * sy)
                    aq = sx * sx + sy * sy
                    cq = tp * tp - target * target
                    lam = (-bq + math.sqrt(max(bq * bq - aq * cq, 0.0))) / aq if aq > 0.0 else 0.0
                    lam = min(max(lam, 0.0), 1.0)
                    Tx = Tpx - lam * sx
                    Ty = Tpy - lam * sy
                    tnn = math.sqrt(Tx * Tx + Ty * Ty)
                    if tnn > capn:
                        Tx *= capn / tnn
                        Ty *= capn / tnn
                    sx = Tpx - Tx
                    sy = Tpy - Ty
                err = math.sqrt(sx * sx + sy * sy) / (fN + 1e-300)
                if err < newton_tol:
                    if rn <= 1e-8 * fN * cH * Nj ** (-1.0 / 3.0):
                        conv = True
                    elif tnn >= capn * (1.0 - 1e-6):
                        # the iterates creep onto the rim with δ1 out of
                        # reach inside the disc: gross slip along their limit
                        rim = True
                    break
            if ngb < 0:
                ng = -1
                break
            if rim:
                tnn = math.sqrt(Tx * Tx + Ty * Ty)
                for d in range(3):
                    tmp[10, d] = 0.0          # the slip direction is held
                    tmp[11, d] = 0.0
                _gross_slip(Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc, Nj, dNj, f, Tx / tnn, Ty / tnn, tmp, djx, djy,
                            w)
                ng = 1
                continue
            if not conv:
                ng = -2
                break
            # the final evaluation: seeds of the leg end (T held) and ∂/∂T
            for d in range(nd):
                dN1[d] = dNj[d] if d < 3 else 0.0
                dT1[0, d] = 1.0 if d == 3 else 0.0
                dT1[1, d] = 1.0 if d == 4 else 0.0
            ng = substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc, Nj, dN1, Tx, Ty, dT1, tmp, f, cH)
            if ng < 0:
                break
            Ja = dsc[3, 3]
            Jb = dsc[3, 4]
            Jc = dsc[4, 3]
            Jd = dsc[4, 4]
            for d in range(3):
                # dT = J⁻¹ (dδ_target − ∂δ/∂seed at fixed T)
                tx, ty = _solve2(Ja, Jb, Jc, Jd, (w if d == 1 else 0.0) - dsc[3, d],
                                 (w if d == 2 else 0.0) - dsc[4, d])
                tmp[0, d] = tx
                tmp[1, d] = ty
            for d in range(3):
                tx = tmp[0, d]
                ty = tmp[1, d]
                for g in range(ng):
                    for c in range(2):
                        dQ[g, c, d] += dQ[g, c, 3] * tx + dQ[g, c, 4] * ty
                        dm[g, c, d] += dm[g, c, 3] * tx + dm[g, c, 4] * ty
                    dlo[g, d] += dlo[g, 3] * tx + dlo[g, 4] * ty
                    dhi[g, d] += dhi[g, 3] * tx + dhi[g, 4] * ty
                for r in range(5):
                    dsc[r, d] += dsc[r, 3] * tx + dsc[r, 4] * ty
            for d in range(3, nd):
                for g in range(ng):
                    for c in range(2):
                        dQ[g, c, d] = 0.0
                        dm[g, c, d] = 0.0
                    dlo[g, d] = 0.0
                    dhi[g, d] = 0.0
                for r in range(5):
                    dsc[r, d] = 0.0
            # on a converged contact the requested δ is kept
            sc[3] = djx
            sc[4] = djy
            for d in range(3):
                dsc[3, d] = w if d == 1 else 0.0
                dsc[4, d] = w if d == 2 else 0.0
        if ng < 0:
            flag[i] = OVERFLOW if ng == -1 else NO_CONVERGENCE
            bad += 1
            continue
        ng = bound_history(Q, m, lo, hi, ng, sc[0], f, capacity, tol, ost[i])
        _store(i, Q, m, lo, hi, ng, sc, O)
        for r in range(3):
            for d in range(3):
                D[i, r, d] = dsc[r, d]
    return bad


# ------------------------------------------------------------ force paths
@njit(**_jit)
def force_path(C, Np, Tp, ks, f, cH, capacity, tol, O, out_N, out_T, out_D, out_slip, flag):
    """Contact 0 of the committed arrays C along a force path of m points
    (Np (m,), Tp (m, 2), kgf): to each point in ks[j] equal substeps (0: no
    leg) with the history bounded after every leg — the same arithmetic as
    m calls of :func:`force_legs` — recording N, T, δ and the slip flag at
    every point; the final state in O (width: the larger of C's and
    capacity, plus 2 max(ks) + 2).  flag[0] = 1 if the storage overflowed
    (then the arrays hold the points before it).  Returns flag[0]."""
    nd = 3
    Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc = _scratch(O[2].shape[1], nd)
    tmp = np.empty((_NTMP, nd))
    dN1 = np.zeros(nd)
    dT1 = np.zeros((2, nd))
    ost = O[9]
    for s in range(3):
        ost[0, s] = C[9][0, s]
    flag[0] = 0
    ng = _load(0, C, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
    for p in range(Np.shape[0]):
        k = ks[p]
        if k > 0:
            # every leg starts with zero derivatives, as force_legs does
            for g in range(ng):
                for c in range(2):
                    for d in range(nd):
                        dQ[g, c, d] = 0.0
                        dm[g, c, d] = 0.0
                for d in range(nd):
                    dlo[g, d] = 0.0
                    dhi[g, d] = 0.0
            for r in range(5):
                for d in range(nd):
                    dsc[r, d] = 0.0
            N0 = sc[0]
            T0x = sc[1]
            T0y = sc[2]
            for j in range(1, k + 1):
                w = j / k
                for d in range(nd):
                    dN1[d] = w if d == 2 else 0.0
                    dT1[0, d] = w if d == 0 else 0.0
                    dT1[1, d] = w if d == 1 else 0.0
                ng = substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc, N0 + w * (Np[p] - N0), dN1,
                             T0x + w * (Tp[p, 0] - T0x), T0y + w * (Tp[p, 1] - T0y), dT1, tmp, f, cH)
                if ng < 0:
                    break
            if ng < 0:
                flag[0] = OVERFLOW
                return flag[0]
            ng = bound_history(Q, m, lo, hi, ng, sc[0], f, capacity, tol, ost[0])
        out_N[p] = sc[0]
        out_T[p, 0] = sc[1]
        out_T[p, 1] = sc[2]
        out_D[p, 0] = sc[3]
        out_D[p, 1] = sc[4]
        out_slip[p] = sc[5] > 0.5
    _store(0, Q, m, lo, hi, ng, sc, O)
    return flag[0]
