"""Figures of the aggregate's load paths (report Chapters 8.3 and 9): PNG,
matplotlib Agg.  Stress kgf/cm², strains dimensionless, compression positive.

* biaxial: σ1/σ2 against ε1 and ε2, and Poisson's ratio (Figs. 55, 58);
* cyclic isotropic: σ against the volumetric strain (Fig. 65);
* cyclic shear: τ–γ loops (Figs. 66–67), G/G_max and damping against γ_c
  (Figs. 68–69, beside published sand curves when :mod:`.dynamic` is there);
* moduli: D11(K)/D11(1), D22(K)/D22(1) against K (Fig. 70).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _fig(n=1, w=5.2, h=4.0):
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure(figsize=(w * n, h))
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(1, n, i + 1) for i in range(n)]


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    return path


def path_figures(out: Path, path: str, entries, hists):
    """Write the figures of one path's runs into ``out``; returns the paths."""
    fn = {"biaxial": _biaxial, "cyclic-isotropic": _cyclic_iso, "cyclic-shear": _cyclic_shear,
          "moduli": _moduli}.get(path)
    return [] if fn is None else fn(Path(out), entries, hists)


def _biaxial(out, entries, hists):
    fig, (a, b) = _fig(2)
    for e in entries:
        h = hists[e["label"]]
        r = h["sigma1"] / h["sigma2"]
        a.plot(h["eps1"] - h["eps1"][0] * 0, r, label=f"{e['label']} ε1")
        a.plot(h["eps2"], r, "--", label=f"{e['label']} ε2")
        nu = e.get("poisson_ratio", {}).get("along")
        if nu:
            b.plot(r, nu, label=e["label"])
    a.set_xlabel("principal strain (compression +)")
    a.set_ylabel("σ1/σ2")
    a.set_title("biaxial, σ2 held (like Figs. 55, 58)")
    a.legend(fontsize=7)
    b.axhspan(0.02, 0.05, color="0.85", label="report 0.02–0.05")
    b.set_xlabel("σ1/σ2")
    b.set_ylabel("ν = −Δε2/Δε1")
    b.legend(fontsize=7)
    p = _save(fig, out / "biaxial.png")
    return [str(p)]


def _cyclic_iso(out, entries, hists):
    fig, (a,) = _fig(1)
    for e in entries:
        h = hists[e["label"]]
        a.plot(-(h["exx"] + h["eyy"]), h["sigma1"], label=e["label"])
    a.set_xlabel("volumetric strain ε_v (compression +)")
    a.set_ylabel("σ (kgf/cm²)")
    a.set_title("cyclic isotropic compression (like Fig. 65)")
    a.legend(fontsize=7)
    p = _save(fig, out / "cyclic_isotropic.png")
    return [str(p)]


def _cyclic_shear(out, entries, hists):
    fig, (a,) = _fig(1)
    for e in entries:
        h = hists[e["label"]]
        a.plot(h["gamma"], h["tau"], lw=0.8, label=e["label"])
    a.set_xlabel("γ = ε1 − ε2")
    a.set_ylabel("τ = (σ1 − σ2)/2 (kgf/cm²)")
    a.set_title("cyclic shear at constant mean stress (like Figs. 66–67)")
    a.legend(fontsize=7)
    p1 = _save(fig, out / "cyclic_shear_loops.png")
    # dynamic properties of the last cycle of each amplitude
    g, G, D = [], [], []
    for e in entries:
        if e.get("cycles"):
            c = e["cycles"][-1]
            g.append(c["gamma_amplitude"])
            G.append(c["G_ratio"])
            D.append(c["damping"])
    paths = [str(p1)]
    if g:
        o = np.argsort(g)
        g, G, D = np.array(g)[o], np.array(G)[o], np.array(D)[o]
        p2 = out / "dynamic_properties.png"
        from .dynamic import plot_dynamic
        from .materials import KPA_PER_KGF_CM2
        s0 = entries[0]["parameters"]["sigma0"]
        plot_dynamic(p2, [dict(label="aggregate (last cycle)", gamma=g, G_ratio=G, damping=D, style="o-")],
                     mean_stress_kpa=s0 * KPA_PER_KGF_CM2)
        paths.append(str(p2))
    return paths


def _moduli(out, entries, hists):
    fig, (a,) = _fig(1)
    for e in entries:
        m = e.get("moduli") or []
        K = [x["K"] for x in m]
        a.plot(K, [x["D11_ratio"] for x in m], "o-", label=f"D11/D11(1) {e['label']}")
        a.plot(K, [x["D22_ratio"] for x in m], "s--", label=f"D22/D22(1) {e['label']}")
    if entries and entries[0].get("moduli"):
        K = np.array([x["K"] for x in entries[0]["moduli"]])
        a.plot(K, K ** (1 / 3), ":", color="k", label="K^(1/3) (sc array)")
        a.plot(K, K ** 0.44, "-.", color="0.5", label="K^0.44 (V_p ∝ σ_a^0.22, Kopperman et al. 1982)")
    a.set_xlabel("K = σ1/σ2 (σ2 held)")
    a.set_ylabel("constrained modulus ratio")
    a.set_title("constrained moduli (like Fig. 70)")
    a.legend(fontsize=7)
    p = _save(fig, out / "moduli.png")
    return [str(p)]
