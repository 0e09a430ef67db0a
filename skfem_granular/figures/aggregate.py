"""Figures of the aggregate's load paths (report Chapters 8.3 and 9): PNG,
drawn on the package's canvas (:mod:`skfem_granular.figures.canvas`).
Stress kgf/cm², strains dimensionless, compression positive.

* biaxial: σ1/σ2 against ε1 and ε2, and Poisson's ratio (Figs. 55, 58);
* cyclic isotropic: σ against the volumetric strain (Fig. 65);
* cyclic shear: τ–γ loops (Figs. 66–67), G/G_max and damping against γ_c
  (Figs. 68–69, beside published sand curves, :mod:`.dynamic`);
* moduli: D11(K)/D11(1), D22(K)/D22(1) against K (Fig. 70);
* pure shear: (σ1 − σ2) against γ (Fig. 50, :func:`plot_shear_curves`) and
  the monotonic G/G_max.

Each load path's entry in :mod:`skfem_granular.loading.registry` names its
figure function here.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from skfem_granular.materials import KPA_PER_KGF_CM2
from skfem_granular.figures.canvas import DPI, new_figure, save
from skfem_granular.figures.dynamic import plot_dynamic

#: size (inches) of one panel of the load-path figures
_PANEL = (5.2, 4.0)


def _fig(n=1):
    """A figure of ``n`` load-path panels side by side; (fig, list of axes)."""
    fig, axes = new_figure(1, n, size=(_PANEL[0] * n, _PANEL[1]), squeeze=False)
    return fig, list(axes[0])


def _failure_point(f):
    """(γ, q) of a failure marker: a dict with gamma and q (or tau, q = 2τ),
    or a (γ, q) pair; None if absent."""
    if f is None:
        return None
    if isinstance(f, dict):
        g = f.get("gamma")
        q = f.get("q")
        if q is None and f.get("tau") is not None:
            q = 2.0 * float(f["tau"])
        if g is None or q is None:
            return None
        return float(g), float(q)
    g, q = f
    return float(g), float(q)


def plot_shear_curves(path, runs, title: str | None = None, dpi: int = DPI) -> Path:
    """(σ1 − σ2) against γ = ε1 − ε2 for every run, like the report's Fig. 50.

    runs : list of dicts with ``label``, ``gamma`` (array), ``q`` (array,
        σ1 − σ2 in kgf/cm²) and optionally ``failure`` (dict with gamma and q
        or tau, or a (γ, q) pair) marked with a cross.
    Returns ``Path(path)``.
    """
    fig, ax = new_figure(size=(6.4, 4.8))
    markers_done = False
    for i, r in enumerate(runs):
        g = np.asarray(r["gamma"], dtype=float)
        q = np.asarray(r["q"], dtype=float)
        if g.shape != q.shape:
            raise ValueError(f"run {r.get('label', i)!r}: gamma and q differ in shape {g.shape} vs {q.shape}")
        (line,) = ax.plot(g, q, "-", lw=1.2, label=str(r.get("label", f"run {i}")))
        fp = _failure_point(r.get("failure"))
        if fp is not None:
            ax.plot([fp[0]], [fp[1]], "x", color=line.get_color(), ms=8, mew=1.5,
                    label=None if markers_done else "failure")
            markers_done = True
    ax.set_xlabel("γ = ε1 − ε2")
    ax.set_ylabel("σ1 − σ2 (kgf/cm²)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax.grid(True, alpha=0.3)
    if runs:
        ax.legend(fontsize="small", loc="lower right")
    if title:
        ax.set_title(title)
    return save(fig, path, dpi=dpi)


def pure_shear_figures(out, entries, hists):
    """(σ1 − σ2) against γ of every run (like Fig. 50) and the monotonic
    secant G/G_max = (τ/γ)/G_max of each run beside the published sand
    curves (:func:`skfem_granular.figures.dynamic.plot_dynamic`)."""
    out = Path(out)
    curves = []
    for e in entries:
        h = hists[e["label"]]
        fail = e.get("failure")
        curves.append(dict(label=e["label"], gamma=h["gamma"], q=h["sigma1"] - h["sigma2"],
                           failure=None if not fail else {"gamma": fail["gamma"], "tau": fail["tau"]}))
    p1 = out / "shear_curves.png"
    plot_shear_curves(p1, curves, title="pure shear at constant mean stress (like Fig. 50)")
    paths = [str(p1)]
    dyn = []
    for e in entries:
        h = hists[e["label"]]
        if e.get("G_max") and h["gamma"].size:
            dyn.append(dict(label=f"{e['label']} (monotonic)", gamma=h["gamma"],
                            G_ratio=(h["tau"] / h["gamma"]) / e["G_max"], damping=None, style="-"))
    if dyn:
        s0 = entries[0]["parameters"]["sigma0"]
        p2 = out / "dynamic_properties.png"
        plot_dynamic(p2, dyn, mean_stress_kpa=s0 * KPA_PER_KGF_CM2)
        paths.append(str(p2))
    return paths


def biaxial_figures(out, entries, hists):
    out = Path(out)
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
    p = save(fig, out / "biaxial.png")
    return [str(p)]


def cyclic_isotropic_figures(out, entries, hists):
    fig, (a,) = _fig(1)
    for e in entries:
        h = hists[e["label"]]
        a.plot(-(h["exx"] + h["eyy"]), h["sigma1"], label=e["label"])
    a.set_xlabel("volumetric strain ε_v (compression +)")
    a.set_ylabel("σ (kgf/cm²)")
    a.set_title("cyclic isotropic compression (like Fig. 65)")
    a.legend(fontsize=7)
    p = save(fig, out / "cyclic_isotropic.png")
    return [str(p)]


def cyclic_shear_figures(out, entries, hists):
    fig, (a,) = _fig(1)
    for e in entries:
        h = hists[e["label"]]
        a.plot(h["gamma"], h["tau"], lw=0.8, label=e["label"])
    a.set_xlabel("γ = ε1 − ε2")
    a.set_ylabel("τ = (σ1 − σ2)/2 (kgf/cm²)")
    a.set_title("cyclic shear at constant mean stress (like Figs. 66–67)")
    a.legend(fontsize=7)
    p1 = save(fig, out / "cyclic_shear_loops.png")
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
        s0 = entries[0]["parameters"]["sigma0"]
        plot_dynamic(p2, [dict(label="aggregate (last cycle)", gamma=g, G_ratio=G, damping=D, style="o-")],
                     mean_stress_kpa=s0 * KPA_PER_KGF_CM2)
        paths.append(str(p2))
    return paths


def moduli_figures(out, entries, hists):
    fig, (a,) = _fig(1)
    for e in entries:
        m = e.get("moduli") or []
        K = [x["K"] for x in m]
        sign = e["parameters"]["loading"].get("probe_sign", "central")
        a.plot(K, [x["D11_ratio"] for x in m], "o-", label=f"D11/D11(1) {e['label']} ({sign} probe)")
        a.plot(K, [x["D22_ratio"] for x in m], "s--", label=f"D22/D22(1) {e['label']} ({sign} probe)")
    if entries and entries[0].get("moduli"):
        m = entries[0]["moduli"]
        K = np.array([x["K"] for x in m])
        if "D11_ratio_uniform_stress" in m[0]:
            a.plot(K, [x["D11_ratio_uniform_stress"] for x in m], "^:", color="C3", mfc="none",
                   label="D11 ratio, uniform-stress elastic estimate")
            a.plot(K, [x["D22_ratio_uniform_stress"] for x in m], "v:", color="C4", mfc="none",
                   label="D22 ratio, uniform-stress elastic estimate")
        a.plot(K, K ** (1 / 3), ":", color="k", label="K^(1/3) (sc array)")
        a.plot(K, K ** 0.44, "-.", color="0.5", label="K^0.44 (V_p ∝ σ_a^0.22, Kopperman et al. 1982)")
    a.set_xlabel("K = σ1/σ2 (σ2 held)")
    a.set_ylabel("constrained modulus ratio")
    a.set_title("constrained moduli (like Fig. 70)")
    a.legend(fontsize=7)
    p = save(fig, Path(out) / "moduli.png")
    return [str(p)]
