"""Media of Appendix D (meshes/*.toml), random media and their scikit-fem meshes."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from skfem_granular.fe.media import (REPORT_ANGLES, Medium, available_media, build_mesh, load_medium, random_medium)

# Appendix D of the report: rows listed top to bottom (docs/conventions.md, Media).
REPORT_ROWS = {
    "medium1": [[60, 50, 30, 40], [20, 80, 70, 20], [80, 70, 10, 30], [10, 50, 60, 20]],
    "medium2": [[30, 60, 70, 50], [40, 80, 20, 80], [20, 30, 60, 10], [70, 10, 40, 50]],
    "medium3": [[20, 80, 30, 10], [40, 50, 60, 40], [60, 10, 20, 70], [70, 30, 80, 50]],
    "medium4": [
        [10, 50, 30, 40, 70, 80, 60, 20], [20, 70, 50, 10, 30, 50, 70, 60],
        [30, 40, 60, 70, 10, 60, 50, 30], [10, 20, 80, 50, 40, 30, 40, 80],
        [80, 30, 40, 70, 80, 70, 60, 50], [60, 10, 20, 60, 40, 50, 10, 40],
        [20, 40, 30, 80, 50, 20, 80, 70], [30, 60, 20, 10, 70, 10, 20, 80],
    ],
}
_m5 = np.full((8, 8), 45.0)
_m5[3:5, 3:5] = 0.0
REPORT_ROWS["medium5"] = _m5.tolist()

SHAPES = {"medium1": (4, 4), "medium2": (4, 4), "medium3": (4, 4),
          "medium4": (8, 8), "medium5": (8, 8)}


# --------------------------------------------------------------------------- #
# the report's media
# --------------------------------------------------------------------------- #
def test_available():
    assert set(SHAPES) <= set(available_media())


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_media_match_spec(name):
    m = load_medium(name)
    assert isinstance(m, Medium)
    assert m.name == name
    assert m.shape == SHAPES[name]
    assert "Appendix D" in m.source
    # angles indexed [row from bottom, col from left]; the report lists the top row first
    assert_allclose(m.angles, np.flipud(REPORT_ROWS[name]))
    assert m.rows_top_to_bottom == REPORT_ROWS[name]
    assert not m.angles.flags.writeable


def test_medium1_spot_values():
    m = load_medium("medium1")
    assert m.angles[0, 0] == 10   # E1, bottom-left
    assert m.angles[-1, -1] == 40  # E16, top-right
    assert m.angles[-1, 0] == 60   # E13, top-left
    assert m.angles[0, -1] == 20   # E4, bottom-right
    assert m.label(0, 0) == "E1" and m.label(3, 3) == "E16"
    # Appendix F captions: elements 1..16 of medium 1
    fig_f = [10, 50, 60, 20, 80, 70, 10, 30, 20, 80, 70, 20, 60, 50, 30, 40]
    assert_allclose(m.angles.ravel(), fig_f)


def test_medium2_appendix_e():
    # Appendix E captions: elements E1..E16 of medium 2
    fig_e = [70, 10, 40, 50, 20, 30, 60, 10, 40, 80, 20, 80, 30, 60, 70, 50]
    assert_allclose(load_medium(2).angles.ravel(), fig_e)


def test_medium5_block():
    a = load_medium("medium5").angles
    assert np.all(a[3:5, 3:5] == 0)
    rest = a.copy()
    rest[3:5, 3:5] = 45
    assert np.all(rest == 45)
    assert (a == 0).sum() == 4
    # Fig. 61: E36 is stiff (0 deg); Figs. 59-60: E50, E44 soft (45 deg)
    assert a.flat[35] == 0 and a.flat[49] == 45 and a.flat[43] == 45


@pytest.mark.parametrize("alias", ["MEDIUM3", "Medium3", 3, "3", " medium3 "])
def test_load_aliases(alias):
    assert load_medium(alias) == load_medium("medium3")


@pytest.mark.parametrize("bad", ["medium6", "medium0", 6, "foo", None, 2.0, ""])
def test_load_unknown(bad):
    with pytest.raises(ValueError, match="medium1.*medium5"):
        load_medium(bad)


def test_cell_of():
    m = load_medium("medium4")
    L = 3.7
    assert m.cell_of(0.0, 0.0, L) == (0, 0)
    assert m.cell_of(L, L, L) == (7, 7)
    assert m.cell_of(0.99 * L, 0.01 * L, L) == (0, 7)
    row, col = m.cell_of(np.array([0.1, 2.0]), np.array([3.6, 0.5]), L)
    assert row.tolist() == [7, 1] and col.tolist() == [0, 4]
    assert m.beta_at(0.01, 0.01, L) == 30  # bottom-left of medium 4
    with pytest.raises(ValueError, match="x"):
        m.cell_of(-0.1, 0.5, L)
    with pytest.raises(ValueError, match="L"):
        m.cell_of(0.5, 0.5, 0.0)


def test_medium_validation():
    with pytest.raises(ValueError, match="angles"):
        Medium("bad", np.array([[10.0, 180.0]]))
    with pytest.raises(ValueError, match="angles"):
        Medium("bad", np.array([[10.0, np.nan]]))
    with pytest.raises(ValueError, match="2-D"):
        Medium("bad", np.array([10.0, 20.0]))


# --------------------------------------------------------------------------- #
# meshes
# --------------------------------------------------------------------------- #
def _centroids(mesh):
    return mesh.p[:, mesh.t[:4]].mean(axis=1)


@pytest.mark.parametrize("subdivide", [1, 2, 4])
@pytest.mark.parametrize("L", [1.0, 3.7])
def test_beta_by_centroid(subdivide, L):
    med = load_medium("medium1")
    mm = build_mesh(med, L=L, subdivide=subdivide)
    n = 4 * subdivide
    assert mm.mesh.nelements == mm.n_elements == n * n
    assert mm.beta.shape == mm.cell.shape == (n * n,)
    assert_allclose(mm.mesh.p.min(axis=1), 0.0)
    assert_allclose(mm.mesh.p.max(axis=1), L)
    c = _centroids(mm.mesh)
    # independent check: cell from centroid, no use of Medium.cell_of
    col = (c[0] // (L / 4)).astype(int)
    row = (c[1] // (L / 4)).astype(int)
    assert_allclose(mm.beta, med.angles[row, col])
    assert np.array_equal(mm.cell, row * 4 + col)
    # element nearest to a known location: (0.9 L, 0.1 L) is in E4 (20 deg),
    # (0.1 L, 0.9 L) in E13 (60 deg), (0.6 L, 0.4 L) in E7 (10 deg)
    for (x, y), beta, cell in [((0.9, 0.1), 20, 3), ((0.1, 0.9), 60, 12), ((0.6, 0.4), 10, 6)]:
        k = np.argmin((c[0] - x * L) ** 2 + (c[1] - y * L) ** 2)
        assert mm.beta[k] == beta and mm.cell[k] == cell
    # each cell has subdivide**2 elements, all with the parent's orientation
    counts = np.bincount(mm.cell, minlength=16)
    assert np.all(counts == subdivide ** 2)
    assert_allclose(mm.beta, med.angles.ravel()[mm.cell])


def test_beta_independent_of_numbering():
    """Assignment is by centroid: scikit-fem's column-by-column init_tensor numbering
    gives the same per-element beta as our row-by-row mesh, element by element."""
    from skfem import MeshQuad

    med = load_medium("medium4")
    mm = build_mesh(med, L=2.0)
    ref = MeshQuad.init_tensor(np.linspace(0, 2.0, 9), np.linspace(0, 2.0, 9))
    c_ref = _centroids(ref)
    beta_ref = med.beta_at(c_ref[0], c_ref[1], 2.0)
    c = _centroids(mm.mesh)
    for k in range(ref.nelements):
        j = np.argmin(np.hypot(c[0] - c_ref[0, k], c[1] - c_ref[1, k]))
        assert mm.beta[j] == beta_ref[k]
    # and index k of ours is report element E(k+1)
    assert_allclose(mm.beta, med.angles.ravel())


@pytest.mark.parametrize("element,mesh_type,n_dofs", [
    ("quad8", "MeshQuad1", 2 * (25 + 40)),  # 4x4: 25 vertices + 40 edges
    ("quad9", "MeshQuad2", 2 * (25 + 40 + 16)),
])
def test_elements_and_quadrature(element, mesh_type, n_dofs):
    mm = build_mesh(load_medium(1), element=element)
    assert type(mm.mesh).__name__ == mesh_type
    assert mm.element_type == element
    b = mm.basis()
    assert b.N == n_dofs
    assert b.X.shape == (2, 4)            # 2 x 2 reduced
    assert b.dx.shape == (16, 4)
    assert_allclose(b.dx.sum(), 1.0)
    assert mm.basis(reduced=False).X.shape == (2, 9)  # 3 x 3 full
    assert mm.basis(intorder=3, reduced=False).X.shape == (2, 4)
    assert np.all(b.mapping.detDF(b.X) > 0)  # counter-clockwise elements


def test_quad8_is_serendipity():
    from skfem import ElementQuadS2, ElementVector

    mm = build_mesh(load_medium(1))
    assert isinstance(mm.element, ElementVector)
    assert isinstance(mm.element.elem, ElementQuadS2)


def test_patch_test_reduced_quad8():
    """Uniform-strain patch test with the report's element and rule: a linear
    displacement field imposed on the boundary is reproduced exactly inside."""
    from skfem import BilinearForm, condense, solve
    from skfem.helpers import ddot, sym_grad, trace, eye

    mm = build_mesh(load_medium(1), L=2.0, subdivide=2)
    b = mm.basis()
    lam, mu = 1.0, 0.7

    @BilinearForm
    def k(u, v, w):
        e = sym_grad(u)
        return ddot(2 * mu * e + lam * eye(trace(e), 2), sym_grad(v))

    K = k.assemble(b)
    x = b.doflocs
    exact = np.zeros(b.N)
    exact[0::2] = 1e-3 * x[0, 0::2] + 2e-3 * x[1, 0::2]
    exact[1::2] = -5e-4 * x[0, 1::2] + 3e-4 * x[1, 1::2]
    D = b.get_dofs().all()
    u = solve(*condense(K, np.zeros(b.N), x=exact, D=D))
    assert_allclose(u, exact, atol=1e-12)


@pytest.mark.parametrize("kwargs,arg", [
    ({"L": 0.0}, "L"), ({"L": -1.0}, "L"), ({"L": float("inf")}, "L"), ({"L": "1"}, "L"),
    ({"subdivide": 0}, "subdivide"), ({"subdivide": 1.5}, "subdivide"),
    ({"subdivide": True}, "subdivide"),
    ({"element": "quad4"}, "element"),
])
def test_build_mesh_validation(kwargs, arg):
    with pytest.raises(ValueError, match=arg):
        build_mesh(load_medium(1), **kwargs)


def test_build_mesh_needs_medium():
    with pytest.raises(ValueError, match="medium"):
        build_mesh(np.zeros((4, 4)))


# --------------------------------------------------------------------------- #
# random media
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("rule", ["uniform", "list", "balanced"])
def test_random_reproducible(rule):
    a = random_medium((4, 4), seed=7, rule=rule)
    b = random_medium((4, 4), seed=7, rule=rule)
    c = random_medium((4, 4), seed=8, rule=rule)
    assert a.shape == (4, 4)
    assert np.array_equal(a.angles, b.angles)
    assert not np.array_equal(a.angles, c.angles)


def test_random_uniform_range():
    a = random_medium((20, 30), seed=0).angles
    assert a.shape == (20, 30)
    assert a.min() >= 0.0 and a.max() < 90.0
    # roughly uniform: each 10-degree bin holds 600/9 = 67 +- a few sigma
    counts = np.histogram(a, bins=9, range=(0, 90))[0]
    assert np.all(np.abs(counts - 600 / 9) < 30)


def test_random_list():
    angles = [0, 30, 60]
    a = random_medium((6, 5), seed=3, angles=angles, rule="list").angles
    assert set(np.unique(a)) <= set(angles)
    d = random_medium((8, 8), seed=1, rule="list").angles  # default: report angles
    assert set(np.unique(d)) <= set(REPORT_ANGLES)


@pytest.mark.parametrize("cells,angles", [((4, 4), None), ((8, 8), None),
                                          ((3, 4), [0, 45, 90, 135]), ((2, 3), [15.5])])
def test_random_balanced_counts(cells, angles):
    a = random_medium(cells, seed=5, angles=angles, rule="balanced").angles
    listed = REPORT_ANGLES if angles is None else angles
    vals, counts = np.unique(a, return_counts=True)
    assert_allclose(vals, sorted(listed))
    assert np.all(counts == a.size // len(listed))


def test_random_mesh_roundtrip():
    med = random_medium((3, 5), seed=2)
    mm = build_mesh(med, L=1.5, subdivide=2)
    assert mm.n_elements == 60
    assert_allclose(mm.beta, med.angles.ravel()[mm.cell])


@pytest.mark.parametrize("kwargs,arg", [
    ({"cells": (0, 4)}, "cells"), ({"cells": (4,)}, "cells"), ({"cells": (4, 2.0)}, "cells"),
    ({"cells": "44"}, "cells"), ({"cells": (-1, 3)}, "cells"),
    ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"seed": None}, "seed"),
    ({"rule": "normal"}, "rule"),
    ({"rule": "list", "angles": [10, 180]}, "angles"),
    ({"rule": "list", "angles": [10, -5]}, "angles"),
    ({"rule": "list", "angles": [10, float("nan")]}, "angles"),
    ({"rule": "list", "angles": []}, "angles"),
    ({"rule": "list", "angles": [[10, 20]]}, "angles"),
    ({"rule": "list", "angles": "10"}, "angles"),
    ({"rule": "uniform", "angles": [10, 20]}, "angles"),
    ({"rule": "balanced", "cells": (3, 3), "angles": [10, 20]}, "cells"),
])
def test_random_validation(kwargs, arg):
    with pytest.raises(ValueError, match=arg):
        random_medium(**kwargs)


def test_balanced_error_names_both():
    with pytest.raises(ValueError, match=r"cells.*angles"):
        random_medium((3, 3), angles=[10, 20], rule="balanced")


def test_report_media_angle_counts():
    """Media 2-4 use each of 10..80 deg equally often (what rule='balanced' builds);
    medium 1 does not (20 deg three times, 40 deg once) - confirmed by the
    Appendix F captions, so it is the report's medium, not a transcription slip."""
    for name, each in (("medium2", 2), ("medium3", 2), ("medium4", 8)):
        vals, counts = np.unique(load_medium(name).angles, return_counts=True)
        assert_allclose(vals, REPORT_ANGLES)
        assert np.all(counts == each)
    vals, counts = np.unique(load_medium("medium1").angles, return_counts=True)
    assert dict(zip(vals.tolist(), counts.tolist())) == {
        10: 2, 20: 3, 30: 2, 40: 1, 50: 2, 60: 2, 70: 2, 80: 2}
