"""Error against run time for cyclic shear (report §9.2, Figs. 66–69).

    python benchmarks/cyclic_accuracy.py [--quick]

Medium 1, σ0 = 1 kgf/cm², α = 45°, τ_c = 0.2 and 0.43 kgf/cm², 2 cycles: the
last cycle's damping ratio and G_sec/G_max against the number of load steps
per cycle, relative to the finest run, with the wall time.  Also the default
(40 steps per cycle) against the number of cycles needed for the loop to
stabilise.  Units kgf/cm²; no asserts — read the table.
"""
import argparse
import time

from skfem_granular.app.run import run_scene


def run(tc, spc, cycles=2):
    t0 = time.perf_counter()
    s, _ = run_scene({"medium": {"name": "medium1"},
                      "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": 45, "amplitudes": [tc],
                                  "cycles": cycles, "steps_per_cycle": spc}})
    e = s["runs"][0]
    return e["cycles"], time.perf_counter() - t0, e


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", help="also write the error/time series to this file")
    a = ap.parse_args()
    spcs = [8, 16, 40, 80] if a.quick else [8, 16, 24, 40, 80, 160]
    print("cyclic shear, medium 1, σ0 = 1 kgf/cm², α = 45°, 2 cycles; last-cycle values")
    print(f"{'τ_c':>5} {'steps/cycle':>11} {'damping':>9} {'G/Gmax':>8} {'Δdamping':>9} {'ΔG/Gmax':>9} "
          f"{'newton':>6} {'wall s':>7}")
    series = {}
    for tc in (0.2, 0.43):
        res = [(spc,) + run(tc, spc)[:2] + (run.__defaults__,) for spc in spcs]
        fin = res[-1][1][-1]
        for spc, cyc, wall, _ in res:
            c = cyc[-1]
            if spc != spcs[-1]:
                series.setdefault("damping", []).append(dict(
                    line=f"τ_c = {tc:g}", setting=str(spc), time=wall,
                    error=abs(c["damping"] - fin["damping"]) / fin["damping"]))
                series.setdefault("G_ratio", []).append(dict(
                    line=f"τ_c = {tc:g}", setting=str(spc), time=wall,
                    error=abs(c["G_ratio"] - fin["G_ratio"]) / fin["G_ratio"]))
            print(f"{tc:5.2f} {spc:11d} {c['damping']:9.5f} {c['G_ratio']:8.5f} "
                  f"{abs(c['damping'] - fin['damping']) / fin['damping']:9.2e} "
                  f"{abs(c['G_ratio'] - fin['G_ratio']) / fin['G_ratio']:9.2e} {'':>6} {wall:7.2f}")
    print("  Δ: relative to the finest run (%d steps per cycle)." % spcs[-1])
    print()
    print("loop stabilisation (40 steps per cycle): damping change from the cycle before")
    cyc, wall, e = run(0.43, 40, cycles=2 if a.quick else 5)
    for c in cyc:
        print(f"  cycle {c['cycle']}: damping {c['damping']:.5f}, G/Gmax {c['G_ratio']:.5f}, "
              f"change {c.get('damping_change', float('nan')):.2e}, γ drift {c['gamma_drift']:.2e}")
    print(f"  stable (change < 1e-3) from cycle {e['stable_from_cycle']}; wall {wall:.1f} s, "
          f"{e['newton_iterations']} Newton iterations")
    if a.json:
        import json
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(series, fh, indent=1)


if __name__ == "__main__":
    main()
