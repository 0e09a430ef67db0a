"""The FE driver: assembly, tractions, supports, Newton (report Ch. 7–8)."""
import numpy as np
import pytest
import skfem as fe

from skfem_granular import QUARTZ_1964
from skfem_granular.contact import hertz
from skfem_granular.driver import Assembler, Solver, traction_vectors
from skfem_granular.element import ArrayElementMaterial
from skfem_granular.loading import StepControl, isotropic, principal_to_fe, pure_shear
from skfem_granular.media import build_mesh, load_medium


def setup(medium="medium2", subdivide=1, L=1.0, shear=True):
    mm = build_mesh(load_medium(medium), L=L, subdivide=subdivide)
    b = mm.basis()
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1], shear=shear)
    return Solver(b, mat, mm.L), mm


def test_assembler_equals_scikit_fem_forms():
    """einsum assembly of ∫BᵀDB and ∫Bᵀσ equals scikit-fem's BilinearForm /
    LinearForm for a point-varying D and σ."""
    mm = build_mesh(load_medium("medium1"))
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
    assert abs(asm.stiffness(D) - K_ref).max() < 1e-12 * abs(K_ref).max()
    np.testing.assert_allclose(asm.force(sig), f_ref, atol=1e-12 * abs(f_ref).max())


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
