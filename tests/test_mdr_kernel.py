"""The compiled mdr kernel (skfem_granular/contact/mdr_kernel.py) against the
numpy mdr law (its reference) and against the closed forms.

* force paths along a line: δ, α and the springs equal the numpy substeps
  to ≤ 1e-10 (relative to max|δ|);
* the leg's compliances ∂δ/∂T, ∂δ/∂N equal the numpy law's complex-step
  ``line_leg`` / ``line_dN`` and central differences of the compiled leg;
* ``series_shear`` (two contacts in series, report §7.2, Eqs. 62–63): T,
  slip, the derivatives dT/dtarget, dT/dN_A, dT/dN_B and the trial states
  equal the numpy generic version to ≤ 1e-10, with history, open contacts
  and gross slip; the derivatives against central differences;
* the FE element with mdr: stress and consistent tangent equal the numpy
  path;
* a Mindlin–Deresiewicz loop at constant N (closed form) converging like
  1/springs².

Units: kgf, cm.
"""
import numpy as np
import pytest

from skfem_granular.contact import closed_forms as cf
from skfem_granular.contact import hertz
from skfem_granular.contact.drives import follow_force_path
from skfem_granular.contact.law import ContactLaw
from skfem_granular.contact.mdr import MDRLaw, MDRLineState
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial

TOL = 1e-10


def _numpy(law):
    law.compiled = False
    return law


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(np.asarray(b)).max(), 1e-300)


def _path(m=41):
    t = np.linspace(0.0, 1.0, m)
    N = 1.81 + 0.2 * np.sin(2 * np.pi * t)
    T = 0.8 * MDRLaw().f * N * np.sin(3 * np.pi * t) * np.minimum(1.0, 4 * t)
    return N, T


def _oblique_oscillation():
    """Report case 2 (Fig. 18): N falls as T rises (slope −0.3), then the
    force oscillates along that line (T reverses while N rises)."""
    one = np.concatenate([np.linspace(0.3, -0.3, 41)[1:], np.linspace(-0.3, 0.3, 41)[1:]])
    T = np.concatenate([np.linspace(0, 0.3, 21)] + [one] * 2)
    return 1.61 - T / 0.3, T


@pytest.mark.parametrize("path, springs", [(_path, 300), (_oblique_oscillation, 1000)])
def test_force_path_equals_numpy(path, springs):
    """Force paths with N up and down and T reversing: the compiled legs
    give the numpy law's δ to ≤ 1e-10 of max|δ|, and its α exactly (Hertz)."""
    N, T = path()
    opts = dict(springs=springs, substeps=4)
    c = follow_force_path(N, T, law=MDRLaw(**opts))
    r = follow_force_path(N, T, law=_numpy(MDRLaw(**opts)))
    assert _rel(c.tangential, r.tangential) <= TOL
    assert _rel(c.normal, r.normal) <= 1e-14
    assert np.array_equal(c.slip, r.slip)
    # the final spring state too
    assert np.abs(c.state.u - r.state.u).max() <= TOL * np.abs(r.state.u).max()


def test_plane_path_equals_numpy():
    """T turning in its plane (two turns of a circle with N varying): the
    compiled plane legs (2-vector springs, radial return) give the numpy
    law's δ and springs to ≤ 1e-10, and the same slip flags."""
    th = np.linspace(0, 4 * np.pi, 61)
    N = 1.8 + 0.2 * np.sin(th / 3)
    f = MDRLaw().f
    T = 0.6 * f * N[:, None] * np.stack([np.cos(th), np.sin(th)], 1) * np.minimum(1, th / 2)[:, None]
    c = follow_force_path(N, T, law=MDRLaw(springs=300, substeps=3))
    r = follow_force_path(N, T, law=_numpy(MDRLaw(springs=300, substeps=3)))
    assert _rel(c.tangential, r.tangential) <= TOL
    assert np.abs(c.state.u - r.state.u).max() <= TOL * np.abs(r.state.u).max()
    assert np.array_equal(c.slip, r.slip)
    # the plane kernel on a line path is the line kernel's result
    N1, T1 = _path(11)
    law = MDRLaw(springs=200, substeps=2)
    s = law.initial_state(1, N1[0])
    for n1, t1 in zip(N1[1:], T1[1:]):
        a = law.force_step(s, np.array([n1]), np.array([[t1, 0.0]]))
        b = law._plane_force_step(s, np.array([n1]), np.array([[t1, 0.0]]), None)
        assert abs(a.delta[0, 0] - b.delta[0, 0]) <= TOL * abs(a.delta[0, 0]) and b.delta[0, 1] == 0.0
        s = a


@pytest.mark.parametrize("k", [1, 3])
def test_leg_compliances_equal_complex_step(k):
    """∂δ/∂T and ∂δ/∂N of compiled legs equal the numpy law's complex-step
    line interface (from a state with history: loaded, then reversed)."""
    law = MDRLaw(springs=400, substeps=k)
    n = 8
    rng = np.random.default_rng(3)
    N0 = 1.0 + rng.random(n)
    s = ContactLaw.force_step(_numpy(MDRLaw(springs=400)), law.initial_state(n, N0), N0,
                              0.6 * law.f * N0, substeps=4)
    N1 = N0 * (1 + 0.3 * (rng.random(n) - 0.5))
    T1 = law.f * N1 * (rng.random(n) - 0.5)
    d, c, _ = law.line_leg(s, N1, T1)
    dN = law.line_dN(s, N1, T1)
    out, D = law.line_force_step(MDRLineState.from_state(s, law), N1, T1)
    assert _rel(out.delta, d) <= TOL
    assert _rel(D[:, 0], c) <= TOL
    assert _rel(D[:, 1], dN) <= TOL


def test_leg_compliances_against_central_differences():
    """One substep, N decreasing (no spring touches down, so the derivative
    is that of the whole leg): ∂δ/∂T and ∂δ/∂N of the kernel against central
    differences of its δ."""
    law = MDRLaw(springs=400, substeps=1)
    n = 6
    rng = np.random.default_rng(5)
    N0 = 1.0 + rng.random(n)
    s = MDRLineState.from_state(law.initial_state(n, N0), law)
    s, _ = law.line_force_step(s, N0, 0.5 * law.f * N0, substeps=4)
    N1 = N0 * (0.9 - 0.05 * rng.random(n))
    T1 = law.f * N1 * (0.2 + 0.1 * rng.random(n))
    _, D = law.line_force_step(s, N1, T1)
    h = 1e-7 * law.f * N1
    dp = law.line_force_step(s, N1, T1 + h)[0].delta
    dm = law.line_force_step(s, N1, T1 - h)[0].delta
    assert np.allclose((dp - dm) / (2 * h), D[:, 0], rtol=1e-6)
    dp = law.line_force_step(s, N1 + h, T1)[0].delta
    dm = law.line_force_step(s, N1 - h, T1)[0].delta
    assert np.allclose((dp - dm) / (2 * h), D[:, 1], rtol=1e-5, atol=1e-6 * np.abs(D[:, 1]).max())


def _series_case(law, n, rng, amp, N0, open_some=False):
    NA = N0 * (1 + 0.4 * (rng.random(n) - 0.5))
    NB = N0 * (1 + 0.4 * (rng.random(n) - 0.5))
    if open_some:
        NA[:2] = -0.1
        NB[2] = 0.0
    Nw = np.minimum(NA, NB).clip(0.1)
    H0 = hertz.tangential_stiffness(Nw, law.material, law.radius)
    target = 2 * amp * law.f * Nw / H0 * (rng.random(n) - 0.5) * 2
    return NA, NB, target


def _compare(r, c, law):
    scale = np.abs(r.T).max()
    assert np.abs(r.T - c.T).max() <= TOL * scale
    assert np.array_equal(r.slip, c.slip)
    for a, b in ((r.dT_dtarget, c.dT_dtarget), (r.dT_dNA, c.dT_dNA), (r.dT_dNB, c.dT_dNB)):
        assert np.abs(a - b).max() <= TOL * max(np.abs(a).max(), 1e-300)
    for sr, sc in ((r.A, c.A), (r.B, c.B)):
        st = sc.to_state(law)
        assert _rel(st.delta[:, 0], sr.delta[:, 0]) <= TOL
        assert np.abs(st.u - sr.u).max() <= TOL * np.abs(sr.u).max()
        assert np.abs(st.T - sr.T).max() <= TOL * scale


def test_series_shear_equals_numpy_with_history_and_open_contacts():
    """Four steps from a virgin state (loading, reversal, two open contacts,
    reloading): the compiled series_shear equals the generic numpy one."""
    law = MDRLaw(springs=300, substeps=1)
    n = 24
    rng = np.random.default_rng(1)
    N0 = 1.0 + rng.random(n)
    A = law.initial_state(n, N0)
    B = law.initial_state(n, N0)
    lA, lB = MDRLineState.from_state(A, law), MDRLineState.from_state(B, law)
    # (amplitudes the numpy reference can follow: its force substep's Newton,
    # unsafeguarded, fails on reloading to 1.2 here; the kernel brackets δ)
    for step, amp in enumerate((1.2, 0.6, 0.6, 0.9)):
        NA, NB, target = _series_case(law, n, rng, amp, N0, open_some=step == 2)
        r = ContactLaw.series_shear(law, A, B, NA, NB, target)
        c = law.series_shear(lA, lB, NA, NB, target)
        _compare(r, c, law)
        A, B, lA, lB = r.A, r.B, c.A, c.B


def test_series_shear_gross_slip_equals_numpy():
    """Targets beyond the series' gross-slip displacement: the weak contact
    slides at ±f N_weak, as in the numpy version; dT/dN_weak = ±f."""
    law = MDRLaw(springs=300, substeps=1)
    n = 24
    rng = np.random.default_rng(2)
    N0 = 1.0 + rng.random(n)
    A = law.initial_state(n, N0)
    NA, NB, target = _series_case(law, n, rng, 2.0, N0)
    r = ContactLaw.series_shear(law, A, A.copy(), NA, NB, target)
    c = law.series_shear(MDRLineState.from_state(A, law), MDRLineState.from_state(A, law), NA, NB, target)
    assert c.slip.sum() >= 5
    _compare(r, c, law)
    s = c.slip
    Nw = np.minimum(NA, NB)
    assert np.allclose(np.abs(c.T[s]), law.f * Nw[s], rtol=1e-14)
    weakA = (NA <= NB) & s
    assert np.allclose(np.abs(c.dT_dNA[weakA]), law.f) and np.all(c.dT_dNB[weakA] == 0)


def test_series_shear_derivatives_against_central_differences():
    """dT/dtarget and dT/dN_A, dT/dN_B of the compiled series_shear against
    central differences (from a loaded state, normal forces decreasing so
    no spring touches down)."""
    law = MDRLaw(springs=400, substeps=1)
    n = 10
    rng = np.random.default_rng(4)
    N0 = 1.5 + 0.2 * rng.random(n)
    A = MDRLineState.from_state(law.initial_state(n, N0), law)
    tgt0 = 0.5 * law.f * N0 / hertz.tangential_stiffness(N0, law.material, law.radius)
    c0 = law.series_shear(A, A.copy(), N0, N0, tgt0)
    A, B = c0.A, c0.B
    NA = N0 * 0.95
    NB = N0 * 0.93
    target = tgt0 * (1.1 + 0.1 * rng.random(n))
    c = law.series_shear(A, B, NA, NB, target)
    assert not np.any(c.slip)
    h = 1e-7 * np.abs(target)
    fd = (law.series_shear(A, B, NA, NB, target + h).T - law.series_shear(A, B, NA, NB, target - h).T) / (2 * h)
    assert np.allclose(fd, c.dT_dtarget, rtol=1e-6)
    hN = 1e-7 * NA
    for which, an in (("A", c.dT_dNA), ("B", c.dT_dNB)):
        dA = hN if which == "A" else 0.0
        dB = hN if which == "B" else 0.0
        fd = (law.series_shear(A, B, NA + dA, NB + dB, target).T
              - law.series_shear(A, B, NA - dA, NB - dB, target).T) / (2 * hN)
        assert np.allclose(fd, an, rtol=1e-5, atol=1e-6 * np.abs(an).max())


def test_element_mdr_compiled_equals_numpy():
    """The sc-array element with mdr: stresses and the consistent tangent of
    the compiled law equal the numpy law's over a few committed steps
    (shear up, normal change, shear back)."""
    beta = np.array([10.0, 40.0])
    out = []
    for compiled in (True, False):
        el = ArrayElementMaterial(beta, 4, law="mdr", law_options={"springs": 200})
        el.law.compiled = compiled
        e0 = el.set_isotropic(1.0)
        res = []
        for d in ([0, 0, 2e-5], [-1e-6, 5e-7, 6e-5], [0, -1e-6, -2e-5]):
            strain = e0 + np.asarray(d, dtype=float)[:, None, None]
            sig, D = el.integrate(strain)
            el.commit()
            res.append((sig, D))
        out.append(res)
    for (sc, Dc), (sn, Dn) in zip(*out):
        assert np.abs(sc - sn).max() <= TOL * np.abs(sn).max()
        assert np.abs(Dc - Dn).max() <= TOL * np.abs(Dn).max()


def _md_loop_error(springs):
    N = 1.5
    law = MDRLaw(springs=springs, substeps=1)
    f = law.f
    Ts = 0.7 * f * N
    up = np.linspace(0, Ts, 15)
    down = np.linspace(Ts, -Ts, 29)[1:]
    re = np.linspace(-Ts, Ts, 29)[1:]
    T = np.concatenate([up, down, re])
    r = follow_force_path(np.full(T.size, N), T, law=law)
    m = law.material
    ref = np.concatenate([cf.mindlin_loading(up, N, m, 1.0), cf.md_unloading(down, Ts, N, m, 1.0),
                          cf.md_reloading(re, Ts, N, m, 1.0)])
    return np.abs(r.tangential - ref).max() / np.abs(ref).max()


def test_md_loop_closed_form_and_second_order_convergence():
    """Loading, unloading and reloading at constant N (Mindlin–Deresiewicz):
    the compiled law approaches the closed form like 1/springs²."""
    e1 = _md_loop_error(250)
    e2 = _md_loop_error(1000)
    assert e2 <= 2e-6
    assert e1 / e2 > 8.0          # 16 for second order


def test_grid_overflow_and_off_line_state_raise():
    law = MDRLaw(springs=50)
    s = MDRLineState.from_state(law.initial_state(2, 1.0), law)
    with pytest.raises(RuntimeError, match="N_max"):
        law.line_force_step(s, np.array([1.0, 10.0]), np.zeros(2))
    st = law.initial_state(1, 1.0)
    st.u[0, 3, 1] = 1e-6
    with pytest.raises(ValueError, match="y components"):
        MDRLineState.from_state(st, law)
    with pytest.raises(ValueError, match="Coulomb"):
        law.line_force_step(s, np.array([1.0, 1.0]), np.array([0.0, 2.0]))
