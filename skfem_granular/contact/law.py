"""Common interface of the contact laws (report §4.1, §7.2).

A contact law advances the state of *n* contacts at once.  States are plain
objects holding numpy arrays with a leading contact axis; a step never mutates
its input state, it returns a new one (so a caller keeps the committed state and
throws a trial state away — the integrate / commit / revert discipline the FE
element needs).

Sign conventions: compression positive; N ≥ 0 is the normal force (kgf), α the
approach of the centres (cm), T = (Tx, Ty) the tangential force (kgf) and
δ = (δx, δy) the relative tangential displacement of the centres (cm).

Two drives:

* :meth:`ContactLaw.force_step` — force increment → displacement increment
  (the report's program CONTACT, Eq. 12);
* :meth:`ContactLaw.displacement_step` — displacement increment → force
  increment (Eqs. 62–63, what the FE element needs), optionally with the
  consistent tangent d(N, Tx, Ty)/d(α, δx, δy) of the whole (sub-stepped)
  update, computed by complex-step differentiation: exact to round-off, and
  consistent with the update by construction.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass

import numpy as np

from skfem_granular.materials import Material, QUARTZ_1964, check_radius
from skfem_granular.contact import hertz

#: Relative slack on the Coulomb limit |T| ≤ fN accepted in a force drive.
COULOMB_TOL = 1e-9


def _as_tangential(T, n):
    T = np.asarray(T, dtype=np.result_type(T, float))
    if T.ndim == 1:
        T = np.stack([T, np.zeros_like(T)], axis=-1)
    if T.shape != (n, 2):
        raise ValueError(f"tangential array must have shape ({n},) or ({n}, 2), got {T.shape}")
    return T


def _check_int(name, value, lo, hi=None):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo \
            or (hi is not None and value > hi):
        rng = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
    return int(value)


def _check_real(name, value, gt=None, ge=None, lt=None):
    """A finite real option in an interval (open at gt and lt, closed at ge);
    ValueError naming the key otherwise."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    v = float(value) if ok else float("nan")
    ok = ok and np.isfinite(v) and (gt is None or v > gt) and (ge is None or v >= ge) and (lt is None or v < lt)
    if not ok:
        lo = f"({gt}" if gt is not None else (f"[{ge}" if ge is not None else "(-inf")
        hi = f"{lt})" if lt is not None else "inf)"
        raise ValueError(f"{name} must be a number in {lo}, {hi}, got {value!r}")
    return v


# The bounds of the options every law takes (the scene's [contact] keys use
# the same constants, so a value the scene accepts the law accepts).
#: ``substeps``: integers in [lo, hi].
SUBSTEPS = (1, 10**6)
#: ``newton_tol``: reals in the open interval (lo, hi).
NEWTON_TOL = (0.0, 1e-3)
#: ``max_newton``: integers in [lo, hi].
MAX_NEWTON = (1, 10000)


def check_substeps(value):
    """``substeps`` (of a leg, or per load step in the FE element) as an int;
    ValueError naming ``contact.substeps`` unless an integer in SUBSTEPS."""
    return _check_int("contact.substeps", value, *SUBSTEPS)


def check_newton(newton_tol, max_newton):
    """The local Newton settings of a law, checked: (float, int)."""
    tol = _check_real("contact.newton_tol", newton_tol, gt=NEWTON_TOL[0], lt=NEWTON_TOL[1])
    return tol, _check_int("contact.max_newton", max_newton, *MAX_NEWTON)


class ContactState:
    """Arrays of n contacts with a leading contact axis, named by the
    subclass's ``__slots__`` (its constructor takes them in that order)."""

    __slots__ = ()

    @property
    def n(self):
        return self.N.shape[0]

    def copy(self):
        return type(self)(*(np.array(getattr(self, k), copy=True) for k in self.__slots__))

    def take(self, idx):
        """The sub-state of contacts ``idx``."""
        return type(self)(*(np.array(getattr(self, k)[idx], copy=True) for k in self.__slots__))

    @property
    def opened(self):
        return np.real(self.N) <= 0.0

    def real_part(self):
        """A copy with the real part of every array (after complex steps)."""
        return type(self)(*(np.real(getattr(self, k)).copy() for k in self.__slots__))


@dataclass
class SeriesShear:
    """Two contacts in series carrying one tangential force (the sc-array
    element, report §7.2): the result of :meth:`ContactLaw.series_shear`.

    T (n,): the common tangential force (kgf); A, B: the trial states;
    slip (n,) bool: gross slip of the weak contact; dT_dtarget, dT_dNA,
    dT_dNB (n,): the consistent derivatives of T with respect to the
    relative displacement 2Rγ12 (cm) and the two normal forces (kgf);
    iterations: root-solve iterations (largest over the points, and total);
    excess_slip (n,) or None: at points in gross slip, the part of the
    target 2Rγ12 beyond the sum of both contacts' displacements at the cap
    T = ±f N_weak (cm, ≥ 0; 0 elsewhere) — what a regularised cap
    (:mod:`skfem_granular.fe.cells.sc_array`) turns into stress."""

    T: np.ndarray
    A: object
    B: object
    slip: np.ndarray
    dT_dtarget: np.ndarray
    dT_dNA: np.ndarray
    dT_dNB: np.ndarray
    iterations: int = 0
    iterations_total: int = 0
    excess_slip: np.ndarray | None = None


def _put(dst, idx, src):
    """dst[idx] = src (all fields), growing group storage as needed."""
    G = max(getattr(dst, "capacity", 0), getattr(src, "capacity", 0))
    _pad(dst, G)
    _pad(src, G)
    for k in dst.__slots__:
        getattr(dst, k)[idx] = getattr(src, k)


def _merge(dst, src, idx):
    """A copy of dst with the contacts idx taken from src (same n)."""
    out = dst.copy()
    G = max(getattr(out, "capacity", 0), getattr(src, "capacity", 0))
    _pad(out, G)
    src = _pad(src.copy(), G)
    for k in out.__slots__:
        getattr(out, k)[idx] = getattr(src, k)[idx]
    return out


def _pad(s, G):
    pad = getattr(s, "pad", None)
    return pad(G) if pad is not None else s


class ContactLaw:
    """Base class.  Subclasses implement ``_force_substep``,
    ``_displacement_substep`` and ``initial_state(n, N0)``; for the FE element
    they provide the line interface ``line_leg``, ``line_dN`` and
    ``line_gross_slip`` used by :meth:`series_shear` (or override it).

    One interface for every law: the state constructors
    ``initial_state(n, N0)`` and ``series_state(n, N0)`` take the same
    arguments in every law; whatever else a law needs (a spring count, the
    extent of a spring grid, a history bound, ``substeps``) is an option of
    its constructor, checked there, once, with the error naming the key as a
    scene spells it (``contact.<key>``).  Laws are made by name through
    :func:`skfem_granular.contact.law_registry.make_law`."""

    name = "base"

    def __init__(self, material: Material = QUARTZ_1964, radius: float = 1.0, substeps: int = 20):
        if not isinstance(material, Material):
            raise ValueError(f"material must be a skfem_granular.Material, got {type(material).__name__}")
        self.material = material
        self.radius = check_radius(radius)
        self.substeps = check_substeps(substeps)

    @classmethod
    def option_names(cls):
        """The keyword options of the constructor (beyond material and
        radius), through the class hierarchy."""
        names = []
        for c in cls.__mro__:
            init = c.__dict__.get("__init__")
            if init is None:
                continue
            params = inspect.signature(init).parameters.values()
            names += [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                      and p.name not in ("self", "material", "radius") and p.name not in names]
            if not any(p.kind == p.VAR_KEYWORD for p in params):
                break
        return tuple(names)

    def initial_state(self, n, N0=0.0):
        """n contacts loaded by the normal force N0 (kgf, scalar or (n,))
        alone, set exactly (Hertz, no tangential history)."""
        raise NotImplementedError

    def sized_for(self, N_max):
        """A law like this one whose states carry normal forces up to N_max
        (kgf): this law itself unless its states are sized by the largest
        normal force (MDR's spring grid), which returns a copy."""
        return self

    # ---------------------------------------------------------------- helpers
    @property
    def f(self):
        return self.material.friction

    def hertz_force(self, alpha):
        return hertz.force(alpha, self.material, self.radius)

    def hertz_approach(self, N):
        return hertz.approach(N, self.material, self.radius)

    # ------------------------------------------------------------ force drive
    def _check_force_targets(self, N1, T1):
        """Force targets (n,), (n,) or (n, 2): finite, N ≥ 0, |T| ≤ fN (to
        COULOMB_TOL); ValueError naming the first offending contact."""
        if not np.all(np.isfinite(N1)) or not np.all(np.isfinite(T1)):
            raise ValueError("force targets must be finite")
        if np.any(N1 < 0):
            raise ValueError("normal force N must be >= 0 (compression positive; contacts carry no tension)")
        Tm = np.sqrt(np.sum(T1 * T1, axis=1)) if T1.ndim == 2 else np.abs(T1)
        bad = Tm > self.f * N1 * (1.0 + COULOMB_TOL) + 1e-300
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"tangential force |T| = {Tm[i]:.6g} exceeds the Coulomb limit f·N = {self.f * N1[i]:.6g} "
                f"at contact {i}: a force-driven path cannot pass gross slip (use the displacement drive)")

    def force_step(self, state, N1, T1, substeps=None):
        """Advance from ``state`` along a straight force leg to (N1, T1).

        N1 has shape (n,), T1 shape (n,) or (n, 2).  The leg is split into
        ``substeps`` equal force substeps.  Returns the new state (with
        ``.alpha`` and ``.delta`` filled).  Raises ValueError where the target
        violates the Coulomb limit |T| ≤ fN (beyond a relative 1e-9) or N < 0.
        """
        n = state.n
        N1 = np.asarray(N1, dtype=float).reshape(n)
        T1 = _as_tangential(T1, n)
        self._check_force_targets(N1, T1)
        k = self.substeps if substeps is None else check_substeps(substeps)
        N0 = state.N.copy()
        T0 = state.T.copy()
        s = state
        for j in range(1, k + 1):
            w = j / k
            s = self._force_substep(s, N0 + w * (N1 - N0), T0 + w * (T1 - T0))
        return s

    # ----------------------------------------------------- displacement drive
    def displacement_step(self, state, alpha1, delta1, substeps=None, tangent=False, h=1e-30):
        """Advance along a straight displacement leg to (α1, δ1).

        Returns ``(new_state, D)`` where D is None or, with ``tangent=True``,
        the consistent tangent of shape (n, 3, 3): rows (N, Tx, Ty), columns
        (α, δx, δy) — the derivative of the end forces of the whole update
        with respect to the end displacements, by complex step (step ``h``).
        """
        n = state.n
        a1 = np.asarray(alpha1, dtype=float).reshape(n)
        d1 = _as_tangential(delta1, n).astype(float)
        if not np.all(np.isfinite(a1)) or not np.all(np.isfinite(d1)):
            raise ValueError("displacement targets must be finite")
        k = self.substeps if substeps is None else check_substeps(substeps)
        new = self._displacement_leg(state, a1, d1, k)
        D = None
        if tangent:
            D = np.zeros((n, 3, 3))
            for c in range(3):
                ac = a1.astype(complex)
                dc = d1.astype(complex)
                if c == 0:
                    ac = ac + 1j * h
                else:
                    dc[:, c - 1] = dc[:, c - 1] + 1j * h
                sc = self._displacement_leg(state, ac, dc, k)
                D[:, 0, c] = np.imag(sc.N) / h
                D[:, 1:, c] = np.imag(sc.T) / h
        return new, D

    def _displacement_leg(self, state, a1, d1, k):
        a0 = state.alpha
        d0 = state.delta
        s = state
        for j in range(1, k + 1):
            w = j / k
            s = self._displacement_substep(s, a0 + w * (a1 - a0), d0 + w * (d1 - d0))
        return s

    # ------------------------------------------- two contacts in series
    def series_state(self, n, N0=0.0):
        """Initial state of n contacts under N0 for :meth:`series_shear`
        (the same arguments as :meth:`initial_state` in every law)."""
        return self.initial_state(n, N0)

    def series_shear(self, A, B, NA, NB, target, root_tol=1e-12, out=None):
        """Two contacts in series carrying one tangential force T along one
        line (the sc-array element, report §7.2, Eqs. 62–63): from committed
        states A, B, find T with δ_A(T) + δ_B(T) = target at the normal forces
        NA, NB (≤ 0: open), by Newton safeguarded on the bracket
        [−f N_weak, f N_weak] (Illinois), vectorised over points.  Past the
        bracket the weak contact slides (T = ±f N_weak).  Open contacts carry
        no shear; the open one takes the kinematics.  Returns
        :class:`SeriesShear`.  This generic version uses the law's line
        interface; a law may override it with a compiled one (``out``: trial
        storage a law may reuse; ignored here)."""
        f = self.f
        n = NA.shape[0]
        openA, openB = NA <= 0, NB <= 0
        anyopen = openA | openB
        Nweak = np.minimum(NA, NB)
        Tmax = f * Nweak * (1.0 - 1e-12)
        NAs = np.where(openA, 0.0, NA)
        NBs = np.where(openB, 0.0, NB)
        act = ~anyopen
        lo = np.where(act, -Tmax, 0.0)
        hi = np.where(act, Tmax, 0.0)
        glo = np.full(n, np.nan)
        ghi = np.full(n, np.nan)
        known_lo = np.zeros(n, dtype=bool)
        known_hi = np.zeros(n, dtype=bool)
        slip_pos = np.zeros(n, dtype=bool)
        slip_neg = np.zeros(n, dtype=bool)
        Tc = np.real(A.T[:, 0]) if np.ndim(A.T) == 2 else np.real(A.T)
        T = np.where(act, np.clip(Tc, -Tmax * (1 - 1e-9), Tmax * (1 - 1e-9)), 0.0)
        conv = ~act
        scale = np.maximum(Tmax, 1e-300)
        side = np.zeros(n, dtype=int)
        iters = 0
        total = 0

        def g_at(Tv):
            return self.line_leg(A, NAs, Tv)[0] + self.line_leg(B, NBs, Tv)[0] - target

        for it in range(200):
            if np.all(conv):
                break
            total += int(np.sum(~conv))
            dA, cAa, _ = self.line_leg(A, NAs, T)
            dB, cBb, _ = self.line_leg(B, NBs, T)
            g = dA + dB - target
            c = cAa + cBb
            live = ~conv
            left = live & (g < 0)
            right = live & (g > 0)
            ghi = np.where(left & (side == -1) & known_hi, 0.5 * ghi, ghi)
            glo = np.where(right & (side == 1) & known_lo, 0.5 * glo, glo)
            lo = np.where(left, T, lo)
            glo = np.where(left, g, glo)
            known_lo = known_lo | left
            hi = np.where(right, T, hi)
            ghi = np.where(right, g, ghi)
            known_hi = known_hi | right
            side = np.where(left, -1, np.where(right, 1, side))
            Tn = T - g / np.where(c > 0, c, 1.0)
            for end, sgn_end in ((Tmax, 1.0), (-Tmax, -1.0)):
                known = known_hi if sgn_end > 0 else known_lo
                want = live & ~known & ((Tn >= end) if sgn_end > 0 else (Tn <= end))
                if np.any(want):
                    ge = g_at(np.where(want, end, T))
                    if sgn_end > 0:
                        sl = want & (ge <= 0)
                        slip_pos |= sl
                        ghi = np.where(want & ~sl, ge, ghi)
                        known_hi = known_hi | want
                    else:
                        sl = want & (ge >= 0)
                        slip_neg |= sl
                        glo = np.where(want & ~sl, ge, glo)
                        known_lo = known_lo | want
                    conv = conv | sl
            live = ~conv
            bad = (Tn <= lo) | (Tn >= hi) | ~(c > 0)
            both = known_lo & known_hi
            rf = np.where(both, lo + (hi - lo) * (-glo) / np.where(both & (ghi - glo != 0), ghi - glo, 1.0),
                          0.5 * (lo + hi))
            Tn = np.where(bad, rf, Tn)
            done = (np.abs(Tn - T) <= root_tol * scale) | (g == 0) | (hi - lo <= root_tol * scale)
            T = np.where(live, Tn, T)
            conv = conv | (live & done)
            iters = it + 1
        act = ~(slip_pos | slip_neg | anyopen)
        T = np.where(act, T, 0.0)
        dA, cAa, sA = self.line_leg(A, NAs, T)
        dB, cBb, sB = self.line_leg(B, NBs, T)
        dAdN = self.line_dN(A, NAs, T)
        dBdN = self.line_dN(B, NBs, T)
        c = cAa + cBb
        dTdg = np.where(act, 1.0 / np.where(act, c, 1.0), 0.0)
        dTdNA = np.where(act, -dAdN / np.where(act, c, 1.0), 0.0)
        dTdNB = np.where(act, -dBdN / np.where(act, c, 1.0), 0.0)
        gs = (slip_pos | slip_neg) & ~anyopen
        sgn = np.where(slip_pos, 1.0, -1.0)
        weakA = NA <= NB
        if np.any(gs):
            Tg = np.where(gs, sgn * Tmax, 0.0)
            T = np.where(gs, sgn * f * Nweak, T)
            dAg, _, sAg = self.line_leg(A, NAs, Tg)
            dBg, _, sBg = self.line_leg(B, NBs, Tg)
            for weak_mask, s_g, d_other in ((gs & weakA, sAg, dBg), (gs & ~weakA, sBg, dAg)):
                w = np.flatnonzero(weak_mask)
                if w.size:
                    N_w = np.where(weakA, NA, NB)[w]
                    sub = self.line_gross_slip(s_g.take(w), N_w, sgn[w], target[w] - d_other[w])
                    _put(s_g, w, sub)
            sA = _merge(sA, sAg, np.flatnonzero(gs))
            sB = _merge(sB, sBg, np.flatnonzero(gs))
            dTdg = np.where(gs, 0.0, dTdg)
            dTdNA = np.where(gs & weakA, sgn * f, np.where(gs, 0.0, dTdNA))
            dTdNB = np.where(gs & ~weakA, sgn * f, np.where(gs, 0.0, dTdNB))
        if np.any(anyopen):
            T = np.where(anyopen, 0.0, T)
            dAo = self.line_delta(sA)
            dBo = self.line_delta(sB)
            self.line_set_delta(sA, np.where(openA, target - dBo, dAo))
            dAo = self.line_delta(sA)
            self.line_set_delta(sB, np.where(openB & ~openA, target - dAo, dBo))
            dTdg = np.where(anyopen, 0.0, dTdg)
            dTdNA = np.where(anyopen, 0.0, dTdNA)
            dTdNB = np.where(anyopen, 0.0, dTdNB)
        return SeriesShear(T, sA, sB, gs, dTdg, dTdNA, dTdNB, iters, total)

    # the line interface used by the generic series_shear (tangential force
    # along x): a leg from state s to (N1, T1) in ``substeps`` substeps
    def _line_path(self, s, N1, T1):
        N0 = s.N
        T0 = s.T[:, 0]
        k = self.substeps
        for j in range(1, k + 1):
            w = j / k
            Tj = T0 + w * (T1 - T0)
            s = self._force_substep(s, N0 + w * (N1 - N0), np.stack([Tj, 0.0 * Tj], axis=1))
        return s

    def line_leg(self, s, N1, T1):
        """δ (n,) after a leg to (N1, T1) along x, ∂δ/∂T at fixed N1 and the
        new state (complex step through the law's force substeps)."""
        sc = self._line_path(s, N1 + 0j, T1 + 1j * 1e-30)
        return np.real(sc.delta[:, 0]), np.imag(sc.delta[:, 0]) / 1e-30, sc.real_part()

    def line_dN(self, s, N1, T1):
        """∂δ/∂N of the leg to (N1, T1) at fixed T1 (complex step)."""
        sc = self._line_path(s, N1 + 1j * 1e-30, T1 + 0j)
        return np.imag(sc.delta[:, 0]) / 1e-30

    def line_gross_slip(self, s, N, sign, delta):
        """The state s of contacts in gross slip at T = sign·fN carrying δ."""
        raise NotImplementedError

    @staticmethod
    def line_delta(s):
        return np.real(s.delta[:, 0]).copy()

    @staticmethod
    def line_set_delta(s, d):
        s.delta[:, 0] = d
