"""Robustness and cost of the 3-D sc-array cell's point solve
(skfem_granular/fe/cells/sc_array_3d.py) on random mixed-shear increments
from random histories: n_el points (random array rotations), `steps` steps,
every step a random increment of the three shears (amplitude `amp`·γ_t,
γ_t the sc threshold strain at σ0 = 1 kgf/cm²) and of the three normal
strains (0.05 of the isotropic strain), for 3 seeds.

Prints, per amplitude: the points whose plain Newton solve failed (solved
again in sub-increments), points still failing, µs/point per integrate,
Newton iterations per point, and the ratio of the time with sub-increments
to the time without (max_subdivisions=0: a failing step is skipped, as the
FE solver would cut it) measured back to back in one run.

    python benchmarks/cell3d_robustness.py [amp ...]      (default 0.1 0.4 1.0 2.0)
"""
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

from skfem_granular.fe.cells import ArrayElementMaterial3D
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra

GT = float(ra.threshold_strain("sc", 1.0, QUARTZ_1964))


def run(amp, seed, max_subdivisions, n_el=100, steps=30):
    rng = np.random.default_rng(seed)
    cell = ArrayElementMaterial3D(Rotation.random(n_el, random_state=11).as_matrix(), 1, material=QUARTZ_1964,
                                  max_subdivisions=max_subdivisions)
    e0 = cell.set_isotropic(1.0)
    eps = e0.copy()
    out = dict(points=0, newton_failed=0, failed=0, time=0.0, iters=0, subinc=0, kmax=1)
    for _ in range(steps):
        d = np.zeros_like(eps)
        d[3:] = rng.normal(size=(3, n_el, 1)) * amp * GT
        d[:3] = rng.normal(size=(3, n_el, 1)) * 0.05 * abs(e0[0, 0, 0])
        out["points"] += n_el
        it0, s0 = cell.iterations_total, cell.subincrements_total
        t0 = time.perf_counter()
        try:
            cell.integrate(eps + d)
        except RuntimeError as ex:
            out["time"] += time.perf_counter() - t0
            k = int(str(ex).split("at ")[1].split(" ")[0])
            out["failed"] += k
            out["newton_failed"] += k
            cell.revert()
            continue
        out["time"] += time.perf_counter() - t0
        out["iters"] += cell.iterations_total - it0
        out["subinc"] += cell.subincrements_total - s0
        out["newton_failed"] += cell.last_subdivided
        out["kmax"] = max(out["kmax"], cell.last_subincrements)
        cell.commit()
        eps = eps + d
    return out


def main(amps):
    run(0.1, 0, 10, n_el=4, steps=2)                 # compile / warm up
    for amp in amps:
        tot = {}
        for ms in (0, 10):
            acc = dict(points=0, newton_failed=0, failed=0, time=0.0, iters=0, subinc=0, kmax=1)
            for seed in range(3):
                o = run(amp, seed, ms)
                for k in acc:
                    acc[k] = max(acc[k], o[k]) if k == "kmax" else acc[k] + o[k]
            tot[ms] = acc
        a, b = tot[0], tot[10]
        print(f"increment {amp:g} γt: Newton failed at {b['newton_failed']}/{b['points']} points "
              f"({b['newton_failed'] / b['points']:.2%}); with sub-increments failed {b['failed']} "
              f"(largest K {b['kmax']}, {b['subinc']} point sub-increments); "
              f"{1e6 * b['time'] / b['points']:.0f} µs/point, {b['iters'] / b['points']:.1f} iterations/point; "
              f"without sub-increments: failed {a['failed']} points, {1e6 * a['time'] / a['points']:.0f} µs/point, "
              f"time ratio with/without {b['time'] / a['time']:.2f}", flush=True)


if __name__ == "__main__":
    main([float(x) for x in sys.argv[1:]] or [0.1, 0.4, 1.0, 2.0])
