"""The principal axes of the 3-D load paths (skfem_granular.loading.axes3d):
the FE stress has the principal stresses on d1, d2, d3; the Lode stresses
keep p and give back b; γ = ε1 − ε3 of the weights equals that of the
principal strains."""
import numpy as np
import pytest

from skfem_granular.fe import voigt
from skfem_granular.loading.axes3d import (directions_3d, gamma_weights_3d, lode_angle, lode_stresses,
                                           principal_strains_3d, principal_to_fe_3d)


@pytest.mark.parametrize("alpha", [0.0, 22.5, 45.0, 90.0, 137.0])
def test_principal_stresses_on_their_axes(alpha):
    s1, s2, s3 = 2.7, 1.9, 0.4
    S = -voigt.voigt_to_stress(principal_to_fe_3d(s1, s2, s3, alpha))
    for s, d in zip((s1, s2, s3), directions_3d(alpha)):
        np.testing.assert_allclose(S @ d, s * d, atol=1e-14)
    d = np.array(directions_3d(alpha))
    np.testing.assert_allclose(d @ d.T, np.eye(3), atol=1e-15)


def test_alpha_zero_is_sigma1_on_z():
    np.testing.assert_allclose(principal_to_fe_3d(3.0, 2.0, 1.0, 0.0), [-1.0, -2.0, -3.0, 0, 0, 0], atol=1e-15)


@pytest.mark.parametrize("b", [0.0, 0.25, 0.5, 0.8, 1.0])
def test_lode_stresses_keep_p_and_b(b):
    s1, s2, s3 = lode_stresses(1.3, 0.4, b)
    assert (s1 + s2 + s3) / 3 == pytest.approx(1.3, abs=1e-15)
    assert (s1 - s3) / 2 == pytest.approx(0.4, abs=1e-15)
    assert (s2 - s3) / (s1 - s3) == pytest.approx(b, abs=1e-14)
    assert s1 >= s2 >= s3


def test_lode_b_out_of_range_is_refused():
    with pytest.raises(ValueError, match="b must be in"):
        lode_stresses(1.0, 0.1, 1.2)


def test_lode_angle_ends():
    assert lode_angle(0.0) == pytest.approx(-30.0)
    assert lode_angle(0.5) == pytest.approx(0.0, abs=1e-14)
    assert lode_angle(1.0) == pytest.approx(30.0)


@pytest.mark.parametrize("alpha", [0.0, 30.0, 60.0])
def test_gamma_weights_are_principal_strain_difference(alpha):
    rng = np.random.default_rng(3)
    em = rng.normal(size=6) * 1e-3
    e1, e2, e3 = principal_strains_3d(em, alpha)
    assert gamma_weights_3d(alpha) @ em == pytest.approx(e1 - e3, abs=1e-15)
    # the trace is invariant
    assert e1 + e2 + e3 == pytest.approx(-em[:3].sum(), abs=1e-15)
