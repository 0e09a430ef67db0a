"""The sc-array element material (report §7.2, Eqs. 18–21, Fig. 47)."""
import numpy as np
import pytest

from skfem_granular import QUARTZ_1964
from skfem_granular.packings.regular_arrays import stiffness as array_stiffness
from skfem_granular.contact import closed_forms as cf, hertz
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial, rotation

M = QUARTZ_1964
R = 1.0


def fd_tangent(mat, e, rel=1e-7):
    D = np.zeros((3, 3) + e.shape[1:])
    for j in range(3):
        h = rel * np.maximum(np.abs(e[j]), 1e-5)
        ep, em = e.copy(), e.copy()
        ep[j] += h
        em[j] -= h
        sp, _ = mat.integrate(ep)
        sm, _ = mat.integrate(em)
        D[:, j] = (sp - sm) / (2 * h)
    mat.revert()
    return D


def test_consistent_tangent_against_central_differences():
    """Stick, partial slip, gross slip, a contact near opening, rotated and
    not.  Every point changes both normal strains, so no contact sits on the
    dN = 0 kink (loading/unloading in N), where no derivative exists."""
    beta = [0.0, 30.0, 0.0, 45.0, 10.0, 0.0, 70.0, 0.0]
    mat = ArrayElementMaterial(beta, 1)
    e = mat.set_isotropic(1.0)
    e[0, :, 0] += np.array([-3e-6, -2e-6, -4e-6, 1e-4, -1e-6, 3e-4, -2e-6, 6e-4])
    e[1, :, 0] += np.array([-1e-6, 1e-6, -1e-6, -1e-6, -2e-6, -1e-6, 3e-4, -1e-6])
    e[2, :, 0] = np.array([2e-6, 1e-5, 1e-3, 1e-5, 8e-6, 1e-5, -1e-5, 1e-5])
    s, D = mat.integrate(e)
    slip = mat.trial.slip
    assert slip[2] and not slip[0]           # gross slip and stick both present
    assert mat.trial.open[0, 7]           # contact A open (tension along axis 1)
    Dfd = fd_tangent(mat, e)
    for i in range(len(beta)):
        err = np.max(np.abs(D[:, :, i, 0] - Dfd[:, :, i, 0])) / np.max(np.abs(D[:, :, i, 0]))
        assert err < 1e-6, (i, err)
    # σ12 couples to the normal strains (the report's Eq. 62 coupling)
    assert abs(D[2, 0, 1, 0]) > 0


def test_sc_closed_form_stiffness_at_beta_and_rotated():
    """Small strain from an isotropic state: the element's tangent equals the
    sc array's in-plane stiffness (Eqs. 19–21) rotated by β."""
    for beta in (0.0, 25.0, 60.0):
        mat = ArrayElementMaterial([beta], 1)
        e = mat.set_isotropic(1.3)
        # a strain change of 1e-10 (2e-7 of ε0) moves the Hertz stiffness,
        # ∝ ε^{1/2}, by 1e-7 relative: well inside the 2e-6 tolerance
        e[0] -= 1e-10
        e[1] -= 2e-10
        _, D = mat.integrate(e)
        S6 = array_stiffness("sc", 1.3, M)
        S = np.array([[S6[0, 0], S6[0, 1], 0], [S6[1, 0], S6[1, 1], 0], [0, 0, S6[3, 3]]])
        T = rotation(beta)
        Sg = T.T @ S @ T
        np.testing.assert_allclose(D[:, :, 0, 0], Sg, rtol=2e-6, atol=1e-9 * np.abs(Sg).max())


def test_fig47_element_biaxial_then_shear_to_gross_slip():
    """Fig. 47: σ11 = 1.61, σ22 = 2.0 kgf/cm², then σ12 to gross slip.  The
    weak contact slides at σ12 = f·σ_min = 0.805, and the shear curve is the
    two contacts in series: 2Rγ12 = δ_M(T; N_A) + δ_M(T; N_B) (Mindlin, Eq. B1)."""
    mat = ArrayElementMaterial([0.0], 1)
    e = mat.set_isotropic(1.61)
    NB = 2.0 * 4 * R * R
    e[1] = -hertz.approach(NB, M, R) / (2 * R)
    mat.integrate(e)
    mat.commit()
    NA = 1.61 * 4 * R * R
    Ts = np.linspace(0.05, 0.999, 12) * 0.5 * NA
    gam = (cf.mindlin_loading(Ts, NA, M, R) + cf.mindlin_loading(Ts, NB, M, R)) / (2 * R)
    for T, g in zip(Ts, gam):
        ee = e.copy()
        ee[2] = g
        s, _ = mat.integrate(ee)
        assert s[2, 0, 0] == pytest.approx(T / (4 * R * R), rel=1e-9)
        mat.commit()
    ee = e.copy()
    ee[2] = 2 * gam[-1]
    s, D = mat.integrate(ee)
    assert mat.trial.slip[0]
    assert s[2, 0, 0] == pytest.approx(0.5 * 1.61, rel=1e-12)
    assert s[0, 0, 0] == pytest.approx(-1.61, rel=1e-12) and s[1, 0, 0] == pytest.approx(-2.0, rel=1e-12)
    assert abs(D[2, 2, 0, 0]) < 1e-9 * D[0, 0, 0, 0]


def test_commit_and_revert_keep_history():
    mat = ArrayElementMaterial([20.0], 4)
    e = mat.set_isotropic(1.0)
    ee = e.copy()
    ee[2] = 2e-4
    s1, _ = mat.integrate(ee)
    mat.revert()
    s2, _ = mat.integrate(ee)           # same trial from the same committed state
    np.testing.assert_array_equal(s1, s2)
    mat.commit()
    s3, _ = mat.integrate(ee)           # zero increment from the new state
    np.testing.assert_allclose(s3, s2, rtol=1e-12, atol=1e-15)


def test_tension_opens_a_contact_and_no_shear_is_carried():
    mat = ArrayElementMaterial([0.0], 1)
    e = mat.set_isotropic(1.0)
    e[0] = 1e-4                          # tension along axis 1: contact A opens
    e[2] = 1e-4
    s, D = mat.integrate(e)
    assert mat.trial.open[0, 0]
    assert s[0, 0, 0] == 0.0 and s[2, 0, 0] == 0.0
    assert np.all(np.isfinite(D))


def test_isotropic_scene_carries_no_tangential_history():
    mat = ArrayElementMaterial([0.0, 40.0], 4, shear=False)
    e = mat.set_isotropic(1.0)
    e[:2] *= 1.2
    s, D = mat.integrate(e)
    assert mat.trial.A is None and mat.trial.B is None
    assert np.all(D[2, 2] > 0)


def test_mdr_element_matches_yield_cone_and_series_closed_form():
    """The element with the mdr law: Fig. 47's series shear curve (Mindlin
    closed form) to the spring discretisation (400 springs: ~1e-5), gross
    slip at f·σ_min, and the same stresses as yield-cone on a general point."""
    mat = ArrayElementMaterial([0.0], 1, law="mdr", law_options={"springs": 400})
    e = mat.set_isotropic(1.61)
    NB = 2.0 * 4 * R * R
    e[1] = -hertz.approach(NB, M, R) / (2 * R)
    mat.integrate(e)
    mat.commit()
    NA = 1.61 * 4 * R * R
    for T in (0.2 * 0.5 * NA, 0.9 * 0.5 * NA):
        g = (cf.mindlin_loading(T, NA, M, R) + cf.mindlin_loading(T, NB, M, R)) / (2 * R)
        ee = e.copy()
        ee[2] = g
        s, _ = mat.integrate(ee)
        assert s[2, 0, 0] == pytest.approx(T / (4 * R * R), rel=1e-4)
        mat.commit()
    ee = e.copy()
    ee[2] = 3 * g
    s, D = mat.integrate(ee)
    assert mat.trial.slip[0] and s[2, 0, 0] == pytest.approx(0.805, rel=1e-9)
    # a rotated point where N_B falls while T rises from zero: mdr (exact to
    # its springs) against yield-cone with 100 substeps (its first-order error
    # with N falling during slip is 3e-4 of σ12 with 1 substep, 4e-5 with 10)
    out = []
    for law in ("yield-cone", "mdr"):
        m2 = ArrayElementMaterial([30.0], 1, law=law,
                                  law_options={"springs": 1000} if law == "mdr" else {"substeps": 100})
        e2 = m2.set_isotropic(1.0)
        e2[0] -= 2e-6
        e2[1] += 1e-6
        e2[2] = 1e-5
        out.append(m2.integrate(e2)[0][:, 0, 0])
    np.testing.assert_allclose(out[1], out[0], rtol=1e-5)
