"""Cattaneo–Mindlin contact by the method of dimensionality reduction (MDR).

Popov & Heß (2015, "Method of Dimensionality Reduction in Contact Mechanics and
Friction", Springer, Ch. 3 and 7): the contact of two elastic bodies of revolution
is replaced by a row of independent springs under the 1-D profile
g(x) = x²/R*, R* = R/2 for two identical spheres of radius R.  Each spring at
|x| has normal stiffness E*Δx and tangential stiffness G*Δx, with

    E* = G/(1 − ν)      (1/E* = 2(1 − ν²)/E),
    G* = 2G/(2 − ν)     (1/G* = 2(2 − ν)/(4G)),

and carries at most f times its normal force tangentially (Coulomb).  A spring
that comes into contact starts with zero tangential displacement; one that
leaves contact forgets it.  For paths whose tangential direction is fixed this
reproduces the Mindlin–Deresiewicz (1953) solution for *any* history of N and T
as the spring count grows — it is our reference for paths with no closed form.
With T turning in its plane each spring's tangential displacement is a
2-vector with a circular Coulomb limit (radial return): an approximation that
neglects the micro-slip coupling of the two tangential directions.

Checks against the closed forms (see tests):  Σ springs gives the Hertz N and
H0 = G*·2a = 4Ga/(2 − ν).  The spring normal forces are rescaled so that their
sum is exactly the Hertz N, which makes the Coulomb limit of the total exactly
|T| ≤ fN; the discretisation error is then in the tangential response only:
measured close to second order, ∝ 1/springs² (1.6e-4 of max|δ| at 50 springs,
4e-7 at 1000, 2e-8 at 4000 on a Masing loop; benchmarks/contact_accuracy.py),
while the elastic stiffness H0 counts whole springs (≤ 1/springs in contact).

Units: kgf, cm.  Spring positions are fixed per contact on [0, x_max], x_max
the contact radius at the largest normal force of the path (``N_max``).

Integration: the numpy substeps below are the reference; force paths (T on a
line or turning in its plane) and the FE element's two contacts in series
(report §7.2, Eqs. 62–63) run the compiled kernel of :mod:`.mdr_kernel`,
which computes the same substeps (agreement to round-off, tests).  Set
``compiled = False`` on a law (or the class) to run the numpy reference.
"""
from __future__ import annotations

import copy

import numpy as np

from skfem_granular.contact.law import (ContactLaw, ContactState, SeriesShear, _as_tangential, _check_int,
                                        _check_real, check_newton, check_substeps)
from skfem_granular.contact import hertz
from skfem_granular.contact.compiled import load as load_kernel
from skfem_granular.materials import QUARTZ_1964

#: ``springs``: integers in [lo, hi].
SPRINGS = (2, 10**7)
#: ``grid_factor``: reals in [lo, hi).  The grid covers normal forces up to
#: grid_factor × the initial one, so it must be at least 1.
GRID_FACTOR = (1.0, 1e6)


def _check_N_max(N_max):
    """N_max (kgf), a scalar or an array over the contacts: finite and > 0."""
    a = np.asarray(N_max, dtype=float)
    if a.size == 0 or np.any(~np.isfinite(a)) or np.any(a <= 0):
        raise ValueError(f"N_max must be finite and > 0 (kgf; it sets the MDR spring grid), got {N_max!r}")
    return a.copy() if a.ndim else float(a)


def _re(x):
    return np.real(x)


def _norm(v):
    return np.sqrt(np.sum(v * v, axis=-1))


class MDRState(ContactState):
    """State of n MDR contacts: N, alpha (n,), T, delta (n, 2), u (n, S, 2)
    spring tangential displacements, xmax (n,) grid extent."""

    __slots__ = ("N", "alpha", "T", "delta", "u", "xmax", "slip")

    def __init__(self, N, alpha, T, delta, u, xmax, slip):
        self.N, self.alpha, self.T, self.delta, self.u, self.xmax, self.slip = N, alpha, T, delta, u, xmax, slip


class MDRLineState:
    """MDR springs of n contacts whose tangential force stays on one line, in
    the storage of the compiled kernel (:mod:`.mdr_kernel`).

    u (n, S): the springs' tangential displacements (cm; valid for the
    springs in contact at α, the others are zero by definition and never
    read); sc (n, 8): N (kgf), α (cm), T (kgf), δ (cm), x_max (cm), the
    gross-slip flag, and ∂δ/∂T, ∂δ/∂N of the last leg (the next step's
    predictor)."""

    __slots__ = ("u", "sc")

    def __init__(self, u, sc):
        self.u, self.sc = u, sc

    @classmethod
    def empty(cls, n, S):
        """Storage for n contacts of S springs (contents undefined)."""
        return cls(np.empty((n, S)), np.zeros((n, 8)))

    @property
    def n(self):
        return self.sc.shape[0]

    @property
    def springs(self):
        return self.u.shape[1]

    N = property(lambda self: self.sc[:, 0])
    alpha = property(lambda self: self.sc[:, 1])
    T = property(lambda self: self.sc[:, 2])
    delta = property(lambda self: self.sc[:, 3])
    xmax = property(lambda self: self.sc[:, 4])
    slip = property(lambda self: self.sc[:, 5] > 0.5)

    def arrays(self):
        return (self.u, self.sc)

    def copy(self):
        return MDRLineState(self.u.copy(), self.sc.copy())

    def take(self, idx):
        return MDRLineState(self.u[idx].copy(), self.sc[idx].copy())

    def in_contact(self, law):
        """Springs in contact per contact (n,) (the valid part of u)."""
        out = np.zeros(self.n, dtype=np.int64)
        load_kernel("mdr_kernel").n_contacts(np.ascontiguousarray(self.alpha), np.ascontiguousarray(self.xmax), self.springs,
                             float(law.Rstar), out)
        return out

    def to_state(self, law):
        """The same contacts as an :class:`MDRState` of the numpy law (T and
        δ along x, springs out of contact zero)."""
        n, S = self.n, self.springs
        nin = self.in_contact(law)
        u = np.zeros((n, S, 2))
        mask = np.arange(S)[None, :] < nin[:, None]
        u[..., 0] = np.where(mask, self.u, 0.0)
        z = np.zeros(n)
        return MDRState(self.N.copy(), self.alpha.copy(), np.stack([self.T, z], 1), np.stack([self.delta, z], 1),
                        u, self.xmax.copy(), self.slip.copy())

    @classmethod
    def from_state(cls, s, law):
        """The line storage of an :class:`MDRState` whose springs, T and δ lie
        along x (ValueError otherwise); the predictor compliances are those of
        the virgin elastic response (∂δ/∂N = 0)."""
        s = s.real_part()
        if np.any(s.u[..., 1] != 0) or np.any(s.T[:, 1] != 0) or np.any(s.delta[:, 1] != 0):
            raise ValueError("MDRLineState.from_state: the state is not on the line (y components must be 0)")
        n = s.n
        sc = np.zeros((n, 8))
        sc[:, 0], sc[:, 1], sc[:, 2], sc[:, 3] = s.N, s.alpha, s.T[:, 0], s.delta[:, 0]
        sc[:, 4] = s.xmax
        sc[:, 5] = s.slip
        out = cls(np.ascontiguousarray(s.u[..., 0]), sc)
        nin = out.in_contact(law)
        w = 2.0 * s.xmax / law.springs
        k = law.Gstar * w * nin
        sc[:, 6] = np.where(k > 0, 1.0 / np.where(k > 0, k, 1.0), 1e300)
        return out


class MDRLaw(ContactLaw):
    """Row of Coulomb springs under the MDR profile of a sphere.

    Parameters
    ----------
    springs : int
        Springs on [0, x_max] (default 2000).  Error in δ decreases about
        like 1/springs² (benchmarks/contact_accuracy.py).
    substeps : int
        Substeps per leg (default 20).  Springs that touch down within a
        substep are engaged at the interpolated instant of touch-down.
    grid_factor : float >= 1
        Without ``N_max``, the spring grid of a state made under N0 covers
        normal forces up to grid_factor·N0 (default 4).
    N_max : float or (n,) array, optional
        The largest normal force (kgf) the contacts carry: the spring grid
        covers it (and then must cover N0).  :meth:`sized_for` sets it from
        a path's largest normal force.
    newton_tol, max_newton : the force drive's local Newton settings.
    """

    name = "mdr"

    def __init__(self, material=None, radius=1.0, substeps=20, springs=2000,
                 newton_tol=1e-12, max_newton=100, grid_factor=4.0, N_max=None):
        super().__init__(QUARTZ_1964 if material is None else material, radius, substeps)
        self.springs = _check_int("contact.springs", springs, *SPRINGS)
        self.newton_tol, self.max_newton = check_newton(newton_tol, max_newton)
        self.grid_factor = _check_real("contact.grid_factor", grid_factor, ge=GRID_FACTOR[0], lt=GRID_FACTOR[1])
        self.N_max = None if N_max is None else _check_N_max(N_max)
        G, nu = self.material.G, self.material.nu
        self.Estar = G / (1.0 - nu)
        self.Gstar = 2.0 * G / (2.0 - nu)
        self.Rstar = self.radius / 2.0

    def sized_for(self, N_max):
        """A copy whose spring grid covers normal forces up to N_max (kgf),
        or this law if its own ``N_max`` already covers that."""
        N_max = _check_N_max(N_max)
        if self.N_max is not None and np.all(self.N_max >= N_max):
            return self
        out = copy.copy(self)
        out.N_max = N_max
        return out

    def initial_state(self, n, N0=0.0):
        """n contacts under N0 alone.  The spring grid covers normal forces
        up to ``N_max`` if the law has one, else up to grid_factor·N0; a path
        whose N exceeds it raises an error naming N_max."""
        n = _check_int("n", n, 1)
        N0 = np.broadcast_to(np.asarray(N0, dtype=float), (n,)).copy()
        if np.any(~np.isfinite(N0)) or np.any(N0 < 0):
            raise ValueError("initial normal force N0 must be finite and >= 0")
        N_max = self.grid_factor * N0 if self.N_max is None else self.N_max
        N_max = np.broadcast_to(np.asarray(N_max, dtype=float), (n,)).copy()
        if np.any(N_max <= 0) or np.any(N_max < N0):
            raise ValueError("N_max must be > 0 and >= N0 (it sets the MDR spring grid; "
                             "with grid_factor, N0 must be > 0)")
        xmax = hertz.contact_radius(N_max, self.material, self.radius) * (1.0 + 1e-9)
        u = np.zeros((n, self.springs, 2))
        return MDRState(N0, self.hertz_approach(N0), np.zeros((n, 2)), np.zeros((n, 2)), u, xmax,
                        np.zeros(n, dtype=bool))

    def _grid(self, s):
        S = self.springs
        t = (np.arange(S) + 0.5) / S
        x = s.xmax[:, None] * t[None, :]
        w = 2.0 * s.xmax / S
        return x, w

    def _limits(self, s, alpha):
        """Spring gaps w⁺ (n, S) and displacement limits L = f p/(G* w)."""
        x, w = self._grid(s)
        gap = alpha[:, None] - x * x / self.Rstar
        inc = _re(gap) > 0
        gp = np.where(inc, gap, 0.0 * gap)
        a_now = np.sqrt(np.where(_re(alpha) > 0, alpha, 0.0) * self.Rstar)
        if np.any(_re(a_now) > s.xmax * (1 + 1e-9)):
            i = int(np.flatnonzero(_re(a_now) > s.xmax * (1 + 1e-9))[0])
            raise RuntimeError(
                f"mdr: contact {i} grew beyond its spring grid (radius {_re(a_now[i]):.4g} cm > x_max "
                f"{s.xmax[i]:.4g} cm); pass a larger N_max")
        Nex = hertz.force(alpha, self.material, self.radius)
        tot = self.Estar * w[:, None] * np.sum(gp, axis=1, keepdims=True)
        scale = np.where(_re(tot[:, 0]) > 0, Nex / np.where(_re(tot[:, 0]) > 0, tot[:, 0], 1.0), 0.0)
        L = self.f * scale[:, None] * self.Estar * gp / self.Gstar
        return gp, inc, L, w

    def _displacement_substep(self, state, alpha1, delta1):
        s = state.copy()
        dt = np.result_type(s.u, alpha1, delta1)
        a0 = s.alpha
        gp0, inc0, _, w = self._limits(s, a0)
        gp1, inc1, L1, _ = self._limits(s, alpha1)
        dd = (delta1 - s.delta).astype(dt)
        # touch-down fraction for springs engaging within the substep
        x, _ = self._grid(s)
        gsq = x * x / self.Rstar
        da = alpha1 - a0
        da_safe = np.where(np.abs(_re(da)) > 0, da, 1.0)
        theta = np.clip(_re((gsq - a0[:, None]) / da_safe[:, None]), 0.0, 1.0)
        new = inc1 & ~inc0
        ut = np.where((inc0 & inc1)[..., None], s.u + dd[:, None, :],
                      np.where(new[..., None], (1.0 - theta)[..., None] * dd[:, None, :], 0.0 * s.u))
        un = _norm(ut)
        over = _re(un) > _re(L1)
        fac = np.where(over, L1 / np.where(over, un, 1.0), 1.0)
        u1 = ut * fac[..., None]
        s.u = u1
        s.T = self.Gstar * w[:, None] * np.sum(u1, axis=1)
        s.alpha = alpha1 + 0.0 * s.alpha
        s.N = hertz.force(alpha1, self.material, self.radius)
        s.delta = delta1 + 0.0 * s.delta
        s.slip = np.all(over | ~inc1, axis=1) & np.any(inc1, axis=1)
        return s

    def _jacobian(self, s1, ut_norm, L1, inc1, w):
        """dT/dδ at fixed α for the spring state after a substep."""
        over = _re(ut_norm) > _re(L1)
        e = s1.u / np.where(_re(_norm(s1.u)) > 0, _norm(s1.u), 1.0)[..., None]
        k = self.Gstar * w[:, None]
        stick = (inc1 & ~over)
        J = np.sum(stick, axis=1)[:, None, None] * k[..., None] * np.eye(2)
        fac = np.where(over & inc1, L1 / np.where(over, ut_norm, 1.0), 0.0)
        proj = np.eye(2)[None, None] - e[..., :, None] * e[..., None, :]
        J = J + k[..., None] * np.sum(fac[..., None, None] * proj, axis=1)
        return J

    def _force_substep(self, state, N1, T1):
        """Given (N1, T1), α1 from Hertz and δ1 from Newton on the springs."""
        alpha1 = self.hertz_approach(N1)
        opened = _re(N1) <= 0
        H0 = hertz.tangential_stiffness(np.where(opened, 1.0, N1), self.material, self.radius)
        d = state.delta + (T1 - state.T) / H0[:, None]
        d = np.where(opened[:, None], state.delta, d)
        conv = opened.copy()
        s1 = None
        for it in range(self.max_newton):
            s1 = self._displacement_substep(state, alpha1, d)
            r = s1.T - T1
            if np.all(conv):
                break
            # Jacobian (analytic)
            gp1, inc1, L1, w = self._limits(state, alpha1)
            x, _ = self._grid(state)
            ut = s1.u  # after return; norm of trial needed: recompute
            dd = d - state.delta
            gp0, inc0, _, _ = self._limits(state, state.alpha)
            utr = np.where((inc0 & inc1)[..., None], state.u + dd[:, None, :], s1.u)
            J = self._jacobian(s1, _norm(utr), L1, inc1, w)
            J = J + 1e-12 * H0[:, None, None] * np.eye(2)
            J = np.where(conv[:, None, None], np.eye(2), J)
            step = np.linalg.solve(J, np.where(conv[:, None], 0.0, r)[..., None])[..., 0]
            # damp steps that would jump far beyond the elastic estimate
            d = d - step
            scale_T = self.f * np.where(opened, 1.0, N1) + 1e-300
            err = _norm(r) / scale_T
            # converged on the residual, or on a step below round-off of δ
            dscale = _norm(d) + scale_T / H0
            conv = conv | (err < self.newton_tol) | (_norm(step) < 1e-13 * dscale)
        if not np.all(conv):
            i = int(np.flatnonzero(~conv)[0])
            raise RuntimeError(f"mdr force drive: Newton for δ did not converge at contact {i}")
        s1.T = np.where(opened[:, None], 0.0, T1)
        return s1

    # ------------------------------------------------ the line interface
    def _dT(self, s0, s1, wrt):
        """∂T/∂δ or ∂T/∂α of the displacement substep s0 → s1 (complex step)."""
        a = s1.alpha.astype(complex)
        d = s1.delta.astype(complex)
        if wrt == "delta":
            d[:, 0] += 1j * 1e-30
        else:
            a = a + 1j * 1e-30
        sc = self._displacement_substep(s0, a, d)
        return np.imag(sc.T[:, 0]) / 1e-30

    def line_leg(self, s, N1, T1):
        s1 = self._line_path(s, N1, T1)
        J = self._dT(s, s1, "delta")
        return s1.delta[:, 0].copy(), 1.0 / np.where(J > 0, J, 1e-300), s1

    def line_dN(self, s, N1, T1):
        s1 = self._line_path(s, N1, T1)
        dTdd = self._dT(s, s1, "delta")
        dTda = self._dT(s, s1, "alpha")
        k = hertz.stiffness(s1.alpha, self.material, self.radius)
        return -dTda / np.where(dTdd > 0, dTdd, 1e-300) / np.where(k > 0, k, 1.0)

    def line_gross_slip(self, s, N, sign, delta):
        d = np.stack([delta, np.zeros(delta.size)], axis=1)
        return self._displacement_substep(s, s.alpha, d)

    # ------------------------------------------- the line kernel (compiled)
    #: Integrate line paths and the element with the compiled kernel
    #: (:mod:`.mdr_kernel`); False on an instance selects the numpy reference.
    compiled = True

    def _kernel_params(self):
        k = load_kernel("mdr_kernel")
        m = self.material
        hk = float(hertz.hertz_k(m, self.radius))
        cB = 3.0 * (1.0 - m.nu) * self.radius / (8.0 * m.G)
        return k.params(self.Estar, self.Gstar, self.Rstar, self.f, hk, cB, m.G, m.nu, self.springs,
                        self.newton_tol, self.max_newton)

    def series_state(self, n, N0=0.0):
        """n contacts under N0 alone (virgin) in the compiled kernel's line
        storage (:class:`MDRLineState`); the numpy MDRState if ``compiled``
        is False."""
        s = self.initial_state(n, N0)
        return MDRLineState.from_state(s, self) if self.compiled else s

    def line_force_step(self, state, N1, T1, substeps=None):
        """Force legs of n contacts along one line, compiled: from ``state``
        (an :class:`MDRLineState`) to (N1, T1) (n,) kgf in ``substeps`` equal
        substeps.  Returns (new state, D) with D (n, 2) = (∂δ/∂T, ∂δ/∂N) the
        compliances of the numpy law's ``line_leg`` / ``line_dN``.  Same
        checks as :meth:`force_step`."""
        k = load_kernel("mdr_kernel")
        n = state.n
        N1 = np.ascontiguousarray(np.asarray(N1, dtype=float).reshape(n))
        T1 = np.ascontiguousarray(np.asarray(T1, dtype=float).reshape(n))
        self._check_force_targets(N1, T1)
        ks = self.substeps if substeps is None else check_substeps(substeps)
        out = MDRLineState.empty(n, state.springs)
        flags = np.zeros(n, dtype=np.int64)
        k.run_chunks(k.force_legs, n, state.u, state.sc, N1, T1, ks, self._kernel_params(), out.u, out.sc,
                     flags, min_chunk=64)
        self._raise(flags, out, state, "contact")
        return out, out.sc[:, 6:8].copy()

    def _raise(self, flags, out, state, what):
        k = load_kernel("mdr_kernel")
        if np.any(flags == k.ERR_GRID):
            i = int(np.flatnonzero(flags == k.ERR_GRID)[0])
            raise RuntimeError(f"mdr: {what} {i} grew beyond its spring grid (x_max {state.xmax[i]:.4g} cm); "
                               "pass a larger N_max")
        if np.any(flags != 0):
            i = int(np.flatnonzero(flags != 0)[0])
            raise RuntimeError(f"mdr force drive: Newton for δ did not converge at {what} {i}")

    @staticmethod
    def _on_line(state, T1):
        return (not np.any(T1[:, 1]) and not np.any(state.T[:, 1]) and not np.any(state.delta[:, 1])
                and not np.any(state.u[..., 1]))

    def force_step(self, state, N1, T1, substeps=None):
        """:meth:`ContactLaw.force_step` through the compiled kernel (the
        numpy law's substeps, same result to round-off): its line case when
        the tangential force and the springs stay on the x line, else the
        plane case; the numpy substeps when ``compiled`` is False or the
        arrays are complex (complex-step differentiation)."""
        if not self.compiled:
            return super().force_step(state, N1, T1, substeps)
        n = state.n
        N1a = np.asarray(N1, dtype=float).reshape(n)
        T1a = _as_tangential(T1, n)
        if not isinstance(state, MDRState) or np.iscomplexobj(state.u) or np.iscomplexobj(T1a):
            return super().force_step(state, N1, T1, substeps)
        self._check_force_targets(N1a, T1a)
        if self._on_line(state, T1a):
            ls, _ = self.line_force_step(MDRLineState.from_state(state, self), N1a, T1a[:, 0], substeps)
            return ls.to_state(self)
        return self._plane_force_step(state, N1a, T1a, substeps)

    def _plane_force_step(self, state, N1, T1, substeps):
        """Compiled force legs with T turning in its plane (n contacts,
        kgf): :func:`.mdr_kernel.force_legs_plane`, the numpy law's substeps."""
        k = load_kernel("mdr_kernel")
        n = state.n
        ks = self.substeps if substeps is None else check_substeps(substeps)
        sc = np.stack([state.N, state.alpha, state.T[:, 0], state.T[:, 1], state.delta[:, 0], state.delta[:, 1],
                       state.xmax, state.slip.astype(float)], axis=1)
        tu = np.zeros_like(state.u)
        tsc = np.zeros_like(sc)
        flags = np.zeros(n, dtype=np.int64)
        k.run_chunks(k.force_legs_plane, n, np.ascontiguousarray(state.u), sc, np.ascontiguousarray(N1),
                     np.ascontiguousarray(T1), ks, self._kernel_params(), tu, tsc, flags, min_chunk=64)
        self._raise(flags, MDRLineState(tu[..., 0], np.zeros((n, 8))), state, "contact")
        return MDRState(tsc[:, 0].copy(), tsc[:, 1].copy(), tsc[:, 2:4].copy(), tsc[:, 4:6].copy(), tu,
                        tsc[:, 6].copy(), tsc[:, 7] > 0.5)

    def series_shear(self, A, B, NA, NB, target, root_tol=1e-12, out=None):
        """Compiled :meth:`ContactLaw.series_shear` (per point Newton on T
        with a bisection safeguard, analytic derivatives; report §7.2,
        Eqs. 62–63) for :class:`MDRLineState` A, B; kgf, cm.  ``out``: a pair
        of MDRLineStates of the same shape to write the trial states into
        (their contents are overwritten).  On :class:`MDRState` the numpy
        version of the base class runs: the test reference."""
        if not isinstance(A, MDRLineState):
            return super().series_shear(A, B, NA, NB, target, root_tol)
        k = load_kernel("mdr_kernel")
        n = A.n
        NA = np.ascontiguousarray(NA, dtype=float)
        NB = np.ascontiguousarray(NB, dtype=float)
        target = np.ascontiguousarray(target, dtype=float)
        if (out is not None and all(isinstance(o, MDRLineState) and o.n == n and o.springs == A.springs
                                    and o is not A and o is not B for o in out) and out[0] is not out[1]):
            tA, tB = out
        else:
            tA = MDRLineState.empty(n, A.springs)
            tB = MDRLineState.empty(n, B.springs)
        res = np.zeros((n, 8))
        k.run_chunks(k.series_shear, n, A.arrays(), B.arrays(), NA, NB, target, self.substeps,
                     self._kernel_params(), float(root_tol), tA.arrays(), tB.arrays(), res, min_chunk=64)
        self._raise(res[:, 6].astype(np.int64), tA, A, "point")
        it = res[:, 5]
        return SeriesShear(res[:, 0].copy(), tA, tB, res[:, 1] != 0.0, res[:, 2].copy(), res[:, 3].copy(),
                           res[:, 4].copy(), int(it.max(initial=0)), int(it.sum()))
