"""The cell protocol: LinearElasticCell and MixedCell in the 2-D Solver."""
import numpy as np
import pytest
import skfem as fe
from skfem.helpers import ddot, sym_grad, trace

from skfem_granular.fe import voigt
from skfem_granular.fe.cells import ArrayElementMaterial, Cell, LinearElasticCell, MixedCell
from skfem_granular.fe.media import build_mesh, load_medium
from skfem_granular.fe.newton import Solver

NU = 0.3


def _basis():
    mm = build_mesh(load_medium("medium1"), subdivide=2)
    return mm.basis(), mm


def _split(n_el, seed=0):
    perm = np.random.default_rng(seed).permutation(n_el)
    return np.sort(perm[: n_el // 3]), np.sort(perm[n_el // 3:])


def _run(b, L, cell):
    s = Solver(b, cell, L)
    s.set_isotropic(1.2)
    s.solve_step(np.array([-1.5, -1.0, 0.3]))
    s.commit()
    return s


def test_cells_satisfy_the_protocol():
    assert isinstance(LinearElasticCell(1.0, NU, 2, 4, 2), Cell)
    assert isinstance(ArrayElementMaterial([0.0, 10.0], 4, shear=False), Cell)
    a, c = _split(6)
    m = MixedCell([(a, LinearElasticCell(1.0, NU, a.size, 4, 2)), (c, LinearElasticCell(1.0, NU, c.size, 4, 2))])
    assert isinstance(m, Cell) and m.n_el == 6 and m.n_voigt == 3 and m.n_qp == 4


def test_mixed_cell_rejects_bad_parts():
    c2 = LinearElasticCell(1.0, NU, 2, 4, 2)
    with pytest.raises(ValueError, match="exactly once"):
        MixedCell([([0, 1], c2), ([1, 2], LinearElasticCell(1.0, NU, 2, 4, 2))])
    with pytest.raises(ValueError, match="n_el"):
        MixedCell([([0, 1, 2], c2)])
    with pytest.raises(ValueError, match="n_voigt and n_qp"):
        MixedCell([([0, 1], c2), ([2, 3], LinearElasticCell(1.0, NU, 2, 1, 2))])


def test_mixed_of_equal_cells_is_the_single_cell():
    """Two LinearElasticCells of the same E, ν on a random split of the
    elements give the Solver run of one cell, to 1e-14."""
    b, mm = _basis()
    nel, nqp = b.dx.shape
    a, c = _split(nel)
    one = _run(b, mm.L, LinearElasticCell(900.0, NU, nel, nqp, 2))
    mix = _run(b, mm.L, MixedCell([(a, LinearElasticCell(900.0, NU, a.size, nqp, 2)),
                                   (c, LinearElasticCell(900.0, NU, c.size, nqp, 2))]))
    np.testing.assert_allclose(mix.u, one.u, rtol=0, atol=1e-14 * np.abs(one.u).max())
    f1, fm = one.material.fields(), mix.material.fields()
    for k in ("strain", "stress"):
        np.testing.assert_allclose(fm[k], f1[k], rtol=0, atol=1e-14 * np.abs(f1[k]).max())
    assert mix.material.initial_strain == one.material.initial_strain
    assert mix.material.history() == one.material.history()


def test_mixed_stiffness_is_the_direct_assembly():
    """Different E on the two parts: the stiffness the Solver assembles from
    the MixedCell's tangent equals scikit-fem's plane-strain elasticity form
    with E per element; the run is in equilibrium with the load."""
    b, mm = _basis()
    nel, nqp = b.dx.shape
    a, c = _split(nel, 1)
    Ea, Ec = 400.0, 1500.0
    cell = MixedCell([(a, LinearElasticCell(Ea, NU, a.size, nqp, 2)), (c, LinearElasticCell(Ec, NU, c.size, nqp, 2))])
    s = _run(b, mm.L, cell)
    _, D = cell.integrate(cell.fields()["strain"])
    K = s.asm.stiffness(D)
    Eel = np.empty(nel)
    Eel[a], Eel[c] = Ea, Ec
    lam = Eel * NU / ((1 + NU) * (1 - 2 * NU))
    mu = Eel / (2 * (1 + NU))

    @fe.BilinearForm
    def k(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return 2 * w["mu"] * ddot(eu, ev) + w["lam"] * trace(eu) * trace(ev)

    per_qp = lambda v: np.repeat(v[:, None], b.X.shape[1], axis=1)  # noqa: E731
    K_ref = k.assemble(b, lam=per_qp(lam), mu=per_qp(mu))
    assert abs(K - K_ref).max() <= 1e-12 * abs(K_ref).max()
    # equilibrium of the committed state with the load of σ⁰
    f = s.external(np.array([-1.5, -1.0, 0.3]))
    r = s.asm.force(cell.fields()["stress"]) - f
    assert np.linalg.norm(r[s.free]) <= 1e-8 * np.linalg.norm(f[s.free])
    # the stresses differ between the parts (a heterogeneous response)
    st = cell.fields()["stress"]
    assert not np.allclose(st[:, a].mean(axis=(1, 2)), st[:, c].mean(axis=(1, 2)), rtol=1e-3)


def test_mixed_sc_array_with_an_elastic_inclusion():
    """sc-array elements and an elastic inclusion in one medium, no change to
    the core: both start at the in-plane isotropic σ0 (so the start is in
    equilibrium), a deviatoric step converges, and fields gather the sc-array
    names with NaN / False on the elastic elements."""
    b, mm = _basis()
    nel, nqp = b.dx.shape
    inc = np.arange(0, nel, 5)
    rest = np.setdiff1d(np.arange(nel), inc)
    sc = ArrayElementMaterial(mm.beta[rest], nqp, shear=False)
    el = LinearElasticCell(3000.0, 0.2, inc.size, nqp, 2)
    cell = MixedCell([(rest, sc), (inc, el)])
    s = Solver(b, cell, mm.L)
    u = s.set_isotropic(1.0)
    st0 = cell.fields()["stress"]
    np.testing.assert_allclose(st0, np.broadcast_to((-1.0 * voigt.kronecker(2))[:, None, None], st0.shape),
                               atol=1e-12)
    assert np.isfinite(cell.initial_strain)
    s.solve_step(np.array([-1.1, -0.95, 0.02]), u0=u)
    s.commit()
    f = cell.fields()
    assert f["N_A"].shape == (nel, nqp)
    assert np.all(np.isnan(f["N_A"][inc])) and np.all(np.isfinite(f["N_A"][rest]))
    assert f["slip"].dtype == bool and not f["slip"][inc].any()
    assert set(cell.history()) == set(sc.history())


def test_a_load_path_runs_on_a_cell_without_contacts():
    """The load paths ask a cell only for the protocol's fields: pure shear of
    a linear-elastic medium under stress control follows τ = G γ with the
    plane-strain G = E/(2(1 + ν)) exactly (uniform strain), no slip, no
    open contacts — the same stepping and Newton as the sc-array medium."""
    from skfem_granular.fe.cells import LinearElasticCell
    from skfem_granular.fe.media import build_mesh, load_medium
    from skfem_granular.fe.newton import Solver
    from skfem_granular.loading import StepControl, pure_shear
    mm = build_mesh(load_medium("medium2"))
    b = mm.basis()
    E, nu = 1000.0, 0.25
    s = Solver(b, LinearElasticCell(E, nu, mm.n_elements, b.X.shape[1], dim=2), mm.L)
    h = pure_shear(s, 1.0, 30.0, StepControl(), tau_max=0.5, to_failure=False)
    G = E / (2 * (1 + nu))
    g0 = h.array("gamma")
    np.testing.assert_allclose(h.array("tau"), G * g0, rtol=1e-9)
    assert h.G_max == pytest.approx(G, rel=1e-9)
    assert not h.array("slid_fraction").any() and not h.array("open_fraction").any()
