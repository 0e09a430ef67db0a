"""The compiled line kernel of the yield-cone law (skfem_granular.contact.kernel)
against the numpy law it replaces on the hot path: the same displacements, the
analytic derivatives against complex step and central finite differences, the
series-shear solve against the numpy reference, Masing's exact erasure and the
stated bound of the history merges."""
import numpy as np
import pytest

from skfem_granular import QUARTZ_1964 as MAT
from skfem_granular.contact import kernel, hertz
from skfem_granular.contact.law import ContactLaw
from skfem_granular.contact.yield_cone import YieldConeLaw, LineState

F = MAT.friction
R = 1.0


def _random_path(rng, n, steps, N0=1.0):
    N = np.full(n, N0)
    T = np.zeros(n)
    out = []
    for _ in range(steps):
        N = np.clip(N + rng.normal(0, 0.1, n), 0.2, 3.0)
        T = np.clip(T + rng.normal(0, 0.2, n), -0.95 * F * N, 0.95 * F * N)
        out.append((N.copy(), T.copy()))
    return out


def _centres(Q, m, lo, hi, ng, K):
    """The curve of centres C(K) of each contact's history at radii K (n, k);
    NaN outside the stored groups."""
    n, W = Q.shape
    C = np.full(K.shape, np.nan)
    valid = np.arange(W)[None, :] < ng[:, None]          # slots past ng are not initialised
    Q, m, lo, hi = (np.where(valid, a, 0.0) for a in (Q, m, lo, hi))
    for g in range(W):
        inside = valid[:, g:g + 1] & (K >= lo[:, g:g + 1]) & (K <= hi[:, g:g + 1])
        C = np.where(inside, Q[:, g:g + 1] - K * m[:, g:g + 1], C)
    return C


def _unbounded(substeps=1):
    # capacity far above what the path needs and no tolerance merges: the
    # kernel must then reproduce the numpy law's history exactly
    return YieldConeLaw(material=MAT, radius=R, substeps=substeps, capacity=500, merge_tol=0.0)


def _numpy(substeps=1):
    # the numpy law (force_step runs the compiled plane kernel by default)
    return YieldConeLaw(material=MAT, radius=R, substeps=substeps, backend="numpy")


@pytest.mark.parametrize("substeps", [1, 3])
def test_kernel_equals_numpy_law_on_random_1d_paths(substeps):
    rng = np.random.default_rng(1)
    n = 300
    law = _unbounded(substeps)
    ref = _numpy(substeps)
    s_np = ref.initial_state(n, 1.0)
    s_k = law.line_state(n, 1.0)
    worst = 0.0
    for N, T in _random_path(rng, n, 40):
        s_np = ref.force_step(s_np, N, T)
        s_k, _ = law.line_force_step(s_k, N, T)
        scale = np.max(np.abs(s_np.delta[:, 0]))
        worst = max(worst, np.max(np.abs(s_k.delta - s_np.delta[:, 0])) / scale)
        # the stored history is the same curve of centres C(K), K ∈ [0, fN]
        # (group counts may differ by degenerate groups: merge_tol = 0 still
        # merges exactly redundant breakpoints — zero width, or one line)
        K = (np.linspace(0, 1, 41)[None, :] * F * N[:, None])[:, 1:-1]
        Cn = _centres(s_np.Q[..., 0], s_np.m[..., 0], s_np.lo, s_np.hi, s_np.ng, K)
        Ck = _centres(s_k.Q, s_k.m, s_k.lo, s_k.hi, s_k.ng, K)
        np.testing.assert_allclose(Ck, Cn, rtol=0, atol=1e-11 * F * N.max())
    # both are closed-form integrations of the same rules; the only
    # difference is the order of floating-point operations: 40 steps of
    # sums of ~10 group integrals accumulate a few 1e-13
    assert worst < 1e-11
    assert np.all(s_k.history()["merge_error"] == 0.0)


@pytest.mark.parametrize("substeps", [1, 4])
def test_analytic_derivatives_equal_complex_step_and_fd(substeps):
    rng = np.random.default_rng(2)
    n = 200
    law = _unbounded(substeps)
    ref = _numpy(substeps)
    s_np = ref.initial_state(n, 1.0)
    s_k = law.line_state(n, 1.0)
    for N, T in _random_path(rng, n, 25):
        s_np = ref.force_step(s_np, N, T)
        s_k, _ = law.line_force_step(s_k, N, T)
    N1 = np.clip(s_k.N + rng.normal(0, 0.1, n), 0.2, 3.0)
    T1 = np.clip(s_k.T + rng.normal(0, 0.2, n), -0.9 * F * N1, 0.9 * F * N1)
    _, D = law.line_force_step(s_k, N1, T1)
    h = 1e-30
    cT = law._line_path(s_np, N1 + 0j, T1 + 1j * h)
    cN = law._line_path(s_np, N1 + 1j * h, T1 + 0j)
    dT_cs = np.imag(cT.delta[:, 0]) / h
    dN_cs = np.imag(cN.delta[:, 0]) / h
    # complex step is exact to round-off: the two must agree to round-off
    np.testing.assert_allclose(D[:, 0], dT_cs, rtol=1e-9, atol=1e-12 * np.max(np.abs(dT_cs)))
    np.testing.assert_allclose(D[:, 1], dN_cs, rtol=1e-8, atol=1e-9 * np.max(np.abs(dN_cs)))
    # central differences of the kernel itself (step 1e-7 of the force
    # scale: truncation ~1e-14, round-off ~1e-9 relative); points whose
    # stencil crosses a kink of the piecewise-smooth map are excluded
    e = 1e-7 * F * N1
    dp = law.line_force_step(s_k, N1, T1 + e)[0].delta
    dm = law.line_force_step(s_k, N1, T1 - e)[0].delta
    fd = (dp - dm) / (2 * e)
    ok = np.abs(fd - D[:, 0]) <= 1e-6 * np.abs(D[:, 0])
    assert ok.mean() > 0.95, ok.mean()


def test_series_shear_kernel_equals_numpy_reference():
    rng = np.random.default_rng(3)
    n = 400
    law = YieldConeLaw(material=MAT, radius=R, substeps=1, capacity=500, merge_tol=0.0)
    NA = rng.uniform(0.5, 2.0, n)
    NB = rng.uniform(0.5, 2.0, n)
    A_np, B_np = law.initial_state(n, NA), law.initial_state(n, NB)
    A_k, B_k = law.line_state(n, NA), law.line_state(n, NB)
    H0 = hertz.tangential_stiffness(np.minimum(NA, NB), MAT, R)
    dslip = 1.5 * F * np.minimum(NA, NB) / H0
    tgt = np.zeros(n)
    slid = np.zeros(n, dtype=bool)
    for step in range(12):
        NA = np.clip(NA * (1 + rng.normal(0, 0.05, n)), 0.3, 3.0)
        NB = np.clip(NB * (1 + rng.normal(0, 0.05, n)), 0.3, 3.0)
        NB[:5] = -1.0 if step == 6 else NB[:5]          # some contacts open once
        tgt = tgt + rng.normal(0, 0.6, n) * dslip       # reaches gross slip at times
        ref = ContactLaw.series_shear(law, A_np, B_np, NA, NB, tgt)
        got = law.series_shear(A_k, B_k, NA, NB, tgt)
        scale = F * np.maximum(np.minimum(NA, NB), 1e-300)
        # both converge T to 1e-12 of f N_weak (different iterations)
        np.testing.assert_allclose(got.T, ref.T, rtol=0, atol=1e-10 * scale.max())
        np.testing.assert_array_equal(got.slip, ref.slip)
        # the derivatives agree to round-off except at the rare point whose
        # T (converged to 1e-12 by two different iterations) lies on a kink
        # of the piecewise-smooth δ(T, N), where the one-sided derivatives
        # differ: at most 1 % of the points
        for a, b in ((got.dT_dtarget, ref.dT_dtarget), (got.dT_dNA, ref.dT_dNA), (got.dT_dNB, ref.dT_dNB)):
            off = np.abs(a - b) > 1e-7 * np.abs(b) + 1e-9 * np.max(np.abs(b)) + 1e-300
            assert off.mean() <= 0.01, off.mean()
        np.testing.assert_allclose(got.A.delta, ref.A.delta[:, 0], rtol=0, atol=1e-10 * np.max(np.abs(ref.A.delta)))
        A_np, B_np, A_k, B_k = ref.A, ref.B, got.A, got.B
        slid |= got.slip
    assert 0.05 < slid.mean() < 0.95           # the paths cover gross slip and stick


def test_masing_cycles_at_constant_N_erase_exactly():
    """At constant N every closed inner loop is erased by the drag (Masing's
    return-point memory): the group count stays bounded with no merge."""
    law = YieldConeLaw(material=MAT, radius=R, substeps=1, capacity=500, merge_tol=0.0)
    n = 3
    N = np.array([1.0, 1.61, 2.5])
    s = law.line_state(n, N)
    amps = np.array([0.3, 0.5, 0.9]) * F * N
    counts = []
    d_first = None
    for cyc in range(50):
        for w in np.concatenate([np.linspace(0, 1, 11)[1:], np.linspace(1, -1, 21)[1:], np.linspace(-1, 0, 11)[1:]]):
            s, _ = law.line_force_step(s, N, w * amps)
        # an inner loop inside each cycle, closed again
        for w in (0.2, -0.1, 0.2, 0.0):
            s, _ = law.line_force_step(s, N, w * amps)
        counts.append(s.ng.max())
        if cyc == 1:
            d_first = s.delta.copy()
    assert max(counts) <= 5
    assert np.all(s.history()["merge_error"] == 0.0)
    # the loop is closed: cycles 2..50 return to the same displacement
    np.testing.assert_allclose(s.delta, d_first, rtol=0, atol=1e-12 * np.max(np.abs(d_first)))


def test_merge_error_bounds_every_later_path():
    """Merging a history down to a small capacity moves no later
    displacement (at the same N) by more than the recorded merge error
    times the gross-slip displacement 3fN/(2H0)."""
    rng = np.random.default_rng(4)
    n = 200
    law = YieldConeLaw(material=MAT, radius=R, substeps=1, capacity=500, merge_tol=0.0)
    s = law.line_state(n, 1.0)
    for N, T in _random_path(rng, n, 60):
        s, _ = law.line_force_step(s, N, T)
    assert s.ng.max() >= 8
    merged = s.copy()
    stats = np.zeros((n, 3))
    for i in range(n):
        ng = kernel.bound_history(merged.Q[i], merged.m[i], merged.lo[i], merged.hi[i], int(merged.ng[i]),
                                  merged.N[i], F, 3, 0.0, stats[i])
        merged.ng[i] = ng
    assert np.all(merged.ng <= 3) and np.sum(stats[:, 0] > 0) > n // 2
    bound = stats[:, 1] * 1.5 * F * s.N / hertz.tangential_stiffness(s.N, MAT, R)
    worst = np.zeros(n)
    a, b = s, merged
    N = s.N.copy()
    T = s.T.copy()
    for _ in range(40):
        T = np.clip(T + rng.normal(0, 0.3, n), -0.97 * F * N, 0.97 * F * N)
        a, _ = law.line_force_step(a, N, T)
        b, _ = law.line_force_step(b, N, T)
        # the displacement accumulated since the merge
        worst = np.maximum(worst, np.abs((a.delta - s.delta) - (b.delta - merged.delta)))
    assert np.all(worst <= bound * (1 + 1e-9) + 1e-15 * np.max(np.abs(a.delta)))
    # and the bound is not vacuous: it is within a few orders of the effect
    assert np.max(worst) > 0


def test_bounded_history_on_cyclic_path_with_varying_N():
    """Cycles with N varying add groups without bound unless merged: with the
    defaults the count stays ≤ capacity and every merge is counted."""
    law = YieldConeLaw(material=MAT, radius=R, substeps=1, capacity=8, merge_tol=1e-8)
    n = 2
    s = law.line_state(n, 1.0)
    for cyc in range(60):
        for ph in np.linspace(0, 2 * np.pi, 25)[1:]:
            N = np.array([1.0 + 0.2 * np.sin(ph + 0.1 * cyc), 1.0 + 0.1 * np.cos(ph)])
            T = 0.4 * F * N * np.sin(ph)
            s, _ = law.line_force_step(s, N, T)
    h = s.history()
    assert h["groups"].max() <= 8
    assert h["merges"].sum() > 0
    assert np.all(h["merge_error"] >= h["merge_error_single"])


def test_bad_history_options():
    with pytest.raises(ValueError, match="capacity"):
        YieldConeLaw(capacity=1)
    with pytest.raises(ValueError, match="merge_tol"):
        YieldConeLaw(merge_tol=-1e-3)
    with pytest.raises(ValueError, match="merge_tol"):
        YieldConeLaw(merge_tol=float("nan"))
    law = YieldConeLaw()
    s = law.line_state(2, 1.0)
    with pytest.raises(ValueError, match="Coulomb"):
        law.line_force_step(s, np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="N must be >= 0"):
        law.line_force_step(s, -np.ones(2), np.zeros(2))
    assert isinstance(s, LineState)
