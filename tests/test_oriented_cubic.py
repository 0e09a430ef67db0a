"""The linear-elastic "oriented cubic" 3-D check: boxes of hex20 elements,
each carrying the sc array's cubic stiffness rotated by its cell's Q, through
the existing Solver (uniform tractions) and the same assembly with affine
displacements on the whole boundary.  Rigorous bounds (Hill 1952, valid for
the discrete problem with 2 × 2 × 2 points too):
G_Reuss ≤ G_traction ≤ G_affine ≤ G_Voigt of the box's own orientation
average; K is exact (a cubic array is isotropic in bulk)."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from skfem_granular.fe import orientations as ori
from skfem_granular.fe import voigt
from skfem_granular.fe.assembly import Assembler, uniform_strain_displacement
from skfem_granular.fe.cells import AnisotropicElasticCell, LinearElasticCell, isotropic_stiffness, oriented_stiffness
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.packings.regular_arrays import stiffness

SC = stiffness("sc", 1.0)              # kgf/cm², the sc array at σ0 = 1 kgf/cm²
BOUNDS = ori.cubic_bounds(SC)
SHEARS = (3, 4, 5)                     # yz, xz, xy


def _box(cells, orientations, seed=0, subdivide=1):
    mm = build_mesh_3d(random_medium_3d(cells, seed=seed, orientations=orientations), L=1.0,
                       subdivide=subdivide)
    b = mm.basis()
    cell = AnisotropicElasticCell(oriented_stiffness(SC, mm.rotations), b.nelems, b.X.shape[1])
    return mm, b, cell


def _traction_shear_moduli(b, cell):
    """τ/γ of the box mean strain under each unit shear stress (Solver)."""
    s = Solver(b, cell, L=1.0)
    G = []
    for a in SHEARS:
        sig = np.zeros(6)
        sig[a] = 1.0
        rec = s.solve_step(sig)
        assert rec["iterations"] == 1        # linear: one Newton iteration
        s.commit()
        G.append(1.0 / s.mean_strain()[a])
    return np.array(G), s


def _affine_shear_moduli(b, cell):
    """σ̄/γ under u = ε̄·x on every boundary DOF (same assembly)."""
    asm = Assembler(b)
    D = cell.integrate(np.zeros((6,) + b.dx.shape))[1]
    cell.revert()
    K = asm.stiffness(D).tocsr()
    fixed = b.get_dofs().all()
    free = np.setdiff1d(np.arange(b.N), fixed)
    G = []
    for a in SHEARS:
        e = np.zeros(6)
        e[a] = 1e-3
        u = uniform_strain_displacement(b, e)
        u[free] = 0.0
        u[free] = spla.spsolve(K[free][:, free].tocsc(), -(K[free] @ u))
        sig = np.einsum("abeq,beq->aeq", D, asm.strain(u))
        G.append(asm.average(sig)[a] / e[a])
    return np.array(G)


def _own_bounds(Q):
    """Reuss lower and Voigt upper bounds of the shear moduli of the box's own
    orientation distribution: 1/⟨S⟩_aa and ⟨D⟩_aa."""
    V = ori.voigt_average(SC, Q)
    S = np.linalg.inv(ori.reuss_average(SC, Q))
    idx = np.array(SHEARS)
    return 1.0 / S[idx, idx], V[idx, idx]


def test_icosahedral_60_cell_box_between_reuss_and_voigt():
    """[5, 4, 3] = 60 cells, every rotation of I once: the box's average is
    isotropic, and the traction and affine apparent shear moduli lie between
    the isotropic Reuss and Voigt bounds of the sc cubic stiffness, ordered
    G_R ≤ G_t ≤ G_u ≤ G_V (strictly inside: the box is heterogeneous)."""
    mm, b, cell = _box((5, 4, 3), "icosahedral", seed=0)
    lo, hi = _own_bounds(mm.rotations)
    np.testing.assert_allclose(lo, BOUNDS["G_reuss"], rtol=1e-12)
    np.testing.assert_allclose(hi, BOUNDS["G_voigt"], rtol=1e-12)
    Gt, _ = _traction_shear_moduli(b, cell)
    Gu = _affine_shear_moduli(b, cell)
    assert np.all(BOUNDS["G_reuss"] < Gt) and np.all(Gt < Gu) and np.all(Gu < BOUNDS["G_voigt"]), (Gt, Gu)


@pytest.mark.parametrize("orientations", ["icosahedral", "random"])
def test_4x4x4_box_between_its_own_bounds(orientations):
    """4³ = 64 cells (icosahedral: 4 rotations twice; random: Haar draws):
    G_R ≤ G_t ≤ G_u ≤ G_V with the bounds of the box's own distribution; the
    icosahedral box also lies inside the isotropic bounds, within 3e-4 of
    the Hill mean."""
    mm, b, cell = _box((4, 4, 4), orientations, seed=0)
    lo, hi = _own_bounds(mm.rotations)
    Gt, _ = _traction_shear_moduli(b, cell)
    Gu = _affine_shear_moduli(b, cell)
    assert np.all(lo < Gt) and np.all(Gt < Gu) and np.all(Gu < hi), (lo, Gt, Gu, hi)
    if orientations == "icosahedral":
        assert np.all(BOUNDS["G_reuss"] < Gt) and np.all(Gt < BOUNDS["G_voigt"])
        assert np.abs(Gt / BOUNDS["G_hill"] - 1).max() < 3e-4


@pytest.mark.parametrize("orientations", ["icosahedral", "random"])
def test_bulk_modulus_is_exact(orientations):
    """Isotropic stress −p I: the strain is −p/(3K) I at every point (K of
    the cubic array, whatever the rotation) and the box's K is exact."""
    _, b, cell = _box((3, 2, 2), orientations, seed=3)
    s = Solver(b, cell, L=1.0)
    p = 1.7
    s.solve_step(-p * voigt.kronecker(3))
    s.commit()
    e = cell.fields()["strain"]
    want = -p / (3 * BOUNDS["K"]) * voigt.kronecker(3)
    assert np.abs(e - want[:, None, None]).max() <= 1e-10 * abs(want[0])
    K = -p / (3 * s.mean_strain()[0])
    assert K == pytest.approx(BOUNDS["K"], rel=1e-10)


def test_set_isotropic_is_the_solved_state():
    """set_isotropic commits ε = −σ0/(3K) I at every point, and Solver's
    u = ε·x is in equilibrium with the isotropic traction (zero residual)."""
    _, b, cell = _box((2, 2, 2), "random", seed=4)
    s = Solver(b, cell, L=1.0)
    u = s.set_isotropic(2.0)
    assert cell.initial_strain == pytest.approx(-2.0 / (3 * BOUNDS["K"]), rel=1e-13)
    rec = s.solve_step(-2.0 * voigt.kronecker(3), u0=u)
    assert rec["residuals"][0] < 1e-12                       # ‖r‖/‖f‖ of u = ε·x itself
    assert np.abs(rec["u"] - u).max() <= 1e-10 * np.abs(u).max()


def test_isotropic_stiffness_reproduces_linear_elastic_cell():
    """AnisotropicElasticCell with an isotropic D is LinearElasticCell
    (same tangent, same stress, same isotropic start), rotated or not."""
    E, nu = 850.0, 0.27
    D = isotropic_stiffness(E, nu, 3)
    Q = ori.sample_orientations(6, "random", 9)
    a = AnisotropicElasticCell(oriented_stiffness(D, Q), 6, 8)
    ref = LinearElasticCell(E, nu, 6, 8, 3)
    eps = np.random.default_rng(0).normal(size=(6, 6, 8))
    sa, Da = a.integrate(eps)
    sr, Dr = ref.integrate(eps)
    np.testing.assert_allclose(sa, sr, rtol=1e-12, atol=1e-12 * np.abs(sr).max())
    np.testing.assert_allclose(Da, Dr, atol=1e-12 * E)
    e = ref.set_isotropic(1.5)
    np.testing.assert_allclose(a.set_isotropic(1.5), e, rtol=1e-12, atol=1e-12 * np.abs(e).max())


def test_anisotropic_cell_state_discipline_and_validation():
    cell = AnisotropicElasticCell(SC, 2, 8)
    with pytest.raises(RuntimeError):
        cell.commit()
    eps = np.full((6, 2, 8), 1e-4)
    cell.integrate(eps)
    cell.revert()
    np.testing.assert_array_equal(cell.fields()["strain"], 0.0)
    cell.integrate(eps)
    cell.commit()
    np.testing.assert_allclose(cell.fields()["stress"][:, 0, 0], SC @ eps[:, 0, 0])
    with pytest.raises(ValueError, match="strain must have shape"):
        cell.integrate(np.zeros((6, 2, 4)))
    with pytest.raises(ValueError, match="symmetric"):
        AnisotropicElasticCell(SC + np.triu(np.ones((6, 6)), 1), 1, 1)
    with pytest.raises(ValueError, match="positive definite"):
        AnisotropicElasticCell(-SC, 1, 1)
    with pytest.raises(ValueError, match="broadcast"):
        AnisotropicElasticCell(np.broadcast_to(SC[:, :, None], (6, 6, 3)), 2, 8)
    with pytest.raises(ValueError, match="sigma0"):
        cell.set_isotropic(-1.0)
    # an orthotropic D gives a non-uniform strain under isotropic stress if rotated
    D = np.diag([3000.0, 2000.0, 1000.0, 900.0, 800.0, 700.0])
    c2 = AnisotropicElasticCell(oriented_stiffness(D, ori.sample_orientations(2, "random", 1)), 2, 8)
    with pytest.raises(ValueError, match="same strain"):
        c2.set_isotropic(1.0)
