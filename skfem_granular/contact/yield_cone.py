"""The report's contact law: nested conical yield surfaces with kinematic
hardening (Seridi & Dobry 1984; report §4.1, Eqs. 9–17, Appendix C).

Formulation
-----------
In (N, Tx, Ty) space the failure surface is the cone |T| = fN (Eq. 9).  Inside
it lies a continuum of yield cones of the same semi-angle atan f (Eq. 10).
A cone translates without rotation and parallel to the π-plane (kinematic
hardening, Eq. 17), so at the current normal force N its trace is a circle of
radius K = f(N − N_apex) whose centre C(K) moves only when the force point drags
it.  The elastic region is the inside of the cone whose apex is the force point.

Cutting all cones at the current N gives a continuum of nested circles, one for
every radius K ∈ [0, fN].  We store that continuum exactly, piecewise, as a
stack of *groups* (the report's "yield-circle groups", Appendix C): in group g
the circles of radius K ∈ [lo_g, hi_g] have centres on a line,

    C(K) = Q_g − K m_g,   |m_g| ≤ 1.

|m| = 1 is a family tangent internally at the point Q (the report's groups of
the second kind, IC = 1: reference point TTS, unit normal VV); m = 0 is a
concentric family (the virgin state: Q = 0, m = 0, K ∈ [0, fN]); 0 < |m| < 1
are the cones born along a straight elastic leg with dN > 0 (the apexes of the
cones born on the leg lie on the force path).  Group 0 is the outermost; its
circle K = fN is the failure circle, centred at the origin.

The three rules of a step from (N0, T0) to (N1, T1):

1. Normal force changes by dN: every cone's trace changes radius by f dN with
   its centre fixed (Fortran: XKKI/XKKS += Z·DTN, and TTXS += Z·DTN·VVX for the
   reference points), i.e. lo, hi += f dN and Q += f dN m.  Circles whose radius
   would turn negative (cones whose apex is now above N) vanish; with dN > 0 the
   cones whose apexes lie on the leg are born: a group K ∈ [0, f dN] with
   Q = T1, m = (T1 − T0)/(f dN) (the report's "new elastic group").
2. The force point T1 drags every circle it lies outside of: the centre moves
   towards T1 until the circle passes through it (Mróz / vector play rule).
   Circles are nested, so the dragged set is K ∈ [0, K_act]; after the drag it
   is one family tangent at T1 whose normal is that of the largest dragged
   circle.  This is exact when the dragging direction does not change within the
   dragged set (every one-dimensional path); for two-dimensional paths it is an
   approximation of second order in the step, controlled by the substeps.
3. Displacement (flow rule, Eq. 12): dδ = dT/H0 + ∫ φ(K) ΔC(K) dK over the
   dragged circles, with the compliance density of the Mindlin solution

       φ(K) = 1/(3 H0 fN) · (1 − K/(fN))^{−4/3},   H0 = 4Ga/(2 − ν).

   φ is what makes a single monotonic tangential loading at constant N
   reproduce Mindlin's Eq. B1 exactly, and the drag makes unloading and reloading
   obey Masing's rule with the memory of Mindlin & Deresiewicz (1953).  The
   incremental modulus of the active circle K is H0 (1 − K/(fN))^{1/3} (Eq. 16,
   corrected: docs/conventions.md).  ΔC is linear in K inside a group, so the integrals are
   closed forms: at constant N a step of any size is exact, and so are legs
   with N rising and elastic legs (|dT| ≤ f dN); only where N falls while the
   contact slips is the substep error first order (φ, H0 are evaluated at the
   end of the substep; the elastic part dT/H0(N) is integrated exactly along
   the leg).  Measured in benchmarks/contact_accuracy.py: with N falling by
   20 % during slip, 1.6e-2 of δ with one substep, 1.5e-3 with 10.

Where this differs from Appendix C: the Fortran integrates with the tangent
modulus of the active circle (forward Euler, hence the report's increment
sensitivity, §4.1.1) and treats the component of dT tangent to the active circle
with a secant modulus H_p (Eq. 16); here the drag of every circle is done
exactly.  The history is never truncated: the group stack grows as needed (the
Fortran's fixed cap of 100 groups returned IDEX = 4); groups that become
identical are merged (same Q and m: adjacent circles of one line), and groups
are erased by the drag (Masing's memory rule) and by unloading in N.

Two implementations of these rules: the vectorised numpy law below
(``backend="numpy"``: unbounded history, complex-step tangents — the tests'
reference) and the compiled kernels, :mod:`.kernel` for T on one line (the FE
element) and :mod:`.kernel_plane` for T in its plane (``force_step`` and
``displacement_step`` by default), whose history is bounded by counted merges
with a recorded error (``capacity``, ``merge_tol``).

Normal force: Hertz, path independent (see :mod:`.hertz`).  At N = 0 the
contact is open: T = 0 and the history is reset.
"""
from __future__ import annotations

import numpy as np

from skfem_granular.contact.law import (COULOMB_TOL, ContactLaw, ContactState, SeriesShear, _as_tangential,
                                        _check_int, _check_real, check_newton, check_substeps)
from skfem_granular.contact import hertz
from skfem_granular.contact.compiled import load as load_kernel
from skfem_granular.materials import QUARTZ_1964


_TINY = 1e-300
#: Default per-contact capacity and merge tolerance of the line kernel
#: (chosen from the error-against-cost table of docs/history.md).
DEFAULT_CAPACITY = 32
DEFAULT_MERGE_TOL = 1e-8
#: ``max_groups``: integers in [lo, hi].
MAX_GROUPS = (2, 10**7)
#: ``capacity``: integers in [lo, hi].
CAPACITY = (2, 10**5)
#: ``merge_tol``: reals in [lo, hi) (a relative error in δ).
MERGE_TOL = (0.0, 1.0)
#: ``backend`` of ``force_step`` / ``displacement_step``: the compiled plane
#: kernel (:mod:`.kernel_plane`, default) or the vectorised numpy law (the
#: tests' reference).
BACKENDS = ("kernel", "numpy")
#: Relative size of a force change treated as round-off (no change): far
#: below any increment a user or the FE asks for (1e-12 fN is still resolved),
#: far above double-precision noise in sums of a few forces (~1e-15).
ROUNDOFF = 1e-13


def _re(x):
    return np.real(x)


def _norm(v):
    """Euclidean norm over the last axis, complex-step safe."""
    return np.sqrt(np.sum(v * v, axis=-1))


def pad_groups(s, G):
    """Grow the group storage of a yield-cone state to capacity G (in place;
    new slots are zero).  States of other laws are returned unchanged."""
    if not hasattr(s, "capacity") or s.capacity >= G:
        return s
    n, pad = s.n, G - s.capacity
    s.Q = np.concatenate([s.Q, np.zeros((n, pad, 2), s.Q.dtype)], axis=1)
    s.m = np.concatenate([s.m, np.zeros((n, pad, 2), s.m.dtype)], axis=1)
    s.lo = np.concatenate([s.lo, np.zeros((n, pad), s.lo.dtype)], axis=1)
    s.hi = np.concatenate([s.hi, np.zeros((n, pad), s.hi.dtype)], axis=1)
    return s


class YieldConeState(ContactState):
    """State of n contacts of the yield-cone law (arrays, leading contact axis).

    N, alpha: (n,);  T, delta: (n, 2);  groups: Q, m (n, G, 2), lo, hi (n, G),
    ng (n,) number of valid groups (index 0 outermost);  slip (n,) gross slip;
    st (n, 3): merges of the bounded history (:mod:`.kernel_plane`) so far,
    the sum of their errors (relative, in δ) and the largest single one
    (zero under the numpy backend, which never merges).
    """

    __slots__ = ("N", "alpha", "T", "delta", "Q", "m", "lo", "hi", "ng", "slip", "st")

    def __init__(self, N, alpha, T, delta, Q, m, lo, hi, ng, slip, st=None):
        self.N, self.alpha, self.T, self.delta = N, alpha, T, delta
        self.Q, self.m, self.lo, self.hi, self.ng, self.slip = Q, m, lo, hi, ng, slip
        self.st = np.zeros((ng.shape[0], 3)) if st is None else st

    def history(self):
        """Groups per contact and the merge record: dict of arrays (n,)."""
        return dict(groups=self.ng.copy(), merges=np.real(self.st[:, 0]).astype(np.int64),
                    merge_error=np.real(self.st[:, 1]).copy(), merge_error_single=np.real(self.st[:, 2]).copy())

    @property
    def capacity(self):
        return self.lo.shape[1]

    def pad(self, G):
        return pad_groups(self, G)


class LineState:
    """Yield-cone history of n contacts whose tangential force stays on one
    line, in the storage of the compiled kernel (:mod:`.kernel`).

    Q, m, lo, hi (n, W): the groups C(K) = Q − K m on K ∈ [lo, hi] (index 0
    outermost), ng (n,) their number; sc (n, 6): N, T, δ, gross-slip flag,
    and ∂δ/∂T, ∂δ/∂N at the end of the last leg (the next step's predictor);
    st (n, 3): merges so far, the sum of their errors (relative, in δ; an
    upper bound of this state's deviation from the unmerged history) and the
    largest single merge error."""

    __slots__ = ("Q", "m", "lo", "hi", "ng", "sc", "st")

    def __init__(self, Q, m, lo, hi, ng, sc, st):
        self.Q, self.m, self.lo, self.hi, self.ng, self.sc, self.st = Q, m, lo, hi, ng, sc, st

    @classmethod
    def empty(cls, n, W):
        """Storage for n contacts of width W; slots at or past ng are never
        read (left uninitialised)."""
        e = lambda *sh: np.empty(sh)
        return cls(e(n, W), e(n, W), e(n, W), e(n, W), np.zeros(n, dtype=np.int64), np.zeros((n, 6)),
                   np.zeros((n, 3)))

    @property
    def n(self):
        return self.ng.shape[0]

    @property
    def width(self):
        return self.Q.shape[1]

    @property
    def N(self):
        return self.sc[:, 0]

    @property
    def T(self):
        return self.sc[:, 1]

    @property
    def delta(self):
        return self.sc[:, 2]

    @property
    def slip(self):
        return self.sc[:, 3] > 0.5

    def arrays(self):
        return (self.Q, self.m, self.lo, self.hi, self.ng, self.sc, self.st)

    def copy(self):
        return LineState(*(a.copy() for a in self.arrays()))

    def take(self, idx):
        return LineState(*(a[idx].copy() for a in self.arrays()))

    def history(self):
        """Groups per contact and the merge record: dict of arrays (n,)."""
        return dict(groups=self.ng.copy(), merges=self.st[:, 0].astype(np.int64),
                    merge_error=self.st[:, 1].copy(), merge_error_single=self.st[:, 2].copy())


class YieldConeLaw(ContactLaw):
    """Nested yield cones with kinematic hardening (report Eqs. 9–17).

    Parameters
    ----------
    material, radius : the spheres (radius in cm).
    substeps : int
        Substeps of every force or displacement leg (default 20).  At constant
        N the law is exact for any step; with varying N the error is first
        order in the substep (see benchmarks/contact_accuracy.py).
    max_groups : int or None
        Optional hard cap on the yield-circle groups per contact.  None (the
        default) grows the storage as needed; with a cap, exceeding it raises
        RuntimeError instead of truncating history.
    newton_tol : float
        Relative tolerance of the displacement-driven solve for T.
    capacity, merge_tol :
        Bounded history of the compiled line kernel (:mod:`.kernel`; the FE
        element and 1-D force legs): breakpoints of the curve of centres whose
        merge error (relative, in δ) is ≤ merge_tol are merged as they appear,
        and a contact never keeps more than ``capacity`` groups (the cheapest
        breakpoints are merged, counted, their error recorded).  Defaults from
        the error-against-cost table in docs/history.md.  The same
        bound applies to the plane kernel of ``force_step`` and
        ``displacement_step`` (:mod:`.kernel_plane`).
    backend : "kernel" or "numpy"
        ``force_step`` and ``displacement_step`` (hence the path followers)
        run the compiled plane kernel (:mod:`.kernel_plane`: bounded
        history, analytic derivatives) by default; "numpy" runs the
        vectorised numpy law (unbounded history, complex-step tangents), the
        tests' reference.  A ``max_groups`` cap, or complex-valued input (a
        complex step through the law), also runs the numpy law.
    """

    name = "yield-cone"

    def __init__(self, material=None, radius=1.0, substeps=20, max_groups=None,
                 newton_tol=1e-13, max_newton=60, initial_capacity=8,
                 capacity=DEFAULT_CAPACITY, merge_tol=DEFAULT_MERGE_TOL, backend="kernel"):
        super().__init__(QUARTZ_1964 if material is None else material, radius, substeps)
        if max_groups is not None:
            max_groups = _check_int("contact.max_groups", max_groups, *MAX_GROUPS)
        self.max_groups = max_groups
        self.newton_tol, self.max_newton = check_newton(newton_tol, max_newton)
        self.initial_capacity = _check_int("initial_capacity", initial_capacity, 2, 10**6)
        self.capacity = _check_int("contact.capacity", capacity, *CAPACITY)
        self.merge_tol = _check_real("contact.merge_tol", merge_tol, ge=MERGE_TOL[0], lt=MERGE_TOL[1])
        if not isinstance(backend, str) or backend not in BACKENDS:
            raise ValueError(f"contact.backend must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}")
        self.backend = backend

    # ------------------------------------------------------------------ state
    def initial_state(self, n, N0=0.0):
        """n contacts loaded by normal force N0 alone (virgin: one concentric
        group of circles centred at the origin), set exactly."""
        n = _check_int("n", n, 1)
        N0 = np.broadcast_to(np.asarray(N0, dtype=float), (n,)).copy()
        if np.any(~np.isfinite(N0)) or np.any(N0 < 0):
            raise ValueError("initial normal force N0 must be finite and >= 0")
        G = self.initial_capacity
        Q = np.zeros((n, G, 2))
        m = np.zeros((n, G, 2))
        lo = np.zeros((n, G))
        hi = np.zeros((n, G))
        closed = N0 > 0
        hi[:, 0] = np.where(closed, self.f * N0, 0.0)
        ng = closed.astype(np.int64)
        return YieldConeState(N0, self.hertz_approach(N0), np.zeros((n, 2)), np.zeros((n, 2)),
                              Q, m, lo, hi, ng, np.zeros(n, dtype=bool), np.zeros((n, 3)))

    def _grow(self, s, need):
        G = s.capacity
        if need <= G:
            return s
        if self.max_groups is not None and need > self.max_groups:
            raise RuntimeError(
                f"yield-cone history needs {need} groups, more than max_groups = {self.max_groups}; "
                "raise max_groups or pass None to grow without limit (history is never truncated)")
        newG = max(need, 2 * G)
        if self.max_groups is not None:
            newG = min(newG, self.max_groups)
        return pad_groups(s, newG)

    def _push(self, s, mask, at, Q, m, hi):
        """Put a new group (Q, m, [0, hi]) at index ``at`` of the contacts in
        ``mask`` (growing storage as needed); returns the state."""
        s = self._grow(s, int(np.max(at[mask])) + 1)
        rr = np.flatnonzero(mask)
        jj = at[mask]
        s.Q[rr, jj] = Q[mask]
        s.m[rr, jj] = m[mask]
        s.lo[rr, jj] = 0.0
        s.hi[rr, jj] = hi[mask]
        return s

    @staticmethod
    def _promote(s, *vals):
        dt = np.result_type(s.Q, s.N, *vals)
        if dt != s.Q.dtype or dt != s.N.dtype:
            for k in ("N", "alpha", "T", "delta", "Q", "m", "lo", "hi"):
                setattr(s, k, getattr(s, k).astype(dt))
        return s

    # ----------------------------------------------------- the three rules
    def _shift(self, s, N1, T1):
        """Rule 1: change N to N1 (all circles change radius by f dN; births
        and deaths of circles).  Mutates ``s`` (a private copy)."""
        f = self.f
        n = s.n
        G = s.capacity
        N0 = np.where(_re(s.N) > 0, s.N, 0.0 * s.N)
        dN = N1 - N0
        # a change of N at round-off level (|dN| ≤ ROUNDOFF·N) is no change:
        # otherwise it would give birth to a group of slope ΔT/(f dN) → ∞
        still = np.abs(_re(dN)) <= ROUNDOFF * np.abs(_re(N0))
        sh = f * np.where(still, dN - _re(dN), dN)
        idx = np.arange(G)
        valid = idx[None, :] < s.ng[:, None]
        s.lo = np.where(valid, s.lo + sh[:, None], s.lo)
        s.hi = np.where(valid, s.hi + sh[:, None], s.hi)
        s.Q = np.where(valid[..., None], s.Q + sh[:, None, None] * s.m, s.Q)
        # deaths (dN < 0): circles of negative radius vanish
        s.lo = np.where(_re(s.lo) < 0, 0.0 * s.lo, s.lo)
        alive = valid & (_re(s.hi) > 0)
        s.ng = np.sum(alive, axis=1).astype(np.int64)
        # births (dN > 0): cones with apexes on the leg
        born = _re(sh) > 0
        if np.any(born):
            shs = np.where(born, sh, 1.0)
            mb = (T1 - s.T) / shs[:, None]
            top = np.maximum(s.ng - 1, 0)
            r = np.arange(n)
            Qi = s.Q[r, top]
            mi = s.m[r, top]
            scale = np.maximum(_re(_norm(T1)), _re(f * N1)) + _TINY
            same = (s.ng > 0) & (_re(_norm(Qi - T1)) <= 1e-13 * scale) & (_re(_norm(mi - mb)) <= 1e-12)
            merge = born & same
            if np.any(merge):
                lo_top = s.lo[r, top]
                s.lo[r, top] = np.where(merge, 0.0 * lo_top, lo_top)
            push = born & ~same
            if np.any(push):
                s = self._push(s, push, s.ng, T1, mb, sh)
                s.ng = s.ng + push
        return s

    @staticmethod
    def _drag_radius(u, m):
        """Radius K* below which circles of the family C(K) = Q − K m are
        dragged by the point Q + u (|u + K m| > K ⇔ K < K*)."""
        A = 1.0 - np.sum(m * m, axis=-1)
        B = np.sum(u * m, axis=-1)
        C = np.sum(u * u, axis=-1)
        Ar, Br, Cr = _re(A), _re(B), _re(C)
        inf = np.inf
        disc = np.sqrt(np.where(Ar > 1e-12, B * B + A * C, 1.0 + 0.0 * A))
        Asafe = np.where(Ar > 1e-12, A, 1.0)
        k_pos = np.where(Br >= 0, (B + disc) / Asafe,
                         C / np.where(_re(disc - B) > 0, disc - B, 1.0))
        Bsafe = np.where(Br < 0, B, -1.0)
        k_tan = np.where(Br < 0, -C / (2.0 * Bsafe), np.where(Cr > 0, inf, 0.0))
        out = np.where(Ar > 1e-12, k_pos, k_tan)
        # |m| > 1 only occurs for a newborn group with u = 0: all dragged
        out = np.where(Ar < -1e-12, inf, out)
        return out

    def _weights(self, N1):
        """(1/H0, fN) at N1."""
        H0 = hertz.tangential_stiffness(N1, self.material, self.radius)
        return 1.0 / H0, self.f * N1

    @staticmethod
    def _F(K, invH0, fN):
        """Primitives of φ and Kφ:  F0 = (1−x)^{−1/3}/H0,
        F1 = fN/H0 · ((1−x)^{−1/3} + ½(1−x)^{2/3}),  x = K/(fN)."""
        y = 1.0 - K / fN[..., None]
        y = np.where(_re(y) < 1e-15, 1e-15 + 0.0 * y, y)
        c = y ** (-1.0 / 3.0)
        F0 = invH0[..., None] * c
        F1 = (fN * invH0)[..., None] * (c + 0.5 * c ** -2)
        return F0, F1

    def _drag(self, s, N1, T1):
        """Rule 2 and 3 at N1 for the point T1 (after :meth:`_shift`).
        Returns the dragged-circle part of dδ; mutates ``s``."""
        n, G = s.n, s.capacity
        r = np.arange(n)
        idx = np.arange(G)[None, :]
        valid = idx < s.ng[:, None]
        u = T1[:, None, :] - s.Q
        Ks = self._drag_radius(u, s.m)
        Ksr = _re(Ks)
        full = (Ksr >= _re(s.hi)) | ~valid
        notfull_rev = (~full)[:, ::-1]
        anynf = np.any(notfull_rev, axis=1)
        q = np.where(anynf, G - 1 - np.argmax(notfull_rev, axis=1), -1)
        qc = np.maximum(q, 0)
        partial = anynf & (Ksr[r, qc] > _re(s.lo[r, qc]))
        gross = ~anynf & (s.ng > 0)
        # the largest dragged circle: in group q (partial) or q+1 at hi_{q+1}
        jstar = np.where(partial, qc, np.minimum(q + 1, G - 1))
        jstar = np.where(gross, 0, jstar)
        Kact = np.where(partial, Ks[r, qc], s.hi[r, jstar])
        Kact = np.where(gross, s.hi[r, 0], Kact)
        dragged_any = partial | gross | (anynf & (q + 1 < s.ng))
        Kact = np.where(dragged_any, Kact, 0.0 * Kact)
        v = T1 - (s.Q[r, jstar] - Kact[:, None] * s.m[r, jstar])
        vn = _norm(v)
        ok = _re(vn) > 1e-300
        mnew = np.where(ok[:, None], v / np.where(ok, vn, 1.0)[:, None], s.m[r, jstar])
        # integrals over the dragged part of each group
        invH0, fN = self._weights(N1)
        lower = s.lo
        upper = np.where(idx > q[:, None], s.hi,
                         np.where((idx == q[:, None]) & partial[:, None], Ks, s.lo))
        upper = np.where(valid, upper, s.lo)
        F0a, F1a = self._F(lower, invH0, fN)
        F0b, F1b = self._F(upper, invH0, fN)
        dF0 = np.where(valid, F0b - F0a, 0.0)
        dF1 = np.where(valid, F1b - F1a, 0.0)
        dd = np.sum(dF0[..., None] * u - dF1[..., None] * (mnew[:, None, :] - s.m), axis=1)
        dd = np.where(dragged_any[:, None], dd, 0.0 * dd)
        # update the stack: pop fully dragged groups, trim the partial one,
        # push the new tangent family [0, Kact] at T1
        newng = np.where(gross, 0, np.where(partial, q + 1, q + 1))
        newng = np.where(dragged_any, newng, s.ng)
        trim = partial
        if np.any(trim):
            s.lo[r[trim], q[trim]] = Ks[r[trim], q[trim]]
        push = dragged_any
        if np.any(push):
            s = self._push(s, push, newng, T1, mnew, Kact)
            newng = newng + push
        s.ng = newng.astype(np.int64)
        return dd, gross

    # ------------------------------------------------------- force substep
    def _force_substep(self, state, N1, T1):
        s = state.copy()
        s = self._promote(s, N1, T1)
        f = self.f
        N1 = N1 + 0.0 * s.N
        T1 = T1 + 0.0 * s.T
        opened = _re(N1) <= 0.0
        # keep T inside the failure circle (force targets were checked to 1e-9)
        fN = f * np.where(opened, 0.0, N1)
        Tm = _norm(T1)
        cap = _re(fN) * (1.0 - 1e-13)
        over = _re(Tm) > cap
        if np.any(over & ~opened):
            sc = np.where(over & ~opened, cap / np.where(_re(Tm) > 0, Tm, 1.0), 1.0)
            T1 = T1 * sc[:, None]
        T1 = np.where(opened[:, None], 0.0 * T1, T1)
        # a tangential move at round-off level (|dT| ≤ ROUNDOFF·fN) is no move:
        # otherwise every step would drag a sliver of circles and add a group
        dTr = _re(_norm(T1 - s.T))
        still_T = (dTr <= ROUNDOFF * _re(fN)) & ~opened
        T1 = np.where(still_T[:, None], _re(s.T) + (T1 - _re(T1)), T1)
        N0 = np.where(_re(s.N) > 0, s.N, 0.0 * s.N)
        Nsafe = np.where(opened, 1.0, N1)
        el = hertz.tangential_compliance_average(N0, Nsafe, self.material, self.radius)
        dT = T1 - s.T
        s = self._shift(s, Nsafe, T1)
        dd, gross = self._drag(s, Nsafe, T1)
        dd = dd + el[:, None] * dT
        s.delta = s.delta + np.where(opened[:, None], 0.0 * dd, dd)
        s.T = T1
        s.N = np.where(opened, 0.0 * N1, N1)
        s.alpha = self.hertz_approach(s.N)
        s.ng = np.where(opened, 0, s.ng)
        s.slip = gross & ~opened
        return s

    # ------------------------------------------------ displacement substep
    def _displacement_substep(self, state, alpha1, delta1):
        """Given the end displacements, find T1 with δ(T1) = δ1 by Newton's
        method on the force substep (Jacobian dδ/dT by complex step), with
        gross slip detected along the trial direction (Eq. 62–63 inverted)."""
        f = self.f
        N1 = self.hertz_force(alpha1)
        Nr = _re(N1)
        opened = Nr <= 0.0
        n = state.n
        cplx = np.iscomplexobj(N1) or np.iscomplexobj(delta1)
        fN = f * N1
        H0 = hertz.tangential_stiffness(np.where(opened, 1.0 + 0.0 * N1, N1), self.material, self.radius)
        # trial direction (complex-analytic: its rotation with δ and, through
        # H0(N), with α is part of the gross-slip tangent)
        Ttrial = state.T + H0[:, None] * (delta1 - state.delta)
        tnc = _norm(Ttrial)
        tn = _re(tnc)
        e = np.where(tn[:, None] > 0, Ttrial / np.where(tn > 0, tnc, 1.0)[:, None], np.array([1.0, 0.0]))
        # gross slip test: δ at the limit along e
        Tlim = (fN * (1.0 - 1e-10))[:, None] * e
        Tlim = np.where(opened[:, None], 0.0, Tlim)
        slim = self._force_substep(state, np.where(opened, 0.0 * N1, N1), _re(Tlim))
        beyond = (np.sum((_re(delta1) - _re(slim.delta)) * e, axis=1) >= 0) & ~opened
        # Newton for the others
        T = np.where(beyond[:, None], _re(Tlim), np.clip(tn, 0, _re(fN) * 0.999)[:, None] * e)
        T = T.astype(complex if cplx else float)
        act = ~beyond & ~opened
        hcs = 1e-30
        conv = ~act
        for it in range(self.max_newton):
            if np.all(conv):
                break
            s1 = self._force_substep(state, N1, T)
            r = s1.delta - delta1
            # Jacobian by complex step about the real part
            Tr = _re(T)
            J = np.zeros((n, 2, 2))
            Nr1 = np.where(opened, 0.0, Nr)
            for c in range(2):
                Tc = Tr.astype(complex)
                Tc[:, c] += 1j * hcs
                sc = self._force_substep(_real_state(state), Nr1, Tc)
                J[:, :, c] = np.imag(sc.delta) / hcs
            J = np.where(act[:, None, None], J, np.eye(2))
            rr = np.where(act[:, None], r, 0.0 * r)
            step = np.linalg.solve(J, np.real(rr)[..., None])[..., 0]
            if cplx:
                step = step + 1j * np.linalg.solve(J, np.imag(rr)[..., None])[..., 0]
            Tn = T - step
            # stay inside the cone
            tnn = _re(_norm(Tn))
            capn = _re(fN) * (1.0 - 1e-12)
            sc_ = np.where(tnn > capn, capn / np.where(tnn > 0, tnn, 1.0), 1.0)
            Tn = Tn * sc_[:, None]
            err = _re(_norm(step)) / (_re(fN) + 1e-300)
            T = np.where(act[:, None], Tn, T)
            conv = conv | (err < self.newton_tol)
        if not np.all(conv):
            i = int(np.flatnonzero(~conv)[0])
            raise RuntimeError(f"yield-cone displacement drive: Newton for T did not converge at contact {i}")
        T = np.where(opened[:, None], 0.0 * T, T)
        s1 = self._force_substep(state, np.where(opened, 0.0 * N1, N1), T)
        if np.any(beyond):
            # gross slip: T on the failure circle along e, all circles tangent at T
            s1 = self._set_gross_slip(s1, beyond, N1, fN, e, delta1)
        s1.delta = np.where(opened[:, None] | beyond[:, None], delta1 + 0.0 * s1.delta, s1.delta)
        # on converged contacts keep the requested δ (differs by the tolerance)
        s1.delta = np.where(act[:, None], delta1 + 0.0 * s1.delta, s1.delta)
        # the approach is the driven one (negative: an open gap), not Hertz(N)
        s1.alpha = alpha1 + 0.0 * s1.alpha
        return s1

    def _set_gross_slip(self, s, mask, N1, fN, e, delta1):
        s = self._promote(s, N1, delta1)
        r = np.flatnonzero(mask)
        T = (fN[:, None] * e)
        s.T = np.where(mask[:, None], T, s.T)
        s.Q[r, 0] = T[r]
        s.m[r, 0] = e[r]
        s.lo[r, 0] = 0.0
        s.hi[r, 0] = fN[r]
        s.ng = np.where(mask, 1, s.ng)
        s.slip = s.slip | mask
        return s


    # ------------------------------------------ the plane kernel (compiled)
    def _compiled(self, state, *vals):
        """True when the drives of ``state`` run the plane kernel: backend
        "kernel", no ``max_groups`` cap, real arrays."""
        return (self.backend == "kernel" and self.max_groups is None and isinstance(state, YieldConeState)
                and not any(np.iscomplexobj(a) for a in (state.N, state.T, state.delta, state.Q, *vals)))

    def _plane_arrays(self, state, W):
        """(committed arrays of ``state``, new output arrays of width W) as
        the plane kernel takes them."""
        c = np.ascontiguousarray
        n = state.n
        C = (c(state.Q, dtype=float), c(state.m, dtype=float), c(state.lo, dtype=float), c(state.hi, dtype=float),
             c(state.ng, dtype=np.int64), c(state.N, dtype=float), c(state.T, dtype=float),
             c(state.delta, dtype=float), c(state.slip, dtype=bool), c(state.st, dtype=float))
        # group slots past a contact's count stay zero (the numpy law reads them)
        O = (np.zeros((n, W, 2)), np.zeros((n, W, 2)), np.zeros((n, W)), np.zeros((n, W)),
             np.empty(n, dtype=np.int64), np.empty(n), np.empty((n, 2)), np.empty((n, 2)),
             np.empty(n, dtype=bool), np.empty((n, 3)))
        return C, O

    @staticmethod
    def _plane_state(O, alpha):
        """The YieldConeState of the kernel's output arrays, group storage
        trimmed to the largest count (at least 1)."""
        Q, m, lo, hi, ng, N, T, D, slip, st = O
        G = max(int(ng.max(initial=0)), 1)
        if 2 * G < lo.shape[1]:            # trim only storage at least twice the need
            c = np.ascontiguousarray
            Q, m, lo, hi = c(Q[:, :G]), c(m[:, :G]), c(lo[:, :G]), c(hi[:, :G])
        return YieldConeState(N, alpha, T, D, Q, m, lo, hi, ng, slip, st)

    def _width(self, state, k):
        return int(np.max(state.ng, initial=0)) + 2 * k + 2

    def plane_force_step(self, state, N1, T1, substeps=None):
        """Compiled :meth:`force_step` (:mod:`.kernel_plane`): from
        ``state`` along straight force legs to (N1 (n,), T1 (n,) or (n, 2)),
        kgf, in ``substeps`` equal substeps, history bounded by
        ``capacity`` / ``merge_tol``.  Returns (new state, D) with
        D (n, 2, 3) = ∂δ/∂(Tx1, Ty1, N1) (cm/kgf), the analytic derivatives
        of the end displacement.  Same checks as :meth:`force_step`
        (ValueError naming the first contact past the Coulomb limit)."""
        kp = load_kernel("kernel_plane")
        n = state.n
        N1 = np.ascontiguousarray(np.asarray(N1, dtype=float).reshape(n))
        T1 = np.ascontiguousarray(_as_tangential(T1, n), dtype=float)
        self._check_force_targets(N1, T1)
        k = self.substeps if substeps is None else check_substeps(substeps)
        C, O = self._plane_arrays(state, self._width(state, k))
        D = np.zeros((n, 2, 3))
        flag = np.zeros(n, dtype=np.int64)
        f, cH = self._kernel_consts()
        nbad = kp.run_chunks(kp.force_legs, n, C, N1, T1, k, f, cH, self.capacity, self.merge_tol, O, D, flag)
        if nbad:
            i = int(np.flatnonzero(flag)[0])
            raise RuntimeError(f"yield-cone plane kernel: group storage overflow at contact {i}; "
                               "this is a bug, please report it")
        return self._plane_state(O, self.hertz_approach(O[5])), D

    def plane_displacement_step(self, state, alpha1, delta1, substeps=None):
        """Compiled :meth:`displacement_step` (:mod:`.kernel_plane`): from
        ``state`` along straight displacement legs to (α1 (n,), δ1 (n,) or
        (n, 2)), cm: N from Hertz, T by a guarded 2×2 Newton inside the
        Coulomb disc or gross slip.  Returns (new state, D) with D (n, 3, 3)
        the consistent tangent, rows (N, Tx, Ty), columns (α, δx, δy)
        (kgf/cm), from the analytic derivatives."""
        kp = load_kernel("kernel_plane")
        n = state.n
        a1 = np.ascontiguousarray(np.asarray(alpha1, dtype=float).reshape(n))
        d1 = np.ascontiguousarray(_as_tangential(delta1, n), dtype=float)
        if not np.all(np.isfinite(a1)) or not np.all(np.isfinite(d1)):
            raise ValueError("displacement targets must be finite")
        k = self.substeps if substeps is None else check_substeps(substeps)
        C, O = self._plane_arrays(state, self._width(state, k))
        a0 = np.ascontiguousarray(state.alpha, dtype=float)
        D = np.zeros((n, 3, 3))
        flag = np.zeros(n, dtype=np.int64)
        f, cH = self._kernel_consts()
        kH = float(hertz.hertz_k(self.material, self.radius))
        nbad = kp.run_chunks(kp.displacement_legs, n, C, a0, a1, d1, k, f, cH, kH, self.newton_tol,
                             self.max_newton, self.capacity, self.merge_tol, O, D, flag)
        if nbad:
            i = int(np.flatnonzero(flag)[0])
            if flag[i] == kp.NO_CONVERGENCE:
                raise RuntimeError(f"yield-cone displacement drive: Newton for T did not converge at contact {i}")
            raise RuntimeError(f"yield-cone plane kernel: group storage overflow at contact {i}; "
                               "this is a bug, please report it")
        return self._plane_state(O, a1.copy()), D

    def force_path(self, state, N, T, substeps):
        """One contact (``state.n == 1``) along a force path of m points,
        compiled (:func:`.kernel_plane.force_path`): to point j in
        ``substeps[j]`` equal substeps (0: no leg), history bounded after
        every leg — the same result as m calls of :meth:`force_step`,
        without their per-call overhead.  N (m,), T (m, 2) in kgf.  Returns
        (N, T, δ (cm), slip at every point, final state), or None where the
        numpy law runs (``backend="numpy"``, ``max_groups``, complex input):
        then the caller steps point by point.  ValueError at the first point
        past the Coulomb limit, with :meth:`force_step`'s message."""
        if state.n != 1 or not self._compiled(state, N, T):
            return None
        kp = load_kernel("kernel_plane")
        N = np.ascontiguousarray(N, dtype=float)
        T = np.ascontiguousarray(T, dtype=float)
        ks = np.ascontiguousarray(substeps, dtype=np.int64)
        m = N.shape[0]
        Tm = np.sqrt(np.sum(T * T, axis=1))
        bad = ~np.isfinite(N) | ~np.isfinite(Tm) | (N < 0) | (Tm > self.f * N * (1.0 + COULOMB_TOL) + 1e-300)
        if np.any(bad & (ks > 0)):
            j = int(np.flatnonzero(bad & (ks > 0))[0])
            self._check_force_targets(N[j:j + 1], T[j:j + 1])
        for k in np.unique(ks[ks > 0]):
            check_substeps(int(k))
        W = max(self.capacity, int(np.max(state.ng, initial=0))) + 2 * int(np.max(ks, initial=0)) + 2
        C, O = self._plane_arrays(state, W)
        oN, oT, oD = np.zeros(m), np.zeros((m, 2)), np.zeros((m, 2))
        oslip = np.zeros(m, dtype=bool)
        flag = np.zeros(1, dtype=np.int64)
        f, cH = self._kernel_consts()
        kp.announce_compile(kp.force_path)
        if kp.force_path(C, N, T, ks, f, cH, self.capacity, self.merge_tol, O, oN, oT, oD, oslip, flag):
            raise RuntimeError("yield-cone plane kernel: group storage overflow on a force path; "
                               "this is a bug, please report it")
        return oN, oT, oD, oslip, self._plane_state(O, self.hertz_approach(O[5]))

    def force_step(self, state, N1, T1, substeps=None):
        """See :meth:`ContactLaw.force_step`; runs the compiled plane kernel
        (:meth:`plane_force_step`) unless ``backend="numpy"``, a
        ``max_groups`` cap or complex input asks for the numpy law."""
        if not self._compiled(state, N1, T1):
            return super().force_step(state, N1, T1, substeps)
        return self.plane_force_step(state, N1, T1, substeps)[0]

    def displacement_step(self, state, alpha1, delta1, substeps=None, tangent=False, h=1e-30):
        """See :meth:`ContactLaw.displacement_step`; runs the compiled plane
        kernel (:meth:`plane_displacement_step`, analytic tangent) unless
        ``backend="numpy"``, a ``max_groups`` cap or complex input asks for
        the numpy law (complex-step tangent, step ``h``)."""
        if not self._compiled(state, alpha1, delta1):
            return super().displacement_step(state, alpha1, delta1, substeps, tangent, h)
        s, D = self.plane_displacement_step(state, alpha1, delta1, substeps)
        return s, (D if tangent else None)

    # ------------------------------------------- the line kernel (compiled)
    def _kernel_consts(self):
        cH = float(1.0 / hertz.tangential_stiffness(1.0, self.material, self.radius))
        return self.f, cH

    def line_width(self):
        """Group storage per contact of the line kernel: the capacity plus
        room for the groups a leg can add before its history is bounded."""
        return self.capacity + 2 * self.substeps + 2

    def line_state(self, n, N0=0.0):
        """n contacts under N0 alone (virgin), in the line kernel's storage."""
        n = _check_int("n", n, 1)
        N0 = np.broadcast_to(np.asarray(N0, dtype=float), (n,)).copy()
        if np.any(~np.isfinite(N0)) or np.any(N0 < 0):
            raise ValueError("initial normal force N0 must be finite and >= 0")
        s = LineState.empty(n, self.line_width())
        for a in (s.Q, s.m, s.lo, s.hi):
            a[:] = 0.0
        closed = N0 > 0
        s.hi[:, 0] = np.where(closed, self.f * N0, 0.0)
        s.ng[:] = closed
        s.sc[:, 0] = N0
        return s

    series_state = line_state

    def line_force_step(self, state, N1, T1, substeps=None):
        """Force legs of n contacts along one line, compiled: from ``state``
        (a :class:`LineState`) to (N1, T1) (n,), in ``substeps`` equal
        substeps.  Returns (new state, D) with D (n, 2) = (∂δ/∂T1, ∂δ/∂N1),
        the analytic derivatives of the end displacement.  Same checks as
        :meth:`force_step`."""
        kernel = load_kernel("kernel")
        n = state.n
        N1 = np.ascontiguousarray(np.asarray(N1, dtype=float).reshape(n))
        T1 = np.ascontiguousarray(np.asarray(T1, dtype=float).reshape(n))
        self._check_force_targets(N1, T1)
        k = self.substeps if substeps is None else check_substeps(substeps)
        if state.width < self.capacity + 2 * k + 2:
            state = _widen(state, self.capacity + 2 * k + 2)
        out = LineState.empty(n, state.width)
        D = np.zeros((n, 2))
        f, cH = self._kernel_consts()
        nbad = kernel.run_chunks(kernel.force_legs, n, state.arrays(), N1, T1, k, f, cH, self.capacity,
                                 self.merge_tol, out.arrays(), D)
        if nbad:
            raise RuntimeError(f"yield-cone line kernel: group storage overflow at {nbad} contacts "
                               f"(width {state.width}); this is a bug, please report it")
        return out, D

    def series_shear(self, A, B, NA, NB, target, root_tol=1e-12, out=None):
        """Compiled :meth:`ContactLaw.series_shear` (per point Newton with a
        bisection safeguard, analytic derivatives, bounded history): A, B
        are :class:`LineState`.  ``out``: a pair of LineStates of the same
        shape to write the trial states into (storage reused by the element;
        their contents are overwritten).  The numpy version of the base
        class, run on :class:`YieldConeState`, is its test reference."""
        kernel = load_kernel("kernel")
        if not isinstance(A, LineState):
            return super().series_shear(A, B, NA, NB, target, root_tol)
        n = A.n
        NA = np.ascontiguousarray(NA, dtype=float)
        NB = np.ascontiguousarray(NB, dtype=float)
        target = np.ascontiguousarray(target, dtype=float)
        if (out is not None and all(isinstance(o, LineState) and o.n == n and o.width == A.width
                                    and o is not A and o is not B for o in out) and out[0] is not out[1]):
            tA, tB = out
        else:
            tA = LineState.empty(n, A.width)
            tB = LineState.empty(n, B.width)
        out = np.zeros((n, 9))
        f, cH = self._kernel_consts()
        kernel.run_chunks(kernel.series_shear, n, A.arrays(), B.arrays(), NA, NB, target, self.substeps, f, cH,
                          self.capacity, self.merge_tol, float(root_tol), tA.arrays(), tB.arrays(), out)
        if np.any(out[:, 6] > 0):
            i = int(np.flatnonzero(out[:, 6] > 0)[0])
            raise RuntimeError(f"yield-cone line kernel: group storage overflow at point {i}; "
                               "this is a bug, please report it")
        it = out[:, 5]
        return SeriesShear(out[:, 0].copy(), tA, tB, out[:, 1] != 0.0, out[:, 2].copy(), out[:, 3].copy(),
                           out[:, 4].copy(), int(it.max(initial=0)), int(it.sum()), out[:, 8].copy())

    def line_gross_slip(self, s, N, sign, delta):
        """Reference (numpy) state in gross slip at T = sign·fN carrying δ."""
        e = np.stack([sign, np.zeros(sign.size)], axis=1)
        s = self._set_gross_slip(s, np.ones(sign.size, dtype=bool), N, self.f * N, e, np.zeros((sign.size, 2)))
        s.delta[:, 0] = delta
        s.delta[:, 1] = 0.0
        return s

def _real_state(s):
    out = s.copy()
    for k in ("N", "alpha", "T", "delta", "Q", "m", "lo", "hi"):
        setattr(out, k, np.real(getattr(out, k)).copy())
    return out


def _widen(s, W):
    out = LineState.empty(s.n, W)
    G = s.width
    for a, b in zip(out.arrays()[:4], s.arrays()[:4]):
        a[:, :G] = b
    out.ng[:] = s.ng
    out.sc[:] = s.sc
    out.st[:] = s.st
    return out
