"""Wall time of drawing each figure of the package (best of REPEAT), with the
contact figure's force-path computations cached so that only drawing is timed.
Prints wall and CPU seconds per figure function (CPU time is the steadier
number on a shared machine).  Usage:
PYTHONPATH=. python benchmarks/figure_timing.py [outdir]"""
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from skfem_granular.loading import registry

REPEAT = 5


def _inputs():
    g = np.linspace(0.0, 2e-4, 60)
    hists, entries = {}, []
    for i, lab in enumerate(("a0", "a45")):
        tau = 0.4 * (1 - np.exp(-g / (4e-5 * (1 + i))))
        s1, s2 = 1.0 + tau, 1.0 - tau
        hists[lab] = dict(gamma=g, tau=tau, sigma1=s1, sigma2=s2, eps1=g / 2, eps2=-g / 2,
                          exx=-g / 3, eyy=-g / 4)
        entries.append(dict(label=lab, parameters={"sigma0": 1.0, "loading": {"probe_sign": "central"}},
                            failure={"gamma": g[-1], "tau": tau[-1]}, G_max=3000.0,
                            poisson_ratio={"along": list(np.linspace(0.02, 0.05, 60))},
                            cycles=[{"gamma_amplitude": 1e-4 * (i + 1), "G_ratio": 0.7 - 0.1 * i,
                                     "damping": 0.03 + 0.01 * i}],
                            moduli=[{"K": k, "D11_ratio": k ** 0.4, "D22_ratio": k ** 0.2,
                                     "D11_ratio_uniform_stress": k ** 0.35,
                                     "D22_ratio_uniform_stress": k ** 0.15} for k in (1, 2, 3)]))
    return entries, hists


def jobs(out):
    from skfem_granular.figures import arrays, stress_map
    from skfem_granular.figures import contact
    from skfem_granular.figures.dynamic import plot_dynamic, plot_monotonic_and_cyclic
    from skfem_granular.figures.aggregate import plot_shear_curves
    from skfem_granular.packings.dynamic_curves import sc_array_curve
    run = contact._run
    cache = {}

    def cached(law, N, T, opts, material, radius):
        k = (law, N.tobytes(), T.tobytes(), repr(sorted(opts.items())))
        if k not in cache:
            cache[k] = run(law, N, T, opts, material, radius)
        return cache[k]
    contact._run = cached
    entries, hists = _inputs()
    gam, G, lam = sc_array_curve(1.0, n=20)
    curves = [dict(label="m", gamma=gam, G_ratio=G, damping=lam, style="o-")]
    pts = np.array([[x, y] for y in range(5) for x in range(5)], float)
    cells = np.array([[j * 5 + i, j * 5 + i + 1, (j + 1) * 5 + i + 1, (j + 1) * 5 + i]
                      for j in range(4) for i in range(4)])
    rng = np.random.default_rng(0)
    fields = {"sigma11_ratio": 1 + 0.1 * rng.standard_normal(16), "sigma22_ratio": 1 + 0.1 * rng.standard_normal(16)}
    runs = [dict(label=e["label"], gamma=hists[e["label"]]["gamma"], q=2 * hists[e["label"]]["tau"],
                 failure=e["failure"]) for e in entries]
    return {
        "contact.verification_figure": lambda: contact.verification_figure(out / "contact.png",
                                                                           law_options={"springs": 400}),
        "arrays.write_array_figures (4 PNG)": lambda: arrays.write_array_figures(out / "arr"),
        "arrays.write_scm_figures (4 PNG)": lambda: arrays.write_scm_figures(out / "scm", verbose=False),
        "plot_dynamic": lambda: plot_dynamic(out / "dyn.png", curves, 98.0665),
        "plot_monotonic_and_cyclic": lambda: plot_monotonic_and_cyclic(
            out / "mc.png", [dict(label="m", tau=hists["a0"]["tau"], gamma=g_, G_max=3000.0)
                             for g_ in [hists["a0"]["gamma"]]],
            [dict(label="c", gamma=[1e-4, 2e-4], G_ratio=[0.8, 0.6], damping=[0.02, 0.05])], 98.0665),
        "plot_shear_curves": lambda: plot_shear_curves(out / "shear.png", runs, title="t"),
        "pure-shear figures (2 PNG)": lambda: registry.get("pure-shear").figures(out, entries, hists),
        "biaxial figures": lambda: registry.get("biaxial").figures(out, entries, hists),
        "cyclic-isotropic figures": lambda: registry.get("cyclic-isotropic").figures(out, entries, hists),
        "cyclic-shear figures (2 PNG)": lambda: registry.get("cyclic-shear").figures(out, entries, hists),
        "moduli figures": lambda: registry.get("moduli").figures(out, entries, hists),
        "stress_map_png (matplotlib)": lambda: stress_map.stress_map_png(out / "sm.png", pts, cells, fields,
                                                                         title="t", backend="matplotlib"),
    }


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    js = jobs(out)
    for f in js.values():       # warm-up: imports, font cache, contact cache
        f()
    total = ctotal = 0.0
    for name, f in js.items():
        ts, cs = [], []
        for _ in range(REPEAT):
            t0, c0 = time.perf_counter(), time.process_time()
            f()
            ts.append(time.perf_counter() - t0)
            cs.append(time.process_time() - c0)
        total += min(ts)
        ctotal += min(cs)
        print(f"{name:42s} wall {min(ts):7.3f} s  cpu {min(cs):7.3f} s")
    print(f"{'total':42s} wall {total:7.3f} s  cpu {ctotal:7.3f} s   (PNGs in {out})")


if __name__ == "__main__":
    main()
