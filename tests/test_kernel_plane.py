"""The compiled plane kernel of the yield-cone law
(skfem_granular.contact.kernel_plane) against the numpy law it replaces in
force_step / displacement_step: the same displacements and forces on random,
rotating and displacement-driven plane paths, the analytic derivatives
against complex step of the numpy law and central differences of the
kernel, the line kernel on 1-D paths, the stated merge-error bound in the
plane, Coulomb errors naming the contact and Masing's closure."""
import numpy as np
import pytest

from skfem_granular import QUARTZ_1964 as MAT
from skfem_granular.contact import closed_forms as cf, hertz, kernel_plane
from skfem_granular.contact.drives import follow_force_path
from skfem_granular.contact.yield_cone import YieldConeLaw

F = MAT.friction
R = 1.0


def _laws(substeps):
    """(kernel law with ample capacity and no tolerance merges, numpy law)."""
    k = YieldConeLaw(material=MAT, radius=R, substeps=substeps, capacity=500, merge_tol=0.0)
    p = YieldConeLaw(material=MAT, radius=R, substeps=substeps, backend="numpy")
    return k, p


def _inside(T, N, frac):
    """T scaled back into the disc |T| ≤ frac·fN."""
    r = np.linalg.norm(T, axis=1)
    c = np.minimum(1.0, frac * F * N / np.maximum(r, 1e-300))
    return T * c[:, None]


def _random_plane_path(rng, n, steps, N0=1.0, dN=0.15, frac=0.95):
    N = np.full(n, N0)
    T = np.zeros((n, 2))
    out = []
    for _ in range(steps):
        N = np.clip(N + rng.normal(0, dN, n), 0.2, 3.0)
        T = _inside(T + rng.normal(0, 0.2, (n, 2)), N, frac)
        out.append((N.copy(), T.copy()))
    return out


def _centres(s, K):
    """The curve of centres C(K) (n, k, 2) of each contact's history; NaN
    outside the stored groups."""
    n, W = s.lo.shape
    C = np.full(K.shape + (2,), np.nan)
    for g in range(W):
        valid = (g < s.ng)[:, None]
        inside = valid & (K >= s.lo[:, g:g + 1]) & (K <= s.hi[:, g:g + 1])
        Cg = s.Q[:, g:g + 1, :] - K[..., None] * s.m[:, g:g + 1, :]
        C = np.where(inside[..., None], Cg, C)
    return C


def _np_leg(law, s, N1, T1, k):
    """The numpy law's force leg through its substeps (complex-step safe)."""
    N0, T0 = s.N, s.T
    for j in range(1, k + 1):
        w = j / k
        s = law._force_substep(s, N0 + w * (N1 - N0), T0 + w * (T1 - T0))
    return s


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("substeps", [1, 3])
def test_plane_kernel_equals_numpy_law_on_random_plane_paths(substeps):
    rng = np.random.default_rng(11)
    n = 200
    lk, lp = _laws(substeps)
    sk, sp = lk.initial_state(n, 1.0), lp.initial_state(n, 1.0)
    worst_d = worst_T = 0.0
    slid = np.zeros(n, dtype=bool)
    for N, T in _random_plane_path(rng, n, 30):
        sk = lk.force_step(sk, N, T)
        sp = lp.force_step(sp, N, T)
        worst_d = max(worst_d, _rel(sk.delta, sp.delta))
        worst_T = max(worst_T, _rel(sk.T, sp.T))
        np.testing.assert_array_equal(sk.N, sp.N)
        np.testing.assert_allclose(sk.alpha, sp.alpha, rtol=1e-14)
        slid |= sp.slip
        K = (np.linspace(0, 1, 31)[None, :] * F * N[:, None])[:, 1:-1]
        np.testing.assert_allclose(_centres(sk, K), _centres(sp, K), rtol=0, atol=1e-11 * F * N.max())
    assert worst_d <= 1e-10 and worst_T <= 1e-13, (worst_d, worst_T)
    assert np.all(sk.history()["merge_error"] == 0.0)
    assert sp.ng.max() >= 6          # a history worth comparing


@pytest.mark.parametrize("varying_N", [False, True])
def test_plane_kernel_equals_numpy_law_on_rotating_T(varying_N):
    """T turning round the origin (and a spiral in and out) at radii up to
    0.9 fN: the drag turns within a step, the part of the 2-D law that the
    1-D line kernel never exercises."""
    lk, lp = _laws(4)
    n = 5
    N0 = np.array([0.5, 1.0, 1.61, 2.0, 3.0])
    amp = np.array([0.2, 0.5, 0.7, 0.9, 0.8])
    sk, sp = lk.initial_state(n, N0), lp.initial_state(n, N0)
    th = np.linspace(0, 6 * np.pi, 97)
    worst = 0.0
    reach = np.zeros(2)
    for i, t in enumerate(th):
        N = N0 * (1 + 0.2 * np.sin(0.7 * t)) if varying_N else N0
        r = amp * (0.6 + 0.4 * np.cos(0.5 * t))
        T = (F * N * r)[:, None] * np.array([np.cos(t), np.sin(t)])[None, :]
        sk = lk.force_step(sk, N, T)
        sp = lp.force_step(sp, N, T)
        worst = max(worst, _rel(sk.delta, sp.delta))
        reach = np.maximum(reach, np.max(np.abs(sp.delta), axis=0))
    assert worst <= 1e-10, worst
    assert reach[1] > 0.5 * reach[0]          # δ turns in the plane


def test_plane_kernel_equals_numpy_law_on_displacement_paths():
    rng = np.random.default_rng(12)
    n = 120
    lk, lp = _laws(2)
    sk, sp = lk.initial_state(n, 1.0), lp.initial_state(n, 1.0)
    for N, T in _random_plane_path(rng, n, 6):
        sk, sp = lk.force_step(sk, N, T), lp.force_step(sp, N, T)
    slid = np.zeros(n, dtype=bool)
    opened = np.zeros(n, dtype=bool)
    for step in range(10):
        a1 = sp.alpha * np.exp(rng.normal(0, 0.1, n))
        if step == 4:
            a1[:6] = -1e-5                           # some contacts open, and close again
        scale = 1.5 * F * np.maximum(sp.N, 0.3) / hertz.tangential_stiffness(np.maximum(sp.N, 0.3), MAT, R)
        # (larger random turns make the numpy reference's unguarded Newton
        # cycle: see test_displacement_drive_on_random_turns_converges)
        d1 = sp.delta + rng.normal(0, 0.1, (n, 2)) * scale[:, None]
        sk, Dk = lk.displacement_step(sk, a1, d1, tangent=True)
        sp, Dp = lp.displacement_step(sp, a1, d1, tangent=True)
        np.testing.assert_array_equal(sk.slip, sp.slip)
        np.testing.assert_array_equal(sk.alpha, a1)
        np.testing.assert_allclose(sk.N, sp.N, rtol=1e-14, atol=0)
        fN = F * np.max(sp.N)
        assert np.max(np.abs(sk.T - sp.T)) <= 1e-10 * fN
        assert _rel(sk.delta, sp.delta) <= 1e-12
        # the consistent tangent: analytic against complex step of the numpy law
        big = np.max(np.abs(Dp), axis=(1, 2))[:, None, None]
        err = np.abs(Dk - Dp) / np.where(big > 0, big, 1.0)
        assert np.all(err[sp.N > 0] <= 1e-6), np.max(err)
        assert np.all(Dk[sp.N <= 0] == 0)
        slid |= sp.slip
        opened |= sp.N <= 0
    assert 0.05 < slid.mean() < 0.95 and opened.sum() == 6


@pytest.mark.parametrize("substeps", [1, 4])
def test_force_derivatives_equal_complex_step_and_central_differences(substeps):
    rng = np.random.default_rng(13)
    n = 150
    lk, lp = _laws(substeps)
    sk, sp = lk.initial_state(n, 1.0), lp.initial_state(n, 1.0)
    for N, T in _random_plane_path(rng, n, 15):
        sk, sp = lk.force_step(sk, N, T), lp.force_step(sp, N, T)
    N1 = np.clip(sk.N + rng.normal(0, 0.1, n), 0.2, 3.0)
    T1 = _inside(sk.T + rng.normal(0, 0.2, (n, 2)), N1, 0.9)
    _, D = lk.plane_force_step(sk, N1, T1)
    h = 1e-30
    cs = np.zeros((n, 2, 3))
    for c in range(3):
        Nc = N1 + (1j * h if c == 2 else 0j)
        Tc = T1.astype(complex)
        if c < 2:
            Tc[:, c] += 1j * h
        cs[:, :, c] = np.imag(_np_leg(lp, sp, Nc, Tc, substeps).delta) / h
    big = np.max(np.abs(cs), axis=(1, 2))[:, None, None]
    assert np.max(np.abs(D - cs) / big) <= 1e-9
    # central differences of the kernel (step 1e-7 of fN); stencils that
    # cross a kink of the piecewise-smooth map are the rare exceptions
    e = 1e-7 * F * N1
    fd = np.zeros((n, 2, 3))
    for c in range(3):
        dN = e if c == 2 else 0 * e
        dT = np.zeros((n, 2))
        if c < 2:
            dT[:, c] = e
        plus = lk.plane_force_step(sk, N1 + dN, _inside(T1 + dT, N1 + dN, 1.0))[0].delta
        minus = lk.plane_force_step(sk, N1 - dN, T1 - dT)[0].delta
        fd[:, :, c] = (plus - minus) / (2 * e)[:, None]
    ok = np.max(np.abs(fd - D), axis=(1, 2)) <= 1e-6 * np.max(np.abs(D), axis=(1, 2))
    assert ok.mean() > 0.95, ok.mean()


def test_displacement_tangent_equals_central_differences():
    rng = np.random.default_rng(14)
    n = 80
    lk, _ = _laws(3)
    s = lk.initial_state(n, 1.0)
    for N, T in _random_plane_path(rng, n, 8, frac=0.8):
        s = lk.force_step(s, N, T)
    a1 = s.alpha * (1 + rng.normal(0, 0.02, n))
    H0 = hertz.tangential_stiffness(s.N, MAT, R)
    d1 = s.delta + rng.normal(0, 0.05, (n, 2)) * (F * s.N / H0)[:, None]
    d1[:10] = s.delta[:10] + 3.0 * (F * s.N / H0)[:10, None] * np.array([0.6, 0.8])   # gross slip
    s1, D = lk.displacement_step(s, a1, d1, tangent=True)
    assert np.all(s1.slip[:10]) and not np.all(s1.slip)
    fd = np.zeros((n, 3, 3))
    for c in range(3):
        ea = 1e-7 * s.alpha if c == 0 else 0 * s.alpha
        ed = np.zeros((n, 2))
        if c > 0:
            ed[:, c - 1] = 1e-7 * F * s.N / H0
        p = lk.displacement_step(s, a1 + ea, d1 + ed)[0]
        m = lk.displacement_step(s, a1 - ea, d1 - ed)[0]
        step = 2 * (ea if c == 0 else ed[:, c - 1])
        fd[:, 0, c] = (p.N - m.N) / step
        fd[:, 1:, c] = (p.T - m.T) / step[:, None]
    ok = np.max(np.abs(fd - D), axis=(1, 2)) <= 1e-6 * np.max(np.abs(D), axis=(1, 2))
    assert ok.mean() > 0.95, ok.mean()
    # gross slip: T = fN e, so ∂|T|/∂α = f dN/dα
    e = s1.T[:10] / np.linalg.norm(s1.T[:10], axis=1)[:, None]
    np.testing.assert_allclose(np.sum(D[:10, 1:, 0] * e, axis=1), F * D[:10, 0, 0], rtol=1e-9)


def test_one_line_path_equals_the_line_kernel():
    """With T on one line the plane kernel is the line kernel — with the
    default bounded history too (the merge error in the plane reduces to
    the line kernel's)."""
    rng = np.random.default_rng(15)
    n = 200
    law = YieldConeLaw(material=MAT, radius=R, substeps=2, capacity=6)
    sk, sl = law.initial_state(n, 1.0), law.line_state(n, 1.0)
    N = np.full(n, 1.0)
    T = np.zeros(n)
    kinks = 0
    for _ in range(40):
        N = np.clip(N + rng.normal(0, 0.15, n), 0.2, 3.0)
        T = np.clip(T + rng.normal(0, 0.2, n), -0.95 * F * N, 0.95 * F * N)
        sk, D = law.plane_force_step(sk, N, np.stack([T, 0 * T], axis=1))
        sl, Dl = law.line_force_step(sl, N, T)
        assert _rel(sk.delta[:, 0], sl.delta) <= 1e-12
        assert np.all(sk.delta[:, 1] == 0) and np.all(sk.T[:, 1] == 0)
        # the derivatives agree except at the rare contact whose leg ends on a
        # kink of the piecewise-smooth δ(T, N) (a drag radius equal to a group
        # end to round-off, decided differently by the two closed forms)
        for a, b in ((D[:, 0, 0], Dl[:, 0]), (D[:, 0, 2], Dl[:, 1])):
            off = np.abs(a - b) > 1e-10 * np.abs(b) + 1e-12 * np.max(np.abs(b))
            kinks += int(off.sum())
        assert np.all(D[:, 1, [0, 2]] == 0) and np.all(D[:, 0, 1] == 0)       # reflection y → −y
    assert kinks <= 0.002 * n * 40, kinks
    hk, hl = sk.history(), sl.history()
    np.testing.assert_array_equal(hk["groups"], hl["groups"])
    # (merge counts may differ by merges of exactly redundant breakpoints,
    # error 0: a zero-width group the one closed form leaves and the other not)
    assert hk["merges"].sum() > 0 and abs(hk["merges"].sum() - hl["merges"].sum()) <= 0.01 * hl["merges"].sum()
    # merge errors of round-off size (1e-17) differ in their round-off
    np.testing.assert_allclose(hk["merge_error"], hl["merge_error"], rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("angle", [0.0, 0.9, 2.5])
def test_merge_error_bounds_later_paths_along_a_turned_line(angle):
    """A history along a line of direction e (any angle in the plane),
    merged down to 3 groups: no later displacement along e (same N) moves by
    more than the recorded merge error times 3fN/(2H0) — the line kernel's
    proven bound, here with |e_b| the 2-D distance of the chord.  (On paths
    that turn in the plane the recorded error is an estimate only: the
    law's drag of a dragged set takes the normal of its largest circle,
    which is not continuous in the stored curve; see kernel_plane.)"""
    rng = np.random.default_rng(16)
    n = 200
    lk, _ = _laws(1)
    e = np.array([np.cos(angle), np.sin(angle)])
    s = lk.initial_state(n, 1.0)
    N = np.full(n, 1.0)
    T = np.zeros(n)
    for _ in range(60):
        N = np.clip(N + rng.normal(0, 0.1, n), 0.2, 3.0)
        T = np.clip(T + rng.normal(0, 0.2, n), -0.95 * F * N, 0.95 * F * N)
        s = lk.force_step(s, N, T[:, None] * e)
    assert s.ng.max() >= 8
    merged = s.copy()
    stats = np.zeros((n, 3))
    for i in range(n):
        merged.ng[i] = kernel_plane.bound_history(merged.Q[i], merged.m[i], merged.lo[i], merged.hi[i],
                                                  int(merged.ng[i]), merged.N[i], F, 3, 0.0, stats[i])
    assert np.all(merged.ng <= 3) and np.sum(stats[:, 0] > 0) > n // 2
    bound = stats[:, 1] * 1.5 * F * s.N / hertz.tangential_stiffness(s.N, MAT, R)
    worst = np.zeros(n)
    a, b = s, merged
    N = s.N.copy()
    T = s.T @ e
    for _ in range(40):
        T = np.clip(T + rng.normal(0, 0.3, n), -0.97 * F * N, 0.97 * F * N)
        a, b = lk.force_step(a, N, T[:, None] * e), lk.force_step(b, N, T[:, None] * e)
        dev = (a.delta - s.delta) - (b.delta - merged.delta)
        worst = np.maximum(worst, np.linalg.norm(dev, axis=1))
    assert np.all(worst <= bound * (1 + 1e-9) + 1e-15 * np.max(np.abs(a.delta)))
    assert np.max(worst) > 0.01 * np.max(bound)          # the bound is not vacuous


def test_bounded_plane_history_counts_merges():
    """Turning cycles with N varying: with capacity 8 the count stays ≤ 8
    and every merge is counted; with the defaults (32, 1e-8) the result is
    the unbounded one to round-off."""
    lb = YieldConeLaw(material=MAT, radius=R, substeps=2, capacity=8, merge_tol=1e-8)
    ld = YieldConeLaw(material=MAT, radius=R, substeps=2)
    lu, _ = _laws(2)
    n = 2
    sb, sd, su = lb.initial_state(n, 1.0), ld.initial_state(n, 1.0), lu.initial_state(n, 1.0)
    worst = 0.0
    for cyc in range(20):
        for ph in np.linspace(0, 2 * np.pi, 17)[1:]:
            N = np.array([1.0 + 0.2 * np.sin(ph + 0.1 * cyc), 1.0 + 0.1 * np.cos(2 * ph)])
            T = (0.5 * F * N)[:, None] * np.array([np.cos(ph), 0.6 * np.sin(ph + 0.3 * cyc)])[None, :]
            sb, sd, su = lb.force_step(sb, N, T), ld.force_step(sd, N, T), lu.force_step(su, N, T)
            worst = max(worst, _rel(sd.delta, su.delta))
    h = sb.history()
    assert h["groups"].max() <= 8 and su.ng.max() > 8
    assert h["merges"].sum() > 0 and np.all(h["merge_error"] >= h["merge_error_single"])
    assert sd.history()["merges"].sum() > 0 and worst <= 1e-12, worst


def test_displacement_drive_on_random_turns_converges():
    """Random plane displacement legs three times larger than in the
    comparison with the numpy law (whose Newton does not converge on them):
    the guarded Newton converges at every contact, and the force drive from
    the same state to the forces found gives back the displacement asked
    for (one substep, so that both legs are the same substep)."""
    rng = np.random.default_rng(12)
    n = 120
    lk, _ = _laws(1)
    s = lk.initial_state(n, 1.0)
    for N, T in _random_plane_path(rng, n, 6):
        s = lk.force_step(s, N, T)
    slid = np.zeros(n, dtype=bool)
    for step in range(10):
        a1 = s.alpha * np.exp(rng.normal(0, 0.1, n))
        scale = 1.5 * F * s.N / hertz.tangential_stiffness(s.N, MAT, R)
        d1 = s.delta + rng.normal(0, 0.3, (n, 2)) * scale[:, None]
        r, _ = lk.displacement_step(s, a1, d1)
        assert np.all(np.linalg.norm(r.T, axis=1) <= F * r.N * (1 + 1e-12))
        stick = ~r.slip
        back = lk.force_step(s, r.N, r.T)
        assert np.max(np.abs(back.delta - d1)[stick]) <= 1e-9 * np.max(np.abs(d1))
        s = r
        slid |= r.slip
    assert 0.05 < slid.mean() < 0.95


def test_displacement_drive_turning_out_of_gross_slip():
    """A contact sliding along e0 whose displacement then turns while N
    rises (the case where an unguarded Newton leaves the disc and cycles):
    the guarded Newton converges, and the force drive from the same state
    to the forces found returns the displacement asked for."""
    lk, _ = _laws(1)
    e0 = np.array([0.97, 0.234])
    e0 /= np.linalg.norm(e0)
    s = lk.initial_state(1, 1.0)
    s = lk.force_step(s, [1.0], 0.9 * F * e0[None, :])
    s, _ = lk.displacement_step(s, s.alpha, s.delta + 3 * s.delta)
    assert s.slip[0]
    H0 = hertz.tangential_stiffness(1.0, MAT, R)
    ok = 0
    for sub in (1, 2, 4, 8, 32):
        for ang in np.linspace(-2.8, 2.8, 15):
            turn = np.array([np.cos(ang) * e0[0] - np.sin(ang) * e0[1], np.sin(ang) * e0[0] + np.cos(ang) * e0[1]])
            d1 = s.delta + 0.1 * F / H0 * turn[None, :]
            a1 = s.alpha * 1.05
            r, _ = lk.displacement_step(s, a1, d1, substeps=sub)
            assert np.linalg.norm(r.T[0]) <= F * r.N[0] * (1 + 1e-12)
            if not r.slip[0] and sub == 1:
                back = lk.force_step(s, r.N, r.T, substeps=1)
                assert np.max(np.abs(back.delta - d1)) <= 1e-9 * np.max(np.abs(d1))
                ok += 1
    assert ok > 0


def test_coulomb_violation_names_the_contact():
    law = YieldConeLaw(material=MAT, radius=R)
    s = law.initial_state(4, 1.0)
    T = np.array([[0.1, 0.0], [0.0, 0.2], [0.3, 0.4 * 1.0001], [0.0, 0.0]])      # |T| > fN = 0.5 at 2
    with pytest.raises(ValueError, match="at contact 2"):
        law.force_step(s, np.ones(4), T)
    with pytest.raises(ValueError, match="N must be >= 0"):
        law.force_step(s, -np.ones(4), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="contact.backend"):
        YieldConeLaw(backend="fortran")


def test_masing_closure_at_constant_N_in_a_turned_direction():
    """At constant N, cycling T = ±A e along a direction e of the plane:
    the virgin branch is Mindlin's (Eq. B1), the unloading branch is
    Masing's 2·δ_v((A − T)/2), the loop closes exactly, δ stays along e,
    and an inner loop is erased (group count bounded, no merge)."""
    N, A = 1.61, 0.7
    e = np.array([np.cos(0.7), np.sin(0.7)])
    up = np.linspace(0, A, 15)[1:]
    down = np.linspace(A, -A, 29)[1:]
    inner = np.array([-0.2, 0.3, -0.2, -A])
    back = np.linspace(-A, A, 29)[1:]
    T = np.concatenate([[0.0], up, down, inner, back, down, inner, back])
    r = follow_force_path(np.full(T.size, N), T[:, None] * e, substeps=3)
    d = r.tangential @ e
    assert np.max(np.abs(r.tangential @ np.array([-e[1], e[0]]))) <= 1e-14 * np.max(np.abs(d))
    i_up = slice(1, 15)
    np.testing.assert_allclose(d[i_up], cf.mindlin_loading(up, N, MAT, R), rtol=1e-10)
    i_down = slice(15, 43)
    dA = d[14]
    np.testing.assert_allclose(dA - d[i_down], 2 * cf.mindlin_loading((A - down) / 2, N, MAT, R), rtol=1e-10)
    # the second cycle retraces the first: the loop is closed
    n1 = 1 + 14 + 28 + 4 + 28
    np.testing.assert_allclose(d[n1 - 28:n1], d[n1 + 32:n1 + 60], rtol=0, atol=1e-12 * np.max(np.abs(d)))
    # and after the inner loop the branch from −A is the one without it
    np.testing.assert_allclose(d[n1 - 28:n1] - d[n1 - 29], 2 * cf.mindlin_loading((back + A) / 2, N, MAT, R),
                               rtol=1e-10)
    assert r.state.ng[0] <= 4 and r.state.history()["merge_error"][0] == 0.0


def test_compiled_force_path_equals_point_by_point_force_steps():
    """follow_force_path runs the whole path in one compiled call; it must
    give what stepping point by point through force_step gives (the same
    arithmetic: equal to the last bit), bounded history included."""
    rng = np.random.default_rng(17)
    m = 60
    N = np.clip(1.0 + np.cumsum(rng.normal(0, 0.1, m)), 0.3, 3.0)
    T = _inside(np.cumsum(rng.normal(0, 0.15, (m, 2)), axis=0), N, 0.95)
    law = YieldConeLaw(material=MAT, radius=R, substeps=3, capacity=4, merge_tol=1e-6)
    r = follow_force_path(N, T, law=law)
    s = law.initial_state(1, N[0])
    d = np.zeros((m, 2))
    for i in range(m):
        s = law.force_step(s, N[i:i + 1], T[i:i + 1])
        d[i] = s.delta[0]
    np.testing.assert_array_equal(r.tangential, d)
    np.testing.assert_array_equal(r.state.st, s.st)
    assert s.st[0, 0] > 0                       # the capacity was reached: merges made
    np.testing.assert_allclose(r.normal, hertz.approach(N, MAT, R), rtol=1e-15)
    with pytest.raises(ValueError, match="Coulomb"):
        follow_force_path(N, np.where(np.arange(m)[:, None] == 30, 2 * F * N[:, None], T), law=law)


def test_merge_error_floor_is_a_lower_bound():
    """bound_history skips (within capacity) the breakpoints whose error
    floor |e_b|(c − a)/(9 fN²) exceeds 2(merge_tol + 1e-14): the floor must
    bound the merge error from below on real plane histories."""
    rng = np.random.default_rng(18)
    n = 100
    lk, _ = _laws(1)
    s = lk.initial_state(n, 1.0)
    for N, T in _random_plane_path(rng, n, 40):
        s = lk.force_step(s, N, T)
    pairs = 0
    for i in range(n):
        fN = F * s.N[i]
        for g in range(int(s.ng[i]) - 1):
            e = kernel_plane.merge_error(s.Q[i], s.m[i], s.lo[i], s.hi[i], g, fN)
            lo = kernel_plane._merge_error_floor(s.Q[i], s.m[i], s.lo[i], s.hi[i], g, fN)
            # the skip test of bound_history: 0.5·floor > tol + 1e-14 ⇒ error > tol
            assert 0.5 * lo <= e + 1e-14, (i, g, lo, e)
            if e > 1e-12:                       # away from round-off: a true lower bound
                assert lo <= e * (1 + 1e-9), (i, g, lo, e)
                pairs += 1
    assert pairs > 200
