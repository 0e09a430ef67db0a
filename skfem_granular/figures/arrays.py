"""PNG figures for the regular arrays (Figs. 27, 30, 32, 33) and the
self-consistent packing (Figs. 41–44), drawn on the package's canvas
(:mod:`skfem_granular.figures.canvas`).

Stresses on the axes are in psi, as in the report's Chapter 6 and Appendix B;
the computations use Table 3 quartz (E = 11e6 psi, ν = 0.15, f = 0.5).
"""
from __future__ import annotations

import os

import numpy as np

from skfem_granular.packings import regular_arrays as arrays, self_consistent as scm
from skfem_granular.materials import QUARTZ_TABLE3
from skfem_granular.figures.canvas import label, new_figure, save

SCM_VOID_RATIOS = (0.46, 0.54, 0.58)
#: σ0 (psi) at which the model/correlation ratio is reported.
RATIO_SIGMA0_PSI = (1.0, 5.0, 10.0, 15.0, 30.0, 100.0)


#: size (inches) of every figure here
_SIZE = (6, 4.5)


def _save(fig, outdir, name):
    return str(save(fig, os.path.join(outdir, name)))


def write_array_figures(outdir, material=QUARTZ_TABLE3):
    """Write fig27_threshold_strain.png, fig30_gmax_vs_K.png,
    fig32_poisson.png and fig33_obliquity.png into ``outdir``; return the paths."""
    os.makedirs(outdir, exist_ok=True)
    m = arrays.psi_material(material)
    paths = []

    s0 = np.logspace(-1, 3, 100)                      # psi
    fig, ax = new_figure(size=_SIZE, layout="fixed")
    ax.loglog(s0, 100 * arrays.threshold_strain("sc", s0, m), label="sc, pure shear (Eq. B4)")
    ax.loglog(s0, 100 * arrays.threshold_strain("bcc", s0, m), label="bcc, triaxial (derived)")
    ax.loglog(s0, 4.5e-3 * s0 ** (2 / 3), "k:", lw=1, label="report B5: 4.5e-3 σ0^{2/3} %")
    ax.loglog(s0, 3.438e-3 * s0 ** (2 / 3), "k--", lw=1, label="report B42: 3.438e-3 σ0^{2/3} %")
    label(ax, "isotropic pressure σ0 (psi)", "threshold strain (%)", title="Fig. 27 — threshold strain, quartz spheres (Table 3)", legend=8, grid="both")
    paths.append(_save(fig, outdir, "fig27_threshold_strain.png"))

    K = np.linspace(1, 4, 100)
    fig, ax = new_figure(size=_SIZE, layout="fixed")
    ax.plot(K, arrays.normalized_gmax(K, 0.5), label="Ĝ = 2K^{0.25}/(1+K^{0.5})")
    ax.plot(K, arrays.normalized_gmax(K, 1 / 3), "--", label="Hertz exponent 1/3")
    label(ax, "K = σ_v/σ_h", "normalised G_max", title="Fig. 30 — sc array, G_max vs stress ratio", legend=8, grid="major")
    paths.append(_save(fig, outdir, "fig30_gmax_vs_K.png"))

    nus = np.linspace(0.0, 0.499, 60)
    fig, ax = new_figure(size=_SIZE, layout="fixed")
    for kind in arrays.KINDS:
        ax.plot(nus, arrays.poisson_ratio(kind, nus, material), label=kind)
    label(ax, "Poisson's ratio of the spheres ν_s", "Poisson's ratio of the array ν", title="Fig. 32 — Poisson's ratio of cubic arrays", legend=True, grid="major")
    paths.append(_save(fig, outdir, "fig32_poisson.png"))

    f = np.linspace(0.0, 0.9, 91)
    fig, ax = new_figure(size=_SIZE, layout="fixed")
    labels = {"sc": "sc along [110]", "bcc": "bcc (B40)", "fcc": "fcc (B50)"}
    for kind in arrays.KINDS:
        ax.plot(f, arrays.failure_obliquity(kind, f), label=labels[kind])
    ax.plot(f, arrays.mohr_coulomb_obliquity(f), "k--", label="Mohr–Coulomb, tan φ = f")
    ax.set_ylim(1, 20)
    ax.set_yscale("log")
    label(ax, "coefficient of friction f", "obliquity at failure σ22/σ0", title="Fig. 33 — triaxial failure of cubic arrays", legend=8, grid="both")
    paths.append(_save(fig, outdir, "fig33_obliquity.png"))
    return paths


def model_to_correlation_ratio(void_ratio, sigma0_psi, material=QUARTZ_TABLE3):
    """G*(model)/G(Hardin–Richart, Eq. 1) at σ0 in psi (vectorised over σ0)."""
    m = arrays.psi_material(material)
    G, _ = scm.effective_moduli(void_ratio, sigma0_psi, m)
    return G / scm.hardin_richart_G(void_ratio, sigma0_psi, "psi")


def write_scm_figures(outdir, material=QUARTZ_TABLE3, verbose=True):
    """Write fig41/42/43 (G* vs σ0 beside Hardin–Richart, e = 0.46, 0.54, 0.58)
    and fig44 (σ0 vs volumetric strain, e = 0.54) into ``outdir``.

    Returns (paths, info); info["ratio"][e] maps σ0 (psi) in RATIO_SIGMA0_PSI to
    G*/G_HR, info["fractions"][e] the phase fractions.  Printed if ``verbose``.
    """
    os.makedirs(outdir, exist_ok=True)
    m = arrays.psi_material(material)
    s0 = np.logspace(-1, 3, 100)
    sig = np.array(RATIO_SIGMA0_PSI)
    paths, info = [], {"ratio": {}, "fractions": {}, "nu_star": {}}
    solved = {}
    for num, e in zip((41, 42, 43), SCM_VOID_RATIOS):
        # one solve per void ratio, on the plotted σ0 and the table's σ0 together:
        # the scaled solution does not depend on σ0 (G*, K* ∝ σ0^{1/3}, Eqs. 55-61),
        # so these are the numbers of separate calls
        both = scm.self_consistent(e, np.concatenate([s0, sig]), m)
        r = {k: (v[:s0.size] if isinstance(v, np.ndarray) and v.shape[:1] == (s0.size + sig.size,) else v)
             for k, v in both.items()}
        solved[e] = r
        hr = scm.hardin_richart_G(e, s0, "psi")
        fig, ax = new_figure(size=_SIZE, layout="fixed")
        ax.loglog(s0, r["G"], label="self-consistent model G*")
        ax.fill_between(s0, r["reuss_G"], r["voigt_G"], alpha=0.2, label="Reuss–Voigt bounds")
        ax.loglog(s0, hr, "k--", label="Hardin–Richart (Eq. 1), uncycled sand")
        label(ax, "isotropic confining pressure σ0 (psi)", "G_max (psi)", title=f"Fig. {num} — e = {e}", legend=8, grid="both")
        paths.append(_save(fig, outdir, f"fig{num}_gmax_e{e:.2f}.png"))
        ratio = both["G"][s0.size:] / scm.hardin_richart_G(e, sig, "psi")     # model_to_correlation_ratio
        info["ratio"][e] = dict(zip(RATIO_SIGMA0_PSI, ratio.tolist()))
        info["fractions"][e] = r["fractions"]
        info["nu_star"][e] = r["nu"]

    e = 0.54
    K = solved[e]["K"] if e in solved else scm.effective_moduli(e, s0, m)[1]
    ev = 1.5 * s0 / K                                 # scm.volumetric_strain: ∫dσ/K* = 1.5σ0/K*
    fig, ax = new_figure(size=_SIZE, layout="fixed")
    ax.plot(100 * ev, s0, label="model, ε_v = ∫dσ/K* = 1.5σ0/K*")
    ax.plot(100 * s0 / K, s0, ":", label="report's ε_v = σ0/K*")
    ax.set_xlim(0, 100 * ev[s0 <= 100].max())
    ax.set_ylim(0, 100)
    label(ax, "volumetric strain ε_v (%)", "confining pressure σ0 (psi)", title="Fig. 44 — isotropic compression, e = 0.54", legend=8, grid="major")
    paths.append(_save(fig, outdir, "fig44_volumetric_e0.54.png"))
    if verbose:
        for e, d in info["ratio"].items():
            txt = ", ".join(f"{s:g} psi: {v:.2f}" for s, v in d.items())
            print(f"e = {e}: G*/G_Hardin-Richart  {txt}")
    return paths, info
