"""Frame invariance of the 3-D box of sc arrays (report §5.1, Eqs. 18–21):
turning every array by one rotation R (Q_e → Q_e Rᵀ) and the applied
stress with it (σ → R σ Rᵀ) turns the response with it — exactly, not only
statistically:

* a box whose arrays all have one orientation is homogeneous, so any R: the
  mean strain is R ε Rᵀ and every contact force is unchanged;
* a random (heterogeneous) box under a rotation R of the cube's symmetry
  group, which maps the box, its mesh and its Gauss points onto themselves:
  the medium turned by R puts the cell at x onto R(x − c) + c with its array
  turned by R, and the FE solution is the turned one (the statically
  determinate supports change, the deformation does not).

Units kgf/cm²; FE signs (tension positive).
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.fe import voigt
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media3d import Medium3D, build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver

SIGMA0 = 1.0


def _solver(medium):
    mm = build_mesh_3d(medium)
    basis = mm.basis(reduced=True)
    s = Solver(basis, ArrayElementMaterial3D(mm.rotations, basis.X.shape[1]), mm.L, linear_solver="splu")
    s.set_isotropic(SIGMA0)
    return s


def _turn(v, R):
    """Voigt stress v turned by R: R σ Rᵀ."""
    return voigt.stress_to_voigt(R @ voigt.voigt_to_stress(v) @ R.T)


def _turn_strain(v, R):
    return voigt.strain_to_voigt(R @ voigt.voigt_to_strain(v) @ R.T)


def _path(dq):
    """FE stresses of a loading path from the isotropic σ0: σz compression
    raised by q with a shear σxz = −0.2 q and σxy = 0.1 q (tension positive)."""
    out = []
    for q in dq:
        s = -SIGMA0 * np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
        s[2] -= q
        s[4] = -0.2 * q
        s[5] = 0.1 * q
        out.append(s)
    return out


def _follow(solver, stresses):
    strains, N, slid, mob = [], [], [], 0.0
    for s in stresses:
        solver.solve_step(s)
        solver.commit()
        strains.append(solver.mean_strain())
        f = solver.material.fields()
        N.append(f["N"].reshape(3, -1))
        slid.append(float(np.mean(f["slip"])))
    T = np.linalg.norm(f["T"], axis=1)
    mob = float(np.max(T / (solver.material.f * np.maximum(f["N"], 1e-300))))
    return np.array(strains), N, slid, mob


def _compare(a, b, R):
    (ea, Na, _, _), (eb, Nb, _, _) = a, b
    scale = np.abs(ea).max()
    turned = np.array([_turn_strain(e, R) for e in ea])
    assert np.abs(eb - turned).max() <= 1e-8 * scale
    for na, nb in zip(Na, Nb):                 # contact i of the turned array is contact i
        assert np.abs(np.sort(na, axis=1) - np.sort(nb, axis=1)).max() <= 1e-8 * np.abs(na).max()


def test_homogeneous_box_turns_with_any_rotation():
    Q0 = Rotation.from_rotvec([0.3, -0.7, 0.5]).as_matrix()
    R = Rotation.from_rotvec([-1.1, 0.4, 0.9]).as_matrix()
    cells = (2, 1, 1)
    a = Medium3D(name="a", cells=cells, rotations=np.repeat(Q0[None], 2, axis=0))
    b = Medium3D(name="b", cells=cells, rotations=np.repeat((Q0 @ R.T)[None], 2, axis=0))
    path = _path([0.4, 0.8, 1.2])            # this array fails near q = 1.3
    ra = _follow(_solver(a), path)
    rb = _follow(_solver(b), [_turn(s, R) for s in path])
    # no gross slip before one array fails, but deep partial slip (Mindlin's
    # nonlinear range): some contact carries |T| > 0.8 f N at the end
    assert ra[3] > 0.8
    _compare(ra, rb, R)


def _turned_medium(med, R):
    """The medium turned by R about the box centre: cell c of ``med`` at x goes
    to R(x − c) + c with its array turned, Q → Q Rᵀ (R a symmetry of the cube)."""
    nx, ny, nz = med.cells
    Q = np.empty_like(med.rotations)
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                x = (np.array([i, j, k]) + 0.5) / np.array(med.cells)
                y = R @ (x - 0.5) + 0.5
                Q[med.cell_of(*y)] = med.rotations[i + nx * (j + ny * k)] @ R.T
    return Medium3D(name=med.name + "-turned", cells=med.cells, rotations=Q)


@pytest.mark.parametrize("R", [
    np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),     # 90° about x
    np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),      # 120° about (1, 1, 1)
], ids=["90-about-x", "120-about-diagonal"])
def test_random_box_turns_with_a_symmetry_of_the_cube(R):
    med = random_medium_3d(cells=(2, 2, 2), seed=4)
    path = _path([0.4, 0.8, 1.2])            # this box fails near q = 1.3
    ra = _follow(_solver(med), path)
    rb = _follow(_solver(_turned_medium(med, R)), [_turn(s, R) for s in path])
    assert ra[2][-1] > 0.0                     # some contacts slide: gross slip on the path
    _compare(ra, rb, R)
    # and it is not trivially so: the same load on the unturned medium along the
    # turned axes gives another response (the box is anisotropic)
    rc = _follow(_solver(med), [_turn(s, R) for s in path])
    assert np.abs(rc[0] - rb[0]).max() > 1e-4 * np.abs(rb[0]).max()
