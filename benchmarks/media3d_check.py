"""Orientation samplers of 3-D media and the linear-elastic oriented-cubic
box (docs/media3d.md).

Run:  python benchmarks/media3d_check.py [--big] [--memory]

Prints plain-text tables:

1. Isotropy of the orientation averages of the sc array's cubic stiffness
   (``regular_arrays.stiffness("sc", 1 kgf/cm²)``, QUARTZ_TABLE3): the
   anisotropy ‖D − D_iso‖/‖D‖ (Mandel norm) of the Voigt and Reuss averages
   for the icosahedral sampler (n = 60, 64, 512) and for Haar draws (RMS
   over 24 seeds, n = 60 … 7680, with √n × RMS).
2. The box: apparent shear moduli (τ/γ of the box mean strain, unit shear
   stresses yz, xz, xy through the Solver; kgf/cm²) and bulk modulus against
   the Reuss and Voigt bounds, for icosahedral boxes [5, 4, 3] (60 cells),
   4³ and (``--big``) 8³, and a random 4³ box; wall time of building the
   Solver and of the 4 solves, and the ratio of the 8³ solve time to the 4³
   one measured in this run.
3. (``--memory``) Peak RSS of one linear-elastic hex20 Solver solve on
   random boxes of 4³ … 12³ elements, each in a fresh process, against
   ``fe.media.run_memory_estimate(n, 8, dim=3)`` (the fit of the 3-D
   memory estimate).
"""
from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from skfem_granular.fe import orientations as ori
from skfem_granular.fe.cells import AnisotropicElasticCell, oriented_stiffness
from skfem_granular.fe.media import run_memory_estimate
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.packings.regular_arrays import stiffness

SC = stiffness("sc", 1.0)


def isotropy_table():
    print("1. anisotropy of orientation averages of the sc cubic stiffness "
          f"(single array: {ori.anisotropy(SC):.3e})")
    print(f"{'sampler':>12} {'n':>6} {'Voigt avg':>10} {'Reuss avg':>10} {'sqrt(n)*RMS':>12}")
    for n in (60, 64, 512):
        Q = ori.sample_orientations(n, "icosahedral", 0)
        print(f"{'icosahedral':>12} {n:>6} {ori.anisotropy(ori.voigt_average(SC, Q)):10.2e} "
              f"{ori.anisotropy(ori.reuss_average(SC, Q)):10.2e} {'':>12}")
    for n in (60, 240, 960, 3840, 7680):
        v = [ori.anisotropy(ori.voigt_average(SC, ori.sample_orientations(n, "random", s))) for s in range(24)]
        r = [ori.anisotropy(ori.reuss_average(SC, ori.sample_orientations(n, "random", s))) for s in range(24)]
        rv, rr = np.sqrt(np.mean(np.square(v))), np.sqrt(np.mean(np.square(r)))
        print(f"{'Haar (RMS)':>12} {n:>6} {rv:10.2e} {rr:10.2e} {rv * np.sqrt(n):12.4f}")


def box(cells, orientations, seed=0):
    t0 = time.perf_counter()
    mm = build_mesh_3d(random_medium_3d(cells, seed=seed, orientations=orientations), L=1.0)
    b = mm.basis()
    cell = AnisotropicElasticCell(oriented_stiffness(SC, mm.rotations), b.nelems, b.X.shape[1])
    s = Solver(b, cell, L=1.0)
    t1 = time.perf_counter()
    G = []
    for a in (3, 4, 5):
        sig = np.zeros(6)
        sig[a] = 1.0
        s.solve_step(sig)
        s.commit()
        G.append(1.0 / s.mean_strain()[a])
    s.solve_step(-np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    s.commit()
    K = -1.0 / (3.0 * s.mean_strain()[0])
    t2 = time.perf_counter()
    return dict(N=b.N, G=np.array(G), K=K, setup=t1 - t0, solve=t2 - t1, Q=mm.rotations,
                solver=s.linear_solver)


def box_table(big):
    bd = ori.cubic_bounds(SC)
    print(f"\n2. oriented-cubic boxes (hex20, 2x2x2 points, unit shear stresses; kgf/cm²): "
          f"K = {bd['K']:.4f}, G_Reuss = {bd['G_reuss']:.4f}, G_Voigt = {bd['G_voigt']:.4f}, "
          f"G_Hill = {bd['G_hill']:.4f}")
    print("   (own Reuss: the smallest of the box's three 1/<S>_aa; own Voigt: the largest <D>_aa)")
    print(f"{'box':>16} {'DOFs':>6} {'G_yz':>10} {'G_xz':>10} {'G_xy':>10} {'own Reuss':>10} {'own Voigt':>10} "
          f"{'K/K_cubic-1':>12} {'setup s':>8} {'solve s':>8}")
    cases = [((5, 4, 3), "icosahedral"), ((4, 4, 4), "icosahedral"), ((4, 4, 4), "random")]
    if big:
        cases.append(((8, 8, 8), "icosahedral"))
    times = {}
    for cells, kind in cases:
        r = box(cells, kind)
        S = np.linalg.inv(ori.reuss_average(SC, r["Q"]))
        V = ori.voigt_average(SC, r["Q"])
        lo = min(1.0 / S[a, a] for a in (3, 4, 5))
        hi = max(V[a, a] for a in (3, 4, 5))
        name = f"{kind[:4]} {cells[0]}x{cells[1]}x{cells[2]}"
        times[(cells, kind)] = r["solve"]
        print(f"{name:>16} {r['N']:>6} {r['G'][0]:10.4f} {r['G'][1]:10.4f} {r['G'][2]:10.4f} {lo:10.4f} {hi:10.4f} "
              f"{r['K'] / bd['K'] - 1:12.1e} {r['setup']:8.2f} {r['solve']:8.2f}")
    if big:
        ratio = times[((8, 8, 8), "icosahedral")] / times[((4, 4, 4), "icosahedral")]
        print(f"solve time 8^3 / 4^3 (same run): {ratio:.1f}")


_PEAK = """
import resource, sys
import numpy as np
from skfem_granular.fe.cells import AnisotropicElasticCell, oriented_stiffness
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.packings.regular_arrays import stiffness
n = int(sys.argv[1])
mm = build_mesh_3d(random_medium_3d((n, n, n), seed=0), L=1.0)
b = mm.basis()
cell = AnisotropicElasticCell(oriented_stiffness(stiffness("sc", 1.0), mm.rotations), b.nelems, b.X.shape[1])
s = Solver(b, cell, L=1.0)
s.solve_step(np.array([0, 0, 0, 0, 0, 1.0]))
print(b.N, s.linear_solver, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def memory_table():
    print("\n3. peak RSS of one hex20 solve (fresh process) against the 3-D estimate")
    print(f"{'box':>6} {'elements':>8} {'DOFs':>6} {'solver':>8} {'peak MB':>8} {'estimate MB':>11}")
    for n in (4, 6, 8, 10, 12):
        out = subprocess.run([sys.executable, "-c", _PEAK, str(n)], capture_output=True, text=True, check=True)
        N, solver, mb = out.stdout.split()
        est = run_memory_estimate(n ** 3, 8, dim=3) / 2**20
        print(f"{f'{n}^3':>6} {n ** 3:>8} {N:>6} {solver:>8} {float(mb):8.0f} {est:11.0f}")


if __name__ == "__main__":
    isotropy_table()
    box_table("--big" in sys.argv[1:])
    if "--memory" in sys.argv[1:]:
        memory_table()
