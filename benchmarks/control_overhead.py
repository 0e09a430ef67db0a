"""Cost of one Newton iteration under strain control (bordered system, one
LU of K_ff and a two-column solve) against stress control (one LU, one
solve), at the same state, interleaved in one run; and the cost of the
stability record per converged step (det K sign, the critical mode, the
symmetric part's eigenvalue nearest zero).

    python benchmarks/control_overhead.py [--media medium2] [--subdivide 1,2] [--repeat 15]

Ratios are medians over the repeats (the machine is shared: absolute times
are noisy, ratios measured side by side are not).
"""
import argparse
import time

import numpy as np

from skfem_granular.fe.newton import LinearConstraint, LoadControl, Solver
from skfem_granular.fe.stability import state_stability
from skfem_granular.fe.stepping import StrainControl
from skfem_granular.loading.axes import gamma_weights, strain_vector
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import principal_to_fe
from skfem_granular.fe.media import build_mesh, load_medium


def stress_iteration(sol, u, f_ext):
    """One iteration of the Newton loop under load control (stress):
    integrate, residual, tangent on the free DOFs, factor, one solve."""
    fr = sol.free
    sig, D = sol.material.integrate(sol.asm.strain(u))
    r = (sol.asm.force(sig) - f_ext)[fr]
    K = sol.asm.stiffness(D, fr)
    sol.linear.factor(K)
    du, _ = LoadControl().increment(sol.linear, r, 0.0, None, None, 1, rtol=1e-10)
    sol.material.revert()
    return du


def strain_iteration(sol, cp, u, lam, target):
    """The same iteration under strain control: the bordered increment
    (one factorisation, a two-column solve)."""
    fr = sol.free
    sig, D = sol.material.integrate(sol.asm.strain(u))
    r = (sol.asm.force(sig) - cp.f0 - lam * cp.g)[fr]
    con = LinearConstraint(cp.c[fr], target, cp.scale)
    h, _ = con.residual(u[fr], None)
    K = sol.asm.stiffness(D, fr)
    sol.linear.factor(K)
    con.increment(sol.linear, r, h, cp.g[fr], None, 1, rtol=1e-10)
    sol.material.revert()
    return K


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--media", default="medium2")
    ap.add_argument("--subdivide", default="1,2")
    ap.add_argument("--repeat", type=int, default=15)
    a = ap.parse_args()
    print(f"{'medium':8} {'sub':>3} {'dofs':>7} {'stress it ms':>12} {'strain it ms':>12} {'ratio':>6} "
          f"{'stab/it (no eig)':>16} {'stab/it (eig)':>13}")
    for med in a.media.split(","):
        for sub in map(int, a.subdivide.split(",")):
            mm = build_mesh(load_medium(med), subdivide=sub)
            b = mm.basis()
            sol = Solver(b, ArrayElementMaterial(mm.beta, b.X.shape[1]), mm.L)
            sol.set_isotropic(1.0)
            tau = 0.3
            sol.solve_step(principal_to_fe(1.0 + tau, 1.0 - tau, 0.0))   # a sheared state with slip history
            sol.commit()
            cp = StrainControl(sol, principal_to_fe(1.0, 1.0, 0.0), principal_to_fe(1.0, -1.0, 0.0),
                               strain_vector(sol, gamma_weights(0.0)), 1e-3)
            u = sol.u.copy()
            f_ext = sol.external(principal_to_fe(1.0 + tau, 1.0 - tau, 0.0))
            g = cp.gamma()
            ts, tn, tst, tse = [], [], [], []
            for _ in range(a.repeat):
                t = time.perf_counter(); stress_iteration(sol, u, f_ext); ts.append(time.perf_counter() - t)
                t = time.perf_counter(); K = strain_iteration(sol, cp, u, tau, g); tn.append(time.perf_counter() - t)
                lu = sol.linear.factor_of_current()
                t = time.perf_counter(); state_stability(K, cp.g[sol.free], lu, eig=False); tst.append(time.perf_counter() - t)
            for _ in range(max(3, a.repeat // 5)):
                t = time.perf_counter(); state_stability(K, cp.g[sol.free], lu, eig=True); tse.append(time.perf_counter() - t)
            ms, mn = np.median(ts), np.median(tn)
            print(f"{med:8} {sub:3d} {sol.free.size:7d} {1e3 * ms:12.2f} {1e3 * mn:12.2f} {mn / ms:6.3f} "
                  f"{np.median(tst) / ms:16.2f} {np.median(tse) / ms:13.2f}", flush=True)


if __name__ == "__main__":
    main()
