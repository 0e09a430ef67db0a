"""Numbers of Chapters 8.3 and 9 beside the report's (medium 1 unless noted).

    python benchmarks/chapter9_table.py [--out DIR]

Biaxial (Figs. 55, 58), cyclic isotropic 3 ± 2 kgf/cm² (Fig. 65), cyclic pure
shear α = 45°, τ_c = 0.2 … 0.43 kgf/cm² (Figs. 66–69) with the sc array's
closed form (Dobry et al. 1982) at the same γ_c, and constrained moduli of
medium 4 against K (Fig. 70).  σ in kgf/cm².  With ``--out DIR`` also
``DIR/fig68_monotonic_and_cyclic.png``: the monotonic G/G_max of pure shear
(the report's Fig. 68a measure), the cyclic secants and the Seed–Idriss bounds
in one figure.
"""
import argparse
import time
from pathlib import Path

import numpy as np

from skfem_granular import KPA_PER_KGF_CM2, QUARTZ_1964
from skfem_granular.packings.dynamic_curves import darendeli, sc_array_pure_shear
from skfem_granular.figures.dynamic import plot_monotonic_and_cyclic
from skfem_granular.app.run import run_scene


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="directory for the Fig. 68a figure (monotonic and cyclic G/G_max)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    s, _ = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "biaxial", "sigma0": 1.0}})
    e = s["runs"][0]
    nu, f = e["poisson_ratio"], e["failure"]
    print("biaxial, medium 1, σ2 = 1 held (report: ν 0.02–0.05; obliquity as in constant-mean-stress shear)")
    print(f"  ν initial {nu['initial']:.4f}, mean to half failure {nu['mean_to_half_failure']:.4f}, "
          f"at failure {nu['at_failure']:.4f}; σ1/σ2 at failure {f['ratio']:.4f}, "
          f"(σ1−σ2)/(σ1+σ2) {f['obliquity']:.4f}")
    s, _ = run_scene({"medium": {"name": "medium1"},
                      "loading": {"path": "cyclic-isotropic", "sigma0": 3.0, "amplitude": 2.0, "cycles": 3}})
    print("cyclic isotropic 3 ± 2, medium 1 (report: nonlinear elastic, no loop)")
    print(f"  loop closure per cycle {s['runs'][0]['loop_closure']['per_cycle']}")
    amps = [0.2, 0.3, 0.35, 0.4, 0.43]
    s, _ = run_scene({"medium": {"name": "medium1"},
                      "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": 45, "amplitudes": amps,
                                  "cycles": 3, "steps_per_cycle": 40}})
    print("cyclic pure shear, medium 1, σ0 = 1, α = 45°, 3 cycles, 40 steps/cycle (report Figs. 66–69)")
    print(f"  {'τ_c':>5} {'γ_c':>10} {'G/Gmax':>7} {'λ %':>6} {'λ1 %':>6} {'sc G/Gmax':>9} {'sc λ %':>7} "
          f"{'Darendeli G/Gmax':>16} {'λ %':>6}")
    for r in s["runs"]:
        c, c1 = r["cycles"][-1], r["cycles"][0]
        gsc, dsc = sc_array_pure_shear(np.array([c["gamma_amplitude"]]), 1.0, QUARTZ_1964)
        gd, dd = darendeli(np.array([c["gamma_amplitude"]]), KPA_PER_KGF_CM2)
        print(f"  {c['amplitude']:5.2f} {c['gamma_amplitude']:10.3e} {c['G_ratio']:7.4f} {100 * c['damping']:6.3f} "
              f"{100 * c1['damping']:6.3f} {float(gsc[0]):9.4f} {100 * float(dsc[0]):7.3f} {float(gd[0]):16.4f} "
              f"{100 * float(dd[0]):6.3f}")
    if args.out:
        sm, hm = run_scene({"medium": {"name": "medium1"},
                            "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 45}})
        em = sm["runs"][0]
        hh = hm[em["label"]]
        cyc = [r["cycles"][-1] for r in s["runs"]]
        Path(args.out).mkdir(parents=True, exist_ok=True)
        p = plot_monotonic_and_cyclic(
            Path(args.out) / "fig68_monotonic_and_cyclic.png",
            [dict(label="medium 1, α = 45°", tau=hh["tau"], gamma=hh["gamma"], G_max=em["G_max"])],
            [dict(label="medium 1, α = 45° (last of 3 cycles)", gamma=[c["gamma_amplitude"] for c in cyc],
                  G_ratio=[c["G_ratio"] for c in cyc], damping=[c["damping"] for c in cyc])],
            mean_stress_kpa=KPA_PER_KGF_CM2)
        print(f"  wrote {p} (monotonic G/G_max of pure shear, cyclic secants, Seed–Idriss bounds)")
    K = [1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5]
    s, _ = run_scene({"medium": {"name": "medium4"},
                      "loading": {"path": "moduli", "sigma0": 1.0, "ratios": K, "probe": 0.01}})
    m = s["runs"][0]["moduli"]
    print("constrained moduli, medium 4, σ2 = 1 held, probes ±0.01 (report Fig. 70: D11 rises with σ1, D22 constant)")
    for x in m:
        print(f"  K {x['K']:.2f}: D11 {x['D11']:.1f}, D22 {x['D22']:.1f} kgf/cm²; D11/D11(1) {x['D11_ratio']:.4f} "
              f"(K^1/3 {x['K'] ** (1 / 3):.4f}), D22/D22(1) {x['D22_ratio']:.4f}")
    Kk = np.array([x["K"] for x in m])
    sl = np.polyfit(np.log(Kk), np.log([x["D11_ratio"] for x in m]), 1)[0]
    print(f"  log-slope of D11/D11(1) against K: {sl:.3f} (sc array 1/3; Kopperman et al. V_p ∝ σ^0.22 → 0.44)")
    if s["runs"][0]["message"]:
        print("  ", s["runs"][0]["message"])
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
