"""Voigt algebra for d = 2 and 3 (fe/voigt.py)."""
import numpy as np
import pytest

from skfem_granular.fe import voigt
from skfem_granular.fe.cells.sc_array import rotation


def _rotations_3d(rng, n):
    """n random proper rotations (QR of Gaussian matrices, det +1)."""
    Q, R = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    Q = Q * np.sign(np.diagonal(R, axis1=1, axis2=2))[:, None, :]
    Q[np.linalg.det(Q) < 0, :, 0] *= -1
    return Q


def _rotation_2d_reference(beta_deg):
    """The explicit 2-D Tε (c², s², cs, …) that sc_array.rotation held before it
    became voigt's 2-D case."""
    b = np.deg2rad(np.asarray(beta_deg, dtype=float))
    c, s = np.cos(b), np.sin(b)
    T = np.empty(b.shape + (3, 3))
    T[..., 0, :] = np.stack([c * c, s * s, c * s], -1)
    T[..., 1, :] = np.stack([s * s, c * c, -c * s], -1)
    T[..., 2, :] = np.stack([-2 * c * s, 2 * c * s, c * c - s * s], -1)
    return T


def test_counts_and_order():
    assert [voigt.n_voigt(d) for d in (1, 2, 3)] == [1, 3, 6]
    assert [voigt.dim_of(n) for n in (1, 3, 6)] == [1, 2, 3]
    I, J = voigt.index_pairs(3)
    assert list(zip(I, J)) == [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
    I, J = voigt.index_pairs(2)
    assert list(zip(I, J)) == [(0, 0), (1, 1), (0, 1)]
    np.testing.assert_array_equal(voigt.kronecker(3), [1, 1, 1, 0, 0, 0])
    with pytest.raises(ValueError):
        voigt.n_voigt(4)
    with pytest.raises(ValueError):
        voigt.dim_of(4)


def test_2d_strain_transform_is_the_sc_array_rotation():
    """Tε of Q(β) equals the explicit 2-D formula (and sc_array.rotation,
    now built from it) to 1e-14 — in fact bitwise."""
    beta = np.random.default_rng(0).uniform(-360, 360, size=(7, 11))
    T = voigt.strain_transform(voigt.rotation_2d(beta))
    ref = _rotation_2d_reference(beta)
    assert T.shape == (7, 11, 3, 3)
    assert np.abs(T - ref).max() <= 1e-14
    np.testing.assert_array_equal(rotation(beta), ref)
    np.testing.assert_array_equal(rotation(beta), T)


@pytest.mark.parametrize("d", [2, 3])
def test_tensor_voigt_round_trip_and_rotation(d):
    """Voigt ↔ tensor for stress (tensor shear) and strain (engineering
    shear); Tε and Tσ reproduce Q A Qᵀ; Tσ = Tε⁻ᵀ."""
    rng = np.random.default_rng(d)
    n = 50
    Q = voigt.rotation_2d(rng.uniform(0, 360, n)) if d == 2 else _rotations_3d(rng, n)
    A = rng.normal(size=(n, d, d))
    S = A + np.swapaxes(A, -1, -2)
    sv = voigt.stress_to_voigt(S)
    ev = voigt.strain_to_voigt(S)
    sh = voigt.shear_mask(d)
    np.testing.assert_array_equal(ev[:, sh], 2 * sv[:, sh])
    np.testing.assert_array_equal(voigt.voigt_to_stress(sv), S)
    np.testing.assert_allclose(voigt.voigt_to_strain(ev), S, rtol=0, atol=1e-15)
    # component axis first, as the FE fields are shaped
    np.testing.assert_array_equal(voigt.voigt_to_stress(sv.T, axis=0), S)
    S_axes = Q @ S @ np.swapaxes(Q, -1, -2)
    Te, Ts = voigt.strain_transform(Q), voigt.stress_transform(Q)
    np.testing.assert_allclose(np.einsum("nab,nb->na", Ts, sv), voigt.stress_to_voigt(S_axes), atol=1e-13)
    np.testing.assert_allclose(np.einsum("nab,nb->na", Te, ev), voigt.strain_to_voigt(S_axes), atol=1e-13)
    np.testing.assert_allclose(np.swapaxes(Te, -1, -2) @ Ts, np.broadcast_to(np.eye(sv.shape[1]), Te.shape),
                               atol=1e-14)


@pytest.mark.parametrize("d", [2, 3])
def test_energy_is_invariant(d):
    """σ·ε is the same in any axes: σ_axes = Tσ σ, ε_axes = Tε ε; and
    σ_global = Tεᵀ σ_axes, D_global = Tεᵀ D_axes Tε keep σ = D ε."""
    rng = np.random.default_rng(10 + d)
    n, nv = 40, voigt.n_voigt(d)
    Q = voigt.rotation_2d(rng.uniform(0, 360, n)) if d == 2 else _rotations_3d(rng, n)
    Te, Ts = voigt.strain_transform(Q), voigt.stress_transform(Q)
    eps = rng.normal(size=(n, nv))
    sig = rng.normal(size=(n, nv))
    w = np.sum(sig * eps, -1)
    w_axes = np.sum(np.einsum("nab,nb->na", Ts, sig) * np.einsum("nab,nb->na", Te, eps), -1)
    np.testing.assert_allclose(w_axes, w, rtol=0, atol=1e-13)
    # back-transformation of a stress in the axes
    np.testing.assert_allclose(np.einsum("nba,nb->na", Te, np.einsum("nab,nb->na", Ts, sig)), sig, atol=1e-13)
    A = rng.normal(size=(n, nv, nv))
    D_axes = A @ np.swapaxes(A, -1, -2)
    D = np.swapaxes(Te, -1, -2) @ D_axes @ Te
    s_axes = np.einsum("nab,nb->na", D_axes, np.einsum("nab,nb->na", Te, eps))
    np.testing.assert_allclose(np.einsum("nab,nb->na", D, eps),
                               np.einsum("nba,nb->na", Te, s_axes), atol=1e-12)


@pytest.mark.parametrize("d", [2, 3])
def test_transform_of_a_product_is_the_product(d):
    rng = np.random.default_rng(20 + d)
    n = 30
    if d == 2:
        b1, b2 = rng.uniform(0, 360, (2, n))
        Q1, Q2 = voigt.rotation_2d(b1), voigt.rotation_2d(b2)
        # rotations of the plane add
        np.testing.assert_allclose(voigt.strain_transform(voigt.rotation_2d(b1 + b2)),
                                   voigt.strain_transform(Q2) @ voigt.strain_transform(Q1), atol=1e-14)
    else:
        Q1, Q2 = _rotations_3d(rng, n), _rotations_3d(rng, n)
    for tf in (voigt.strain_transform, voigt.stress_transform):
        np.testing.assert_allclose(tf(Q2 @ Q1), tf(Q2) @ tf(Q1), atol=1e-14)


@pytest.mark.parametrize("d", [2, 3])
def test_principal_values_against_eigh(d):
    rng = np.random.default_rng(30 + d)
    A = rng.normal(size=(5, 8, d, d))
    S = A + np.swapaxes(A, -1, -2)
    ref = np.linalg.eigvalsh(S)
    val, vec = voigt.principal(voigt.stress_to_voigt(S))
    np.testing.assert_allclose(val, ref, atol=1e-13)
    # directions: S n = λ n, orthonormal
    np.testing.assert_allclose(S @ vec, vec * val[..., None, :], atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(vec, -1, -2) @ vec, np.broadcast_to(np.eye(d), S.shape), atol=1e-13)
    # strain vectors (engineering shear), components on axis 0
    ev = np.moveaxis(voigt.strain_to_voigt(S), -1, 0)
    val_e, _ = voigt.principal(ev, kind="strain", axis=0)
    np.testing.assert_allclose(val_e, ref, atol=1e-13)
    with pytest.raises(ValueError):
        voigt.principal(ev, kind="nope", axis=0)
