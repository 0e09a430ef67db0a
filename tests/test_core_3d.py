"""One FE core, generic in the dimension: the patch test of hex20 (3-D) and
quad8 (2-D, plane strain) through the same assembly and Solver, the 3-D
tractions and the statically determinate supports."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla
import skfem as fe

from skfem_granular.fe import voigt
from skfem_granular.fe.assembly import (Assembler, dof_components, support_dofs, traction_vectors,
                                        uniform_strain_displacement)
from skfem_granular.fe.cells import LinearElasticCell
from skfem_granular.fe.newton import Solver

E, NU = 850.0, 0.27            # kgf/cm²


def _distort(mesh, cls, seed, amount):
    """The mesh with its interior nodes moved randomly by up to ``amount``
    (× the grid spacing) in every direction."""
    p = mesh.p.copy()
    interior = np.setdiff1d(np.arange(p.shape[1]), mesh.boundary_nodes())
    rng = np.random.default_rng(seed)
    p[:, interior] += amount * rng.uniform(-1, 1, size=(p.shape[0], interior.size))
    return cls(p, mesh.t)


def _mesh(dim, distorted):
    n = 4 if distorted else 3                       # 3 x 3 (x 3) or 2 x 2 (x 2) elements
    x = np.linspace(0.0, 1.0, n)
    if dim == 3:
        m = fe.MeshHex.init_tensor(x, x, x)
        return _distort(m, fe.MeshHex, 3, 0.12 / (n - 1)) if distorted else m
    m = fe.MeshQuad.init_tensor(x, x)
    return _distort(m, fe.MeshQuad, 2, 0.2 / (n - 1)) if distorted else m


def _basis(dim, distorted):
    """hex20 with 2 × 2 × 2 points, or quad8 with 2 × 2 (as fe/media.py builds it)."""
    m = _mesh(dim, distorted)
    el = fe.ElementVector(fe.ElementHexS2() if dim == 3 else fe.ElementQuadS2())
    return fe.Basis(m, el, intorder=3)


def _cell(b, E=E):
    return LinearElasticCell(E, NU, b.nelems, b.X.shape[1], b.mesh.dim())


def _sig0(dim, shear=True):
    s = np.array([-1.3, -0.7, 0.4]) if dim == 2 else np.array([-1.3, -0.7, -2.1, 0.25, -0.35, 0.4])
    if not shear:
        s[voigt.shear_mask(dim)] = 0.0
    return s


def _assert_uniform(eps, expected):
    scale = np.abs(expected).max()
    err = np.abs(eps - expected[:, None, None]).max()
    assert err <= 1e-10 * scale, err / scale


@pytest.mark.parametrize("distorted", [False, True])
@pytest.mark.parametrize("dim", [2, 3])
def test_patch_test_through_the_assembly(dim, distorted):
    """K u = Σ σ⁰_a F_a with the supports gives the uniform strain C⁻¹σ⁰ at
    every quadrature point, on a distorted mesh too (6 stress components in
    3-D); the reactions are zero (the supports are statically determinate)."""
    b = _basis(dim, distorted)
    cell = _cell(b)
    asm = Assembler(b)
    assert asm.n_voigt == voigt.n_voigt(dim) and asm.B.shape[0] == asm.n_voigt
    F = traction_vectors(b.mesh, b.elem)
    assert F.shape == (voigt.n_voigt(dim), b.N)
    s0 = _sig0(dim)
    f = s0 @ F
    fixed = support_dofs(b, 1.0)
    free = np.setdiff1d(np.arange(b.N), fixed)
    D = cell.integrate(np.zeros((asm.n_voigt,) + b.dx.shape))[1]
    u = np.zeros(b.N)
    u[free] = spla.spsolve(asm.stiffness(D, free).tocsc(), f[free])
    _assert_uniform(asm.strain(u), np.linalg.solve(D[:, :, 0, 0], s0))
    reaction = asm.stiffness(D) @ u - f
    assert np.abs(reaction).max() <= 1e-12 * np.abs(f).max()


@pytest.mark.parametrize("distorted", [False, True])
@pytest.mark.parametrize("dim", [2, 3])
def test_patch_test_through_the_solver_normal_stress(dim, distorted):
    """The same Solver(basis, cell, L) runs quad8 and hex20: solve_step of a
    normal FE stress σ⁰ (tension positive) gives ε = C⁻¹σ⁰ at every point
    (2-D: all 3 components, shear included)."""
    b = _basis(dim, distorted)
    cell = _cell(b)
    s = Solver(b, cell, L=1.0)
    s0 = _sig0(dim, shear=(dim == 2))
    rec = s.solve_step(s0)
    assert rec["iterations"] == 1
    s.commit()
    C = cell.D[:, :, 0, 0]
    _assert_uniform(cell.fields()["strain"], np.linalg.solve(C, s0))
    e0 = np.linalg.solve(C, s0)
    np.testing.assert_allclose(s.mean_strain(), e0, rtol=1e-10, atol=1e-10 * np.abs(e0).max())


@pytest.mark.parametrize("distorted", [False, True])
def test_patch_test_through_the_solver_3d_full_stress(distorted):
    b = _basis(3, distorted)
    cell = _cell(b)
    s = Solver(b, cell, L=1.0)
    s0 = _sig0(3)
    s.solve_step(s0)
    s.commit()
    _assert_uniform(cell.fields()["strain"], np.linalg.solve(cell.D[:, :, 0, 0], s0))


@pytest.mark.parametrize("dim", [2, 3])
def test_tractions_are_sigma_dot_n(dim):
    """Each traction vector is the internal force of its unit uniform stress
    (divergence theorem, exact for the straight-sided elements), and every
    one is self-equilibrated (zero net force)."""
    b = _basis(dim, True)
    asm = Assembler(b)
    F = traction_vectors(b.mesh, b.elem)
    comp = dof_components(b)
    for a in range(asm.n_voigt):
        sig = np.zeros((asm.n_voigt,) + b.dx.shape)
        sig[a] = 1.0
        np.testing.assert_allclose(F[a], asm.force(sig), rtol=0, atol=1e-13)
        for k in range(dim):
            assert abs(F[a][comp == k].sum()) < 1e-13


def _rigid_modes(b):
    """(N, n_rb) rigid-body displacement modes: translations, then rotations."""
    x = b.doflocs
    d = x.shape[0]
    comp = dof_components(b)
    modes = [(comp == k).astype(float) for k in range(d)]
    if d == 2:
        modes.append(np.where(comp == 0, -x[1], x[0]))
    else:
        for i, j in ((1, 2), (0, 2), (0, 1)):       # rotation in the (i, j) plane
            modes.append(np.where(comp == i, -x[j], np.where(comp == j, x[i], 0.0)))
    return np.stack(modes, axis=1)


@pytest.mark.parametrize("dim", [2, 3])
def test_supports_are_statically_determinate(dim):
    """3 (2-D) or 6 (3-D) distinct DOFs, exactly as many as rigid-body modes
    and removing them all; a self-equilibrated load gives zero reactions
    (also a random one, not of a uniform stress)."""
    b = _basis(dim, True)
    fixed = support_dofs(b, 1.0)
    n_rb = 3 if dim == 2 else 6
    assert fixed.size == n_rb and np.unique(fixed).size == n_rb
    R = _rigid_modes(b)
    assert np.linalg.matrix_rank(R[fixed]) == n_rb
    if dim == 3:
        c = dof_components(b)[fixed]
        x = b.doflocs[:, fixed]
        np.testing.assert_array_equal(c, [0, 1, 2, 1, 2, 2])
        np.testing.assert_allclose(x.T, [[0, 0, 0]] * 3 + [[1, 0, 0]] * 2 + [[0, 1, 0]], atol=1e-15)
    cell = _cell(b)
    asm = Assembler(b)
    D = cell.integrate(np.zeros((asm.n_voigt,) + b.dx.shape))[1]
    K = asm.stiffness(D)
    free = np.setdiff1d(np.arange(b.N), fixed)
    rng = np.random.default_rng(7)
    f = rng.normal(size=b.N)
    f -= R @ np.linalg.lstsq(R, f, rcond=None)[0]      # remove its net force and moment
    assert np.abs(R.T @ f).max() < 1e-12
    u = np.zeros(b.N)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), f[free])
    reaction = K @ u - f
    assert np.abs(reaction).max() <= 1e-12 * np.abs(f).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_uniform_strain_displacement(dim):
    """u = ε·x reproduces ε at every point, for nodal, edge (hex20) and
    facet (quad8) DOFs alike."""
    b = _basis(dim, True)
    asm = Assembler(b)
    eps = np.random.default_rng(dim).normal(size=asm.n_voigt) * 1e-3
    u = uniform_strain_displacement(b, eps)
    _assert_uniform(asm.strain(u), eps)
    with pytest.raises(ValueError):
        uniform_strain_displacement(b, np.zeros(asm.n_voigt + 1))


def test_uniform_strain_displacement_is_solver_set_isotropic_in_2d():
    """In 2-D Solver.set_isotropic's u equals uniform_strain_displacement of
    the cell's isotropic start strain (so the lead can call it for any d)."""
    b = _basis(2, True)
    cell = _cell(b)
    s = Solver(b, cell, L=1.0)
    u = s.set_isotropic(1.7)
    np.testing.assert_array_equal(u, uniform_strain_displacement(b, cell.initial_strain * voigt.kronecker(2)))


def test_linear_elastic_isotropic_start():
    """set_isotropic: σ = −σ0 in the plane (2-D plane strain) or −σ0 I (3-D)."""
    for dim in (2, 3):
        c = LinearElasticCell(E, NU, 2, 4, dim)
        e = c.set_isotropic(1.7)
        sv = c.fields()["stress"]
        want = -1.7 * voigt.kronecker(dim)
        np.testing.assert_allclose(sv, np.broadcast_to(want[:, None, None], sv.shape), rtol=0, atol=1e-14)
        assert np.all(e[~voigt.shear_mask(dim)] == c.initial_strain)
        K = E / (3 * (1 - 2 * NU))
        if dim == 3:
            assert c.initial_strain == pytest.approx(-1.7 / (3 * K), rel=1e-14)


def test_solver_set_isotropic_3d():
    b = _basis(3, True)
    cell = _cell(b)
    s = Solver(b, cell, L=1.0)
    u = s.set_isotropic(1.7)
    _assert_uniform(s.asm.strain(u), cell.initial_strain * voigt.kronecker(3))
