"""Speed of the compiled mdr law (skfem_granular/contact/mdr_kernel.py)
against the yield-cone kernel and against the numpy mdr law, in one run.

1. The FE element: medium 2, pure shear at σ0 = 1 kgf/cm², α = 0, to
   τ = 0.2 σ0 (scene below), yield-cone and mdr (compiled) interleaved
   ``--repeat`` times: wall time per Newton iteration of the whole run and
   time per call of the element's ``integrate`` (the contact law's share);
   ``--numpy`` adds one run of the numpy mdr (``MDRLaw.compiled = False``,
   about 2.5 min).
2. ``--failure``: the same scene to failure, yield-cone and mdr (compiled).
3. A 161-point force path through ``follow_force_path(..., law="mdr")``
   (20 substeps per leg, 2000 springs), compiled and numpy, with the largest
   difference in δ: T on a line, then the same magnitudes turning in the plane.

    python benchmarks/mdr_speed.py [--repeat 3] [--numpy] [--failure] [--no-path]

Ratios are medians over the repeats, measured side by side (the machine is
shared: absolute times are noisy).  Units: kgf, cm, kgf/cm².
"""
import argparse
import statistics
import time

import numpy as np

from skfem_granular.app.run import run_scene
from skfem_granular.contact.drives import follow_force_path
from skfem_granular.contact.mdr import MDRLaw
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial


def scene(law, to_failure=False):
    loading = {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0, "to_failure": to_failure}
    if not to_failure:
        loading["targets"] = [0.2]
    return {"medium": {"name": "medium2"}, "contact": {"law": law}, "loading": loading,
            "output": {"vtu": False}}


class IntegrateTimer:
    """Wraps ArrayElementMaterial.integrate to count calls and their time."""

    def __init__(self):
        self.calls = 0
        self.time = 0.0
        self._orig = ArrayElementMaterial.integrate
        timer = self

        def integrate(self_, strain):
            t = time.perf_counter()
            try:
                return timer._orig(self_, strain)
            finally:
                timer.time += time.perf_counter() - t
                timer.calls += 1

        ArrayElementMaterial.integrate = integrate

    def reset(self):
        self.calls, self.time = 0, 0.0

    def close(self):
        ArrayElementMaterial.integrate = self._orig


def run(law, timer, to_failure=False):
    timer.reset()
    t = time.perf_counter()
    summary, hist = run_scene(scene(law, to_failure))
    wall = time.perf_counter() - t
    r = summary["runs"][0]
    return dict(wall=wall, its=r["newton_iterations"], steps=r["steps"], status=r["status"],
                gamma=np.asarray(hist[r["label"]]["gamma"], dtype=float),
                integrate=timer.time / max(timer.calls, 1), calls=timer.calls,
                tau=float(r["failure"]["tau"]) / 1.0 if r.get("failure") else np.nan)   # σ0 = 1 kgf/cm²


def show(name, r):
    print(f"  {name:16} wall {r['wall']:8.3f} s  steps {r['steps']:4d}  Newton its {r['its']:4d}  "
          f"per it {1e3 * r['wall'] / r['its']:9.2f} ms  integrate {1e3 * r['integrate']:9.3f} ms/call "
          f"({r['calls']} calls)  {r['status']}")


def element(repeat, numpy_too):
    print("element: medium 2, pure shear σ0 = 1 kgf/cm², α = 0, to τ = 0.2 σ0")
    timer = IntegrateTimer()
    try:
        run("yield-cone", timer)             # warm: compile / load the kernels
        run("mdr", timer)
        res = {"yield-cone": [], "mdr": []}
        for _ in range(repeat):
            for law in res:
                r = run(law, timer)
                res[law].append(r)
                show(law, r)
        if numpy_too:
            MDRLaw.compiled = False
            try:
                r = run("mdr", timer)
            finally:
                MDRLaw.compiled = True
            show("mdr (numpy)", r)
            res["mdr (numpy)"] = [r]
            g = res["mdr"][-1]["gamma"]
            print(f"  mdr compiled against numpy: max|γ − γ_numpy| / max|γ| = "
                  f"{np.abs(g - r['gamma']).max() / np.abs(r['gamma']).max():.2e} over the history")
    finally:
        timer.close()
    med = {k: (statistics.median(x["wall"] / x["its"] for x in v), statistics.median(x["integrate"] for x in v))
           for k, v in res.items()}
    y = med["yield-cone"]
    for k, (it, integ) in med.items():
        print(f"  ratio {k:12} / yield-cone: per Newton iteration {it / y[0]:7.2f}×, "
              f"per integrate call {integ / y[1]:7.2f}×")
    if "mdr (numpy)" in med:
        print(f"  speed-up of mdr per Newton iteration, numpy / compiled: {med['mdr (numpy)'][0] / med['mdr'][0]:.1f}×")


def failure():
    print("element: the same scene to failure")
    timer = IntegrateTimer()
    try:
        out = {law: run(law, timer, to_failure=True) for law in ("yield-cone", "mdr")}
    finally:
        timer.close()
    for law, r in out.items():
        show(law, r)
        print(f"    failure τ/σ0 = {r['tau']:.6g}")
    y, m = out["yield-cone"], out["mdr"]
    print(f"  ratio mdr / yield-cone: wall {m['wall'] / y['wall']:.2f}×, per Newton iteration "
          f"{(m['wall'] / m['its']) / (y['wall'] / y['its']):.2f}×")


def force_path():
    print("force path: 161 points, 20 substeps per leg, mdr 2000 springs")
    t = np.linspace(0.0, 1.0, 161)
    N = 1.81 + 0.2 * np.sin(2 * np.pi * t)
    f = MDRLaw().f
    T = 0.8 * f * N * np.sin(3 * np.pi * t) * np.minimum(1.0, 4 * t)
    follow_force_path(N[:3], T[:3], law="mdr")          # warm
    t0 = time.perf_counter()
    c = follow_force_path(N, T, law="mdr")
    tc = time.perf_counter() - t0
    ref = MDRLaw()
    ref.compiled = False
    t0 = time.perf_counter()
    r = follow_force_path(N, T, law=ref)
    tn = time.perf_counter() - t0
    dev = np.abs(c.tangential - r.tangential).max() / np.abs(r.tangential).max()
    print(f"  line:  numpy {tn:8.3f} s   compiled {tc:8.3f} s   speed-up {tn / tc:7.1f}×   "
          f"max|δ_compiled − δ_numpy| / max|δ| = {dev:.2e}")
    # the same magnitudes with T turning in its plane (two turns)
    th = 4 * np.pi * t
    T2 = np.abs(T)[:, None] * np.stack([np.cos(th), np.sin(th)], axis=1)
    t0 = time.perf_counter()
    c = follow_force_path(N, T2, law="mdr")
    tc = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = follow_force_path(N, T2, law=ref)
    tn = time.perf_counter() - t0
    dev = np.abs(c.tangential - r.tangential).max() / np.abs(r.tangential).max()
    print(f"  plane: numpy {tn:8.3f} s   compiled {tc:8.3f} s   speed-up {tn / tc:7.1f}×   "
          f"max|δ_compiled − δ_numpy| / max|δ| = {dev:.2e}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy", action="store_true", help="also run the element with the numpy mdr (~2.5 min)")
    ap.add_argument("--failure", action="store_true", help="also run to failure")
    ap.add_argument("--no-path", action="store_true", help="skip the force path")
    a = ap.parse_args()
    element(a.repeat, a.numpy)
    if a.failure:
        failure()
    if not a.no_path:
        force_path()


if __name__ == "__main__":
    main()
