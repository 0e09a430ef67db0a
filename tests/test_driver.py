"""The FE driver: assembly, tractions, supports, Newton (report Ch. 7–8)."""
import numpy as np
import scipy.sparse
import pytest
import skfem as fe

from skfem_granular import QUARTZ_1964
from skfem_granular.contact import hertz
from skfem_granular.fe import linear_solve
from skfem_granular.fe.linear_solve import LINEAR_SOLVERS, pardiso_available
from skfem_granular.fe.assembly import Assembler, traction_vectors
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import StepControl, isotropic, principal_to_fe, pure_shear
from skfem_granular.fe.media import build_mesh, load_medium


def setup(medium="medium2", subdivide=1, L=1.0, shear=True, linear_solver="auto"):
    mm = build_mesh(load_medium(medium), L=L, subdivide=subdivide)
    b = mm.basis()
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1], shear=shear)
    return Solver(b, mat, mm.L, linear_solver=linear_solver), mm


def test_assembler_equals_scikit_fem_forms():
    """Assembly of ∫BᵀDB (batched element matrices summed into the
    precomputed CSR pattern) and ∫Bᵀσ equals scikit-fem's BilinearForm /
    LinearForm for a point-varying, non-symmetric D and σ; so does the
    free-DOF block, also for DOFs kept in an unsorted order.  Tolerance: both
    sum the same 4 quadrature terms per entry in a different order, so they
    agree to a few ulps of the largest entry."""
    mm = build_mesh(load_medium("medium1"), subdivide=2)
    b = mm.basis()
    asm = Assembler(b)
    rng = np.random.default_rng(0)
    D = rng.uniform(0.5, 2.0, size=(3, 3) + b.dx.shape)
    sig = rng.uniform(-1, 1, size=(3,) + b.dx.shape)

    def eps(w):
        return [w.grad[0, 0], w.grad[1, 1], w.grad[0, 1] + w.grad[1, 0]]

    @fe.BilinearForm
    def k(u, v, w):
        eu, ev = eps(u), eps(v)
        return sum(ev[i] * w["D"][i, j] * eu[j] for i in range(3) for j in range(3))

    @fe.LinearForm
    def f(v, w):
        ev = eps(v)
        return sum(ev[i] * w["s"][i] for i in range(3))

    K_ref = k.assemble(b, D=D)
    f_ref = f.assemble(b, s=sig)
    scale = abs(K_ref).max()
    K = asm.stiffness(D)
    assert K.format == "csr" and K.has_canonical_format
    assert abs(K - K_ref).max() < 1e-12 * scale
    # the pattern is that of the mesh: no stored entry outside scikit-fem's
    assert K.nnz == K_ref.tocsr().nnz
    np.testing.assert_allclose(asm.force(sig), f_ref, atol=1e-12 * abs(f_ref).max())
    free = np.setdiff1d(np.arange(b.N), [0, 1, 7])
    Kf = asm.stiffness(D, free)
    assert Kf.shape == (free.size, free.size)
    assert abs(Kf - K_ref[free][:, free]).max() < 1e-12 * scale
    perm = np.random.default_rng(1).permutation(free)
    Kp = asm.stiffness(D, perm)
    Kp.sort_indices()                        # our pattern keeps rows sorted; scipy's check
    assert abs(Kp - K_ref[perm][:, perm]).max() < 1e-12 * scale
    # the cached pattern is reused: the same index arrays on a second call
    assert asm.pattern(free) is asm.pattern(free.copy())
    assert np.shares_memory(asm.stiffness(2.0 * D, free).indices, Kf.indices)
    assert abs(asm.stiffness(2.0 * D, free) - 2.0 * Kf).max() < 1e-12 * scale


def test_tractions_are_sigma_dot_n():
    """The load of a uniform σ⁰ equals the internal force of the uniform
    stress σ⁰ (divergence theorem), and is self-equilibrated."""
    mm = build_mesh(load_medium("medium1"), L=2.5)
    b = mm.basis()
    F = traction_vectors(mm.mesh, mm.element)
    asm = Assembler(b)
    s0 = np.array([-1.3, -0.7, 0.4])
    sig = np.broadcast_to(s0[:, None, None], (3,) + b.dx.shape)
    np.testing.assert_allclose(s0 @ F, asm.force(sig), atol=1e-12)
    assert abs(np.sum((s0 @ F)[b.nodal_dofs[0]])) + abs(np.sum((s0 @ F)[b.facet_dofs[0]])) < 1e-12


def test_isotropic_compression_reaches_analytic_strain_and_unloads():
    sol, mm = setup("medium1", shear=False)
    r = isotropic(sol, [3.0, 5.0, 3.0], StepControl(initial_step=0.1, max_step=0.1))   # equal steps up and down
    assert r.message == ""
    e = sol.material.committed.strain
    N = 3.0 * 4.0
    e_exact = -hertz.approach(N, QUARTZ_1964, 1.0) / 2.0     # every element, both axes
    np.testing.assert_allclose(e[0], e_exact, rtol=1e-9)
    np.testing.assert_allclose(e[1], e_exact, rtol=1e-9)
    np.testing.assert_allclose(e[2], 0.0, atol=1e-12 * abs(e_exact))
    rows = r.rows
    eps = np.array([row["eps1"] for row in rows])
    sig = np.array([row["sigma1"] for row in rows])
    # nonlinear elastic: the unloading branch retraces the loading branch
    i5 = int(np.argmax(sig))
    up = np.interp(sig[i5:][::-1], sig[:i5 + 1], eps[:i5 + 1])
    np.testing.assert_allclose(eps[i5:][::-1], up, rtol=1e-6)
    # locking: the secant bulk stiffness grows with pressure (Hertz, σ ∝ ε^{3/2})
    assert (sig[i5] / eps[i5]) > (sig[1] / eps[1])


def test_newton_converges_quadratically_while_nothing_slides():
    sol, mm = setup("medium2")
    sol.set_isotropic(1.0)
    rec = sol.solve_step(principal_to_fe(1.15, 0.85, 30.0))
    sol.commit()
    assert not np.any(sol.material.committed.slip)
    r = np.array(rec["residuals"])
    r = r[r > 1e-13]
    assert len(r) >= 3
    # e_{k+1} ≈ C e_k²: the log-ratio approaches 2
    orders = np.log(r[2:]) / np.log(r[1:-1]) if len(r) > 2 else np.array([2.0])
    assert np.max(orders) > 1.8, r


def test_initial_state_is_exact_equilibrium():
    sol, mm = setup("medium4")
    sol.set_isotropic(2.0)
    eps = sol.asm.strain(sol.u)
    np.testing.assert_allclose(eps, sol.material.committed.strain, rtol=1e-12, atol=1e-14 * 7.3e-4)
    s, _ = sol.material.integrate(eps)
    sol.material.revert()
    r = sol.asm.force(s) - sol.external([-2.0, -2.0, 0.0])
    assert np.linalg.norm(r[sol.free]) < 1e-12 * np.linalg.norm(sol.external([-2.0, -2.0, 0.0]))


def test_results_do_not_depend_on_L():
    out = []
    for L in (1.0, 7.0):
        sol, mm = setup("medium2", L=L)
        sol.set_isotropic(1.0)
        sol.solve_step(principal_to_fe(1.3, 0.7, 0.0))
        sol.commit()
        out.append(sol.mean_strain())
    np.testing.assert_allclose(out[0], out[1], rtol=1e-9, atol=1e-15)


# --------------------------------------------------------------------------- #
# linear solvers of the Newton correction
# --------------------------------------------------------------------------- #
def _options():
    """Every linear_solver option that can run here (pardiso only where
    pypardiso imports; the fallback test below covers the other case)."""
    return [pytest.param(k, marks=pytest.mark.skipif(k == "pardiso" and not pardiso_available(),
                                                     reason="pypardiso not importable"))
            for k in LINEAR_SOLVERS]


_STEPS = (1.15, 1.30, 1.44)     # σ1/σ0 at α = 0°: the last one slides (first slip ~0.42)


@pytest.fixture(scope="module")
def reference_path():
    """Three shear steps on medium 2 with the former solver (SuperLU, COLAMD)."""
    return _path("splu-colamd")


def _path(linear_solver):
    sol, mm = setup("medium2", linear_solver=linear_solver)
    u0 = sol.set_isotropic(1.0).copy()
    out = []
    for s1 in _STEPS:
        rec = sol.solve_step(principal_to_fe(s1, 2.0 - s1, 0.0))
        sol.commit()
        out.append((sol.u - u0, rec))
    return out, sol


@pytest.mark.parametrize("name", _options())
def test_every_linear_solver_gives_the_same_steps(name, reference_path):
    """Each option converges to the same equilibrium, step by step, including a
    step where contacts slide (non-symmetric tangent).  Tolerance 1e-10 of the
    displacement increment: each run stops at a relative residual < 1e-8 after
    a relative correction < 1e-8, past which Newton's contraction (quadratic
    here, see the residuals) leaves an error of order (1e-8)² — what remains is
    round-off times the tangent's condition (measured 1e-15 to 5e-15)."""
    ref, ref_sol = reference_path
    got, sol = _path(name)
    assert np.any(ref_sol.material.committed.slip)       # the last step does slide
    for (du_ref, rec_ref), (du, rec) in zip(ref, got):
        assert rec["iterations"] == rec_ref["iterations"]
        np.testing.assert_allclose(du, du_ref, rtol=0, atol=1e-10 * np.abs(du_ref).max())
    st = [rec["linear"] for _, rec in got]
    n_solves = sum(s["solves"] for s in st)
    n_fact = sum(s["factorizations"] for s in st)
    assert n_solves == sum(rec["iterations"] for _, rec in got)
    if name in ("gmres", "bicgstab"):
        # the point of the Krylov options: earlier factors are reused
        assert n_fact < n_solves and sum(s["krylov_iterations"] for s in st) > 0
    elif name == "amg":
        # the point of amg: one hierarchy for many tangents; it factors only to fall back
        assert sum(s["amg_setups"] for s in st) < n_solves and sum(s["krylov_iterations"] for s in st) > 0
        assert n_fact == sum(s["direct_fallbacks"] for s in st)
    else:
        assert n_fact == n_solves


@pytest.mark.parametrize("name", ["auto", "gmres", "bicgstab"])
def test_newton_converges_quadratically_with_reused_factors(name):
    """Quadratic convergence while nothing slides also when the correction is
    a Krylov solve preconditioned by stale factors (forcing term η = rn)."""
    sol, mm = setup("medium2", linear_solver=name)
    sol.set_isotropic(1.0)
    sol.solve_step(principal_to_fe(1.05, 0.95, 30.0))       # factors of an earlier step
    sol.commit()
    rec = sol.solve_step(principal_to_fe(1.15, 0.85, 30.0))
    sol.commit()
    assert not np.any(sol.material.committed.slip)
    r = np.array(rec["residuals"])
    r = r[r > 1e-13]
    assert len(r) >= 3
    orders = np.log(r[2:]) / np.log(r[1:-1])
    assert np.max(orders) > 1.8, r
    if name != "auto":
        assert rec["linear"]["factorizations"] < rec["linear"]["solves"]


def test_unknown_linear_solver_is_a_clear_error():
    mm = build_mesh(load_medium("medium1"))
    b = mm.basis()
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1])
    with pytest.raises(ValueError, match=r"linear_solver must be one of 'auto', 'splu'.*got 'lu'"):
        Solver(b, mat, mm.L, linear_solver="lu")
    with pytest.raises(ValueError, match="krylov_maxiter must be an integer >= 1"):
        linear_solve.LinearSolver("gmres", krylov_maxiter=0)


def test_pardiso_is_only_used_when_asked_for(monkeypatch):
    """'auto' never needs pypardiso (it chooses between the SuperLU
    orderings); asking for 'pardiso' without it is a ValueError that says
    what to install."""
    import sys
    monkeypatch.setitem(sys.modules, "pypardiso", None)      # import pypardiso -> ImportError
    monkeypatch.setattr(linear_solve, "AUTO_ND_DOFS", 0)
    assert not pardiso_available()
    sol, mm = setup("medium1", linear_solver="auto")
    assert sol.linear_solver == "splu-nd"
    with pytest.raises(ValueError, match="'pardiso' needs pypardiso"):
        setup("medium1", linear_solver="pardiso")
    assert linear_solve.LinearSolver("bicgstab", n=10**6).name == "bicgstab+splu"


def test_auto_resolves_by_size():
    """'auto' is SuperLU with its minimum-degree ordering up to AUTO_ND_DOFS
    free DOFs and SuperLU on the nested-dissection ordering above (which
    needs the DOF coordinates: without them it stays 'splu')."""
    n = linear_solve.AUTO_ND_DOFS
    xy = np.zeros((2, n + 1))
    assert linear_solve.LinearSolver("auto", n=n, coords=xy[:, :n]).name == "splu"
    assert linear_solve.LinearSolver("auto", n=n + 1, coords=xy).name == "splu-nd"
    assert linear_solve.LinearSolver("auto", n=n + 1).name == "splu"


def test_nested_dissection_superlu_equals_superlu_on_a_sliding_tangent():
    """splu-nd solves the same non-symmetric tangent (contacts sliding) as
    SuperLU with MMD to round-off, with Kᵀ too, gives the same sign(det K),
    and its ordering is a permutation that keeps each node's DOFs together;
    a Newton step taken with either lands on the same state."""
    from skfem_granular.fe.linear_solve import _NestedDissectionSuperLU, _SuperLU
    out = {}
    for name in ("splu", "splu-nd"):
        sol, mm = setup("medium2", linear_solver=name)
        sol.set_isotropic(1.0)
        for s1 in (1.2, 1.35, 1.42):                          # into partial and gross slip
            rec = sol.solve_step(principal_to_fe(s1, 2.0 - s1, 30.0))
            sol.commit()
        out[name] = (sol.u.copy(), rec, sol.last_tangent)
    np.testing.assert_allclose(out["splu-nd"][0], out["splu"][0], rtol=0, atol=1e-12 * np.abs(out["splu"][0]).max())
    K = out["splu"][2]
    assert abs(K - K.T).max() > 1e-6 * abs(K).max()          # non-symmetric: contacts slide
    rng = np.random.default_rng(1)
    b = rng.standard_normal(K.shape[0])
    a, nd = _SuperLU(), _NestedDissectionSuperLU(sol.doflocs[:, sol.free])
    a.factor(K)
    nd.factor(K)
    for f in ("solve", "solve_t"):
        x, y = getattr(a, f)(b), getattr(nd, f)(b)
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-10 * np.abs(x).max())
    assert nd.det_sign() == a.det_sign() != 0
    p = nd._perm
    assert np.array_equal(np.sort(p), np.arange(K.shape[0]))
    node_of = np.unique(np.round(sol.doflocs[:, sol.free].T, 12), axis=0, return_inverse=True)[1].ravel()
    # consecutive DOFs in the ordering share a node, or start a new one never seen before
    runs = node_of[p][np.r_[True, np.diff(node_of[p]) != 0]]
    assert runs.size == np.unique(node_of).size


def test_singular_tangent_is_a_newton_failure():
    """A tangent with a zero-stiffness mode gives NewtonFailure('singular
    tangent') from every direct solver, not a NaN step."""
    from skfem_granular.fe.newton import NewtonFailure
    from skfem_granular.fe.linear_solve import SingularTangent
    A = scipy.sparse.csr_matrix(np.array([[2.0, 1.0, 0.0], [1.0, 0.5, 0.0], [0.0, 0.0, 1.0]]))
    for name in ["splu", "splu-colamd", "splu-nd"] + (["pardiso"] if pardiso_available() else []):
        ls = linear_solve.LinearSolver(name, coords=np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
        with pytest.raises(SingularTangent):
            ls.factor(A)
    assert issubclass(SingularTangent, RuntimeError) and not issubclass(SingularTangent, NewtonFailure)


def test_a_tangent_singular_to_rounding_is_counted_by_the_solve():
    """A mechanism whose pivot rounds to ~1e-16 instead of exactly 0 (as a
    boundary node of elements that all slide in its direction does in a
    random 32 × 32 medium): the factorisation succeeds, and the solution has
    an O(1) relative residual.  The solve measures its residual and counts
    it in stats["singular_solves"] (one per solve, any column); a regular
    tangent is not counted."""
    from skfem_granular.fe.linear_solve import DIRECT_RTOL, SingularTangent
    xy = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    b = np.array([1.0, 0.5, 1.0])
    for name in ["splu", "splu-colamd", "splu-nd"] + (["pardiso"] if pardiso_available() else []):
        found = 0
        for a, c in [(0.1, 0.3), (0.7, 0.9), (1.1, 2.3), (0.3, 0.7), (1.7, 0.3), (2.9, 1.3)]:
            A = scipy.sparse.csr_matrix(np.array([[a, c, 0.0], [c, c * c / a, 0.0], [0.0, 0.0, 1.0]]))
            ls = linear_solve.LinearSolver(name, coords=xy)
            try:
                ls.factor(A)
            except SingularTangent:                 # exactly singular in this pivot order
                continue
            x = ls.solve(b)
            assert np.linalg.norm(A @ x - b) > DIRECT_RTOL * np.linalg.norm(b)      # the case exists
            ls.solve(np.column_stack([b, 2 * b]))                                   # the bordered system's
            assert ls.stats["singular_solves"] == 2 and ls.stats["solves"] == 2     # two columns: one solve
            found += 1
        assert found, name
        ls = linear_solve.LinearSolver(name, coords=xy)
        A = scipy.sparse.csr_matrix(np.array([[2.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 1.0]]))
        ls.factor(A)
        np.testing.assert_allclose(A @ ls.solve(b), b, rtol=1e-14)
        assert ls.stats["singular_solves"] == 0


def test_non_finite_material_tangent_is_a_newton_failure_before_any_factorisation():
    """A cell whose tangent has a NaN at one point (a diverging iterate) ends
    the Newton solve with NewtonFailure naming it, the trial state reverted,
    and no factorisation of the tangent (which would hand NaN to SuperLU)."""
    from skfem_granular.fe.cells import LinearElasticCell
    from skfem_granular.fe.newton import NewtonFailure
    m = fe.MeshQuad.init_tensor(np.linspace(0, 1, 3), np.linspace(0, 1, 3))
    b = fe.Basis(m, fe.ElementVector(fe.ElementQuadS2()), intorder=3)

    class NaNTangent(LinearElasticCell):
        reverted = 0

        def integrate(self, strain):
            s, D = super().integrate(strain)
            D[0, 0, 1, 2] = np.nan
            return s, D

        def revert(self):
            NaNTangent.reverted += 1
            super().revert()

    cell = NaNTangent(100.0, 0.2, b.nelems, b.X.shape[1], 2)
    solver = Solver(b, cell, L=1.0)
    before = dict(solver.linear.stats)
    with pytest.raises(NewtonFailure, match=r"material tangent not finite at 1 of 16 points"):
        solver.solve_step(np.array([-1.0, -1.0, 0.0]))
    assert NaNTangent.reverted >= 1 and cell.trial is None
    assert solver.linear.stats == before


def test_an_iterate_the_cell_cannot_integrate_is_backtracked():
    """A Newton trial iterate whose integration fails (a cell's point solve
    that does not converge there: here a hardening cell that refuses
    strains beyond a bound the first, linear, iterate overshoots) is halved
    by the line search as a rising merit is, even on the first iteration,
    and the step converges to the closed-form uniform strain of the
    hardening law; without a line search the same step fails as before,
    naming the material."""
    from skfem_granular.fe.cells import LinearElasticCell
    from skfem_granular.fe.newton import LINE_SEARCH_CUTS, NewtonFailure
    from scipy.optimize import brentq
    E, nu = 100.0, 0.2
    k = E / ((1 + nu) * (1 - 2 * nu))            # 2(λ + μ): the plane-strain bulk of εxx = εyy = e
    e_lin = -1.0 / k                             # the first (elastic) iterate under σxx = σyy = −1
    a = 1.0 / e_lin ** 2                         # σ = (1 + a εᵀε) D ε: twice as stiff at 2 e_lin²
    limit = 0.8 * abs(e_lin)                     # between the solution (0.59 |e_lin|) and e_lin

    class Hardening(LinearElasticCell):
        refused = 0

        def integrate(self, strain):
            strain = np.asarray(strain, dtype=float)
            if np.abs(strain).max() > limit:
                Hardening.refused += 1
                raise RuntimeError("point solve did not converge")
            s = np.einsum("aeq,aeq->eq", strain, strain)
            De = np.einsum("abeq,beq->aeq", self.D, strain)
            D = (1 + a * s) * self.D + 2 * a * np.einsum("aeq,beq->abeq", De, strain)
            self.trial = (strain.copy(), (1 + a * s) * De)
            return (1 + a * s) * De, D

    m = fe.MeshQuad.init_tensor(np.linspace(0, 1, 3), np.linspace(0, 1, 3))
    b = fe.Basis(m, fe.ElementVector(fe.ElementQuadS2()), intorder=3)
    e_true = brentq(lambda e: k * e * (1 + 2 * a * e * e) + 1.0, e_lin, 0.0, xtol=1e-16)
    assert 0.5 * abs(e_lin) < abs(e_true) < limit
    sig0 = np.array([-1.0, -1.0, 0.0])
    solver = Solver(b, Hardening(E, nu, b.nelems, b.X.shape[1], 2), L=1.0, corner_retry=False)
    rec = solver.solve_step(sig0, line_search=LINE_SEARCH_CUTS)
    assert Hardening.refused >= 1 and rec["line_search_cuts"] >= Hardening.refused
    solver.commit()
    eps = solver.material.fields()["strain"]
    np.testing.assert_allclose(eps[:2], e_true, rtol=1e-7)
    np.testing.assert_allclose(eps[2], 0.0, atol=1e-9 * abs(e_true))
    plain = Solver(b, Hardening(E, nu, b.nelems, b.X.shape[1], 2), L=1.0, corner_retry=False)
    with pytest.raises(NewtonFailure, match="material: point solve did not converge"):
        plain.solve_step(sig0, line_search=0)
    assert plain.material.trial is None


def test_a_stalled_newton_fails_early_and_changes_nothing_else():
    """Under load control a step whose Newton residual stops falling (the best
    of the last 5 iterations not below half the best before) fails there
    instead of at the iteration cap: a random 16 × 16 medium to failure gives
    the same history row for row and the same bracketed τ_f, with fewer
    factorisations (the failing steps beyond the limit load stop early)."""
    from skfem_granular.fe.media import random_medium
    out = {}
    for w in (5, None):
        mm = build_mesh(random_medium(cells=(16, 16), seed=0))
        b = mm.basis()
        s = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, max_iterations=30, stall_window=w)
        h = pure_shear(s, 1.0, 30.0, StepControl())
        out[w] = (h, s.linear.stats["factorizations"])
    (h5, f5), (h0, f0) = out[5], out[None]
    assert h5.failure["tau"] == h0.failure["tau"] and h5.failure["bracket"] == h0.failure["bracket"]
    assert [r["gamma"] for r in h5.rows] == [r["gamma"] for r in h0.rows]
    assert h5.newton_iterations == h0.newton_iterations
    assert f5 < 0.8 * f0
    assert len(h5.failed_solves) == h5.cut_steps and h5.failed_iterations < 0.8 * h0.failed_iterations
    assert "stalled" in h5.failure["reason"] or "diverging" in h5.failure["reason"]


def test_a_newton_without_progress_fails_early_under_strain_control():
    """Under strain control (line search, no stall test) a loop whose best
    residual of the last PROGRESS_WINDOW iterations is not below
    PROGRESS_FACTOR × the best before fails there: the regularised solves
    of the corner retry that cycle at a stick–slip corner stop early.  A
    random 4 × 4 medium past its peak (corner retries and two stick–slip
    events) gives the same history row for row, the same peak and the same
    converged iterations, with fewer failed ones; without the test
    (``stall_window = None``, which also switches the load-control stall
    test off) no failure says "no progress"."""
    from skfem_granular.fe.media import random_medium
    from skfem_granular.loading.pure_shear import strain_controlled_pure_shear
    out = {}
    for w in (5, None):
        mm = build_mesh(random_medium(cells=(4, 4), seed=0))
        b = mm.basis()
        s = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L, max_iterations=30, stall_window=w)
        out[w] = strain_controlled_pure_shear(s, 1.0, 45.0, StepControl(), gamma_max=3e-3, eig_every=0)
    h, h0 = out[5], out[None]
    assert not h.message and not h0.message and h.slip_events == h0.slip_events >= 1
    assert [r["gamma"] for r in h.rows] == [r["gamma"] for r in h0.rows]
    np.testing.assert_allclose([r["tau"] for r in h.rows], [r["tau"] for r in h0.rows], rtol=0, atol=1e-12)
    assert h.failure["tau"] == h0.failure["tau"] and h.newton_iterations == h0.newton_iterations
    failed = h.failed_iterations + h.retry_failed_iterations
    failed0 = h0.failed_iterations + h0.retry_failed_iterations
    assert failed < 0.6 * failed0, (failed, failed0)
    assert any("no progress" in f["reason"] for f in h.failed_solves)
    assert not any("no progress" in f["reason"] for f in h0.failed_solves)


def test_a_cell_with_a_stated_stress_error_is_converged_at_its_residual_floor():
    """A cell whose stress carries a discontinuous error of at most η (a
    sign that flips every 10⁻¹² of εxx: a Newton iterate cannot resolve it,
    as at a 3-D point taken at a backward error) and says so through
    ``stress_error()``.  Plain Newton (``floor_max = 0``) stalls above tol;
    with the floor the step converges there, its record carries the floor,
    and the iterate is an equilibrium of the error-free law to within the
    floor: its exact residual ‖∫Bᵀσ_exact − f‖/‖f‖ ≤ residual + floor (the
    triangle inequality the floor is built on, checked here).  With η = 0
    the floor is 0 and Newton converges below tol as before."""
    from skfem_granular.fe.cells import LinearElasticCell
    from skfem_granular.fe.newton import FLOOR_MAX, NewtonFailure
    E, nu, eta = 100.0, 0.2, 1e-8

    class Jittery(LinearElasticCell):
        def __init__(self, *a, eta=eta):
            super().__init__(*a)
            self.eta = eta

        def integrate(self, strain):
            s, D = super().integrate(strain)
            flip = np.where(np.floor(np.asarray(strain)[0] * 1e12) % 2 == 0, 1.0, -1.0)
            s = s + self.eta * flip
            self.trial = (self.trial[0], s)
            return s, D

        def stress_error(self):
            return np.full((3, self.n_el, self.n_qp), self.eta)

    m = fe.MeshQuad.init_tensor(np.linspace(0, 1, 5), np.linspace(0, 1, 4))
    b = fe.Basis(m, fe.ElementVector(fe.ElementQuadS2()), intorder=3)
    sig0 = np.array([-1.0, -0.7, 0.2])
    args = (E, nu, b.nelems, b.X.shape[1], 2)
    plain = Solver(b, Jittery(*args), L=1.0, corner_retry=False, floor_max=0.0)
    with pytest.raises(NewtonFailure):
        plain.solve_step(sig0)
    s = Solver(b, Jittery(*args), L=1.0, corner_retry=False)
    rec = s.solve_step(sig0)
    assert rec["at_floor"] == 1 and s.tol < rec["floor"] <= FLOOR_MAX
    assert s.tol <= rec["residuals"][-1] < rec["floor"]
    exact = Solver(b, LinearElasticCell(*args), L=1.0)
    sig, _ = exact.material.integrate(exact.asm.strain(s.u_trial))
    fr = s.free
    r_exact = exact.asm.force(sig) - s.external(sig0)
    fnorm = np.linalg.norm(s.external(sig0)[fr])
    assert np.linalg.norm(r_exact[fr]) / fnorm <= rec["residuals"][-1] + rec["floor"]
    smooth = Solver(b, Jittery(*args, eta=0.0), L=1.0, corner_retry=False)
    rec0 = smooth.solve_step(sig0)
    assert rec0["floor"] == 0.0 and rec0["at_floor"] == 0 and rec0["residuals"][-1] < smooth.tol
    for bad in (-1e-7, 1e-3, True, "1e-6"):
        with pytest.raises(ValueError, match=r"floor_max must be a number in \[0, 1e-4\]"):
            Solver(b, Jittery(*args), L=1.0, floor_max=bad)
