"""linear_solver = "amg" (fe.amg_solve): smoothed-aggregation AMG of the
symmetric part with the rigid-body modes preconditioning BiCGSTAB, the
hierarchy reused across tangents; its V-cycle preconditioner is pyamg's
bit for bit, with fewer fine-level products.  The rigid-body modes are the null space of
the unsupported elastic stiffness; AMG solutions equal SuperLU's to the
requested tolerance in 2-D (quad8) and 3-D (hex20); the iteration count does
not grow with the mesh; a non-symmetric tangent converges on the symmetric
part's hierarchy; after a direct fallback the LU of that tangent
preconditions the next ones; a whole Newton path with "amg" equals the
direct one."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem as fe

from skfem_granular.app.run import run_scene
from skfem_granular.fe import linear_solve
from skfem_granular.fe.amg_solve import AMGSolver, rigid_body_modes, v_cycle_preconditioner
from skfem_granular.fe.assembly import Assembler, dof_components, support_dofs
from skfem_granular.fe.cells import LinearElasticCell
from skfem_granular.fe.linear_solve import LinearSolver, _NestedDissectionSuperLU
from skfem_granular.key_types import SceneError
from skfem_granular.scene.schema import load_scene

E, NU = 850.0, 0.27            # kgf/cm²


def _basis(dim, n):
    x = np.linspace(0.0, 1.0, n + 1)
    if dim == 3:
        return fe.Basis(fe.MeshHex.init_tensor(x, x, x), fe.ElementVector(fe.ElementHexS2()), intorder=3)
    return fe.Basis(fe.MeshQuad.init_tensor(x, x), fe.ElementVector(fe.ElementQuadS2()), intorder=3)


def _problem(dim, n, E_field=None):
    """The supported elastic stiffness K_ff (kgf/cm) of an n^d box, its
    free DOFs' coordinates and components; E_field (nel,) scales E."""
    b = _basis(dim, n)
    Ee = E if E_field is None else E * np.asarray(E_field)[:, None]
    cell = LinearElasticCell(Ee, NU, b.nelems, b.X.shape[1], dim)
    asm = Assembler(b)
    free = np.setdiff1d(np.arange(b.N), support_dofs(b, 1.0))
    D = cell.integrate(np.zeros((asm.n_voigt,) + b.dx.shape))[1]
    return asm, b, free, D


def _stiffness(asm, free, D):
    return asm.stiffness(D, free).tocsr()


def _amg(b, free):
    return LinearSolver("amg", n=free.size, coords=b.doflocs[:, free], components=dof_components(b)[free])


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_body_modes_are_the_null_space_of_the_unsupported_stiffness(dim):
    """K B = 0 (to round-off of ‖K‖‖B‖) for the d translations and
    d(d−1)/2 rotations, and B has full column rank."""
    asm, b, _, D = _problem(dim, 2)
    K = asm.stiffness(D, np.arange(b.N))
    B = rigid_body_modes(b.doflocs, dof_components(b))
    assert B.shape == (b.N, 3 if dim == 2 else 6)
    assert np.linalg.matrix_rank(B) == B.shape[1]
    scale = spla.norm(K) * np.linalg.norm(B, axis=0)
    assert np.all(np.linalg.norm(K @ B, axis=0) <= 1e-12 * scale)
    # a non-rigid field (a uniform stretch) is not in the null space
    x = b.doflocs[0] * (dof_components(b) == 0)
    assert np.linalg.norm(K @ x) > 1e-3 * spla.norm(K) * np.linalg.norm(x)


@pytest.mark.parametrize("dim, n", [(2, 12), (3, 3)])
def test_amg_equals_splu_to_the_requested_tolerance(dim, n):
    """Two columns (as the bordered solve of strain control) at rtol 1e-10:
    each residual ‖Kx − b‖ ≤ rtol‖b‖, and x equals SuperLU's solution within
    the error that residual allows (‖x − x*‖/‖x*‖ ≤ κ·rtol, κ ≤ 1e4 here)."""
    asm, b, free, D = _problem(dim, n)
    K = _stiffness(asm, free, D)
    rhs = np.random.default_rng(0).standard_normal((free.size, 2))
    ls = _amg(b, free)
    assert ls.name == "amg"
    ls.factor(K)
    x = ls.solve(rhs, rtol=1e-10)
    assert x.shape == rhs.shape
    res = np.linalg.norm(K @ x - rhs, axis=0) / np.linalg.norm(rhs, axis=0)
    assert np.all(res <= 1e-10 * (1 + 1e-6))
    ref = spla.splu(K.tocsc()).solve(rhs)
    assert np.linalg.norm(x - ref) <= 1e-6 * np.linalg.norm(ref)
    assert ls.stats["direct_fallbacks"] == 0 and ls.stats["amg_setups"] == 1
    # one column in, one column out
    assert ls.solve(rhs[:, 0], rtol=1e-10).shape == (free.size,)


@pytest.mark.parametrize("dim, sizes", [(2, (12, 32)), (3, (5, 8))])
def test_iteration_counts_do_not_grow_with_the_mesh(dim, sizes):
    """The BiCGSTAB iterations to 1e-8 on a 7× (2-D) / 3.5× (3-D) larger
    mesh stay within ±30 % of the coarse mesh's (multigrid: mesh-
    independent; a direct solve's cost grows as n^1.5 / n^2 instead)."""
    its = []
    for n in sizes:
        asm, b, free, D = _problem(dim, n)
        ls = _amg(b, free)
        ls.factor(_stiffness(asm, free, D))
        ls.solve(np.random.default_rng(1).standard_normal(free.size), rtol=1e-8)
        its.append(ls.stats["krylov_iterations"])
    assert abs(its[1] - its[0]) <= 0.3 * its[0], its


def test_the_hierarchy_is_reused_and_rebuilt_when_the_rate_grows():
    """Tangents that change a little (E up by 2 % a step, 5 steps, 2 columns)
    share one hierarchy; a tangent far from the one it was built on
    (elements 30× stiffer in a checkerboard) costs a rebuild, and its
    solution still meets the tolerance."""
    asm, b, free, D = _problem(2, 12)
    ls = _amg(b, free)
    rng = np.random.default_rng(2)
    for k in range(5):
        K = _stiffness(asm, free, D * 1.02 ** k)
        ls.factor(K)
        rhs = rng.standard_normal((free.size, 2))
        x = ls.solve(rhs, rtol=1e-8)
        assert np.all(np.linalg.norm(K @ x - rhs, axis=0) <= 1e-8 * np.linalg.norm(rhs, axis=0) * (1 + 1e-6))
    assert ls.stats["amg_setups"] == 1 and ls.stats["solves"] == 5
    ex, ey = b.mesh.p[:, b.mesh.t].mean(axis=1)
    checker = np.where((np.floor(ex * 12) + np.floor(ey * 12)) % 2 == 0, 30.0, 1.0)
    asm2, _, _, D2 = _problem(2, 12, E_field=checker)
    K = _stiffness(asm2, free, D2)
    ls.factor(K)
    rhs = rng.standard_normal(free.size)
    x = ls.solve(rhs, rtol=1e-8)
    assert np.linalg.norm(K @ x - rhs) <= 1e-8 * np.linalg.norm(rhs) * (1 + 1e-6)
    assert ls.stats["amg_setups"] == 2 and ls.stats["direct_fallbacks"] == 0


@pytest.mark.parametrize("dim, n", [(2, 12), (3, 3)])
def test_a_non_symmetric_tangent_converges(dim, n):
    """D plus a random non-symmetric perturbation (‖K − Kᵀ‖/‖K‖ ≥ 0.03, as
    the partial-slip tangents): BiCGSTAB on K with the hierarchy of (K + Kᵀ)/2
    reaches 1e-8 without falling back to a direct solve, and equals SuperLU."""
    asm, b, free, D = _problem(dim, n)
    mu = E / (2 * (1 + NU))
    Dn = D + 0.15 * mu * np.random.default_rng(3).standard_normal(D.shape)
    K = _stiffness(asm, free, Dn)
    assert spla.norm(K - K.T) / spla.norm(K) >= 0.03
    ls = _amg(b, free)
    ls.factor(K)
    rhs = np.random.default_rng(4).standard_normal(free.size)
    x = ls.solve(rhs, rtol=1e-8)
    assert np.linalg.norm(K @ x - rhs) <= 1e-8 * np.linalg.norm(rhs) * (1 + 1e-6)
    assert ls.stats["direct_fallbacks"] == 0
    ref = spla.splu(K.tocsc()).solve(rhs)
    assert np.linalg.norm(x - ref) <= 1e-4 * np.linalg.norm(ref)


def test_a_failing_fresh_hierarchy_falls_back_to_the_direct_solve():
    """With one BiCGSTAB iteration allowed nothing converges: the tangent is
    factored by splu-nd (counted), the answer is the direct one, and that
    factorisation is what the stability monitors get (det K sign of the
    elastic, positive definite K: +1), without a second factorisation."""
    asm, b, free, D = _problem(2, 6)
    K = _stiffness(asm, free, D)
    ls = _amg(b, free)
    ls.amg.maxiter = 1
    ls.factor(K)
    rhs = np.random.default_rng(5).standard_normal(free.size)
    x = ls.solve(rhs, rtol=1e-10)
    assert ls.stats["direct_fallbacks"] == 1 and ls.stats["factorizations"] == 1
    assert np.linalg.norm(K @ x - rhs) <= 1e-10 * np.linalg.norm(rhs)
    assert ls.factor_of_current().det_sign() == 1
    assert ls.stats["factorizations"] == 1


def _skew(K, scale, seed):
    """K plus a sparse skew-symmetric part of relative size ``scale`` on K's
    pattern (the Mindlin partial-slip tangent is not symmetric)."""
    R = K.copy()
    R.data = np.random.default_rng(seed).standard_normal(R.nnz) * np.abs(K.data)
    return (K + scale * 0.5 * (R - R.T)).tocsr()


def test_after_a_fallback_the_next_tangents_are_solved_on_its_lu():
    """Near a limit load the hierarchy fails (here: one BiCGSTAB iteration
    allowed) and the tangent is factored; the next Newton tangent differs by
    a few per cent in a few elements and by a skew part: it is solved by
    BiCGSTAB on the earlier LU to the requested tolerance, with no new
    factorisation and a few iterations.  A tangent far from it (the LU fails
    within ``lu_maxiter``, the failed hierarchy is not retried) is factored,
    and its factors replace the old ones."""
    asm, b, free, D = _problem(2, 6)
    K1 = _skew(_stiffness(asm, free, D), 0.02, 8)
    nel = b.nelems
    E2 = np.ones(nel)
    E2[np.random.default_rng(7).choice(nel, 4, replace=False)] = 0.97
    asm2, _, _, D2 = _problem(2, 6, E2)
    K2 = _skew(_stiffness(asm2, free, D2), 0.02, 8)           # the same skew part, E changed
    fresh = _amg(b, free)                                      # what the hierarchy needs on K2
    fresh.factor(K2)
    fresh.solve(np.random.default_rng(5).standard_normal(free.size), rtol=1e-10)
    ls = _amg(b, free)
    ls.amg.maxiter = 1
    rhs = np.random.default_rng(5).standard_normal(free.size)
    ls.factor(K1)
    ls.solve(rhs, rtol=1e-10)
    assert ls.stats["direct_fallbacks"] == 1 and ls.stats["lu_preconditioned_solves"] == 0
    lu1 = ls.amg._direct
    ls.factor(K2)
    assert ls.amg._direct is None and ls.amg._lu is lu1
    for rtol in (1e-3, 1e-10):
        its0 = ls.stats["krylov_iterations"]
        x = ls.solve(rhs, rtol=rtol)
        assert np.linalg.norm(K2 @ x - rhs) <= rtol * np.linalg.norm(rhs) * (1 + 1e-6)
    # the point: a nearby tangent's LU is a better preconditioner than a fresh hierarchy
    assert ls.stats["krylov_iterations"] - its0 < fresh.stats["krylov_iterations"] / 2
    assert ls.stats["lu_preconditioned_solves"] == 2 and ls.stats["direct_fallbacks"] == 1
    assert ls.stats["factorizations"] == 1
    # far away: a third of the elements at a tenth of the stiffness, lu_maxiter 1
    E3 = np.where(np.arange(nel) % 3 == 0, 0.1, 1.0)
    asm3, _, _, D3 = _problem(2, 6, E3)
    K3 = _skew(_stiffness(asm3, free, D3), 0.02, 9)
    ls.amg.lu_maxiter = 1
    ls.factor(K3)
    x = ls.solve(rhs, rtol=1e-10)
    assert np.linalg.norm(K3 @ x - rhs) <= 1e-10 * np.linalg.norm(rhs)
    assert ls.stats["direct_fallbacks"] == 2 and ls.stats["factorizations"] == 2
    assert ls.amg._lu is None and ls.amg._direct is not lu1          # one LU held
    ls.factor(K2)
    assert ls.amg._lu is not lu1 and ls.amg._lu is not None


def test_the_monitors_factors_precondition_the_next_step():
    """Strain and arc-length control factor each converged tangent for the
    stability monitors: those factors are the preconditioner of the next
    step's tangents (no hierarchy iterations, no new factorisation)."""
    asm, b, free, D = _problem(3, 2)
    K1 = _stiffness(asm, free, D)
    K2 = _skew(K1, 0.01, 3)
    ls = _amg(b, free)
    ls.factor(K1)
    f = ls.factor_of_current()
    ls.factor(K2)
    assert ls.amg._lu is f
    rhs = np.random.default_rng(4).standard_normal(free.size)
    x = ls.solve(rhs, rtol=1e-8)
    assert np.linalg.norm(K2 @ x - rhs) <= 1e-8 * np.linalg.norm(rhs) * (1 + 1e-6)
    assert ls.stats["lu_preconditioned_solves"] == 1 and ls.stats["factorizations"] == 1


def test_the_stability_monitor_gets_an_exact_det_sign():
    """amg keeps no LU; asked for the factors of the current tangent it
    factors that tangent once (splu-nd): sign det K equals the sign from
    the eigenvalues of a small indefinite K (one negative eigenvalue
    direction made by shifting K by −σI with σ between the two lowest
    eigenvalues of its symmetric part), and Kᵀx = b solves on those factors."""
    asm, b, free, D = _problem(2, 4)
    K0 = _stiffness(asm, free, D)
    w = np.linalg.eigvalsh(K0.toarray())
    for shift, sign in ((0.0, 1), (0.5 * (w[0] + w[1]), -1)):
        K = (K0 - shift * sp.identity(K0.shape[0], format="csr")).tocsr()
        ls = _amg(b, free)
        ls.factor(K)
        f = ls.factor_of_current()
        assert f.det_sign() == sign == np.sign(np.prod(np.sign(np.linalg.eigvals(K.toarray()).real)))
        assert ls.factor_of_current() is f and ls.stats["factorizations"] == 1     # once per tangent
        rhs = np.random.default_rng(6).standard_normal(free.size)
        assert np.linalg.norm(K.T @ f.solve_t(rhs) - rhs) <= 1e-10 * np.linalg.norm(rhs)
        ls.factor(K * 1.01)                        # a new tangent: those factors are dropped
        assert ls.amg._direct is None


def _scene_run(solver, control):
    scene = {"medium": {"name": "medium1"},
             "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 30.0, "control": control,
                         "linear_solver": solver, "max_steps": 24},
             "output": {"plots": False}}
    s, _ = run_scene(scene)
    return s["runs"][0]


def test_a_newton_path_with_amg_equals_the_direct_one(monkeypatch):
    """Strain-controlled pure shear of medium 1 (sc arrays; contacts start
    to slide in several elements within the 24 steps: non-symmetric
    tangents) through Solver with "amg" and "splu": the same steps and
    Newton iterations within one per 10, τ and γ of the last step to 1e-6
    (Newton converges both to 1e-8), the same det K signs (with amg from a
    splu-nd factorisation of each converged tangent), and AMG did the solves
    (hierarchies reused: fewer setups than Newton iterations)."""
    builds = []
    build = AMGSolver._build
    monkeypatch.setattr(AMGSolver, "_build", lambda self, A: (builds.append(1), build(self, A)))
    a, b = _scene_run("splu", "strain"), _scene_run("amg", "strain")
    assert a["linear_solver"] == "splu" and b["linear_solver"] == "amg"
    la, lb = a["linear_stats"], b["linear_stats"]           # the counters reach summary.json
    assert la["factorizations"] == la["solves"] >= a["newton_iterations"] and la["amg_setups"] == 0
    assert lb["amg_setups"] == len(builds) and lb["krylov_iterations"] > 0
    assert max(a["element_first_slip"]) >= 0
    assert b["steps"] == a["steps"] and abs(b["newton_iterations"] - a["newton_iterations"]) <= a["steps"] / 10 + 1
    fa, fb = a["failure"], b["failure"]
    assert fb["tau"] == pytest.approx(fa["tau"], rel=1e-6)
    assert fb["gamma"] == pytest.approx(fa["gamma"], rel=1e-6)
    assert fa["det_sign"] == fb["det_sign"] and fa["det_sign"][0] == 1
    assert 1 <= len(builds) < b["newton_iterations"] / 2


def test_bad_names_and_missing_inputs_are_clear_errors():
    with pytest.raises(ValueError, match=r"linear_solver must be one of 'auto', .*'amg'.*got 'amgx'"):
        LinearSolver("amgx")
    with pytest.raises(SceneError, match=r"linear_solver.*'amg'"):
        load_scene({"medium": {"name": "medium1"},
                    "loading": {"path": "pure-shear", "linear_solver": "AMG"}})
    with pytest.raises(ValueError, match="needs the DOF coordinates and components"):
        LinearSolver("amg", n=10, coords=np.zeros((2, 10)))
    with pytest.raises(ValueError, match="components must be 10 integers in 0 … 1"):
        rigid_body_modes(np.zeros((2, 10)), np.full(10, 2))
    with pytest.raises(ValueError, match="rebuild_factor must be a number > 1"):
        AMGSolver(np.zeros((2, 4)), np.zeros(4, int), direct=None, rebuild_factor=1.0)
    _, b, free, _ = _problem(2, 2)
    ls = _amg(b, free)
    with pytest.raises(ValueError, match=r"rtol must be in \(0, 1\)"):
        ls.amg.solve(np.ones(free.size), rtol=0.0)


def test_auto_picks_amg_only_in_3d_above_the_crossover(monkeypatch):
    """'auto': splu at or below AUTO_ND_DOFS; above it splu-nd in 2-D at
    every size, in 3-D splu-nd up to AUTO_AMG_DOFS_3D and amg above."""
    monkeypatch.setattr(linear_solve, "AUTO_ND_DOFS", 10)
    monkeypatch.setattr(linear_solve, "AUTO_AMG_DOFS_3D", 100)
    for dim, n, name in ((2, 50, "splu-nd"), (2, 500, "splu-nd"), (3, 50, "splu-nd"), (3, 500, "amg"),
                         (3, 5, "splu")):
        coords = np.random.default_rng(0).uniform(size=(dim, n))
        comp = np.arange(n) % dim
        assert LinearSolver("auto", n=n, coords=coords, components=comp).name == name, (dim, n)
    # without components (not from the Solver) 3-D stays direct
    assert LinearSolver("auto", n=500, coords=np.zeros((3, 500))).name == "splu-nd"
    assert isinstance(LinearSolver("auto", n=500, coords=np.zeros((3, 500))).direct, _NestedDissectionSuperLU)


@pytest.mark.parametrize("dim, n", [(2, 12), (3, 4)])
def test_the_v_cycle_preconditioner_is_pyamgs_bit_for_bit_with_fewer_products(dim, n):
    """M b of v_cycle_preconditioner equals ml.aspreconditioner("V") b exactly
    (the same V-cycle from x = 0) on random vectors, and costs two fine-level
    products A·x fewer per application (pyamg's two residual norms)."""
    asm, b, free, D = _problem(dim, n)
    K = _stiffness(asm, free, D)
    a = AMGSolver(b.doflocs[:, free], dof_components(b)[free], direct=None)
    a.factor(K)
    ml = a._ml
    assert len(ml.levels) >= 2
    rng = np.random.default_rng(3)
    ref, fast = ml.aspreconditioner(cycle="V"), v_cycle_preconditioner(ml)
    for _ in range(3):
        v = rng.standard_normal(free.size)
        assert np.array_equal(ref @ v, fast @ v)
    A0 = ml.levels[0].A
    counts = []
    for M in (ref, fast):
        calls = [0]

        class Counting(type(A0)):
            def _matmul_vector(self, other, _calls=calls):
                _calls[0] += 1
                return super()._matmul_vector(other)

        ml.levels[0].A = Counting(A0)
        try:
            M @ rng.standard_normal(free.size)
        finally:
            ml.levels[0].A = A0
        counts.append(calls[0])
    assert counts[0] - counts[1] == 2
