"""Compiled per-contact kernel of the yield-cone law for tangential forces on
one line (report §4.1, Eqs. 9–17; Appendix C, subroutine CONTACT).

This is the production integration of the yield-cone law wherever the
tangential force keeps one direction — every contact of the 2-D FE element
(:mod:`skfem_granular.fe.cells.sc_array`: T = 4R²σ12 along the contact
plane).  Paths with T turning in its plane run the plane kernel
(:mod:`.kernel_plane`); the vectorised numpy law of :mod:`.yield_cone` is the
tests' reference of both (they agree to round-off on 1-D paths).

One line of tangential force
----------------------------
With T = (T, 0) every yield circle is an interval [C − K, C + K] and the
stack of groups of :mod:`.yield_cone` (C(K) = Q − K m on K ∈ [lo, hi]) has
scalar Q and m.  The three rules of a step (N0, T0) → (N1, T1) are those of
:mod:`.yield_cone`:

1. shift: lo, hi += f dN, Q += f dN m; circles of negative radius vanish;
   with dN > 0 a group [0, f dN], Q = T1, m = (T1 − T0)/(f dN) is born;
2. drag: the circle K is dragged by T1 iff |T1 − C(K)| > K, i.e. for
   K < K* = |u| / (1 − s m) with u = T1 − Q, s = sign u (closed form of the
   2-D quadratic); the dragged circles become one family tangent at T1;
3. displacement: dδ = ∫ dT / H0 along the leg + Σ_groups [F0] u − [F1] (m' − m),
   F0, F1 the primitives of the Mindlin compliance density φ(K) and K φ(K),
   φ = (1/(3 H0 fN)) (1 − K/fN)^(−4/3) (Eq. 12 with Eq. 16 corrected, see
   docs/conventions.md).

Analytic derivatives
--------------------
Every quantity carries its derivatives along two directions (forward mode,
written out by hand): the seeds are d/dT1 and d/dN1 of the end of the leg, so
one pass gives δ, ∂δ/∂T and ∂δ/∂N through all substeps.  The discrete
structure (which groups are dragged) is fixed under an infinitesimal change,
so these are the exact derivatives of the piecewise-smooth update — what
complex-step differentiation of the numpy law gives (a test checks both, and
central finite differences).

Bounded history
---------------
At constant N the drag erases every group of an inner loop when the loop
closes (Masing's return-point memory, exact: no merge involved).  Where N
varies, return points do not coincide and groups accumulate; they are then
merged.  A merge removes one breakpoint b of the piecewise-linear curve of
centres C(K) between its neighbours a < b < c (the chord from C(a) to C(c)).
The drag is a projection and does not expand distances, so no later path
(at the same N) moves δ by more than

    ∫ φ(K) |e(K)| dK = |e_b| (fN/H0) [W(y_a, y_b)/(b − a) + W(y_c, y_b)/(c − b)],
    W(y1, y2) = y1 y2^(−1/3) + ½ y2^(2/3) − (3/2) y1^(2/3),   y = 1 − K/fN,

e the chord's distance from the stored curve (triangular, e_b at K = b).
This bound, divided by the displacement of gross slip from a virgin
state 3fN/(2H0), is the *merge error* (relative, in δ).  Breakpoints whose
error is below ``merge_tol`` are merged whenever they appear; when a contact
holds more than ``capacity`` groups the cheapest breakpoints are merged
until it fits, whatever their error.  Every merge is counted and each
contact accumulates the sum of its merge errors (an upper bound of its
state's deviation), reported per run.

Units: kgf, cm.  Compression positive (law signs).
"""
from __future__ import annotations

import os

import numpy as np
from concurrent.futures import ThreadPoolExecutor

from numba import njit

#: Relative size of a force change treated as round-off (as in .yield_cone).
ROUNDOFF = 1e-13


def _cache_possible():
    """Numba caches compiled kernels beside this file (``__pycache__``), or in
    NUMBA_CACHE_DIR, or in the user's cache directory; on a read-only install
    with no writable cache directory it would raise — then compile in memory
    at every start instead."""
    if os.environ.get("SKFEM_GRANULAR_NO_JIT_CACHE", ""):
        return False
    if os.environ.get("NUMBA_CACHE_DIR", ""):
        return True
    here = os.path.dirname(os.path.abspath(__file__))
    pyc = os.path.join(here, "__pycache__")
    if os.access(pyc if os.path.isdir(pyc) else here, os.W_OK):
        return True
    home = os.path.expanduser("~")
    for d in (os.environ.get("XDG_CACHE_HOME", ""), os.path.join(home, ".cache"), home):
        if d and os.path.isdir(d) and os.access(d, os.W_OK):
            return True
    return False


_CACHE = _cache_possible()

_jit = dict(cache=_CACHE, nogil=True, fastmath=False, error_model="numpy")


def threads():
    """Threads of the kernel: SKFEM_GRANULAR_THREADS, else NUMBA_NUM_THREADS,
    else the CPU count (a sweep worker pins it to 1)."""
    for var in ("SKFEM_GRANULAR_THREADS", "NUMBA_NUM_THREADS"):
        v = os.environ.get(var, "")
        if v.strip().isdigit() and int(v) >= 1:
            return int(v)
    return max(1, os.cpu_count() or 1)


_POOL = {}

#: Entry kernels already checked for a cold cache in this process.
_CHECKED = set()
#: What the user is told when an entry kernel is about to be compiled.
COMPILE_NOTICE = "compiling the contact kernel {name} (first run after an install, about 20 s)…"


def cache_is_warm(fn):
    """True when numba will load ``fn`` (an entry kernel) rather than compile
    it: compiled already in this process, or its cache index
    (``__pycache__/kernel.<name>-<line>.py311.nbi``, or under NUMBA_CACHE_DIR)
    exists and matches this source file.  Numba compiles a kernel without an
    explicit signature at its first call, and only the kernels called: a
    pure-shear run compiles ``series_shear`` and what it calls, not
    ``force_legs``."""
    if fn.signatures:
        return True
    cache = getattr(fn, "_cache", None)
    if not _CACHE or type(cache).__name__ == "NullCache":     # no disk cache: compiled at every start
        return False
    try:
        return bool(cache._cache_file._load_index())
    except Exception:          # numba internals moved: say nothing rather than fail
        return True


def announce_compile(fn, stream=None):
    """Once per entry kernel and process: if ``fn`` is about to be compiled
    (:func:`cache_is_warm` false), print :data:`COMPILE_NOTICE` to ``stream``
    (default stderr).  Returns True when it printed."""
    if fn in _CHECKED:
        return False
    _CHECKED.add(fn)
    if cache_is_warm(fn):
        return False
    import sys
    name = getattr(fn, "__name__", "kernel")
    print(COMPILE_NOTICE.format(name=name), file=stream or sys.stderr, flush=True)
    return True


def run_chunks(fn, n, *args, min_chunk=2048):
    """fn(*args, i0, i1) over [0, n) split into contiguous ranges run in
    threads (the kernels release the GIL); returns the sum of the results.
    The first call of an entry kernel whose cache is cold says so
    (:func:`announce_compile`)."""
    if fn not in _CHECKED:
        announce_compile(fn)
    nt = min(threads(), max(1, n // min_chunk))
    if nt <= 1:
        return fn(*args, 0, n)
    pool = _POOL.get(nt)
    if pool is None:
        pool = _POOL[nt] = ThreadPoolExecutor(max_workers=nt, thread_name_prefix="skfem-granular-kernel")
    cuts = [n * j // nt for j in range(nt + 1)]
    futs = [pool.submit(fn, *args, cuts[j], cuts[j + 1]) for j in range(nt)]
    return sum(int(f.result() or 0) for f in futs)


@njit(**_jit)
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(**_jit)
def _compliance_average(N0, N1, cH):
    """Mean of 1/H0 over N0 → N1 (1/H0 = cH N^(−1/3)) and its partial
    derivatives with respect to N0 and N1 (hertz.tangential_compliance_average)."""
    n0 = N0 if N0 > 0.0 else 0.0
    dN = N1 - n0
    if abs(dN) <= 1e-6 * abs(N1):
        Nm = 0.5 * (n0 + N1)
        r = dN / (2.0 * Nm)
        base = cH * Nm ** (-1.0 / 3.0)
        el = base * (1.0 + (2.0 / 27.0) * r * r)
        # d/dNm of base, d/dr of (1 + 2/27 r²); Nm, r as functions of N0, N1
        dbase = -base / (3.0 * Nm)
        dr1 = 1.0 / (2.0 * Nm) - dN / (4.0 * Nm * Nm)
        dr0 = -1.0 / (2.0 * Nm) - dN / (4.0 * Nm * Nm)
        poly = 1.0 + (2.0 / 27.0) * r * r
        d1 = 0.5 * dbase * poly + base * (4.0 / 27.0) * r * dr1
        d0 = 0.5 * dbase * poly + base * (4.0 / 27.0) * r * dr0
        if not N0 > 0.0:
            d0 = 0.0
        return el, d0, d1
    el = cH * 1.5 * (N1 ** (2.0 / 3.0) - n0 ** (2.0 / 3.0)) / dN
    d1 = (cH * N1 ** (-1.0 / 3.0) - el) / dN
    d0 = (el - cH * n0 ** (-1.0 / 3.0)) / dN if n0 > 0.0 else 0.0
    return el, d0, d1


@njit(**_jit)
def _push(Q, m, lo, hi, dQ, dm, dlo, dhi, i, T1, mi, hii, dQa, dQb, dma, dmb, dhia, dhib):
    """Push group i: centre T1 and slope mi over K in [0, hii], with the
    derivatives of Q, m and hi in the two directions (lo = 0, dlo = 0)."""
    Q[i] = T1
    m[i] = mi
    lo[i] = 0.0
    hi[i] = hii
    dQ[i, 0] = dQa
    dQ[i, 1] = dQb
    dm[i, 0] = dma
    dm[i, 1] = dmb
    dlo[i, 0] = 0.0
    dlo[i, 1] = 0.0
    dhi[i, 0] = dhia
    dhi[i, 1] = dhib


@njit(**_jit)
def _F(K, invH0, fN):
    """Primitives F0 = (1−x)^(−1/3)/H0 of φ and F1 = fN/H0 ((1−x)^(−1/3) +
    ½(1−x)^(2/3)) of Kφ, x = K/fN, and their partial derivatives
    (∂/∂K, ∂/∂invH0, ∂/∂fN)."""
    y = 1.0 - K / fN
    clamped = y < 1e-15
    if clamped:
        y = 1e-15
    c = y ** (-1.0 / 3.0)
    F0 = invH0 * c
    g = c + 0.5 / (c * c)
    F1 = fN * invH0 * g
    if clamped:
        dy_dK = 0.0
        dy_dfN = 0.0
    else:
        dy_dK = -1.0 / fN
        dy_dfN = K / (fN * fN)
    dc_dy = -(1.0 / 3.0) * c / y
    dg_dc = 1.0 - 1.0 / (c * c * c)
    F0_K = invH0 * dc_dy * dy_dK
    F0_i = c
    F0_f = invH0 * dc_dy * dy_dfN
    F1_K = fN * invH0 * dg_dc * dc_dy * dy_dK
    F1_i = fN * g
    F1_f = invH0 * g + fN * invH0 * dg_dc * dc_dy * dy_dfN
    return F0, F1, F0_K, F0_i, F0_f, F1_K, F1_i, F1_f


@njit(**_jit)
def _kstar(u, m):
    """Drag radius K* of the family C(K) = Q − K m for the point Q + u
    (|u + K m| > K ⇔ K < K*) and its partials (∂/∂u, ∂/∂m)."""
    A = 1.0 - m * m
    if A < -1e-12:                     # |m| > 1: a newborn group with u = 0: all dragged
        return np.inf, 0.0, 0.0
    if u == 0.0:
        return 0.0, 0.0, 0.0
    s = 1.0 if u > 0.0 else -1.0
    if A > 1e-12:
        den = 1.0 - s * m
        au = abs(u)
        return au / den, s / den, au * s / (den * den)
    # |m| = 1 (tangent family)
    if u * m < 0.0:
        # K* = −u/(2m)
        return -u / (2.0 * m), -1.0 / (2.0 * m), u / (2.0 * m * m)
    return np.inf, 0.0, 0.0


@njit(**_jit)
def substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc, N1, dN1a, dN1b, T1, dT1a, dT1b, f, cH):
    """One force substep of one contact to (N1, T1), in place.

    Q, m, lo, hi (W,): the groups (index 0 outermost); dQ, dm, dlo, dhi
    (W, 2) their derivatives along two directions; sc = [N, T, δ, slip] and
    dsc (3, 2) the derivatives of N, T, δ.  (dN1a, dT1a), (dN1b, dT1b): the
    derivatives of the targets along the two directions.  Returns the new
    number of groups (−1: storage full).  No allocation."""
    W = Q.shape[0]
    N = sc[0]
    T = sc[1]
    if not N1 > 0.0:
        # open: no force, history reset, δ unchanged
        sc[0] = 0.0
        sc[1] = 0.0
        sc[3] = 0.0
        dsc[0, 0] = 0.0
        dsc[0, 1] = 0.0
        dsc[1, 0] = 0.0
        dsc[1, 1] = 0.0
        return 0
    fN1 = f * N1
    # keep T inside the failure circle
    cap = fN1 * (1.0 - 1e-13)
    if abs(T1) > cap:
        sg = _sgn(T1)
        T1 = sg * cap
        dT1a = sg * f * (1.0 - 1e-13) * dN1a
        dT1b = sg * f * (1.0 - 1e-13) * dN1b
    # a tangential move at round-off level is no move (value only)
    if abs(T1 - T) <= ROUNDOFF * fN1:
        T1 = T
    closed0 = N > 0.0
    N0 = N if closed0 else 0.0
    dN0a = dsc[0, 0] if closed0 else 0.0
    dN0b = dsc[0, 1] if closed0 else 0.0
    dTa = dsc[1, 0]
    dTb = dsc[1, 1]
    el, el0, el1 = _compliance_average(N0, N1, cH)
    dTleg = T1 - T
    # ---- rule 1: shift
    dNv = N1 - N0
    sh = f * dNv
    if abs(dNv) <= ROUNDOFF * abs(N0):
        sh = 0.0
    dsha = f * (dN1a - dN0a)
    dshb = f * (dN1b - dN0b)
    for g in range(ng):
        lo[g] += sh
        hi[g] += sh
        Q[g] += sh * m[g]
        dlo[g, 0] += dsha
        dlo[g, 1] += dshb
        dhi[g, 0] += dsha
        dhi[g, 1] += dshb
        dQ[g, 0] += dsha * m[g] + sh * dm[g, 0]
        dQ[g, 1] += dshb * m[g] + sh * dm[g, 1]
        if lo[g] < 0.0:
            lo[g] = 0.0
            dlo[g, 0] = 0.0
            dlo[g, 1] = 0.0
    k = 0
    for g in range(ng):
        if hi[g] > 0.0:
            k += 1
    ng = k
    if sh > 0.0:
        mb = (T1 - T) / sh
        top = ng - 1
        scale = max(abs(T1), fN1) + 1e-300
        same = ng > 0 and abs(Q[top] - T1) <= 1e-13 * scale and abs(m[top] - mb) <= 1e-12
        if same:
            lo[top] = 0.0
            dlo[top, 0] = 0.0
            dlo[top, 1] = 0.0
        else:
            if ng >= W:
                return -1
            _push(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, T1, mb, sh, dT1a, dT1b,
                  (dT1a - dTa - mb * dsha) / sh, (dT1b - dTb - mb * dshb) / sh, dsha, dshb)
            ng += 1
    # ---- rules 2, 3: drag at N1 and the displacement
    invH0 = cH * N1 ** (-1.0 / 3.0)
    dd = 0.0
    ddda = 0.0
    dddb = 0.0
    gross = False
    if ng > 0:
        q = -1
        for g in range(ng - 1, -1, -1):
            Ks, _, _ = _kstar(T1 - Q[g], m[g])
            if not Ks >= hi[g]:
                q = g
                break
        partial = False
        Ksq = 0.0
        dKsqa = 0.0
        dKsqb = 0.0
        if q >= 0:
            Ksq, ku, km = _kstar(T1 - Q[q], m[q])
            partial = Ksq > lo[q]
            if partial:
                dKsqa = ku * (dT1a - dQ[q, 0]) + km * dm[q, 0]
                dKsqb = ku * (dT1b - dQ[q, 1]) + km * dm[q, 1]
        gross = q < 0
        dragged = partial or gross or (q + 1 < ng)
        if dragged:
            if partial:
                j = q
                Kact = Ksq
                dKa = dKsqa
                dKb = dKsqb
            else:
                j = 0 if gross else q + 1
                Kact = hi[j]
                dKa = dhi[j, 0]
                dKb = dhi[j, 1]
            v = T1 - (Q[j] - Kact * m[j])
            fallback = not abs(v) > 1e-300
            mnew = m[j] if fallback else _sgn(v)
            dmna = dm[j, 0] if fallback else 0.0
            dmnb = dm[j, 1] if fallback else 0.0
            dinva = -invH0 / (3.0 * N1) * dN1a
            dinvb = -invH0 / (3.0 * N1) * dN1b
            dfNa = f * dN1a
            dfNb = f * dN1b
            g0 = q if q >= 0 else 0
            for g in range(g0, ng):
                if g > q:
                    up = hi[g]
                    dupa = dhi[g, 0]
                    dupb = dhi[g, 1]
                elif partial:
                    up = Ksq
                    dupa = dKsqa
                    dupb = dKsqb
                else:
                    continue
                a = lo[g]
                u = T1 - Q[g]
                dm_g = mnew - m[g]
                F0a, F1a, F0a_K, F0a_i, F0a_f, F1a_K, F1a_i, F1a_f = _F(a, invH0, fN1)
                F0b, F1b, F0b_K, F0b_i, F0b_f, F1b_K, F1b_i, F1b_f = _F(up, invH0, fN1)
                dF0 = F0b - F0a
                dF1 = F1b - F1a
                dd += dF0 * u - dF1 * dm_g
                # direction a
                ddF0 = (F0b_K * dupa - F0a_K * dlo[g, 0] + (F0b_i - F0a_i) * dinva + (F0b_f - F0a_f) * dfNa)
                ddF1 = (F1b_K * dupa - F1a_K * dlo[g, 0] + (F1b_i - F1a_i) * dinva + (F1b_f - F1a_f) * dfNa)
                ddda += ddF0 * u + dF0 * (dT1a - dQ[g, 0]) - ddF1 * dm_g - dF1 * (dmna - dm[g, 0])
                # direction b
                ddF0 = (F0b_K * dupb - F0a_K * dlo[g, 1] + (F0b_i - F0a_i) * dinvb + (F0b_f - F0a_f) * dfNb)
                ddF1 = (F1b_K * dupb - F1a_K * dlo[g, 1] + (F1b_i - F1a_i) * dinvb + (F1b_f - F1a_f) * dfNb)
                dddb += ddF0 * u + dF0 * (dT1b - dQ[g, 1]) - ddF1 * dm_g - dF1 * (dmnb - dm[g, 1])
            # the stack: pop fully dragged groups, trim the partial one, push
            newng = 0 if gross else q + 1
            if partial:
                lo[q] = Ksq
                dlo[q, 0] = dKsqa
                dlo[q, 1] = dKsqb
            if newng >= W:
                return -1
            _push(Q, m, lo, hi, dQ, dm, dlo, dhi, newng, T1, mnew, Kact, dT1a, dT1b, dmna, dmnb, dKa, dKb)
            ng = newng + 1
    # elastic part along the leg (exact for H0 ∝ N^(1/3))
    sc[2] += dd + el * dTleg
    dsc[2, 0] += ddda + (el0 * dN0a + el1 * dN1a) * dTleg + el * (dT1a - dTa)
    dsc[2, 1] += dddb + (el0 * dN0b + el1 * dN1b) * dTleg + el * (dT1b - dTb)
    dsc[0, 0] = dN1a
    dsc[0, 1] = dN1b
    dsc[1, 0] = dT1a
    dsc[1, 1] = dT1b
    sc[0] = N1
    sc[1] = T1
    sc[3] = 1.0 if gross else 0.0
    return ng


@njit(**_jit)
def _W(y1, y2):
    return y1 * y2 ** (-1.0 / 3.0) + 0.5 * y2 ** (2.0 / 3.0) - 1.5 * y1 ** (2.0 / 3.0)


@njit(**_jit)
def merge_error(Q, m, lo, hi, g, fN):
    """Relative merge error (in δ, per 3fN/(2H0)) of removing the breakpoint
    between group g (outer, [b, c]) and g + 1 (inner, [a, b])."""
    a = lo[g + 1]
    b = hi[g + 1]
    c = hi[g]
    Ca = Q[g + 1] - a * m[g + 1]
    Cb = Q[g + 1] - b * m[g + 1]
    Cc = Q[g] - c * m[g]
    if c - a <= 0.0:
        return 0.0
    chord = Ca + (Cc - Ca) * (b - a) / (c - a)
    e = abs(Cb - chord)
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
def _do_merge(Q, m, lo, hi, g, ng):
    """Replace groups g and g + 1 by the chord over [lo_{g+1}, hi_g]."""
    a = lo[g + 1]
    c = hi[g]
    Ca = Q[g + 1] - a * m[g + 1]
    Cc = Q[g] - c * m[g]
    mm = (Ca - Cc) / (c - a) if c - a > 0.0 else m[g]
    Q[g] = Ca + a * mm
    m[g] = mm
    lo[g] = a
    for k in range(g + 1, ng - 1):
        Q[k] = Q[k + 1]
        m[k] = m[k + 1]
        lo[k] = lo[k + 1]
        hi[k] = hi[k + 1]
    return ng - 1


@njit(**_jit)
def bound_history(Q, m, lo, hi, ng, N, f, capacity, tol, stats):
    """Merge breakpoints with error ≤ tol, then the cheapest ones until
    ng ≤ capacity.  stats[0] += merges, stats[1] += their errors,
    stats[2] = max(stats[2], largest single error).  Returns ng."""
    if ng < 2 or not N > 0.0:
        return ng
    fN = f * N
    while ng >= 2:
        best = -1
        berr = np.inf
        for g in range(ng - 1):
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


# ----------------------------------------------------------------- legs
@njit(**_jit)
def _load(i, cQ, cm, clo, chi, cng, csc, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc):
    ng = cng[i]
    for g in range(ng):
        Q[g] = cQ[i, g]
        m[g] = cm[i, g]
        lo[g] = clo[i, g]
        hi[g] = chi[i, g]
        for d in range(2):
            dQ[g, d] = 0.0
            dm[g, d] = 0.0
            dlo[g, d] = 0.0
            dhi[g, d] = 0.0
    for k in range(4):
        sc[k] = csc[i, k]
    for k in range(3):
        for d in range(2):
            dsc[k, d] = 0.0
    return ng


@njit(**_jit)
def leg(i, cQ, cm, clo, chi, cng, csc, N1, T1, k, f, cH,
        Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc):
    """The leg of contact i from its committed state to (N1, T1) in k equal
    substeps, into the work arrays (:func:`_scratch`), with the derivatives
    of δ along (d/dT1, d/dN1) in dsc[2].  Returns ng (−1: storage full)."""
    ng = _load(i, cQ, cm, clo, chi, cng, csc, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
    N0 = csc[i, 0]
    T0 = csc[i, 1]
    for j in range(1, k + 1):
        w = j / k
        ng = substep(Q, m, lo, hi, dQ, dm, dlo, dhi, ng, sc, dsc,
                     N0 + w * (N1 - N0), 0.0, w, T0 + w * (T1 - T0), w, 0.0, f, cH)
        if ng < 0:
            return ng
    return ng


@njit(**_jit)
def _store(i, Q, m, lo, hi, ng, sc, dsc, tQ, tm, tlo, thi, tng, tsc):
    for g in range(ng):
        tQ[i, g] = Q[g]
        tm[i, g] = m[g]
        tlo[i, g] = lo[g]
        thi[i, g] = hi[g]
    tng[i] = ng
    for k in range(4):
        tsc[i, k] = sc[k]
    # the leg's compliances ∂δ/∂T, ∂δ/∂N at its end: the next step's predictor
    tsc[i, 4] = dsc[2, 0]
    tsc[i, 5] = dsc[2, 1]


@njit(**_jit)
def _scratch(W):
    """The work arrays of one contact's leg (groups of width W and their
    derivatives along two directions), allocated once per range of points."""
    return (np.empty(W), np.empty(W), np.empty(W), np.empty(W), np.empty((W, 2)), np.empty((W, 2)),
            np.empty((W, 2)), np.empty((W, 2)), np.empty(4), np.empty((3, 2)))


# ------------------------------------------------ two contacts in series
@njit(**_jit)
def _final(i, C, tC, N1, T1, k, f, cH, capacity, tol, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc):
    """The leg of contact i (committed arrays C) to (N1, T1) with both
    derivatives, its history bounded, stored in the trial arrays tC.
    Returns (∂δ/∂T, ∂δ/∂N, ok)."""
    cQ, cm, clo, chi, cng, csc, cst = C
    tQ, tm, tlo, thi, tng, tsc, tst = tC
    for s in range(3):
        tst[i, s] = cst[i, s]
    ng = leg(i, cQ, cm, clo, chi, cng, csc, N1, T1, k, f, cH, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
    if ng < 0:
        return 0.0, 0.0, False
    ng = bound_history(Q, m, lo, hi, ng, sc[0], f, capacity, tol, tst[i])
    _store(i, Q, m, lo, hi, ng, sc, dsc, tQ, tm, tlo, thi, tng, tsc)
    return dsc[2, 0], dsc[2, 1], True


@njit(**_jit)
def force_legs(C, N1, T1, k, f, cH, capacity, tol, tC, derivs, i0, i1):
    """Force legs of the contacts i0 ≤ i < i1 (committed arrays C → trial
    arrays tC, tuples (Q, m, lo, hi, ng, sc, st)), with δ's derivatives
    derivs (n, 2) = (∂δ/∂T1, ∂δ/∂N1) and bounded history.  Returns the
    number of contacts whose storage overflowed (0 on success).  Releases the
    GIL: :func:`run_chunks` runs ranges in threads."""
    Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc = _scratch(C[0].shape[1])
    bad = 0
    for i in range(i0, i1):
        dT, dN, ok = _final(i, C, tC, N1[i], T1[i], k, f, cH, capacity, tol, Q, m, lo, hi, dQ, dm, dlo, dhi,
                            sc, dsc)
        if not ok:
            bad += 1
            continue
        derivs[i, 0] = dT
        derivs[i, 1] = dN
    return bad


@njit(**_jit)
def _g(i, A, B, tA, tB, NA, NB, T, tgt, k, f, cH, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc):
    """g(T) = δ_A(T) + δ_B(T) − target and g'(T); both contacts' legs to T
    stored in the trial arrays (history not yet bounded).  ok False: storage
    full."""
    ok = True
    gsum = -tgt
    csum = 0.0
    for c in range(2):
        C = A if c == 0 else B
        tC = tA if c == 0 else tB
        N1 = NA if c == 0 else NB
        cQ, cm, clo, chi, cng, csc, cst = C
        tQ, tm, tlo, thi, tng, tsc, tst = tC
        ng = leg(i, cQ, cm, clo, chi, cng, csc, N1, T, k, f, cH, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
        if ng < 0:
            ok = False
            continue
        _store(i, Q, m, lo, hi, ng, sc, dsc, tQ, tm, tlo, thi, tng, tsc)
        gsum += sc[2]
        csum += dsc[2, 0]
    return gsum, csum, ok


@njit(**_jit)
def _bound_stored(i, tC, f, capacity, tol):
    tQ, tm, tlo, thi, tng, tsc, tst = tC
    tng[i] = bound_history(tQ[i], tm[i], tlo[i], thi[i], tng[i], tsc[i, 0], f, capacity, tol, tst[i])


@njit(**_jit)
def _gross_slip_store(i, N, sgn, delta, f, tQ, tm, tlo, thi, tng, tsc):
    """Contact i in gross slip at T = sgn·fN carrying δ: every circle tangent
    at T (one group Q = T, m = sgn, K ∈ [0, fN])."""
    T = sgn * f * N
    tQ[i, 0] = T
    tm[i, 0] = sgn
    tlo[i, 0] = 0.0
    thi[i, 0] = f * N
    tng[i] = 1
    tsc[i, 0] = N
    tsc[i, 1] = T
    tsc[i, 2] = delta
    tsc[i, 3] = 1.0
    tsc[i, 4] = 0.0          # no predictor from a sliding state
    tsc[i, 5] = 0.0


@njit(**_jit)
def series_shear(A, B, NA, NB, target, k, f, cH, capacity, tol, root_tol, tA, tB, out, i0, i1):
    """Two contacts in series carrying one tangential force (the sc-array
    element, report §7.2): per point solve δ_A(T) + δ_B(T) = target for T in
    [−f N_weak, f N_weak] by Newton safeguarded by bisection on the bracket
    (δ_A + δ_B increases with T), each point until it converges.  Past the
    bracket the weak contact slides (T = ±f N_weak), the strong one sits at
    that force; an open contact carries no shear and takes the kinematics.

    A, B, tA, tB: tuples (Q, m, lo, hi, ng, sc, st) of committed and trial
    arrays.  out (n, 9): T, slip (0/±1), dT/dtarget, dT/dN_A, dT/dN_B,
    iterations, storage overflow flag, open flag bits (1: A, 2: B), the
    excess of the target over δ_A + δ_B at the cap in gross slip (≥ 0).
    Points i0 ≤ i < i1; releases the GIL (see :func:`run_chunks`)."""
    Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc = _scratch(A[0].shape[1])
    csca = A[5]
    cscb = B[5]
    for i in range(i0, i1):
        nA = NA[i] if NA[i] > 0.0 else 0.0
        nB = NB[i] if NB[i] > 0.0 else 0.0
        openA = not NA[i] > 0.0
        openB = not NB[i] > 0.0
        tgt = target[i]
        for s in range(9):
            out[i, s] = 0.0
        out[i, 7] = (1.0 if openA else 0.0) + (2.0 if openB else 0.0)
        for s in range(3):
            tA[6][i, s] = A[6][i, s]
            tB[6][i, s] = B[6][i, s]
        if openA or openB:
            # no shear; the open contact takes the kinematics
            _, _, okA = _final(i, A, tA, nA, 0.0, k, f, cH, capacity, tol, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
            _, _, okB = _final(i, B, tB, nB, 0.0, k, f, cH, capacity, tol, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
            if not (okA and okB):
                out[i, 6] = 1.0
            elif openA:
                tA[5][i, 2] = tgt - tB[5][i, 2]
            else:
                tB[5][i, 2] = tgt - tA[5][i, 2]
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
        T = csca[i, 1]
        cc0 = csca[i, 4] + cscb[i, 4]
        if csca[i, 0] > 0.0 and cscb[i, 0] > 0.0 and cc0 > 0.0:
            rhs = (tgt - csca[i, 2] - cscb[i, 2] - csca[i, 5] * (nA - csca[i, 0])
                   - cscb[i, 5] * (nB - cscb[i, 0]))
            T = T + rhs / cc0
        lim = Tmax * (1.0 - 1e-9)
        if not (T <= lim):
            T = lim
        if not (T >= -lim):
            T = -lim
        ok = True
        while it < 200:
            it += 1
            g, cc, ok = _g(i, A, B, tA, tB, nA, nB, T, tgt, k, f, cH, Q, m, lo, hi, dQ, dm, dlo, dhi, sc, dsc)
            if not ok:
                break
            if g == 0.0:
                break
            if g < 0.0:
                lo_T = T
                known_lo = True
            else:
                hi_T = T
                known_hi = True
            Tn = T - g / cc if cc > 0.0 else np.nan
            # converged: the evaluated point is the answer (its states are stored)
            if abs(Tn - T) <= root_tol * scale:
                break
            # a bracket end Newton wants to pass and that is not yet known
            for e in range(2):
                end = Tmax if e == 0 else -Tmax
                want = (not known_hi and Tn >= Tmax) if e == 0 else (not known_lo and Tn <= -Tmax)
                if want and slip == 0.0:
                    ge, _, ok = _g(i, A, B, tA, tB, nA, nB, end, tgt, k, f, cH, Q, m, lo, hi, dQ, dm, dlo, dhi,
                                   sc, dsc)
                    if (ge <= 0.0) if e == 0 else (ge >= 0.0):
                        slip = 1.0 if e == 0 else -1.0
                        T = end
                        out[i, 8] = -slip * ge
                    elif e == 0:
                        known_hi = True
                    else:
                        known_lo = True
            if slip != 0.0 or not ok:
                break
            if not (Tn > lo_T and Tn < hi_T):
                Tn = 0.5 * (lo_T + hi_T)
            if hi_T - lo_T <= root_tol * scale:
                # the bracket is below the tolerance: evaluate its midpoint last
                g, cc, ok = _g(i, A, B, tA, tB, nA, nB, Tn, tgt, k, f, cH, Q, m, lo, hi, dQ, dm, dlo, dhi,
                               sc, dsc)
                T = Tn
                break
            T = Tn
        out[i, 5] = it
        if not ok:
            out[i, 6] = 1.0
            continue
        tscA = tA[5]
        tscB = tB[5]
        if slip == 0.0:
            cA = tscA[i, 4]
            cB = tscB[i, 4]
            cc = cA + cB
            out[i, 0] = T
            out[i, 2] = 1.0 / cc
            out[i, 3] = -tscA[i, 5] / cc
            out[i, 4] = -tscB[i, 5] / cc
        else:
            # gross slip of the weak contact at T = ±f N_weak (both legs to
            # ±Tmax are stored); the weak one takes the rest of the target
            if nA <= nB:
                _gross_slip_store(i, nA, slip, tgt - tscB[i, 2], f, tA[0], tA[1], tA[2], tA[3], tA[4], tscA)
                out[i, 3] = slip * f
            else:
                _gross_slip_store(i, nB, slip, tgt - tscA[i, 2], f, tB[0], tB[1], tB[2], tB[3], tB[4], tscB)
                out[i, 4] = slip * f
            out[i, 0] = slip * f * Nw
            out[i, 1] = slip
        _bound_stored(i, tA, f, capacity, tol)
        _bound_stored(i, tB, f, capacity, tol)
