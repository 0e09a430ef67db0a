"""Tests of skfem_granular.packings.dynamic_curves (Darendeli, Seed & Idriss data, sc array) and of its figure (skfem_granular.figures.dynamic)."""
from decimal import Decimal, getcontext

import numpy as np
import pytest
from scipy.integrate import quad

from skfem_granular import QUARTZ_1964, QUARTZ_TABLE3, KGF_CM2_PER_PSI, KPA_PER_KGF_CM2, Material
from skfem_granular.packings import dynamic_curves as dyn
from skfem_granular.figures import dynamic as dyn_figures
from skfem_granular.contact import closed_forms as cf


# --------------------------------------------------------------------------- Darendeli

@pytest.mark.parametrize("p", [25.0, KPA_PER_KGF_CM2, 400.0])
def test_darendeli_limits(p):
    g = np.logspace(-8, -2.5, 200)
    G, D = dyn.darendeli(g, p)
    assert G[0] == pytest.approx(1.0, abs=1e-3)
    assert np.all(np.diff(G) < 0)
    assert np.all(np.diff(D) > 0)          # below the peak (≈ 1–2.5 %)
    dmin = dyn.darendeli(np.array([0.0]), p)[1][0]
    assert dmin > 0
    assert D[0] == pytest.approx(dmin, rel=2e-3)   # γ = 1e-8
    G0, D0 = dyn.darendeli(0.0, p)
    assert G0 == 1.0 and D0 == pytest.approx(dmin)
    # D_min (%) = 0.8005 (σ'/pa)^-0.2889 for PI=0, 1 Hz
    assert dmin * 100 == pytest.approx(0.8005 * (p / 101.325) ** -0.2889, rel=1e-12)
    # G/Gmax = 1/2 at γ = γ_r
    gr = dyn.darendeli_reference_strain(p)
    assert dyn.darendeli(gr, p)[0] == pytest.approx(0.5, rel=1e-14)


def test_darendeli_stress_dependence():
    g = np.array([1e-4])
    assert dyn.darendeli(g, 400.0)[0] > dyn.darendeli(g, 25.0)[0]   # stiffer, more linear
    assert dyn.darendeli(g, 400.0)[1] < dyn.darendeli(g, 25.0)[1]


def _masing_bracket_decimal(x):
    getcontext().prec = 60
    x = Decimal(x)
    return 4 * (x - (1 + x).ln()) * (1 + x) / (x * x) - 2


def test_darendeli_small_strain_masing_exact():
    """The small-strain branch (series) agrees with 60-digit arithmetic."""
    p = 100.0
    gr = dyn.darendeli_reference_strain(p)
    a = dyn.DARENDELI_COEFFS["phi5"]
    c1 = -1.1143 * a ** 2 + 1.8618 * a + 0.2523
    c2 = 0.0805 * a ** 2 - 0.0710 * a - 0.0095
    c3 = -0.0005 * a ** 2 + 0.0002 * a + 0.0003
    b = 0.6329 - 0.00566 * np.log(10)
    dmin = dyn.darendeli(0.0, p)[1]
    for g in [1e-9, 1e-8, 1e-7, 3e-7, 1e-6, 1e-5, 1e-3]:
        x = g / gr
        dm1 = 100 / np.pi * float(_masing_bracket_decimal(x))
        dm = c1 * dm1 + c2 * dm1 ** 2 + c3 * dm1 ** 3
        G = 1 / (1 + x ** a)
        ref = dmin + b * G ** 0.1 * dm / 100
        assert dyn.darendeli(g, p)[1] == pytest.approx(ref, rel=1e-11), g


def test_darendeli_nondecreasing_option():
    g = np.logspace(-6, -1, 100)
    D = dyn.darendeli(g, 100.0)[1]
    Dm = dyn.darendeli(g, 100.0, nondecreasing=True)[1]
    assert np.all(np.diff(Dm) >= 0)
    assert np.any(np.diff(D) < 0)           # the raw formula peaks near 2 %
    assert np.array_equal(D[g < 1e-2], Dm[g < 1e-2])
    with pytest.raises(ValueError):
        dyn.darendeli(g[::-1], 100.0, nondecreasing=True)


@pytest.mark.parametrize("p,n,f", [(KPA_PER_KGF_CM2, 10, 1.0), (25.0, 1, 1.0), (400.0, 20, 5.0),
                                   (50.0, 10, 0.5)])
def test_darendeli_against_pystrata(p, n, f):
    site = pytest.importorskip("pystrata.site")
    # γ ≥ 1e-6: below that pystrata's own ln((γ+γr)/γr) loses digits to
    # cancellation (differences up to 6e-8 at 1e-8; ours uses log1p + series,
    # checked against 60-digit arithmetic above)
    g = np.logspace(-6, -1.5, 60)
    st = site.DarendeliSoilType(stress_mean=p, num_cycles=n, freq=f, strains=g)
    G, D = dyn.darendeli(g, p, n_cycles=n, freq=f, nondecreasing=True)
    np.testing.assert_allclose(G, st.mod_reduc.values, rtol=0, atol=1e-10)
    np.testing.assert_allclose(D, st.damping.values, rtol=0, atol=1e-10)


# --------------------------------------------------------------------------- Seed & Idriss

@pytest.mark.parametrize("prefer", [True, False])
def test_seed_idriss_shape_monotonic(prefer):
    si = dyn.seed_idriss_sand(prefer_pystrata=prefer)
    s = si["strain"]
    assert "source" in si and si["source"] and "Seed" in si["reference"]
    if not prefer:
        assert si["source"].startswith("skfem_granular/data/published_curves.toml")
    assert s.ndim == 1 and s.size >= 5
    assert np.all(np.diff(s) > 0)
    assert s[0] == pytest.approx(1e-6) and s[-1] == pytest.approx(1e-2)   # fraction
    for k in ("G_ratio_mean", "G_ratio_upper"):
        v = si[k]
        assert v.shape == s.shape and np.all(np.diff(v) <= 0) and v[0] == 1.0
    for k in ("damping_mean", "damping_lower"):
        v = si[k]
        assert v.shape == s.shape and np.all(np.diff(v) > 0) and np.all(v < 0.3)
    assert si["G_ratio_lower"] is None and si["damping_upper"] is None
    assert np.all(si["G_ratio_upper"] >= si["G_ratio_mean"])
    assert np.all(si["damping_lower"] <= si["damping_mean"])


def test_seed_idriss_local_copy_matches_pystrata():
    pytest.importorskip("pystrata.site")
    a = dyn.seed_idriss_sand()
    b = dyn.seed_idriss_sand(prefer_pystrata=False)
    assert a["source"].startswith("pystrata")
    for k, v in a.items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(v, b[k])


# --------------------------------------------------------------------------- sc array

def test_sc_array_small_strain_limits():
    k = dyn.sc_array_constants(1.0)
    g = k["gamma_t"] * np.logspace(-8, -3, 6)
    G, lam = dyn.sc_array_pure_shear(g, 1.0)
    assert np.all(np.abs(G - 1) < 1e-2) and G[0] == pytest.approx(1.0, abs=1e-8)
    assert np.all(lam < 1e-3) and lam[0] < 1e-9
    # leading terms: 1 − G/Gmax ≈ t/6, λ ≈ t/(9π) with t = T/(fN) ≈ (3/2) γ/γ_t
    t = 1.5 * g[0] / k["gamma_t"]
    assert lam[0] == pytest.approx(t / (9 * np.pi), rel=1e-6)
    G0, l0 = dyn.sc_array_pure_shear(0.0, 1.0)
    assert G0 == 1.0 and l0 == 0.0


def test_sc_array_closed_form_and_threshold():
    sig0 = 1.0
    k = dyn.sc_array_constants(sig0)
    g = k["gamma_t"] * np.array([0.01, 0.2, 0.5, 0.9, 1.0])
    d = dyn.sc_array_pure_shear(g, sig0, full=True)
    t = d["tau_c"] / (QUARTZ_1964.friction * sig0)
    np.testing.assert_allclose(d["G_ratio"], (2 / 3) * t / (1 - (1 - t) ** (2 / 3)), rtol=1e-10)
    # brentq inversion agrees with the closed-form inverse
    N = 4 * sig0
    np.testing.assert_allclose(4 * d["tau_c"], cf.mindlin_loading_force(g * 1.0, N, QUARTZ_1964, 1.0),
                               rtol=1e-12)
    assert d["G_ratio"][-1] == pytest.approx(2 / 3, rel=1e-12)
    assert d["damping"][-1] == pytest.approx(0.8 / (2 * np.pi), rel=1e-12)
    assert np.all(np.diff(d["G_ratio"]) < 0) and np.all(np.diff(d["damping"]) > 0)
    # gross sliding beyond γ_t
    G, lam = dyn.sc_array_pure_shear([1.01 * k["gamma_t"]], sig0)
    assert np.isnan(G[0]) and np.isnan(lam[0])
    # G_max = Ga/((2−ν)R) and the report's Eq. 21 (S_ijij = 2 G_max, tensor strain)
    Gs, nu = QUARTZ_1964.G, QUARTZ_1964.nu
    S = 4 * 1.5 ** (1 / 3) * (1 - nu) ** (1 / 3) / (2 - nu) * Gs ** (2 / 3) / (2 * sig0 ** (-1 / 3))
    assert 2 * k["G_max"] == pytest.approx(S, rel=1e-12)
    assert k["tau_t"] == pytest.approx(0.5 * sig0)


def test_sc_array_threshold_eq_B5():
    """γ_t = 4.5e-3 σ0^{2/3} % (σ0 in psi, Table 3 quartz), report Eq. B5."""
    for s_psi in (5.0, 10.0, 15.0):
        gt = dyn.sc_array_constants(s_psi * KGF_CM2_PER_PSI, QUARTZ_TABLE3)["gamma_t"]
        assert gt * 100 == pytest.approx(4.5e-3 * s_psi ** (2 / 3), rel=5e-3)


@pytest.mark.parametrize("frac", [0.05, 0.4, 0.8, 1.0])
def test_sc_array_loop_area(frac):
    """ΔW = 2ΔW_c/(8R³) equals the numerically integrated τ–γ loop."""
    sig0, R = 1.3, 0.37
    k = dyn.sc_array_constants(sig0, R=R)
    gc = frac * k["gamma_t"]
    d = dyn.sc_array_pure_shear([gc], sig0, R=R, full=True)
    tc = d["tau_c"][0]
    N, Tc = 4 * R * R * sig0, 4 * R * R * tc

    def dgam(tau):                        # γ_unloading − γ_reloading at the same τ
        T = 4 * R * R * tau
        return (cf.md_unloading(T, Tc, N, QUARTZ_1964, R)
                - cf.md_reloading(T, Tc, N, QUARTZ_1964, R)) / R

    area, _ = quad(dgam, -tc, tc, epsabs=0, epsrel=1e-12, limit=200)
    assert area == pytest.approx(d["delta_W"][0], rel=1e-8)
    # the loop polygon (shoelace, clockwise ⇒ ∮τ dγ > 0)
    gam, tau = dyn.sc_array_loop(gc, sig0, R=R, n=4001)
    assert gam[0] == pytest.approx(gc, rel=1e-10) and gam[-1] == pytest.approx(gc, rel=1e-10)
    shoelace = -0.5 * np.sum(gam * np.roll(tau, -1) - np.roll(gam, -1) * tau)
    assert shoelace == pytest.approx(area, rel=1e-5)
    lam = area / (2 * np.pi * tc * gc)
    assert d["damping"][0] == pytest.approx(lam, rel=1e-8)


def test_sc_array_R_independent():
    g = np.logspace(-7, np.log10(0.99 * dyn.sc_array_constants(1.0)["gamma_t"]), 15)
    G1, l1 = dyn.sc_array_pure_shear(g, 1.0, R=1.0)
    for R in (1e-3, 0.05, 7.0):
        G2, l2 = dyn.sc_array_pure_shear(g, 1.0, R=R)
        np.testing.assert_allclose(G2, G1, rtol=1e-9)
        np.testing.assert_allclose(l2, l1, rtol=1e-7, atol=1e-15)
        k1, k2 = dyn.sc_array_constants(1.0, R=1.0), dyn.sc_array_constants(1.0, R=R)
        assert k2["G_max"] == pytest.approx(k1["G_max"], rel=1e-12)
        assert k2["gamma_t"] == pytest.approx(k1["gamma_t"], rel=1e-12)


def test_sc_array_sigma0_scaling():
    """G/Gmax and λ depend on γ/σ0^{2/3} only; G_max ∝ σ0^{1/3}."""
    g = np.logspace(-7, -4, 12)
    G1, l1 = dyn.sc_array_pure_shear(g, 0.5)
    for k in (2.0, 8.0):
        G2, l2 = dyn.sc_array_pure_shear(g * k ** (2 / 3), 0.5 * k)
        np.testing.assert_allclose(G2, G1, rtol=1e-9)
        np.testing.assert_allclose(l2, l1, rtol=1e-7, atol=1e-15)
        r = dyn.sc_array_constants(0.5 * k)["G_max"] / dyn.sc_array_constants(0.5)["G_max"]
        assert r == pytest.approx(k ** (1 / 3), rel=1e-12)
    # and it is not a function of γ alone
    G3, _ = dyn.sc_array_pure_shear(g, 4.0)
    assert np.all(G3[-3:] > G1[-3:])


def test_sc_array_other_material():
    m = Material(E=1e5, nu=0.31, friction=0.3)
    gam, G, lam = dyn.sc_array_curve(1.0, m, n=20)
    assert G[-1] == pytest.approx(2 / 3) and np.all(np.isfinite(lam))


def test_sc_array_rejects_bad_input():
    with pytest.raises(ValueError):
        dyn.sc_array_pure_shear([-1e-5], 1.0)
    with pytest.raises(ValueError):
        dyn.sc_array_pure_shear([1e-5], 0.0)


# --------------------------------------------------------------------------- plot

def test_plot_writes_png(tmp_path):
    gam, G, lam = dyn.sc_array_curve(1.0, n=10)
    curves = [
        {"label": "monotonic pure shear", "gamma": gam, "G_ratio": G, "damping": None,
         "style": "bs-"},
        {"label": "cyclic", "gamma": gam[::3], "G_ratio": G[::3], "damping": lam[::3],
         "style": {"color": "r", "marker": "^", "ls": "none"}},
    ]
    out = tmp_path / "dyn.png"
    dyn_figures.plot_dynamic(out, curves, mean_stress_kpa=KPA_PER_KGF_CM2)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000
    out2 = tmp_path / "bare.png"
    dyn_figures.plot_dynamic(out2, curves, KPA_PER_KGF_CM2, include_references=False)
    assert out2.read_bytes()[:4] == b"\x89PNG"


def test_monotonic_secant_and_the_combined_figure(tmp_path):
    # a linear elastic run: τ/γ = G_max everywhere, so the Fig. 68a measure is 1
    gam = np.linspace(0.0, 2e-4, 21)
    g, r = dyn.monotonic_secant(300.0 * gam, gam, 300.0)
    assert g.size == 20 and np.all(g > 0)              # γ = 0 has no secant
    np.testing.assert_allclose(r, 1.0, rtol=1e-14)
    # Mindlin-like softening: the secant ratio falls below 1 and is monotone
    tau = 300.0 * gam * (1 - gam / 4e-4)
    _, r = dyn.monotonic_secant(tau, gam, 300.0)
    assert np.all(np.diff(r) < 0) and r[-1] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="G_max"):
        dyn.monotonic_secant(tau, gam, None)
    with pytest.raises(ValueError, match="shape"):
        dyn.monotonic_secant(tau[:-1], gam, 300.0)
    out = dyn_figures.plot_monotonic_and_cyclic(
        tmp_path / "g.png", [dict(label="pure shear", tau=tau, gamma=gam, G_max=300.0)],
        [dict(label="cyclic", gamma=[1e-4, 2e-4], G_ratio=[0.8, 0.6], damping=[0.02, 0.05])],
        mean_stress_kpa=KPA_PER_KGF_CM2)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
