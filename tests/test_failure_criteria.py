"""Mohr–Coulomb and Matsuoka–Nakai at constant mean stress as functions of
b (loading.failure_criteria) against their closed forms: MC keeps sin φ =
(σ1 − σ3)/(σ1 + σ3) for every b; MN keeps I1 I2/I3, meets MC at b = 0 and
b = 1 and has x² = (k − 9)/(k − 3) at b = 1/2; the π-plane radius is
√(2 J2)."""
import numpy as np
import pytest

from skfem_granular.loading.axes3d import lode_stresses
from skfem_granular.loading.failure_criteria import (matsuoka_nakai_constant, matsuoka_nakai_tau, mohr_coulomb_tau,
                                                     phi_of, pi_plane, pi_plane_curve, principal_stresses,
                                                     sin_phi_of)

B = np.linspace(0.0, 1.0, 11)


def _invariants(s):
    s1, s2, s3 = s
    return s1 + s2 + s3, s1 * s2 + s2 * s3 + s3 * s1, s1 * s2 * s3


@pytest.mark.parametrize("phi", [15.0, 30.0, 42.0])
def test_mohr_coulomb_keeps_sin_phi_at_constant_p(phi):
    s0 = 1.7
    tau = mohr_coulomb_tau(phi, B, sigma0=s0)
    s = principal_stresses(s0, tau, B)
    sphi = np.sin(np.radians(phi))
    np.testing.assert_allclose(sin_phi_of(s[0], s[2]), sphi, rtol=1e-13)
    np.testing.assert_allclose(s[0] / s[2], (1 + sphi) / (1 - sphi), rtol=1e-13)
    np.testing.assert_allclose(s.mean(axis=0), s0, rtol=1e-14)                 # constant p
    np.testing.assert_allclose((s[1] - s[2]) / (s[0] - s[2]), B, atol=1e-14)   # b held
    # principal_stresses is lode_stresses over arrays
    for k in (0, 4, 10):
        np.testing.assert_allclose(s[:, k], lode_stresses(s0, tau[k], B[k]), rtol=1e-14)
    # the corners: sin φ/(1 − sin φ/3) at b = 0, sin φ at b = 1/2, sin φ/(1 + sin φ/3) at b = 1
    np.testing.assert_allclose(tau[[0, 5, 10]] / s0, [sphi / (1 - sphi / 3), sphi, sphi / (1 + sphi / 3)],
                               rtol=1e-13)


@pytest.mark.parametrize("phi", [15.0, 30.0, 42.0])
def test_matsuoka_nakai_keeps_I1_I2_over_I3(phi):
    s0 = 0.8
    k = matsuoka_nakai_constant(phi)
    sphi = np.sin(np.radians(phi))
    R = (1 + sphi) / (1 - sphi)
    # k of triaxial compression σ = (R, 1, 1)
    I1, I2, I3 = _invariants((R, 1.0, 1.0))
    assert abs(k - I1 * I2 / I3) <= 1e-13 * k
    tau = matsuoka_nakai_tau(phi, B, sigma0=s0)
    s = principal_stresses(s0, tau, B)
    I1, I2, I3 = _invariants(s)
    np.testing.assert_allclose(I1 * I2 / I3, k, rtol=1e-12)
    assert np.all(s[2] > 0)
    # through both corners of the MC hexagon (b = 0: compression; b = 1: extension, same σ1/σ3)
    mc = mohr_coulomb_tau(phi, B, sigma0=s0)
    np.testing.assert_allclose(tau[[0, -1]], mc[[0, -1]], rtol=1e-12)
    np.testing.assert_allclose(phi_of(s[0, [0, -1]], s[2, [0, -1]]), phi, rtol=1e-12)
    # outside the hexagon in between
    assert np.all(tau[1:-1] > mc[1:-1] * (1 + 1e-6))
    # b = 1/2: σ = σ0 (1 + x, 1, 1 − x): 3(3 − x²)/(1 − x²) = k
    assert abs(tau[5] / s0 - np.sqrt((k - 9) / (k - 3))) <= 1e-12


def test_pi_plane_radius_and_the_hexagon():
    s = principal_stresses(1.0, mohr_coulomb_tau(30.0, B), B)
    x, y = pi_plane(*s)
    dev = s - s.mean(axis=0)
    np.testing.assert_allclose(np.hypot(x, y), np.sqrt(np.sum(dev * dev, axis=0)), rtol=1e-13)   # √(2 J2)
    # the σ1 axis points up: triaxial compression (b = 0) lies on x = 0, y > 0
    assert abs(x[0]) <= 1e-14 and y[0] > 0
    # Mohr–Coulomb is a hexagon: the sector b ∈ [0, 1] is a straight side from the
    # compression corner (b = 0) to the extension corner (b = 1)
    e = np.array([x[-1] - x[0], y[-1] - y[0]])
    assert np.abs((x - x[0]) * e[1] - (y - y[0]) * e[0]).max() <= 1e-14
    # the closed curve: six sectors, ordered by angle; the corners are the images
    # of b = 0 (on the σ axes) and b = 1 (between them)
    cx, cy = pi_plane_curve(lambda b: mohr_coulomb_tau(30.0, b), n=21)
    assert (cx[0], cy[0]) == (cx[-1], cy[-1]) and cx.size == 6 * 21 + 1
    ang = np.arctan2(cy[:-1], cx[:-1])
    assert np.all(np.diff(ang) >= 0)
    r = np.hypot(cx, cy)
    rc, re = np.hypot(x[0], y[0]), np.hypot(x[-1], y[-1])
    for k in range(6):
        a = np.pi / 2 - k * np.pi / 3                         # σ1 up, a corner every 60°
        i = np.argmin(np.abs(np.angle(np.exp(1j * (ang - a)))))
        assert abs(r[i] - (rc if k % 2 == 0 else re)) <= 1e-13
    assert rc > re                                            # compression corners farther out


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="b must be in"):
        mohr_coulomb_tau(30.0, [0.5, 1.2])
    with pytest.raises(ValueError, match="b must be in"):
        matsuoka_nakai_tau(30.0, -0.1)
    with pytest.raises(ValueError, match="phi must be in"):
        matsuoka_nakai_constant(90.0)
