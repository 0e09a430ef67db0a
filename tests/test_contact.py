"""The contact law of two elastic rough spheres (report §4.1, §7.2, Appendix C).

Both laws are checked against the Mindlin / Mindlin–Deresiewicz closed forms
(:mod:`skfem_granular.contact.closed_forms`, written independently of the laws)
and against each other on paths with no closed form.  Units: kgf, cm.
"""
import numpy as np
import pytest

from skfem_granular import QUARTZ_1964, Material
from skfem_granular.contact import (follow_force_path, follow_displacement_path, make_law, hertz, closed_forms as cf)

M = QUARTZ_1964
R = 1.0
LAWS = ["yield-cone", "mdr"]
# mdr discretisation error in δ, relative to max|δ|, measured at 1000 springs:
# ~3e-7 (error ∝ 1/springs², benchmarks/contact_accuracy.py).  A tolerance of
# 1e-5 is thirty times that and still far below any physical effect tested.
MDR_TOL = 1e-5
MDR_OPTS = dict(springs=1000)


def opts(law, springs=None, N_max=None, **kw):
    """Law options: mdr gets its spring count (default MDR_OPTS) and, if
    given, the largest normal force its spring grid covers."""
    if law == "mdr":
        kw = dict(MDR_OPTS, **kw) if springs is None else dict(kw, springs=springs)
        if N_max is not None:
            kw["N_max"] = N_max
    return kw


def legs_to_points(legs, n=10):
    """Points along straight legs (N, T) → arrays, n points per leg."""
    N = [legs[0][0]]
    T = [legs[0][1]]
    for (n0, t0), (n1, t1) in zip(legs[:-1], legs[1:]):
        w = np.linspace(0, 1, n + 1)[1:]
        N += list(n0 + w * (n1 - n0))
        T += list(t0 + w * (t1 - t0))
    return np.array(N), np.array(T)


def work(T, d):
    """Trapezoidal ∫ T·dδ along a path, cumulative (first entry 0)."""
    T = np.atleast_2d(T.T).T if T.ndim == 1 else T
    d = np.atleast_2d(d.T).T if d.ndim == 1 else d
    inc = np.sum(0.5 * (T[1:] + T[:-1]) * (d[1:] - d[:-1]), axis=-1)
    return np.concatenate([[0.0], np.cumsum(inc)])


# ------------------------------------------------------------------ Hertz
def test_hertz_against_closed_forms():
    N = np.logspace(-8, 4, 25)
    a = hertz.approach(N, M, R)
    np.testing.assert_allclose(a, cf.hertz_approach(N, M, R), rtol=1e-13)
    np.testing.assert_allclose(hertz.force(a, M, R), N, rtol=1e-13)
    np.testing.assert_allclose(hertz.contact_radius(N, M, R), cf.contact_radius(N, M, R), rtol=1e-13)
    np.testing.assert_allclose(hertz.tangential_stiffness(N, M, R), cf.tangential_stiffness_H0(N, M, R),
                               rtol=1e-13)
    # dN/dα = 2Ga/(1−ν) against a central difference of N(α)
    h = 1e-6 * a
    fd = (hertz.force(a + h, M, R) - hertz.force(a - h, M, R)) / (2 * h)
    np.testing.assert_allclose(hertz.stiffness(a, M, R), fd, rtol=1e-8)
    np.testing.assert_allclose(hertz.stiffness(a, M, R), cf.normal_stiffness(N, M, R), rtol=1e-12)
    assert hertz.force(-1e-3, M, R) == 0.0 and hertz.approach(0.0, M, R) == 0.0


def test_elastic_compliance_average_is_the_integral():
    N0, N1 = 0.3, 2.7
    Ns = np.linspace(N0, N1, 200001)
    num = np.trapezoid(1.0 / hertz.tangential_stiffness(Ns, M, R), Ns) / (N1 - N0)
    assert hertz.tangential_compliance_average(N0, N1, M, R) == pytest.approx(num, rel=1e-9)
    # tiny leg: the series branch equals 1/H0 at the midpoint to second order
    v = hertz.tangential_compliance_average(1.0, 1.0 + 1e-9, M, R)
    assert v == pytest.approx(1.0 / hertz.tangential_stiffness(1.0 + 5e-10, M, R), rel=1e-14)


# ----------------------------------------------------- constant N: Mindlin
@pytest.mark.parametrize("law", LAWS)
def test_mindlin_loading_eq_B1(law):
    N = 1.61
    T = np.linspace(0, 0.8, 17)
    r = follow_force_path(np.full(T.size, N), T, law=law, **opts(law))
    ref = cf.mindlin_loading(T, N, M, R)
    tol = 1e-12 if law == "yield-cone" else MDR_TOL  # yield-cone integrates each drag exactly
    assert np.max(np.abs(r.tangential - ref)) / ref.max() < tol
    np.testing.assert_allclose(r.normal, hertz.approach(N, M, R), rtol=1e-14)


@pytest.mark.parametrize("law", LAWS)
def test_masing_loop_and_energy_per_cycle(law):
    """±T* loops at constant N: Mindlin–Deresiewicz branches (Masing's rule)
    and the dissipated energy per cycle against its closed form."""
    N, Ts = 1.61, 0.8
    up = np.linspace(0, Ts, 41)
    dn = np.linspace(Ts, -Ts, 161)[1:]
    rl = np.linspace(-Ts, Ts, 161)[1:]
    T = np.concatenate([up, dn, rl, dn, rl])
    r = follow_force_path(np.full(T.size, N), T, law=law, substeps=1, **opts(law))
    ref = np.concatenate([cf.mindlin_loading(up, N, M, R), cf.md_unloading(dn, Ts, N, M, R),
                          cf.md_reloading(rl, Ts, N, M, R), cf.md_unloading(dn, Ts, N, M, R),
                          cf.md_reloading(rl, Ts, N, M, R)])
    tol = 1e-12 if law == "yield-cone" else MDR_TOL
    assert np.max(np.abs(r.tangential - ref)) / np.abs(ref).max() < tol
    # energy per cycle: ∮ T dδ over the second cycle, by Simpson on the exact
    # points (the integrand is smooth on each branch: error ~1e-6 at 160 pts)
    from scipy.integrate import simpson
    i0 = 40 + 160 + 160
    dd, TT = r.tangential, T
    W = -simpson(TT[i0:i0 + 161], x=dd[i0:i0 + 161]) * -1 + simpson(TT[i0 + 160:i0 + 321], x=dd[i0 + 160:i0 + 321])
    W = simpson(TT[i0:i0 + 161], x=dd[i0:i0 + 161]) + simpson(TT[i0 + 160:i0 + 321], x=dd[i0 + 160:i0 + 321])
    Wc = cf.md_energy_per_cycle(Ts, N, M, R)
    assert W == pytest.approx(Wc, rel=1e-4)
    assert W > 0


@pytest.mark.parametrize("law", LAWS)
def test_step_size_independence_at_constant_N(law):
    """At constant N a loop followed in 2 points or in 200 gives the same δ
    at the common points (yield-cone exactly; mdr to its discretisation)."""
    N = 1.61
    T_coarse = np.array([0.0, 0.7, -0.5, 0.6])
    r1 = follow_force_path(np.full(4, N), T_coarse, law=law, substeps=1, **opts(law))
    r2 = follow_force_path(np.full(4, N), T_coarse, law=law, substeps=200, **opts(law))
    tol = 1e-12 if law == "yield-cone" else 1e-3  # mdr: slip-front interpolation differs per step
    assert np.max(np.abs(r1.tangential - r2.tangential)) / np.abs(r2.tangential).max() < tol


# ----------------------------------------- §4.1.2 verification paths
VERIFICATION = {
    "case3_N_up_T_up": [(1.61, 0), (1.61, 0.4), (2.01, 0.6), (2.01, 1.0)],
    "case4_N_down_T_up": [(2.01, 0), (2.01, 0.5), (1.61, 0.3), (1.61, 0.8)],
    "case5_N_up_T_down": [(1.61, 0), (1.61, 0.4), (2.01, 0.2)],
    "case6_N_down_T_down": [(2.01, 0), (2.01, 0.6), (1.61, 0.4), (1.81, 0.2), (1.61, 0.0)],
}


@pytest.mark.parametrize("name", sorted(VERIFICATION))
def test_verification_paths_yield_cone_against_mdr(name):
    """Yield-cone against mdr on the report's paths with N between 1.61 and
    2.01 kgf.  Agreement stated: cases 3–5 ≤ 1e-6 of max|δ| (mdr
    discretisation), case 6 ≤ 2e-4 with 5 substeps per point (yield-cone's
    first-order substep error with decreasing N; 4.5e-5 at 20)."""
    N, T = legs_to_points(VERIFICATION[name])
    yc = follow_force_path(N, T, law="yield-cone", substeps=5).tangential
    md = follow_force_path(N, T, law="mdr", springs=1000, substeps=5).tangential
    dev = np.max(np.abs(yc - md)) / np.abs(md).max()
    assert dev < (2e-4 if name.startswith("case6") else 5e-6), dev


@pytest.mark.parametrize("law", LAWS)
def test_verification_paths_against_md_closed_forms(law):
    """Cases 3–5 as chained legs from a Mindlin state, where Mindlin &
    Deresiewicz give closed forms (md_leg)."""
    for legs in (VERIFICATION["case3_N_up_T_up"][:3], VERIFICATION["case5_N_up_T_down"]):
        (N0, _), (N0b, T0), (N1, T1) = legs
        Nl, Tl, dl = cf.md_leg(N0b, T0, N1, T1, M, R, n=21)
        N = np.concatenate([[N0], Nl])
        T = np.concatenate([[0.0], Tl])
        r = follow_force_path(N, T, law=law, substeps=5, **opts(law))
        dev = np.max(np.abs(r.tangential[1:] - dl)) / np.abs(dl).max()
        assert dev < (1e-8 if law == "yield-cone" else MDR_TOL), dev


@pytest.mark.parametrize("law", LAWS)
def test_oblique_oscillation_leaves_no_loop_after_first_cycle(law):
    """Case 2 (Fig. 18): dT/dN = 0.3 < f.  N falls from 1.61 as T rises to
    0.3 (slope −0.3), then the force oscillates along the same line: only the
    first cycle dissipates, and δ retraces exactly afterwards."""
    N0, c = 1.61, 0.3
    one = np.concatenate([np.linspace(0.3, -0.3, 41)[1:], np.linspace(-0.3, 0.3, 41)[1:]])
    Tc = np.concatenate([np.linspace(0, 0.3, 21)] + [one] * 3)
    N = N0 - Tc / c
    r = follow_force_path(N, Tc, law=law, substeps=4, **opts(law))
    d, a = r.tangential, r.normal
    W = []
    for k in range(3):
        sl = slice(20 + 80 * k, 20 + 80 * (k + 1) + 1)
        W.append(np.sum(0.5 * (Tc[sl][1:] + Tc[sl][:-1]) * np.diff(d[sl]))
                 + np.sum(0.5 * (N[sl][1:] + N[sl][:-1]) * np.diff(a[sl])))
    scale = np.max(np.abs(Tc)) * np.max(np.abs(d))
    assert abs(W[1]) < 1e-12 * scale and abs(W[2]) < 1e-12 * scale
    assert abs(d[20 + 160] - d[20 + 80]) < 1e-12 * np.abs(d).max()
    # and the closed form of Mindlin–Deresiewicz for the same path
    # The first leg slips with N falling: there yield-cone's error is first
    # order in the substep (1.6e-3 of max|δ| at 4 substeps per point); mdr
    # is exact up to its spring discretisation.
    Nc, Tcf, dcf, _ = cf.oblique_oscillation(N0, 0.3, c, M, R, n_legs=3, n=41)
    errs = []
    for k in ((4, 16) if law == "yield-cone" else (4,)):
        r2 = follow_force_path(Nc, Tcf, law=law, substeps=k, **opts(law))
        errs.append(np.max(np.abs(r2.tangential - dcf)) / np.abs(dcf).max())
    if law == "yield-cone":
        assert errs[0] < 3e-3 and errs[1] < errs[0] / 3.0, errs  # first-order convergence
    else:
        assert errs[0] < MDR_TOL, errs


# -------------------------------------------------- 2-D tangential paths
def rotating_path(n=161, turns=2.0, Tm=0.6):
    th = np.linspace(0, 2 * np.pi * turns, n)
    ramp = np.minimum(th / 0.5, 1.0)
    return np.stack([Tm * ramp * np.cos(th), Tm * ramp * np.sin(th)], 1)


@pytest.mark.parametrize("law", LAWS)
def test_rotating_tangential_force(law):
    """T turning in its plane at N = 1.61: finite, inside the cone, and the
    work done from the virgin state is never negative (energy dissipated ≥ 0
    with a non-negative stored energy)."""
    T = rotating_path()
    N = np.full(T.shape[0], 1.61)
    r = follow_force_path(N, T, law=law, substeps=3, **opts(law, springs=400))
    assert np.all(np.isfinite(r.tangential))
    W = work(T, r.tangential)
    assert W.min() >= -1e-12 * W.max()
    # the same path in displacement drive: forces stay inside the cone
    rd = follow_displacement_path(r.normal, r.tangential * 2.0, law=law, substeps=3, **opts(law, springs=400))
    Tm = np.linalg.norm(rd.T, axis=1)
    assert np.all(Tm <= 0.5 * 1.61 * (1 + 1e-12))
    assert np.any(rd.slip)  # 2× the displacement (|δ| > δ at T = fN) drives it to gross slip
    Wd = work(rd.T, rd.tangential)
    assert Wd.min() >= -1e-12 * Wd.max()


def test_rotation_yield_cone_vs_mdr_stated_agreement():
    """Where the two laws differ: a steadily rotating T.  yield-cone keeps its
    whole dragged family rigid (like the report's secant modulus H_p, Eq. 16)
    so |δ| stays on Mindlin's curve at |T| and steady rotation dissipates
    nothing; mdr (each spring its own circular limit) dissipates and its |δ|
    is larger.  We state the gap: |δ| differs by 5–15 % at |T| = 0.75 fN."""
    T = rotating_path(n=121)
    N = np.full(T.shape[0], 1.61)
    yc = follow_force_path(N, T, law="yield-cone", substeps=2)
    md = follow_force_path(N, T, law="mdr", substeps=2, springs=400)
    dy = np.linalg.norm(yc.tangential[-1])
    dm = np.linalg.norm(md.tangential[-1])
    assert dy == pytest.approx(cf.mindlin_loading(0.6, 1.61, M, R), rel=1e-6)
    assert 0.05 < (dm - dy) / dy < 0.15


@pytest.mark.parametrize("law", LAWS)
def test_random_2d_paths_dissipate(law):
    """Random closed 2-D force cycles at constant N: the work of every cycle
    after the first is ≥ 0 (dissipation), and |T| ≤ fN is never exceeded."""
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, size=(12, 2))
    pts *= 0.7 * 0.805 / np.maximum(1.0, np.linalg.norm(pts, axis=1))[:, None] * 0.999
    cyc = np.concatenate([pts, pts[:1]])
    T = np.concatenate([np.zeros((1, 2)), cyc, cyc, cyc])
    N = np.full(T.shape[0], 1.61)
    r = follow_force_path(N, T, law=law, substeps=8, **opts(law, springs=400))
    n = cyc.shape[0]
    W = work(T, r.tangential)
    for k in (1, 2):
        Wc = W[1 + n * k] - W[1 + n * (k - 1)]
        assert Wc >= -1e-12 * abs(W).max()


# ------------------------------------------------ the two drives agree
@pytest.mark.parametrize("law", LAWS)
def test_force_path_then_displacement_drive_returns_the_forces(law):
    N, T = legs_to_points(VERIFICATION["case6_N_down_T_down"], n=6)
    T2 = np.stack([T, 0.3 * np.sin(np.linspace(0, 3, T.size)) * T], 1)
    # one substep per leg: the displacement drive then inverts exactly the
    # force substeps (with more, the substeps are straight in force in one
    # drive and straight in displacement in the other: different paths)
    r = follow_force_path(N, T2, law=law, substeps=1, **opts(law))
    rd = follow_displacement_path(r.normal, r.tangential, law=law, substeps=1, **opts(law))
    np.testing.assert_allclose(rd.N, N, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(rd.T - T2)) < 1e-9 * np.abs(T2).max()


def _fd_tangent(law, s, a1, d1, rel=1e-6):
    n = s.n
    D = np.zeros((n, 3, 3))
    for c in range(3):
        h = rel * (np.abs(a1) if c == 0 else np.maximum(np.abs(d1[:, c - 1]), 1e-6))
        ap, am, dp, dm = a1.copy(), a1.copy(), d1.copy(), d1.copy()
        if c == 0:
            ap += h
            am -= h
        else:
            dp[:, c - 1] += h
            dm[:, c - 1] -= h
        sp, _ = law.displacement_step(s, ap, dp)
        sm, _ = law.displacement_step(s, am, dm)
        D[:, 0, c] = (sp.N - sm.N) / (2 * h)
        D[:, 1:, c] = (sp.T - sm.T) / (2 * h)[:, None]
    return D


@pytest.mark.parametrize("law", LAWS)
def test_consistent_tangent_against_central_differences(law):
    """d(N, T)/d(α, δ) of the (sub-stepped) displacement update: stick,
    partial slip, near gross slip, 2-D, in gross slip and open.  Points sit
    away from the kinks (dN = 0, slip onset) where no derivative exists."""
    n = 5
    lw = make_law(law, M, R, substeps=3, **opts(law, springs=400, N_max=np.full(n, 4.0)))
    N0 = np.array([1.61, 1.61, 1.61, 2.0, 1.0])
    s = lw.initial_state(n, N0)
    s = lw.force_step(s, np.array([1.61, 1.7, 1.61, 2.0, 1.0]),
                      np.array([[0.05, 0], [0.5, 0.1], [0.7, 0.0], [-0.5, 0.3], [0.2, 0.0]]))
    a1 = s.alpha * np.array([1 + 1e-3, 1 - 2e-3, 1 + 1e-3, 1 + 5e-4, 1.0])
    d1 = s.delta + np.array([[2e-6, 0], [1e-6, 1e-6], [1e-7, 0], [-1e-6, 2e-6], [1e-3, 0]])
    a1[4] = s.alpha[4] * 1.001
    s1, D = lw.displacement_step(s, a1, d1, tangent=True)
    assert s1.slip[4] and not np.any(s1.slip[:4])
    Dfd = _fd_tangent(lw, s, a1, d1)
    for i in range(n):
        err = np.max(np.abs(D[i] - Dfd[i])) / np.max(np.abs(D[i]))
        assert err < 1e-6, (i, err)
    # gross slip: dT/dδ along the slip is 0, dT/dα = f dN/dα
    assert abs(D[4, 1, 1]) < 1e-9 * D[4, 0, 0]
    assert D[4, 1, 0] == pytest.approx(0.5 * D[4, 0, 0], rel=1e-9)
    # open contact: no force, no stiffness
    so, Do = lw.displacement_step(s.take([0]), np.array([-1e-4]), s.delta[:1], tangent=True)
    assert so.N[0] == 0 and np.all(so.T == 0) and np.all(Do == 0)


# ------------------------------------------------ history bookkeeping
def test_yield_cone_history_grows_instead_of_truncating():
    """A decaying oscillation leaves one memory per reversal: more groups
    than the initial storage (8) and than the Fortran's cap would allow per
    unit of storage — results still agree with mdr; a hard cap errors."""
    amps = 0.78 * 0.6 ** np.arange(0, 14) * 0 + np.linspace(0.78, 0.05, 14)
    T = [0.0]
    for k, A in enumerate(amps):
        T.append(A if k % 2 == 0 else -A)
    T = np.array(T)
    N = np.full(T.size, 1.61)
    r = follow_force_path(N, T, law="yield-cone", substeps=1)
    assert r.state.ng[0] > 8
    md = follow_force_path(N, T, law="mdr", substeps=1, springs=2000)
    assert np.max(np.abs(r.tangential - md.tangential)) / np.abs(md.tangential).max() < MDR_TOL
    with pytest.raises(RuntimeError, match="max_groups"):
        follow_force_path(N, T, law="yield-cone", substeps=1, max_groups=4)


@pytest.mark.parametrize("law", LAWS)
def test_open_and_close_again(law):
    """N reaching 0 opens the contact: T and its history reset; closing again
    starts a virgin contact.  Nothing divides by zero."""
    N = np.array([1.0, 0.5, 0.0, 0.0, 0.8, 0.8])
    T = np.array([0.3, 0.2, 0.0, 0.0, 0.0, 0.35])
    r = follow_force_path(N, T, law=law, **opts(law))
    assert np.all(np.isfinite(r.tangential)) and np.all(np.isfinite(r.normal))
    assert r.normal[2] == 0.0
    # after re-closing at constant N the response is Mindlin's from zero again
    d_after = r.tangential[5] - r.tangential[4]
    assert d_after == pytest.approx(cf.mindlin_loading(0.35, 0.8, M, R), rel=1e-8 if law == "yield-cone" else MDR_TOL)
    # displacement drive through separation
    a0 = hertz.approach(1.61, M, R)
    rd = follow_displacement_path(np.array([a0, -1e-4, a0]), np.array([1e-5, 2e-5, 2.5e-5]), law=law, **opts(law))
    assert rd.N[1] == 0 and np.all(rd.T[1] == 0)
    # closing again: no slip, dT = H0(α) dδ from the instant α crosses 0, and
    # H0 ∝ √α; with α and δ linear in the leg, T = (2/3) H0(a0) Δδ a0/(a0 − α_gap)
    H0 = hertz.tangential_stiffness(1.61, M, R)
    exact = H0 * 0.5e-5 * (2.0 / 3.0) * a0 / (a0 + 1e-4)
    # yield-cone: first-order substep error at the crossing (0.4 % at 20 substeps)
    assert rd.T[2] == pytest.approx(exact, rel=1e-2 if law == "yield-cone" else MDR_TOL)


# ---------------------------------------------------- scale invariance
@pytest.mark.parametrize("law", LAWS)
def test_scale_invariance(law):
    """Hertz–Mindlin has no force scale: forces ×λ give displacements ×λ^{2/3}."""
    N, T = legs_to_points(VERIFICATION["case4_N_down_T_up"], n=5)
    r1 = follow_force_path(N, T, law=law, substeps=3, **opts(law))
    lam = 1000.0
    r2 = follow_force_path(lam * N, lam * T, law=law, substeps=3, **opts(law))
    np.testing.assert_allclose(r2.tangential, r1.tangential * lam ** (2 / 3), rtol=1e-10)
    np.testing.assert_allclose(r2.normal, r1.normal * lam ** (2 / 3), rtol=1e-12)


# ------------------------------------------------ stiff and extreme cases
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("N", [1e-8, 1.0, 1e4])
@pytest.mark.parametrize("nu,f", [(0.0, 0.01), (0.49, 1.5), (0.15, 0.5)])
def test_extreme_parameters(law, N, nu, f):
    mat = Material(E=295182.0, nu=nu, friction=f)
    T = np.array([0.0, 0.5, 1.0 - 1e-12, -0.3, 1.0 - 1e-12]) * f * N
    r = follow_force_path(np.full(5, N), T, law=law, material=mat, substeps=2, **opts(law, springs=300))
    assert np.all(np.isfinite(r.tangential))
    ref = cf.mindlin_loading(T[:3], N, mat, R)
    tol = 1e-9 if law == "yield-cone" else 1e-3  # T within 1e-12 of fN: (1−x)^{−1/3} ~ 1e4 amplifies round-off
    np.testing.assert_allclose(r.tangential[:3], ref, rtol=tol, atol=1e-300)
    # displacement drive far beyond slip: T at the Coulomb limit, not past it
    rd = follow_displacement_path(np.full(3, r.normal[0]), np.array([0.0, 10.0, -10.0]) * r.tangential[2],
                                  law=law, material=mat, substeps=2, **opts(law, springs=300))
    assert np.all(np.isfinite(rd.T))
    assert np.all(np.abs(rd.T) <= f * N * (1 + 1e-12))
    assert rd.T[1] == pytest.approx(f * N, rel=1e-9) and rd.T[2] == pytest.approx(-f * N, rel=1e-9)


@pytest.mark.parametrize("law", LAWS)
def test_very_small_and_very_large_increments(law):
    N = 1.61
    # one substep for the whole loading, or 5000 tiny ones: same Mindlin point
    for k in (1, 5000):
        r = follow_force_path(np.array([N, N]), np.array([0.0, 0.7]), law=law, substeps=k, **opts(law, springs=300))
        assert r.tangential[-1] == pytest.approx(cf.mindlin_loading(0.7, N, M, R),
                                                 rel=1e-10 if law == "yield-cone" else 1e-3)
    # an increment 1e-12 of fN is resolved, not lost
    r = follow_force_path(np.full(3, N), np.array([0.0, 0.4, 0.4 + 0.805e-12]), law=law, **opts(law, springs=300))
    assert r.tangential[2] > r.tangential[1]


# --------------------------------------------------------- bad input
def test_bad_input_messages():
    with pytest.raises(ValueError, match="Coulomb"):
        follow_force_path([1.0, 1.0], [0.0, 0.6])
    with pytest.raises(ValueError, match="N must be >= 0"):
        follow_force_path([1.0, -1.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="law must be one of"):
        follow_force_path([1.0], [0.0], law="elastic")
    with pytest.raises(ValueError, match="shape"):
        follow_force_path([1.0, 1.0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="radius"):
        follow_force_path([1.0], [0.0], radius=0.0)
    with pytest.raises(ValueError, match="substeps"):
        follow_force_path([1.0], [0.0], substeps=0)
    with pytest.raises(ValueError, match="springs"):
        follow_force_path([1.0], [0.0], law="mdr", springs=1)
    with pytest.raises(ValueError, match="finite"):
        follow_force_path([1.0, np.nan], [0.0, 0.0])
    with pytest.raises(ValueError, match="bad option"):
        follow_force_path([1.0], [0.0], law="mdr", colour="red")


@pytest.mark.parametrize("kw,field", [(dict(E=0.0), "E"), (dict(E=-1.0), "E"), (dict(nu=0.5), "nu"),
                                      (dict(nu=-1.0), "nu"), (dict(friction=-0.1), "friction")])
def test_material_validation(kw, field):
    base = dict(E=1.0, nu=0.2, friction=0.5)
    base.update(kw)
    with pytest.raises(ValueError, match=field):
        Material(**base)
