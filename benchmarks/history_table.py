"""Bounded history of the yield-cone law: merge error against cost.

    python benchmarks/history_table.py [--quick] [--cycles N]

Cyclic shear of medium 1 (σ0 = 1 kgf/cm², α = 45°, τ_c = 0.43 kgf/cm², 40
steps per cycle; report §9.2) and the default monotonic scene (medium 2,
α = 0°, to failure) for several (capacity, merge_tol) settings of the
yield-cone kernel, beside the unbounded history (capacity 1000, merge_tol 0:
only exactly redundant breakpoints merged).  Columns: groups per contact at the
end (largest), merges, the run's merge error (largest over the contacts of
the sum of a contact's merge errors, relative in δ), the last cycle's G_sec,
damping and γ_c against the unbounded run, and the cost per cycle — first
and last ten cycles — as a ratio to the unbounded run's first cycles (ratios
in one run: the machine is noisy).  Units kgf/cm².  No asserts — read the
table; docs/history.md quotes it.
"""
import argparse
import time

import numpy as np

from skfem_granular import QUARTZ_1964
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import StepControl, cyclic_shear, pure_shear
from skfem_granular.fe.media import build_mesh, load_medium

SETTINGS = [(1000, 0.0), (64, 1e-10), (32, 1e-8), (16, 1e-8), (16, 1e-6), (8, 1e-6), (4, 1e-4)]


def solver_for(medium, capacity, tol):
    mm = build_mesh(load_medium(medium))
    b = mm.basis(reduced=True)
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1], material=QUARTZ_1964,
                               law_options=dict(capacity=capacity, merge_tol=tol))
    return Solver(b, mat, mm.L, max_iterations=30), mat


def cyclic(capacity, tol, cycles, spc=40):
    sol, mat = solver_for("medium1", capacity, tol)
    stamps = []

    def on_step(row, solver):
        stamps.append(time.perf_counter())

    t0 = time.perf_counter()
    r = cyclic_shear(sol, 1.0, 45.0, 0.43, cycles, spc, StepControl(), on_step=on_step)
    wall = time.perf_counter() - t0
    st = np.array(stamps)
    q = max(1, spc // 4)
    # the end of cycle k is step q + k*spc (1-based)
    ends = [st[q - 1 + k * spc] for k in range(cycles + 1) if q - 1 + k * spc < st.size]
    per_cycle = np.diff(ends)
    return dict(r=r, wall=wall, per_cycle=per_cycle, hist=mat.history())


def monotonic(capacity, tol):
    sol, mat = solver_for("medium2", capacity, tol)
    t0 = time.perf_counter()
    r = pure_shear(sol, 1.0, 0.0, StepControl())
    return dict(ratio=r.failure["ratio"], gamma=r.failure["gamma"], wall=time.perf_counter() - t0,
                hist=mat.history())


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="20 cycles, fewer settings")
    ap.add_argument("--cycles", type=int, default=None)
    a = ap.parse_args(argv)
    cycles = a.cycles or (20 if a.quick else 100)
    settings = SETTINGS if not a.quick else [(1000, 0.0), (32, 1e-8), (8, 1e-6), (4, 1e-4)]
    print(f"cyclic shear, medium 1, σ0 = 1, α = 45°, τ_c = 0.43 kgf/cm², 40 steps/cycle, {cycles} cycles")
    rows = []
    for cap, tol in settings:
        c = cyclic(cap, tol, cycles)
        m = monotonic(cap, tol)
        rows.append((cap, tol, c, m))
        print(f"  done capacity {cap} tol {tol:g}: {c['wall']:.1f} s", flush=True)
    ref_c, ref_m = rows[0][2], rows[0][3]
    last_ref = ref_c["r"].cycles[-1]
    base = np.mean(ref_c["per_cycle"][:10])
    print()
    print(f"{'capacity':>8} {'merge_tol':>9} {'groups':>6} {'merges':>8} {'merge err':>9} "
          f"{'ΔG_sec':>9} {'Δdamping':>9} {'Δγ_c':>9} {'cost first':>10} {'cost last':>9} "
          f"{'Δτ_f':>9} {'Δγ_f':>9} {'mono s':>6}")
    for cap, tol, c, m in rows:
        lc = c["r"].cycles[-1]
        rel = lambda k: abs(lc[k] - last_ref[k]) / abs(last_ref[k])
        pc = c["per_cycle"]
        print(f"{cap:8d} {tol:9.0e} {c['hist']['groups_max']:6d} {c['hist']['merges']:8d} "
              f"{c['hist']['merge_error']:9.1e} {rel('G_secant'):9.1e} {rel('damping'):9.1e} "
              f"{rel('gamma_amplitude'):9.1e} {np.mean(pc[:10]) / base:10.2f} {np.mean(pc[-10:]) / base:9.2f} "
              f"{abs(m['ratio'] - ref_m['ratio']) / ref_m['ratio']:9.1e} "
              f"{abs(m['gamma'] - ref_m['gamma']) / ref_m['gamma']:9.1e} {m['wall']:6.2f}")
    print("  Δ: relative to the first row (unbounded history); cost: mean wall time per cycle over the first")
    print("  and the last ten cycles, over the unbounded run's first ten cycles.")
    print(f"  unbounded: τ_f/σ0 = {ref_m['ratio']:.4f}, γ_f = {ref_m['gamma']:.4e}; last cycle G_sec = "
          f"{last_ref['G_secant']:.2f} kgf/cm², damping {last_ref['damping']:.5f}")


if __name__ == "__main__":
    main()
