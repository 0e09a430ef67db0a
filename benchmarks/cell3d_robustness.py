"""Robustness and cost of the 3-D sc-array cell's point solve
(skfem_granular/fe/cells/sc_array_3d.py) on random mixed-shear increments
from random histories: n_el points (random array rotations), `steps` steps,
every step a random increment of the three shears (amplitude `amp`·γ_t,
γ_t the sc threshold strain at σ0 = 1 kgf/cm²) and of the three normal
strains (0.05 of the isotropic strain), for 3 seeds.

Prints, per amplitude: the points whose plain Newton solve failed (solved
again with a widened band, then in sub-increments), points still failing,
µs/point per integrate, Newton iterations per point.  With
``--before FILE`` (a copy of sc_array_3d.py of another revision) the same
runs with that revision's cell, back to back in one process, and the time
ratio (a step where that cell fails is skipped, as the FE solver would cut
it).

    python benchmarks/cell3d_robustness.py [--before FILE] [amp ...]   (default 0.1 0.4 1.0 2.0)
    python benchmarks/cell3d_robustness.py [--before FILE] --batch   (µs/point of 2000 virgin points)
    python benchmarks/cell3d_robustness.py --fe [amp ...]   (2000 points × 10 steps: the fallbacks' share)
"""
import importlib.util
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

from skfem_granular.fe.cells import ArrayElementMaterial3D
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra

GT = float(ra.threshold_strain("sc", 1.0, QUARTZ_1964))


def run(cls, amp, seed, n_el=100, steps=30, **kw):
    rng = np.random.default_rng(seed)
    cell = cls(Rotation.random(n_el, random_state=11).as_matrix(), 1, material=QUARTZ_1964, **kw)
    e0 = cell.set_isotropic(1.0)
    eps = e0.copy()
    out = {"points": 0, "newton_failed": 0, "widened": 0, "subdivided": 0, "failed": 0, "time": 0.0, "iters": 0,
           "subinc": 0, "kmax": 1}
    for _ in range(steps):
        d = np.zeros_like(eps)
        d[3:] = rng.normal(size=(3, n_el, 1)) * amp * GT
        d[:3] = rng.normal(size=(3, n_el, 1)) * 0.05 * abs(e0[0, 0, 0])
        out["points"] += n_el
        it0, s0 = cell.iterations_total, getattr(cell, "subincrements_total", 0)
        t0 = time.perf_counter()
        try:
            cell.integrate(eps + d)
        except (RuntimeError, np.linalg.LinAlgError) as ex:        # LinAlgError: a singular tangent (all points)
            out["time"] += time.perf_counter() - t0
            k = int(str(ex).split("at ")[1].split(" ")[0]) if isinstance(ex, RuntimeError) else n_el
            out["failed"] += k
            out["newton_failed"] += k
            cell.revert()
            continue
        out["time"] += time.perf_counter() - t0
        out["iters"] += cell.iterations_total - it0
        out["subinc"] += getattr(cell, "subincrements_total", 0) - s0
        out["newton_failed"] += getattr(cell, "last_failed_plain", 0)
        out["widened"] += getattr(cell, "last_widened", 0)
        out["subdivided"] += getattr(cell, "last_subdivided", 0)
        out["kmax"] = max(out["kmax"], getattr(cell, "last_subincrements", 1))
        cell.commit()
        eps = eps + d
    return out


def _load(path):
    """The cell class of another revision's sc_array_3d.py."""
    spec = importlib.util.spec_from_file_location("sc_array_3d_before", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["sc_array_3d_before"] = mod
    spec.loader.exec_module(mod)
    return mod.ArrayElementMaterial3D


def main(amps, before=None):
    cells = {"after": ArrayElementMaterial3D}
    if before:
        cells = {"before": _load(before), **cells}
    for cls in cells.values():
        run(cls, 0.1, 0, n_el=4, steps=2)                 # compile / warm up
    for amp in amps:
        tot = {}
        for name, cls in cells.items():
            acc = {"points": 0, "newton_failed": 0, "widened": 0, "subdivided": 0, "failed": 0, "time": 0.0, "iters": 0,
           "subinc": 0, "kmax": 1}
            for seed in range(3):
                o = run(cls, amp, seed)
                for k in acc:
                    acc[k] = max(acc[k], o[k]) if k == "kmax" else acc[k] + o[k]
            tot[name] = acc
        b = tot["after"]
        line = (f"increment {amp:g} γt: plain Newton failed at {b['newton_failed']}/{b['points']} points "
                f"({b['newton_failed'] / b['points']:.2%}), widened band {b['widened']}, sub-increments {b['subdivided']}; "
                f"failed in the end {b['failed']} (largest sub-increments {b['kmax']}, {b['subinc']} point sub-increments); "
                f"{1e6 * b['time'] / b['points']:.0f} µs/point, {b['iters'] / b['points']:.1f} iterations/point")
        if "before" in tot:
            a = tot["before"]
            line += (f"; before: failed {a['failed']} points ({a['failed'] / a['points']:.2%}), "
                     f"{1e6 * a['time'] / a['points']:.0f} µs/point, {a['iters'] / a['points']:.1f} iterations/point, "
                     f"time ratio after/before {b['time'] / a['time']:.2f}")
        print(line, flush=True)


def batch_timing(cells, n_el=250, n_qp=8, reps=3):
    """µs/point of one integrate of n_el·n_qp virgin points (random array
    rotations) under random shear increments, the cells back to back (best of
    reps); a cell whose solve fails there is reported as failed."""
    rng = np.random.default_rng(0)
    Q = Rotation.random(n_el, random_state=4).as_matrix()
    made = {k: c(Q, n_qp, material=QUARTZ_1964) for k, c in cells.items()}
    e0 = {k: c.set_isotropic(1.0) for k, c in made.items()}[next(iter(made))]
    for c in made.values():                                   # warm up
        d = np.zeros_like(e0)
        d[3:] = rng.normal(size=(3, n_el, n_qp)) * 0.01 * GT
        c.integrate(e0 + d)
        c.revert()
    n = n_el * n_qp
    for name, amp in (("0.01 γt (stick)", 0.01), ("0.2 γt (partial slip)", 0.2), ("1 γt (sliding)", 1.0)):
        dd = np.zeros_like(e0)
        dd[3:] = rng.normal(size=(3, n_el, n_qp)) * amp * GT
        res = {}
        for _ in range(reps):
            for k, c in made.items():
                t0 = time.perf_counter()
                try:
                    c.integrate(e0 + dd)
                except (RuntimeError, np.linalg.LinAlgError) as ex:
                    res[k] = str(ex)[:60]
                    continue
                t = time.perf_counter() - t0
                c.revert()
                if not isinstance(res.get(k), str) and (k not in res or t < res[k][0]):
                    res[k] = (t, c.last_iterations, getattr(c, "last_failed_plain", 0))
        line = f"{n} points, {name}: "
        for k, r in res.items():
            line += (f"{k}: failed ({r}) " if isinstance(r, str) else
                     f"{k} {1e6 * r[0] / n:.0f} µs/point ({r[1]} iterations, plain failures {r[2]})  ")
        if all(not isinstance(r, str) for r in res.values()) and len(res) == 2:
            line += f"ratio after/before {res['after'][0] / res['before'][0]:.2f}"
        print(line, flush=True)


def fe_batch(amps, n_el=2000, steps=10):
    """A mesh-sized batch (n_el points, one random history, `steps` steps of
    amp·γ_t): plain failures, fallbacks and the share of the integrate time
    spent in them (every solve after the first of a step)."""
    for amp in amps:
        cell = ArrayElementMaterial3D(Rotation.random(n_el, random_state=11).as_matrix(), 1, material=QUARTZ_1964)
        orig = cell._step
        acc = {"first": 0.0, "calls": 0}

        def step(c, ea, rb, orig=orig, acc=acc):
            t0 = time.perf_counter()
            out = orig(c, ea, rb)
            if acc["calls"] == 0:
                acc["first"] += time.perf_counter() - t0
            acc["calls"] += 1
            return out

        cell._step = step
        e0 = cell.set_isotropic(1.0)
        eps = e0.copy()
        rng = np.random.default_rng(0)
        tot, fp, sub, wid, its = 0.0, 0, 0, 0, 0
        for _ in range(steps):
            d = np.zeros_like(eps)
            d[3:] = rng.normal(size=(3, n_el, 1)) * amp * GT
            d[:3] = rng.normal(size=(3, n_el, 1)) * 0.05 * abs(e0[0, 0, 0])
            acc["calls"] = 0
            i0 = cell.iterations_total
            t0 = time.perf_counter()
            cell.integrate(eps + d)
            tot += time.perf_counter() - t0
            its += cell.iterations_total - i0
            fp, sub, wid = fp + cell.last_failed_plain, sub + cell.last_subdivided, wid + cell.last_widened
            cell.commit()
            eps = eps + d
        n = steps * n_el
        print(f"{amp:g} γt, {n_el} points × {steps} steps: plain failures {fp} ({fp / n:.2%}), widened band {wid}, "
              f"sub-incremented {sub}; {1e6 * tot / n:.0f} µs/point, time ratio total/plain solve "
              f"{tot / acc['first']:.2f}; "
              f"{its / n:.1f} point-iterations/point", flush=True)


if __name__ == "__main__":
    args = sys.argv[1:]
    before = None
    if args[:1] == ["--before"]:
        before, args = args[1], args[2:]
    if args[:1] == ["--fe"]:
        fe_batch([float(x) for x in args[1:]] or [0.4, 1.0])
    elif args[:1] == ["--batch"]:
        cells = {"after": ArrayElementMaterial3D}
        if before:
            cells = {"before": _load(before), **cells}
        batch_timing(cells)
    else:
        main([float(x) for x in args] or [0.1, 0.4, 1.0, 2.0], before)
