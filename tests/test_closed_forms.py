"""Tests of skfem_granular.contact.closed_forms (Hertz, Mindlin, Mindlin-Deresiewicz).

The strongest check is an independent brute-force discretisation of the
method of dimensionality reduction (MDR) with 20 000 springs, driven by force
substeps; at every substep T(δ) = 2dx Σ clip(q_i + G* w_i Δδ, ±Φ_i) is
piecewise linear and nondecreasing in Δδ and is solved exactly from its sorted
breakpoints.  It knows nothing of the closed forms except the Hertz approach
α(N) (the normal problem is exact and path independent; tested separately).

Tolerance argument: the springs sample q(x) at cell midpoints, dx = xmax/n.
The integrands (q, Φ) are continuous with slope jumps at the contact edge and
at stick/slip boundaries, so the midpoint rule errs by O(κ a dx²) per kink,
i.e. a relative error of O((dx/a)²) ≈ (1/20000)² ≈ 2.5e-9 on T and hence on
δ (δ errors are amplified by (dT/dδ)^-1 close to gross slip, which the paths
avoid).  New springs entering within a substep get a linearly interpolated
entry displacement (error O(h²) per substep, h the substep).  Observed max
errors are 2e-10 … 1.6e-9 of ψ(Nmax) (the gross-slip displacement); we assert
TOL = 2e-8 ψ(Nmax) — >10× the observed error and 4-6 orders of magnitude
below any plausible formula error (a wrong constant or branch gives ≥1e-3).
``test_brute_mdr_error_falls_with_spring_count`` checks the O(dx²) rate.
"""
import math

import numpy as np
import pytest
from scipy import integrate

from skfem_granular.materials import QUARTZ_1964
from skfem_granular.contact import closed_forms as cf

M = QUARTZ_1964
R = 1.0            # cm (any radius; results scale exactly)
F = M.friction


# ---------------------------------------------------------------------------
# Brute-force MDR (independent of the closed forms)
# ---------------------------------------------------------------------------

class BruteMDR:
    """Row of independent springs on 0 < x < xmax (symmetric half, ×2).

    normal line load p = E*(α − x²/R*), tangential q = G* u, |q| ≤ f p;
    springs entering contact start at u = 0; springs leaving drop their load.
    """

    def __init__(self, material, R, Nmax, n=20000):
        G, nu = material.G, material.nu
        self.Es = material.E / (2.0 * (1.0 - nu ** 2))     # 1/E* = 2(1−ν²)/E
        self.Gs = 4.0 * G / (2.0 * (2.0 - nu))            # 1/G* = 2(2−ν)/(4G)
        self.Rs = R / 2.0
        self.f = material.friction
        self.mat, self.R = material, R
        amax = math.sqrt(self.Rs * cf.hertz_approach(Nmax, material, R)) * 1.000001
        self.dx = amax / n
        self.x2 = (((np.arange(n) + 0.5) * self.dx)) ** 2 / self.Rs   # x²/R*
        self.q = np.zeros(n)
        self.alpha = 0.0
        self.delta = 0.0
        self.N, self.T = 0.0, 0.0
        self.scale = float(cf.psi(Nmax, material, R))

    def _alpha(self, N):
        return float(cf.hertz_approach(N, self.mat, self.R))

    def step(self, N, T):
        al0, al1 = self.alpha, self._alpha(N)
        phi = self.f * self.Es * np.clip(al1 - self.x2, 0.0, None)
        old = self.x2 < al0
        # fraction of the substep a spring has been in contact
        w = np.where(old, 1.0, 0.0)
        if al1 > al0:
            new = (~old) & (self.x2 < al1)
            w = np.where(new, (al1 - self.x2) / (al1 - al0), w)
        q0 = np.where(old, self.q, 0.0)
        # T(Δδ) = 2 dx Σ clip(q0 + G* w Δδ, −Φ, Φ) is piecewise linear and
        # nondecreasing in Δδ: solve it exactly from its sorted breakpoints.
        act = (phi > 0.0) & (w > 0.0)
        gw = self.Gs * w[act]
        ph, qa = phi[act], q0[act]
        bp = np.concatenate([(-ph - qa) / gw, (ph - qa) / gw])
        dsl = np.concatenate([gw, -gw])
        o = np.argsort(bp, kind="stable")
        bp, slope = bp[o], np.cumsum(dsl[o])
        Tb = np.empty_like(bp)
        Tb[0] = -ph.sum()
        Tb[1:] = Tb[0] + np.cumsum(slope[:-1] * np.diff(bp))
        Tb *= 2.0 * self.dx
        slope = slope * 2.0 * self.dx
        if not (Tb[0] < T < Tb[-1]):
            raise RuntimeError("gross slip in the brute-force MDR")
        j = int(np.searchsorted(Tb, T, side="right")) - 1
        while slope[j] <= 0.0:
            j -= 1
        dd = bp[j] + (T - Tb[j]) / slope[j]
        qt = np.where(self.x2 < al1, np.clip(q0 + self.Gs * w * dd, -phi, phi), 0.0)[None, :]
        self.q = qt[0]
        self.delta += dd
        self.alpha, self.N, self.T = al1, N, T
        return self.delta

    def normal(self, N):
        """Normal loading (T = 0) from the virgin state."""
        self.alpha, self.N = self._alpha(N), N
        self.q[:] = 0.0

    def path(self, N_pts, T_pts, nsub):
        """Follow straight legs through the points; returns δ at every substep
        and the corresponding (N, T)."""
        Ns, Ts, Ds = [], [], []
        for (Na, Ta), (Nb, Tb) in zip(zip(N_pts[:-1], T_pts[:-1]), zip(N_pts[1:], T_pts[1:])):
            for s in np.linspace(0, 1, nsub + 1)[1:]:
                N, T = Na + s * (Nb - Na), Ta + s * (Tb - Ta)
                Ds.append(self.step(N, T)); Ns.append(N); Ts.append(T)
        return np.array(Ns), np.array(Ts), np.array(Ds)


def brute_from_mindlin_state(N0, T0, Nmax, n=20000, nsub=100):
    b = BruteMDR(M, R, Nmax, n=n)
    b.normal(N0)
    if T0 != 0:
        b.path([N0, N0], [0.0, T0], nsub)
    return b


# ---------------------------------------------------------------------------
# Hertz and MDR constants
# ---------------------------------------------------------------------------

def test_effective_moduli_reproduce_hertz_and_H0():
    Es, Gs, Rs = cf.effective_moduli(M, R)
    assert Es == pytest.approx(M.E / (2 * (1 - M.nu ** 2)), rel=1e-14)
    assert Gs == pytest.approx(2 * M.G / (2 - M.nu), rel=1e-14)
    N = np.array([0.1, 1.61, 2.01, 30.0])
    a = cf.contact_radius(N, M, R)
    # MDR: N = (4/3) E* a³/R*, dN/dα = 2E*a, k_t = 2G*a
    assert np.allclose(4.0 / 3.0 * Es * a ** 3 / Rs, N, rtol=1e-13)
    assert np.allclose(2 * Es * a, cf.normal_stiffness(N, M, R), rtol=1e-13)
    assert np.allclose(2 * Gs * a, cf.tangential_stiffness_H0(N, M, R), rtol=1e-13)
    assert np.allclose(a ** 3, 3 * (1 - M.nu) * N * R / (8 * M.G), rtol=1e-13)


def test_hertz_inverse_pairs_and_stiffness():
    N = np.geomspace(1e-3, 1e2, 11)
    al = cf.hertz_approach(N, M, R)
    assert np.allclose(cf.hertz_force(al, M, R), N, rtol=1e-12)
    assert np.allclose(cf.hertz_approach(cf.hertz_force(al, M, R), M, R), al, rtol=1e-12)
    h = al * 1e-6
    dN = (cf.hertz_force(al + h, M, R) - cf.hertz_force(al - h, M, R)) / (2 * h)
    assert np.allclose(dN, cf.normal_stiffness(N, M, R), rtol=1e-9)
    a = cf.contact_radius(N, M, R)
    assert np.allclose(al, 2 * a ** 2 / R, rtol=1e-13)
    assert cf.hertz_force(-1.0, M, R) == 0.0


# ---------------------------------------------------------------------------
# Mindlin loading at constant N
# ---------------------------------------------------------------------------

def test_mindlin_loading_limits_and_inverse():
    N = 1.61
    a = cf.contact_radius(N, M, R)
    H0 = cf.tangential_stiffness_H0(N, M, R)
    t = 1e-7 * F * N
    assert cf.mindlin_loading(t, N, M, R) / t == pytest.approx(1 / H0, rel=1e-6)
    dgs = 3 * (2 - M.nu) * F * N / (8 * M.G * a)
    assert cf.mindlin_loading(F * N, N, M, R) == pytest.approx(dgs, rel=1e-13)
    assert cf.psi(N, M, R) == pytest.approx(dgs, rel=1e-13)
    assert np.isnan(cf.mindlin_loading(1.01 * F * N, N, M, R))
    T = np.linspace(-F * N, F * N, 41)
    d = cf.mindlin_loading(T, N, M, R)
    assert np.allclose(cf.mindlin_loading_force(d, N, M, R), T, rtol=1e-12, atol=1e-14)
    assert cf.mindlin_loading_force(2 * dgs, N, M, R) == pytest.approx(F * N)
    # tangent stiffness H0 (1 − T/fN)^{1/3}
    T = np.array([0.1, 0.4, 0.7])
    h = 1e-6
    sl = (cf.mindlin_loading(T + h, N, M, R) - cf.mindlin_loading(T - h, N, M, R)) / (2 * h)
    assert np.allclose(1 / sl, cf.mindlin_tangent_stiffness(T, N, M, R), rtol=1e-7)


# ---------------------------------------------------------------------------
# Mindlin-Deresiewicz loops and energy
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("Tstar", [0.05, 0.4, 0.8])
def test_md_loop_closure_and_masing(Tstar):
    N = 1.61
    ds = cf.mindlin_loading(Tstar, N, M, R)
    assert cf.md_unloading(Tstar, Tstar, N, M, R) == pytest.approx(ds, rel=1e-14)
    assert cf.md_unloading(-Tstar, Tstar, N, M, R) == pytest.approx(-ds, rel=1e-12)
    assert cf.md_reloading(-Tstar, Tstar, N, M, R) == pytest.approx(-ds, rel=1e-12)
    assert cf.md_reloading(Tstar, Tstar, N, M, R) == pytest.approx(ds, rel=1e-12)
    T = np.linspace(-Tstar, Tstar, 21)
    # Masing: (T*−T, δ*−δ_u) is the loading curve scaled by 2
    du = cf.md_unloading(T, Tstar, N, M, R)
    Tl = np.linspace(0, Tstar, 21)
    assert np.allclose(ds - du[::-1], 2 * cf.mindlin_loading(Tl, N, M, R),
                       rtol=1e-12, atol=1e-18)
    # odd symmetry of the loop
    assert np.allclose(cf.md_reloading(T, Tstar, N, M, R), -du[::-1], rtol=1e-12, atol=1e-18)
    # independent writing of the same branch: md_leg "reverse" at constant N
    _, _, dl = cf.md_leg(N, Tstar, N, -Tstar, M, R, n=21)
    assert np.allclose(dl, du[::-1], rtol=1e-12, atol=1e-15 * ds)
    # the unloading tangent at the reversal is H0 (elastic unloading)
    h = 1e-7 * Tstar
    sl = (cf.md_unloading(Tstar, Tstar, N, M, R) - cf.md_unloading(Tstar - h, Tstar, N, M, R)) / h
    assert 1 / sl == pytest.approx(cf.tangential_stiffness_H0(N, M, R), rel=1e-5)


@pytest.mark.parametrize("Tstar", [0.01, 0.2, 0.5, 0.8])
def test_md_energy_equals_loop_area(Tstar):
    N = 1.61
    W = float(cf.md_energy_per_cycle(Tstar, N, M, R))
    gap = lambda T: float(cf.md_unloading(T, Tstar, N, M, R) - cf.md_reloading(T, Tstar, N, M, R))
    area, err = integrate.quad(gap, -Tstar, Tstar, epsabs=0, epsrel=1e-13, limit=200)
    assert W > 0
    assert W == pytest.approx(area, rel=1e-8)
    # ∮ T dδ along the discrete polyline (trapezoid), δ-T loop of the branches
    T = np.linspace(Tstar, -Tstar, 20001)
    du = cf.md_unloading(T, Tstar, N, M, R)
    dr = cf.md_reloading(T[::-1], Tstar, N, M, R)
    Tl = np.concatenate([T, T[::-1][1:]])
    dl = np.concatenate([du, dr[1:]])
    poly = np.sum(0.5 * (Tl[1:] + Tl[:-1]) * np.diff(dl))
    assert poly == pytest.approx(W, rel=1e-5)   # dissipated work ∮ T dδ > 0


def test_md_energy_small_amplitude_cubic():
    N = 1.61
    for tau in [1e-4, 1e-3, 1e-2, 0.05]:
        Ts = tau * F * N
        W = float(cf.md_energy_per_cycle(Ts, N, M, R))
        W0 = float(cf.md_energy_small_amplitude(Ts, N, M, R))
        # W = W0 (1 + 2τ/3 + O(τ²))
        assert W / W0 - 1 == pytest.approx(2 * tau / 3, rel=0.1 + 0, abs=1e-12)
    # series branch (τ < 0.1) and the direct formula agree where both are accurate
    for tau in [0.02, 0.09, 0.0999]:
        direct = 1 - (1 - tau) ** (5 / 3) - (5 * tau / 6) * (1 + (1 - tau) ** (2 / 3))
        assert float(cf._energy_bracket_series(tau)) == pytest.approx(direct, rel=1e-9)
    Ts = np.array([0.0999999, 0.1000001]) * F * N
    W = cf.md_energy_per_cycle(Ts, N, M, R)
    assert W[1] / W[0] == pytest.approx(1.0, abs=1e-5)
    # explicit leading term (2−ν)T*³/(18 G a f N)
    a = cf.contact_radius(N, M, R)
    assert float(cf.md_energy_small_amplitude(0.01, N, M, R)) == pytest.approx(
        (2 - M.nu) * 1e-6 / (18 * M.G * a * F * N), rel=1e-14)


# ---------------------------------------------------------------------------
# Varying N: analytic consistency
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("c,N0", [(0.3, 0.0), (-0.2, 0.5), (0.5, 1.0)])
def test_oblique_loading_no_slip_equals_integral_of_dT_over_H0(c, N0):
    N1 = 2.5
    N = np.linspace(max(N0, 1e-9), N1, 7)
    d = cf.oblique_loading(N, c, M, R, N0=N0)
    for Ni, di in zip(N, d):
        ref, _ = integrate.quad(lambda n: c / float(cf.tangential_stiffness_H0(n, M, R)),
                                N0, Ni, epsrel=1e-12, epsabs=0)
        assert di == pytest.approx(ref, rel=1e-9, abs=1e-20)
    # δ = c (2−ν)/(2(1−ν)) Δα
    al = cf.hertz_approach(N, M, R) - cf.hertz_approach(N0, M, R)
    assert np.allclose(d, c * (2 - M.nu) / (2 * (1 - M.nu)) * al, rtol=1e-12, atol=1e-20)


def test_oblique_loading_above_f():
    N0, c = 1.61, 1.0
    Ngs = c * N0 / (c - F)
    N = np.array([1.61, 2.0, 3.0, 0.999 * Ngs, 1.01 * Ngs])
    d = cf.oblique_loading(N, c, M, R, N0=N0)
    assert d[0] == 0.0
    assert np.allclose(d[:4], cf.mindlin_loading(c * (N[:4] - N0), N[:4], M, R))
    assert np.isnan(d[4])
    assert np.all(np.isnan(cf.oblique_loading([0.5, 1.0], 0.8, M, R)))


START = (1.61, 0.4)
LEGS = {
    # end point: regime
    (2.01, 0.5): "elastic",
    (2.01, 0.3): "elastic",
    (2.01, 0.6): "elastic",       # dT/dN = f (boundary elastic/forward)
    (2.01, 0.2): "elastic",       # dT/dN = −f (boundary elastic/reverse)
    (2.01, 0.9): "forward",       # dT/dN = 1.25 > f
    (1.61, 0.75): "forward",      # constant N loading
    (1.41, 0.6): "forward",       # dN < 0, T rising faster than f|dN|
    (2.01, -0.3): "reverse",      # dN > 0, dT/dN = −1.75
    (1.31, -0.3): "reverse",      # dN < 0, dT/dN = 2.33
    (1.61, -0.7): "reverse",      # constant N unloading (Masing)
    (1.21, 0.3): "shrink",        # dN < 0, |dT/dN| < f
    (0.61, -0.05): "shrink",      # through T = 0
    (1.21, 0.2): "reverse",       # dT/dN = f with dN < 0 (boundary reverse/shrink)
}


def test_leg_regimes():
    for end, reg in LEGS.items():
        assert cf.md_leg_regime(*START, *end, F) == reg, end
    # mirror symmetry
    assert cf.md_leg_regime(1.61, -0.4, 2.01, -0.9, F) == "forward"
    assert cf.md_leg_regime(1.61, -0.4, 1.61, 0.5, F) == "reverse"


@pytest.mark.parametrize("end", list(LEGS))
def test_md_leg_starts_at_mindlin_state_and_is_continuous(end):
    N, T, d = cf.md_leg(*START, *end, M, R, n=2001)
    assert d[0] == pytest.approx(float(cf.mindlin_loading(START[1], START[0], M, R)), rel=1e-12)
    # symmetry T → −T, δ → −δ
    _, _, dm = cf.md_leg(START[0], -START[1], end[0], -end[1], M, R, n=2001)
    assert np.allclose(dm, -d, rtol=1e-13, atol=1e-18)
    # continuity along the leg (no jumps between sub-branches)
    assert np.max(np.abs(np.diff(d))) < 5e-3 * float(cf.psi(2.01, M, R))


def test_md_leg_continuous_in_direction_across_regime_boundaries():
    """Legs just on either side of a regime boundary give nearly equal δ."""
    N0, T0 = START
    eps = 1e-7
    for k in [F, -F]:                               # dN > 0 boundaries
        ends = [(2.01, T0 + (k + s) * 0.4) for s in (-eps, 0.0, eps)]
        ds = [cf.md_leg(N0, T0, *e, M, R, n=11)[2] for e in ends]
        assert np.allclose(ds[0], ds[2], rtol=1e-5, atol=1e-12)
        assert np.allclose(ds[0], ds[1], rtol=1e-5, atol=1e-12)
    for k in [F, -F]:                               # dN < 0 boundaries
        ends = [(1.21, T0 - (k + s) * 0.4) for s in (-eps, 0.0, eps)]
        ds = [cf.md_leg(N0, T0, *e, M, R, n=11)[2] for e in ends]
        assert np.allclose(ds[0], ds[2], rtol=1e-5, atol=1e-12)


def test_md_leg_elastic_equals_integral_of_dT_over_H0():
    N0, T0 = START
    for end in [(2.01, 0.5), (2.01, 0.3), (3.0, 0.0)]:
        N, T, d = cf.md_leg(N0, T0, *end, M, R, n=5)
        k = (end[1] - T0) / (end[0] - N0)
        for Ni, di in zip(N, d):
            ref, _ = integrate.quad(lambda n: k / float(cf.tangential_stiffness_H0(n, M, R)),
                                    N0, Ni, epsrel=1e-12, epsabs=0)
            assert di - d[0] == pytest.approx(ref, rel=1e-9, abs=1e-18)


def test_oblique_oscillation_retraces_with_no_loop():
    for Ndec in (True, False):
        N, T, d, leg = cf.oblique_oscillation(1.61, 0.3, 0.3, M, R, n_legs=5, n=201,
                                              N_decreasing=Ndec)
        # from the second leg on (third if N increases first) the path is a
        # single curve traversed back and forth: legs 2 and 4 identical, leg 3 =
        # leg 2 reversed (and leg 1 = leg 3 when N decreases first)
        assert np.array_equal(d[leg == 2], d[leg == 4])
        assert np.allclose(d[leg == 3], d[leg == 2][::-1], rtol=1e-12, atol=1e-18)
        if Ndec:
            assert np.array_equal(d[leg == 1], d[leg == 3])
        else:
            # leg 1 leaves the elastic line below N0 (slip), so it differs
            assert not np.allclose(d[leg == 1], d[leg == 3], rtol=1e-3, atol=0)
        # zero dissipation per subsequent cycle: ∮ T dδ over legs 1+2 vanishes
        m = (leg == 2) | (leg == 3)
        W = np.sum(0.5 * (T[m][1:] + T[m][:-1]) * np.diff(d[m]))
        assert abs(W) < 1e-12 * 0.3 * float(cf.psi(2.61, M, R))
        # the first leg is not on the later line (a net offset = set by slip)
        # continuity at P+
        assert d[leg == 0][-1] == pytest.approx(d[leg == 1][0], rel=1e-13)


# ---------------------------------------------------------------------------
# Brute-force MDR vs closed forms
# ---------------------------------------------------------------------------

TOL = 2e-8     # × ψ(Nmax), see module docstring


def _check(dnum, dref, scale, tol=TOL):
    err = np.max(np.abs(dnum - dref)) / scale
    print(f"brute-force MDR max |Δδ|/ψ = {err:.2e}")
    assert err < tol, err
    return err


def test_brute_mdr_constant_N_loop():
    N, Ts = 1.61, 0.7
    b = brute_from_mindlin_state(N, 0.0, N)
    _, T1, d1 = b.path([N, N], [0.0, Ts], 40)
    _, T2, d2 = b.path([N, N], [Ts, -Ts], 80)
    _, T3, d3 = b.path([N, N], [-Ts, Ts], 80)
    sc = b.scale
    _check(d1, cf.mindlin_loading(T1, N, M, R), sc)
    _check(d2, cf.md_unloading(T2, Ts, N, M, R), sc)
    _check(d3, cf.md_reloading(T3, Ts, N, M, R), sc)
    # numerical dissipation of the brute-force loop vs the closed form
    Tl = np.concatenate([T1[-1:], T2, T3]); dl = np.concatenate([d1[-1:], d2, d3])
    Wn = np.sum(0.5 * (Tl[1:] + Tl[:-1]) * np.diff(dl))
    assert Wn == pytest.approx(float(cf.md_energy_per_cycle(Ts, N, M, R)), rel=2e-3)


def test_brute_mdr_oblique_loading_from_zero():
    c = 0.3
    b = BruteMDR(M, R, 2.5)
    Nn, Tn, dn = b.path([0.0, 2.5], [0.0, c * 2.5], 200)
    _check(dn, cf.oblique_loading(Nn, c, M, R), b.scale)


def test_brute_mdr_oblique_loading_above_f():
    c, N0 = 1.0, 1.61
    b = brute_from_mindlin_state(N0, 0.0, 2.9)
    Nn, Tn, dn = b.path([N0, 2.9], [0.0, c * (2.9 - N0)], 200)
    _check(dn, cf.oblique_loading(Nn, c, M, R, N0=N0), b.scale)


@pytest.mark.parametrize("end", list(LEGS))
def test_brute_mdr_legs(end):
    N0, T0 = START
    Nmax = max(N0, end[0])
    b = brute_from_mindlin_state(N0, T0, Nmax)
    Nn, Tn, dn = b.path([N0, end[0]], [T0, end[1]], 100)
    s = np.linspace(0, 1, 101)[1:]
    _, _, dref = cf.md_leg(N0, T0, *end, M, R, s=s)
    _check(dn, dref, b.scale)


def test_brute_mdr_reverse_leg_covers_both_subbranches():
    # (1.61, 0.4) → (1.31, −0.3): N_b crosses N0 − T0/f inside the leg
    N0, T0, N1, T1 = 1.61, 0.4, 1.31, -0.3
    s = np.linspace(0, 1, 101)[1:]
    N = N0 + s * (N1 - N0); T = T0 + s * (T1 - T0)
    Nb = 0.5 * (N + T / F + N0 - T0 / F)
    assert np.any(Nb > N0 - T0 / F) and np.any(Nb < N0 - T0 / F)


def test_brute_mdr_report_cases_3_4_5():
    """§4.1.2 cases 3-5 (MD 1953 Figs. 7, 10, 12), chained legs."""
    # case 3: (1.61, 0.4) → (2.01, 0.6) → (2.01, 1.0 · 0.98)
    b = brute_from_mindlin_state(1.61, 0.4, 2.01)
    pts_N, pts_T = [1.61, 2.01, 2.01], [0.4, 0.6, 0.98]
    Nn, Tn, dn = b.path(pts_N, pts_T, 100)
    s = np.linspace(0, 1, 101)[1:]
    d1 = cf.md_leg(1.61, 0.4, 2.01, 0.6, M, R, s=s)[2]
    d2 = cf.md_leg(2.01, 0.6, 2.01, 0.98, M, R, s=s)[2]
    _check(dn, np.concatenate([d1, d2]), b.scale)
    # on this path δ is the constant-N Mindlin curve of the current point
    assert np.allclose(np.concatenate([d1, d2]), cf.mindlin_loading(Tn, Nn, M, R), rtol=1e-10)
    # case 4: (2.01, 0.5) → (1.61, 0.3) → (1.61, 0.79)
    b = brute_from_mindlin_state(2.01, 0.5, 2.01)
    Nn, Tn, dn = b.path([2.01, 1.61, 1.61], [0.5, 0.3, 0.79], 100)
    d1 = cf.md_leg(2.01, 0.5, 1.61, 0.3, M, R, s=s)[2]
    d2 = cf.md_leg(1.61, 0.3, 1.61, 0.79, M, R, s=s)[2]
    _check(dn, np.concatenate([d1, d2]), b.scale)
    # case 5: (1.61, 0.4) → (2.01, 0.2)
    b = brute_from_mindlin_state(1.61, 0.4, 2.01)
    Nn, Tn, dn = b.path([1.61, 2.01], [0.4, 0.2], 100)
    _check(dn, cf.md_leg(1.61, 0.4, 2.01, 0.2, M, R, s=s)[2], b.scale)


@pytest.mark.parametrize("Ndec", [True, False])
def test_brute_mdr_oblique_oscillation(Ndec):
    n = 101
    N, T, d, leg = cf.oblique_oscillation(1.61, 0.3, 0.3, M, R, n_legs=5, n=n,
                                          N_decreasing=Ndec)
    b = brute_from_mindlin_state(1.61, 0.0, N.max())
    # corner points of the path
    corners = [0] + [i * n + n - 1 for i in range(5)]
    Nn, Tn, dn = b.path(N[corners], T[corners], n - 1)
    ref = np.concatenate([d[leg == i][1:] for i in range(5)])
    _check(dn, ref, b.scale)
    # the brute force also retraces: leg 4 equals leg 2 (legs of n − 1 substeps)
    m = n - 1
    assert np.allclose(dn[4 * m:5 * m], dn[2 * m:3 * m], rtol=0, atol=TOL * b.scale)
    # and its dissipation over the cycle P+ → P− → P+ (legs 2-3 plus the
    # closing point) vanishes to discretisation accuracy
    Tl, dl = Tn[2 * m - 1:4 * m], dn[2 * m - 1:4 * m]
    W = np.sum(0.5 * (Tl[1:] + Tl[:-1]) * np.diff(dl))
    assert abs(W) < 1e-6 * 0.3 * b.scale


def test_brute_mdr_error_falls_with_spring_count():
    """Mesh study backing the tolerance: reverse leg with a moving edge."""
    N0, T0, N1, T1 = 1.61, 0.4, 1.31, -0.3
    s = np.linspace(0, 1, 41)[1:]
    _, _, dref = cf.md_leg(N0, T0, N1, T1, M, R, s=s)
    errs = []
    for n in (1000, 4000):   # expect ~16× smaller error (O(dx²)); require 4×
        b = brute_from_mindlin_state(N0, T0, N0, n=n, nsub=40)
        _, _, dn = b.path([N0, N1], [T0, T1], 40)
        errs.append(np.max(np.abs(dn - dref)) / b.scale)
    assert errs[1] < errs[0] / 4.0, errs
