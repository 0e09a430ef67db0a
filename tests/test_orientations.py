"""3-D rotations of Voigt stiffnesses (fe/voigt.py rotate_stiffness /
rotate_compliance, the 6 × 6 Bond matrices) and orientation samplers and
averages (fe/orientations.py) on the sc array's cubic stiffness."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.fe import orientations as ori
from skfem_granular.fe import voigt
from skfem_granular.packings.regular_arrays import stiffness

SC = stiffness("sc", 1.0)          # kgf/cm², isotropic σ0 = 1 kgf/cm², cube axes


def _full_tensor(D):
    """C_ijkl (3, 3, 3, 3) of a 6 × 6 Voigt stiffness (engineering shear strain)."""
    I, J = voigt.index_pairs(3)
    C = np.zeros((3, 3, 3, 3))
    for a in range(6):
        for b in range(6):
            for i, j in {(I[a], J[a]), (J[a], I[a])}:
                for k, m in {(I[b], J[b]), (J[b], I[b])}:
                    C[i, j, k, m] = D[a, b]
    return C


def _spd(rng):
    A = rng.normal(size=(6, 6))
    return A @ A.T + 6 * np.eye(6)


def test_rotate_stiffness_is_the_tensor_rotation():
    """Tεᵀ D Tε equals C'_ijkl = Q_pi Q_qj Q_rk Q_sl C_pqrs (rows of Q the new
    axes) for a general anisotropic D, and energy is invariant."""
    rng = np.random.default_rng(0)
    D = _spd(rng)
    Q = ori.sample_orientations(5, "random", 3)
    C = _full_tensor(D)
    Cg = np.einsum("npi,nqj,nrk,nsl,pqrs->nijkl", Q, Q, Q, Q, C)
    I, J = voigt.index_pairs(3)
    Dg = voigt.rotate_stiffness(D, Q)
    assert Dg.shape == (5, 6, 6)
    assert np.abs(Cg[:, I, J][:, :, I, J] - Dg).max() <= 1e-13 * np.abs(D).max()
    # energy ½ ε_g·D_g ε_g = ½ ε_a·D ε_a with ε_a = Tε ε_g
    eg = rng.normal(size=6)
    ea = voigt.strain_transform(Q) @ eg
    np.testing.assert_allclose(np.einsum("a,nab,b->n", eg, Dg, eg), np.einsum("na,ab,nb->n", ea, D, ea),
                               rtol=1e-13)


def test_rotate_compliance_is_the_inverse():
    rng = np.random.default_rng(1)
    D = _spd(rng)
    Q = ori.sample_orientations(4, "random", 5)
    Sg = voigt.rotate_compliance(np.linalg.inv(D), Q)
    np.testing.assert_allclose(Sg @ voigt.rotate_stiffness(D, Q), np.broadcast_to(np.eye(6), (4, 6, 6)),
                               atol=1e-12)
    with pytest.raises(ValueError, match="D_axes"):
        voigt.rotate_stiffness(np.eye(3), Q)
    with pytest.raises(ValueError, match="S_axes"):
        voigt.rotate_compliance(np.eye(3), Q)


def test_sc_stiffness_is_cubic_and_invariant_under_the_cube_group():
    """The 24 rotations of O leave the cubic sc stiffness unchanged (and a
    general rotation does not)."""
    C11, _, C44 = ori.cubic_constants(SC)
    assert C11 > 0 and C44 > 0
    O = ori.cube_group()
    assert O.shape == (24, 3, 3)
    assert np.abs(voigt.rotate_stiffness(SC, O) - SC).max() <= 1e-14 * np.abs(SC).max() * 24
    R = ori.sample_orientations(1, "random", 0)
    assert np.abs(voigt.rotate_stiffness(SC, R)[0] - SC).max() > 1e-3 * np.abs(SC).max()
    with pytest.raises(ValueError, match="cubic"):
        ori.cubic_constants(voigt.rotate_stiffness(SC, R)[0])


def test_icosahedral_average_is_isotropic_between_the_bounds():
    """The Voigt and Reuss averages over the 60 rotations of I are isotropic
    to 1e-12 with K = (C11 + 2C12)/3, G_V = (C11 − C12 + 3C44)/5 and
    G_R = 5(C11 − C12)C44/(4C44 + 3(C11 − C12)); G_R ≤ G_V, both between
    the single array's extremes C44 and (C11 − C12)/2."""
    I = ori.icosahedral_group()
    assert I.shape == (60, 3, 3)
    V, R = ori.voigt_average(SC, I), ori.reuss_average(SC, I)
    assert ori.anisotropy(V) <= 1e-12 and ori.anisotropy(R) <= 1e-12
    assert ori.anisotropy(SC) > 1e-2
    b = ori.cubic_bounds(SC)
    KV, GV = ori.isotropic_moduli(V)
    KR, GR = ori.isotropic_moduli(R)
    assert KV == pytest.approx(b["K"], rel=1e-13) and KR == pytest.approx(b["K"], rel=1e-13)
    assert GV == pytest.approx(b["G_voigt"], rel=1e-13) and GR == pytest.approx(b["G_reuss"], rel=1e-13)
    C11, C12, C44 = ori.cubic_constants(SC)
    lo, hi = sorted((C44, (C11 - C12) / 2))
    assert lo < GR < GV < hi
    # the isotropic tensor of these moduli is the average itself
    np.testing.assert_allclose(V, ori.stiffness_of_moduli(KV, GV), atol=1e-12 * np.abs(V).max())


def test_isotropic_average_of_the_cube_group_is_not_isotropic():
    """The cube group average is the stiffness itself (anisotropic): the
    isotropy of I is not an artefact of averaging over any group."""
    assert ori.anisotropy(ori.voigt_average(SC, ori.cube_group())) == pytest.approx(ori.anisotropy(SC), rel=1e-12)


def test_isotropic_moduli_of_an_isotropic_stiffness():
    D = ori.stiffness_of_moduli(1234.5, 678.9)
    K, G = ori.isotropic_moduli(D)
    assert K == pytest.approx(1234.5, rel=1e-15) and G == pytest.approx(678.9, rel=1e-15)
    assert ori.anisotropy(D) <= 1e-15
    # and rotating it changes nothing
    Q = ori.sample_orientations(3, "random", 2)
    assert np.abs(voigt.rotate_stiffness(D, Q) - D).max() <= 1e-12 * np.abs(D).max()


def test_haar_average_converges_as_one_over_sqrt_n():
    """The anisotropy of the Voigt average of n Haar rotations (RMS over 24
    seeds) falls as n^(-1/2): fitted exponent within 0.1 of −1/2 over
    n = 30 … 7680, and √n × RMS stays within a factor 1.5."""
    ns = np.array([30, 120, 480, 1920, 7680])
    rms = np.array([np.sqrt(np.mean([ori.anisotropy(ori.voigt_average(SC, ori.sample_orientations(int(n), "random", s))) ** 2
                                     for s in range(24)])) for n in ns])
    slope = np.polyfit(np.log(ns), np.log(rms), 1)[0]
    assert abs(slope + 0.5) < 0.1, slope
    c = rms * np.sqrt(ns)
    assert c.max() / c.min() < 1.5, c


def test_haar_draws_are_uniform():
    """Mean of Q over Haar draws tends to 0 (no preferred orientation), the
    draws are proper rotations, and a seed reproduces them."""
    Q = ori.sample_orientations(4000, "random", 11)
    np.testing.assert_allclose(Q @ np.swapaxes(Q, 1, 2), np.broadcast_to(np.eye(3), Q.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(Q), 1.0, atol=1e-12)
    assert np.abs(Q.mean(axis=0)).max() < 5 / np.sqrt(4000)
    np.testing.assert_array_equal(Q, ori.sample_orientations(4000, "random", 11))
    assert not np.array_equal(Q, ori.sample_orientations(4000, "random", 12))


@pytest.mark.parametrize("n", [60, 180, 64, 7])
def test_icosahedral_sampler_counts(n):
    """Every rotation of I ⌊n/60⌋ or ⌈n/60⌉ times (exactly n/60 when 60 | n),
    each one a member of I; isotropic averages exactly when 60 | n."""
    Q = ori.sample_orientations(n, "icosahedral", 4)
    I = ori.icosahedral_group()
    match = np.abs(Q[:, None] - I[None]).max(axis=(2, 3)) < 1e-12
    assert np.all(match.sum(axis=1) == 1)
    counts = match.sum(axis=0)
    assert counts.sum() == n and counts.max() - counts.min() <= (0 if n % 60 == 0 else 1)
    assert counts.min() == n // 60
    a = ori.anisotropy(ori.voigt_average(SC, Q))
    if n % 60 == 0:
        assert a <= 1e-12
    else:
        assert a > 1e-6
    # shuffled: a different seed gives another order of the same multiset
    Q2 = ori.sample_orientations(n, "icosahedral", 5)
    if n % 60 == 0:
        assert not np.array_equal(Q, Q2)
        np.testing.assert_allclose(ori.voigt_average(SC, Q2), ori.voigt_average(SC, Q), atol=1e-10)


def test_rotation_convention_is_the_transpose_of_scipy():
    """Q's rows are the array axes in global components: for scipy's R
    (R e_k = axis k in the global frame) Q = Rᵀ, and Q's first row is R e_1."""
    r = Rotation.from_euler("z", 30, degrees=True)
    Q = np.swapaxes(r.as_matrix(), -1, -2)
    np.testing.assert_allclose(Q[0], r.apply([1.0, 0, 0]), atol=1e-15)
    # the 3-D Q of a rotation about z is the 2-D rotation_2d in its xy block
    np.testing.assert_allclose(Q[:2, :2], voigt.rotation_2d(30.0), atol=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=0), "n"), (dict(n=2.5), "n"), (dict(n=3, orientations="cubic"), "orientations"),
    (dict(n=3, seed=-1), "seed"), (dict(n=3, seed=True), "seed")])
def test_sampler_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ori.sample_orientations(**kwargs)
