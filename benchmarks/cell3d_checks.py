"""The 3-D sc cell's checks with their measured errors (tests/test_cell_3d.py
asserts the bounds; this prints the values): the virgin tangent against the
rotated sc stiffness (report §5.1, Eqs. 18–21), γ13 = γ23 = 0 against the 2-D
element (Eq. 63), the consistent tangent against central differences at
stick, partial slip, gross slip and open, and the compiled plane kernel
against the numpy law inside the cell.  Relative max errors.

    python benchmarks/cell3d_checks.py
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import numpy as np
import test_cell_3d as T
from skfem_granular.fe.cells import ArrayElementMaterial, ArrayElementMaterial3D
from skfem_granular.fe import voigt
from skfem_granular.packings import regular_arrays as ra

MAT = T.MAT
# 1 virgin tangent
Q = T._rot(3, 1); cell = ArrayElementMaterial3D(Q, 2, material=MAT, radius=0.37)
e = cell.set_isotropic(0.7); sig, D = cell.integrate(e)
S = ra.stiffness("sc", 0.7, MAT)[np.ix_(T.RA_TO_FE, T.RA_TO_FE)]
Te = voigt.strain_transform(Q)
err = max(np.abs(D[:, :, el, q] - Te[el].T @ S @ Te[el]).max() / np.abs(S).max() for el in range(3) for q in range(2))
print(f"virgin tangent vs rotated stiffness('sc'): {err:.2e} (relative max)")
# 2 plane shear = 2-D element
path = [(1 + 0.1 * np.sin(k), 1 - 0.15 * np.cos(k), g * T.GT) for k, g in enumerate([0.3, 0.6, -0.2, -0.5, 0.1, 0.7, 0.4])]
c2 = ArrayElementMaterial([0.0], 1, material=MAT); e2 = c2.set_isotropic(1.0)[:, 0, 0]
c = ArrayElementMaterial3D(np.eye(3), 1, material=MAT); e0 = T._iso(c)
es, ed = 0.0, 0.0
for a, b, g in path:
    s2, D2 = c2.integrate(np.array([a * e2[0], b * e2[1], g])[:, None, None]); c2.commit()
    s3, D3 = c.integrate(T._axes_strain(c, np.array([a * e0[0], b * e0[1], 0.8 * e0[2], 0, 0, g]))); c.commit()
    i3 = [0, 1, 5]
    es = max(es, np.abs(s3[i3, 0, 0] - s2[:, 0, 0]).max() / np.abs(s2).max())
    ed = max(ed, np.abs(D3[np.ix_(i3, i3)][:, :, 0, 0] - D2[:, :, 0, 0]).max() / np.abs(D2).max())
print(f"gamma13 = gamma23 = 0 vs the 2-D element, 7-step cyclic path: stress {es:.2e}, tangent {ed:.2e}")
# 3 tangent vs central differences
for name, p, ea in T._states():
    cell = ArrayElementMaterial3D(T._rot(2, 5), 1, material=MAT); T._iso(cell); T._run(cell, p)
    eps = T._axes_strain(cell, ea); sig, D = cell.integrate(eps)
    h = 1e-6 * T.GT; Dfd = np.zeros_like(D)
    for b in range(6):
        ep = eps.copy(); ep[b] += h; em = eps.copy(); em[b] -= h
        Dfd[:, b] = (cell.integrate(ep)[0] - cell.integrate(em)[0]) / (2 * h)
    print(f"tangent vs central differences, {name}: {np.abs(D - Dfd).max() / np.abs(D).max():.2e}")
# 4 compiled vs numpy
cells = [ArrayElementMaterial3D(T._rot(4, 7), 2, material=MAT, law_options={"backend": b}) for b in ("kernel", "numpy")]
e0 = [T._iso(c) for c in cells][0]; rng = np.random.default_rng(3); ws, wd = 0, 0
for k in range(8):
    e = e0 + np.r_[0.02 * e0[:3] * rng.uniform(-1, 1, 3), 0.35 * T.GT * rng.uniform(-1, 1, 3)]
    (s1, D1), (s2, D2) = [c.integrate(T._axes_strain(c, e)) for c in cells]
    [c.commit() for c in cells]
    ws = max(ws, np.abs(s1 - s2).max() / np.abs(s2).max()); wd = max(wd, np.abs(D1 - D2).max() / np.abs(D2).max())
print(f"compiled plane kernel vs numpy law in the cell, 8-step mixed path: stress {ws:.2e}, tangent {wd:.2e}")
