"""The 3-D sc-array cell (fe/cells/sc_array_3d.py): the virgin tangent is the
sc stiffness of report §5.1 (Eqs. 18–21) rotated; plane shear is the 2-D
element's series of two contacts; the consistent tangent is the derivative
of the stress at stick, partial slip, gross slip and with an open contact;
simple shear fails at τ = fσ0 at the threshold strain of Eq. B4; the state
discipline of the cell protocol; isotropic compression through the Solver on
hex20 gives the Hertz (cubic) bulk response."""
import numpy as np
import pytest
import skfem as fe
from scipy.spatial.transform import Rotation

from skfem_granular.contact import hertz
from skfem_granular.fe import voigt
from skfem_granular.fe.cells import ArrayElementMaterial, ArrayElementMaterial3D, Cell
from skfem_granular.fe.newton import Solver
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra

MAT = QUARTZ_1964
#: regular_arrays orders Voigt components (11, 22, 33, 12, 13, 23); the FE (23, 13, 12)
RA_TO_FE = [0, 1, 2, 5, 4, 3]
GT = float(ra.threshold_strain("sc", 1.0, MAT))          # γ_t at σ0 = 1 kgf/cm²


def _rot(n, seed):
    return Rotation.random(n, random_state=seed).as_matrix()


def _axes_strain(cell, ea):
    """Global FE strain (6, n_el, n_qp) whose components in every element's
    axes are ea (6,): ε = Tε⁻¹ ε_axes."""
    Te = voigt.strain_transform(cell.rotations)
    eg = np.linalg.solve(Te, np.broadcast_to(np.asarray(ea, float)[:, None], (cell.n_el, 6, 1)))[..., 0]
    return np.repeat(eg.T[:, :, None], cell.n_qp, axis=2)


def _run(cell, axes_strains):
    for ea in axes_strains:
        cell.integrate(_axes_strain(cell, ea))
        cell.commit()


def _iso(cell, sigma0=1.0):
    e0 = -cell.set_isotropic(sigma0)[0, 0, 0]          # compression of every axis (> 0)
    return np.array([-e0, -e0, -e0, 0, 0, 0])


def test_protocol_and_virgin_tangent_is_the_rotated_sc_stiffness():
    Q = _rot(3, 1)
    cell = ArrayElementMaterial3D(Q, 2, material=MAT, radius=0.37)
    assert isinstance(cell, Cell) and cell.n_voigt == 6
    sigma0 = 0.7
    e = cell.set_isotropic(sigma0)
    sig, D = cell.integrate(e)
    np.testing.assert_allclose(sig, -sigma0 * voigt.kronecker(3)[:, None, None] + 0 * sig, atol=1e-13)
    S = ra.stiffness("sc", sigma0, MAT)[np.ix_(RA_TO_FE, RA_TO_FE)]
    Te = voigt.strain_transform(Q)
    for el in range(3):
        Dg = Te[el].T @ S @ Te[el]
        for q in range(2):
            assert np.abs(D[:, :, el, q] - Dg).max() <= 1e-10 * np.abs(Dg).max()
    # anisotropic stresses: the sc moduli of (σ11, σ22, σ33) along the axes (Eq. 21)
    cell = ArrayElementMaterial3D(np.eye(3), 1, material=MAT)
    ea = _iso(cell)
    s = np.array([0.6, 1.3, 2.2])
    ea[:3] = -hertz.approach(4 * s, MAT, 1.0) / 2.0
    cell.integrate(_axes_strain(cell, ea))
    cell.commit()
    sig, D = cell.integrate(_axes_strain(cell, ea))         # the tangent at that state
    np.testing.assert_allclose(-sig[:3, 0, 0], s, rtol=1e-12)
    S = ra.stiffness("sc", s, MAT)[np.ix_(RA_TO_FE, RA_TO_FE)]
    assert np.abs(D[:, :, 0, 0] - S).max() <= 1e-10 * np.abs(S).max()


def test_plane_shear_is_the_2d_series_of_two_contacts():
    """γ13 = γ23 = 0: contact 3 carries no shear, σ13 = σ23 = 0, and σ11, σ22,
    σ12 and their tangent are the 2-D element's (contacts A, B at the same
    N's, whatever ε33) along a cyclic path with partial slip and reloading."""
    path = []
    for k, g in enumerate([0.3, 0.6, -0.2, -0.5, 0.1, 0.7, 0.4]):
        path.append((1 + 0.1 * np.sin(k), 1 - 0.15 * np.cos(k), g * GT))
    c2 = ArrayElementMaterial([0.0], 1, material=MAT)
    e2 = c2.set_isotropic(1.0)[:, 0, 0]
    cells = [ArrayElementMaterial3D(np.eye(3), 1, material=MAT) for _ in range(2)]
    ea0 = [_iso(c) for c in cells]
    for a, b, g in path:
        s2, D2 = c2.integrate(np.array([a * e2[0], b * e2[1], g])[:, None, None])
        c2.commit()
        for c, e0, e33 in zip(cells, ea0, (0.8, 1.7)):
            ea = np.array([a * e0[0], b * e0[1], e33 * e0[2], 0.0, 0.0, g])
            s3, D3 = c.integrate(_axes_strain(c, ea))
            c.commit()
            i3 = [0, 1, 5]
            scale = np.abs(s2).max()
            assert np.abs(s3[i3, 0, 0] - s2[:, 0, 0]).max() <= 1e-10 * scale
            assert np.abs(s3[[3, 4], 0, 0]).max() <= 1e-12 * scale
            Dsc = np.abs(D2).max()
            assert np.abs(D3[np.ix_(i3, i3)][:, :, 0, 0] - D2[:, :, 0, 0]).max() <= 1e-10 * Dsc
            assert not c.fields()["slip"].any()
    # σ12 does not depend on ε33 (to round-off)
    assert np.ptp([c.fields()["stress"][5, 0, 0] for c in cells]) <= 1e-13


def _states():
    """Committed axis-strain histories and the evaluation point: (name, path, ε_axes)."""
    cell = ArrayElementMaterial3D(np.eye(3), 1, material=MAT)
    e0 = _iso(cell)
    d = lambda *v: e0 + np.array(v)                                   # noqa: E731
    h = GT
    return [
        ("stick", [d(0, 0, 0, 0.2 * h, -0.1 * h, 0.15 * h)], d(1e-6, -2e-6, 1.5e-6, 0.21 * h, -0.12 * h, 0.14 * h)),
        ("partial slip", [d(0, 0, 0, 0.3 * h, 0.5 * h, -0.6 * h), d(0, 0, 0, -0.4 * h, 0.1 * h, 0.2 * h)],
         d(2e-6, 1e-6, -1e-6, 0.5 * h, -0.3 * h, 0.4 * h)),
        ("gross slip", [d(0, 0, 0, 0.5 * h, 0, 0)], d(1e-6, 2e-6, -1e-6, 1.6 * h, 0, 0)),
        ("gross slip, diagonal", [d(0, 0, 0, 0.6 * h, 0.6 * h, 0)], d(-2e-6, -2e-6, -1e-6, 1.5 * h, 1.5 * h, 0)),
        ("sliding in new directions", [d(0, 0, 0, 0.7 * h, -0.5 * h, 0.6 * h)],
         d(1e-6, -2e-6, 1.5e-6, 1.8 * h, 1.8 * h, -1.8 * h)),
        ("one sliding, turned", [d(0, 0, 0, 0.7 * h, -0.5 * h, 0.6 * h)], d(1e-6, -2e-6, 1.5e-6, 1.4 * h, 0.6 * h, -1.2 * h)),
        ("open contact", [d(0, 0, 0, 0.3 * h, 0.2 * h, 0.1 * h)],
         np.array([1.01 * e0[0], 0.9 * e0[1], 1e-5, 0, 0, 0]) + np.array([0, 0, 0, 0.5 * h, 0.4 * h, -0.3 * h])),
    ]


@pytest.mark.parametrize("name,path,ea", _states(), ids=[s[0] for s in _states()])
def test_tangent_is_the_derivative_of_the_stress(name, path, ea):
    """D = ∂σ/∂ε by central differences (relative 1e-6), rotated arrays,
    from committed histories; the state is the one named."""
    cell = ArrayElementMaterial3D(_rot(2, 5), 1, material=MAT)
    _iso(cell)
    _run(cell, path)
    eps = _axes_strain(cell, ea)
    sig, D = cell.integrate(eps)
    fl = cell.fields("trial")
    if name == "stick":
        assert not fl["slip"].any() and not fl["open"].any()
    elif name == "partial slip":
        assert not fl["slip"].any() and cell.history("trial")["groups_max"] > 2
    elif name.startswith(("gross", "sliding", "one sliding")):
        assert fl["slip"].any(axis=0).all() and not fl["open"].any()
    else:
        assert fl["open"][2].all() and not fl["open"][:2].any()
        np.testing.assert_array_equal(fl["stress_axes"][[2, 3, 4]], 0.0)
        assert np.abs(fl["stress_axes"][5]).min() > 0
    h = 1e-6 * GT
    Dfd = np.zeros_like(D)
    for b in range(6):
        ep = eps.copy()
        ep[b] += h
        em = eps.copy()
        em[b] -= h
        Dfd[:, b] = (cell.integrate(ep)[0] - cell.integrate(em)[0]) / (2 * h)
    scale = np.abs(D).max()
    assert np.abs(D - Dfd).max() <= 1e-6 * scale, np.abs(D - Dfd).max() / scale


@pytest.mark.parametrize("plane", [3, 4, 5])
def test_simple_shear_strength_and_threshold_strain(plane):
    """Simple shear γ_ij at constant σ0 (one load step from the isotropic
    state, exact at constant N): τ = Mindlin's curve (Eq. B2,
    regular_arrays.sc_shear_strain), sliding at the threshold strain
    (Eq. B4, regular_arrays.threshold_strain) to 1e-8, τ_f = fσ0 after."""
    sigma0 = 1.3
    gt = float(ra.threshold_strain("sc", sigma0, MAT))
    cell = ArrayElementMaterial3D(np.eye(3), 1, material=MAT, radius=2.0)
    ea0 = _iso(cell, sigma0)

    def shear(g):
        ea = ea0.copy()
        ea[plane] = g
        s = cell.integrate(_axes_strain(cell, ea))[0][:, 0, 0]
        slip = cell.fields("trial")["slip"][:, 0, 0].any()
        cell.revert()
        return s, slip

    for t in (0.1, 0.3, 0.45, 0.499):
        g = float(ra.sc_shear_strain(t * sigma0, sigma0, MAT))
        s, slip = shear(g)
        assert not slip
        assert abs(s[plane] - t * sigma0) <= 1e-10 * sigma0
        assert np.abs(np.delete(s, plane)[3:]).max() <= 1e-12 * sigma0
    lo, hi = 0.9 * gt, 1.1 * gt
    assert not shear(lo)[1] and shear(hi)[1]
    while hi - lo > 1e-12 * gt:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if shear(mid)[1] else (mid, hi)
    assert abs(lo / gt - 1) <= 1e-8
    for g in (1.0001 * gt, 3 * gt):
        s, slip = shear(g)
        assert slip and abs(s[plane] - MAT.friction * sigma0) <= 1e-12 * sigma0


def test_diagonal_shear_slides_the_loaded_contact_along_its_force():
    """γ12 = γ13 = γ: contact 1 carries T1 = A(τ, τ) (|T1| = √2Aτ), contacts 2
    and 3 one component each, so 2Rγ = δ_M(√2Aτ)/√2 + δ_M(Aτ) with Mindlin's
    δ_M (virgin radial legs); contact 1 slides first, at τ = fσ0/√2, and then
    holds τ12 = τ13 = fσ0/√2 while the other two stick."""
    sigma0, R = 1.0, 1.0
    A = 4 * R * R
    f = MAT.friction
    N = A * sigma0
    a = float(hertz.contact_radius(N, MAT, R))
    dmax = 3 * (2 - MAT.nu) * f * N / (8 * MAT.G * a)

    def dM(T):
        return dmax * (1 - (1 - T / (f * N)) ** (2 / 3))

    cell = ArrayElementMaterial3D(np.eye(3), 1, material=MAT, radius=R)
    ea0 = _iso(cell, sigma0)
    for t in (0.1, 0.3, 0.35):
        g = (dM(np.sqrt(2) * A * t) / np.sqrt(2) + dM(A * t)) / (2 * R)
        ea = ea0.copy()
        ea[[4, 5]] = g
        s = cell.integrate(_axes_strain(cell, ea))[0][:, 0, 0]
        cell.revert()
        np.testing.assert_allclose(s[[4, 5]], t, rtol=1e-10)
        assert abs(s[3]) <= 1e-12
    ea = ea0.copy()
    ea[[4, 5]] = 2 * GT
    s = cell.integrate(_axes_strain(cell, ea))[0][:, 0, 0]
    fl = cell.fields("trial")
    np.testing.assert_array_equal(fl["slip"][:, 0, 0], [True, False, False])
    np.testing.assert_allclose(s[[4, 5]], f * sigma0 / np.sqrt(2), rtol=1e-12)
    np.testing.assert_allclose(np.hypot(*fl["T"][0, :, 0, 0]), f * N, rtol=1e-12)


def test_commit_revert_and_fields():
    cell = ArrayElementMaterial3D(_rot(2, 9), 3, material=MAT)
    ea0 = _iso(cell)
    ea = ea0 + np.array([0, 0, 0, 0.7 * GT, -0.5 * GT, 0.6 * GT])
    with pytest.raises(RuntimeError):
        cell.commit()
    with pytest.raises(RuntimeError, match="no trial state"):
        cell.stress_error()
    cell.integrate(_axes_strain(cell, ea))
    # every point solved exactly, no contact on its cap: no stress error
    # (the Newton solver's residual floor, fe.newton.FLOOR_MAX, is 0)
    assert cell.last_backward == 0 and np.all(cell.stress_error() == 0.0)
    cell.commit()
    before = cell.fields()
    hist = cell.history()
    for g in (np.array([0, 0, 0, 0.3, -0.2, 0.1]), np.array([0, 0, 0, 0, 0, 2.5])):
        cell.integrate(_axes_strain(cell, ea0 + g * GT))
        assert cell.history("trial")["groups_max"] >= 1
        cell.revert()
    after = cell.fields()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])
    assert cell.history() == hist
    # a trial replaced by a second integrate, then committed: as if only the second
    s1 = cell.integrate(_axes_strain(cell, ea0 + np.array([0, 0, 0, 2 * GT, 0, 0])))[0]
    s2 = cell.integrate(_axes_strain(cell, ea))[0]
    np.testing.assert_allclose(s2, before["stress"], rtol=0, atol=1e-12)
    assert not np.allclose(s1, s2)
    fl = cell.fields()
    assert fl["strain"].shape == fl["stress"].shape == (6, 2, 3)
    assert fl["N"].shape == fl["slip"].shape == fl["open"].shape == (3, 2, 3)
    assert fl["T"].shape == fl["delta"].shape == (3, 2, 2, 3)
    # global stress = Tεᵀ σ_axes; N_i = 4R²σ_ii; T_1 = 4R²(σ12, σ13)
    Te = voigt.strain_transform(cell.rotations)
    np.testing.assert_allclose(fl["stress"], np.einsum("eji,jeq->ieq", Te, fl["stress_axes"]), atol=1e-14)
    np.testing.assert_allclose(fl["N"], -4 * fl["stress_axes"][:3], rtol=1e-14)
    np.testing.assert_allclose(fl["T"][0], 4 * fl["stress_axes"][[5, 4]], rtol=1e-14)


def test_bad_input():
    with pytest.raises(ValueError, match="rotations"):
        ArrayElementMaterial3D(np.ones((2, 3, 3)), 1)
    with pytest.raises(ValueError, match="rotations"):
        ArrayElementMaterial3D(-np.eye(3)[None], 1)
    with pytest.raises(ValueError, match="rotations"):
        ArrayElementMaterial3D(np.eye(2)[None], 1)
    with pytest.raises(ValueError, match="n_qp"):
        ArrayElementMaterial3D(np.eye(3)[None], 0)
    with pytest.raises(ValueError, match="substeps"):
        ArrayElementMaterial3D(np.eye(3)[None], 1, law_options={"substeps": 0})
    cell = ArrayElementMaterial3D(np.eye(3)[None], 1)
    with pytest.raises(RuntimeError):
        cell.integrate(np.zeros((6, 1, 1)))
    with pytest.raises(ValueError, match="sigma0"):
        cell.set_isotropic(-1.0)
    cell.set_isotropic(1.0)
    with pytest.raises(ValueError, match="shape"):
        cell.integrate(np.zeros((3, 1, 1)))


def test_isotropic_compression_through_the_solver_on_hex20():
    """hex20, 2 × 2 × 2 elements of randomly rotated arrays: an isotropic
    stress σ1 after the isotropic start σ0 gives the uniform Hertz strain
    ε = −α(4R²σ1)/(2R) everywhere (σ = −σ1 I in every rotated array: no
    shear, the cubic bulk response)."""
    x = np.linspace(0.0, 1.0, 3)
    b = fe.Basis(fe.MeshHex.init_tensor(x, x, x), fe.ElementVector(fe.ElementHexS2()), intorder=3)
    cell = ArrayElementMaterial3D(_rot(b.nelems, 3), b.X.shape[1], material=MAT)
    s = Solver(b, cell, L=1.0)
    s.set_isotropic(1.0)
    for s1 in (1.5, 3.0):
        s.solve_step(-s1 * voigt.kronecker(3))
        s.commit()
        e1 = -float(hertz.approach(4 * s1, MAT, 1.0)) / 2.0
        fl = cell.fields()
        err = np.abs(fl["strain"] - e1 * voigt.kronecker(3)[:, None, None]).max()
        assert err <= 1e-9 * abs(e1), err / abs(e1)
        np.testing.assert_allclose(fl["stress"], -s1 * voigt.kronecker(3)[:, None, None] + 0 * fl["stress"],
                                   atol=1e-8 * s1)



def test_compiled_backend_equals_the_numpy_reference_on_a_mixed_path():
    """The default backend (the compiled plane kernel) and the numpy law give
    the same stresses, to 1e-9 of their scale, along a path of mixed shears
    with partial slip, reloading and normal changes on rotated cells (both
    integrate the same law).  Tangents to 1e-7 of their scale: measured,
    they agree to ≤ 1.5e-12 at seven of the eight steps and to 2.3e-9 at one
    (also with merges off, so not the bounded history; no contact slides
    there) — the cause of that one is not pinned down, and the bound is
    the accuracy the tangent needs (the cell's tangent is checked against
    central differences to 1e-6)."""
    Q = _rot(4, 7)
    cells = [ArrayElementMaterial3D(Q, 2, material=MAT, law_options={"backend": b}) for b in ("kernel", "numpy")]
    e0 = [_iso(c) for c in cells][0]
    rng = np.random.default_rng(3)
    e = e0.copy()
    for k in range(8):
        e = e0 + np.r_[0.02 * e0[:3] * rng.uniform(-1, 1, 3), 0.35 * GT * rng.uniform(-1, 1, 3)]
        out = [c.integrate(_axes_strain(c, e)) for c in cells]
        for c in cells:
            c.commit()
        (s1, D1), (s2, D2) = out
        assert np.abs(s1 - s2).max() <= 1e-9 * np.abs(s2).max(), k
        assert np.abs(D1 - D2).max() <= 1e-7 * np.abs(D2).max(), k
