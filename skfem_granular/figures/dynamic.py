r"""Figures of the dynamic properties: G/G_max and damping ratio against shear
strain beside the published sand curves (report §9.2, Figs. 68–69).

* :func:`plot_dynamic` — the two-panel figure (G/G_max and damping, both
  against log shear strain in percent) with the references of
  :mod:`skfem_granular.packings.dynamic_curves`: Seed & Idriss (1970),
  Darendeli (2001) and the sc array in pure shear;
* :func:`plot_monotonic_and_cyclic` — the same figure for the monotonic
  secant of pure-shear runs and the cyclic secants.

Shear strain γ and damping ratios are given as fractions and drawn in
percent; the mean effective stress is in kPa (98.0665 kPa per kgf/cm²).
"""
from __future__ import annotations

import numpy as np

from skfem_granular.materials import QUARTZ_1964, KPA_PER_KGF_CM2
from skfem_granular.packings.dynamic_curves import (darendeli, monotonic_secant, sc_array_curve,
                                                    seed_idriss_sand)
from skfem_granular.figures.canvas import DPI, new_figure, save

__all__ = ["plot_dynamic", "plot_monotonic_and_cyclic"]


def _style_kwargs(style):
    if style is None:
        return (), {}
    if isinstance(style, str):
        return (style,), {}
    return (), dict(style)


def plot_dynamic(path, curves, mean_stress_kpa, include_references=True,
                 material=QUARTZ_1964, title=None, dpi=DPI, darendeli_kpa=(), thresholds=(), bands=()):
    r"""Two-panel PNG: G/G_max and damping ratio (%) against shear strain γ (%).

    Parameters
    ----------
    path : str or Path
        Output PNG.
    curves : list of dict
        Each ``{'label', 'gamma' (fraction), 'G_ratio', 'damping' (fraction or
        None), 'style' (matplotlib format string or dict of kwargs, optional)}``.
    mean_stress_kpa : float
        Mean effective stress (kPa) for the Darendeli curve and the sc array
        (converted to the material's kgf/cm² with 98.0665 kPa per kgf/cm²).
    include_references : bool
        Seed & Idriss (1970) sand range (shaded between the available bounds
        and the mean — pystrata's data give mean and upper bound of G/G_max,
        lower bound and mean of damping — mean solid grey), Darendeli (2001) PI = 0, OCR = 1,
        1 Hz, N = 10 at ``mean_stress_kpa`` (dashed), the sc array in pure
        shear, closed form (dotted, up to its threshold γ_t).
    material : Material
        Sphere material of the sc-array reference (default QUARTZ_1964).
    darendeli_kpa : more mean stresses (kPa) at which Darendeli's curves are
        drawn (dash-dot), e.g. the other σ0 of a set of runs.
    thresholds : ``[(label, γ)]``, strains (fraction) marked by vertical
        lines on both panels (e.g. the sc array's threshold strain γ_t of
        first sliding, report §5–6, Eq. B5); a None γ is skipped.
    bands : ``[{'label', 'gamma', 'G_lo', 'G_hi', 'D_lo', 'D_hi', 'color'
        (optional)}]``, shaded min/max bands (fractions), e.g. over the runs
        of a sweep.

    The x axes are shear strain in **percent** (γ·100), log scale; the
    damping axis is in percent.  Returns ``Path(path)``.
    """
    fig, (axG, axD) = new_figure(1, 2, size=(11, 4.3))
    if include_references:
        si = seed_idriss_sand()
        s = si["strain"] * 100.0
        lo = si["G_ratio_lower"] if si["G_ratio_lower"] is not None else si["G_ratio_mean"]
        hi = si["G_ratio_upper"] if si["G_ratio_upper"] is not None else si["G_ratio_mean"]
        axG.fill_between(s, lo, hi, color="0.85", label="Seed & Idriss (1970) sand, "
                         + ("range" if si["G_ratio_lower"] is not None else "mean to upper bound"))
        axG.plot(s, si["G_ratio_mean"], color="0.5", lw=1.2,
                 label="Seed & Idriss (1970) sand mean")
        dlo = si["damping_lower"] if si["damping_lower"] is not None else si["damping_mean"]
        dhi = si["damping_upper"] if si["damping_upper"] is not None else si["damping_mean"]
        axD.fill_between(s, 100 * dlo, 100 * dhi, color="0.85",
                         label="Seed & Idriss (1970) sand, " + (
                             "range" if si["damping_upper"] is not None else "lower bound to mean"))
        axD.plot(s, 100 * si["damping_mean"], color="0.5", lw=1.2,
                 label="Seed & Idriss (1970) sand mean")

        gd = np.logspace(-7, -2, 200)
        Gd, Dd = darendeli(gd, mean_stress_kpa)
        lab = f"Darendeli (2001), PI=0, OCR=1, σ'm={mean_stress_kpa:.4g} kPa"
        axG.plot(gd * 100, Gd, "k--", lw=1.2, label=lab)
        axD.plot(gd * 100, 100 * Dd, "k--", lw=1.2, label=lab)

        sig0 = mean_stress_kpa / KPA_PER_KGF_CM2
        gs, Gs, Ls = sc_array_curve(sig0, material)
        lab = f"sc array, pure shear (closed form; Dobry et al. 1982), {material.name}"
        axG.plot(gs * 100, Gs, "k:", lw=1.6, label=lab)
        axD.plot(gs * 100, 100 * Ls, "k:", lw=1.6, label=lab)

    if include_references:
        for j, kpa in enumerate(darendeli_kpa):
            Gd, Dd = darendeli(gd, kpa)
            lab = f"Darendeli (2001), σ'm={kpa:.4g} kPa"
            axG.plot(gd * 100, Gd, "-.", color="k", lw=1.0, alpha=0.8 - 0.5 * j / max(len(darendeli_kpa), 1),
                     label=lab)
            axD.plot(gd * 100, 100 * Dd, "-.", color="k", lw=1.0,
                     alpha=0.8 - 0.5 * j / max(len(darendeli_kpa), 1), label=lab)

    for b in bands:
        col = b.get("color", "C0")
        gam = np.asarray(b["gamma"], float) * 100.0
        axG.fill_between(gam, np.asarray(b["G_lo"], float), np.asarray(b["G_hi"], float), color=col,
                         alpha=0.3, lw=0, label=b.get("label"))
        axD.fill_between(gam, 100.0 * np.asarray(b["D_lo"], float), 100.0 * np.asarray(b["D_hi"], float),
                         color=col, alpha=0.3, lw=0, label=b.get("label"))

    for j, (lab, g) in enumerate(thresholds):
        if g is None:
            continue
        for ax in (axG, axD):
            ax.axvline(100.0 * float(g), color="C3", ls=(0, (4, 2)), lw=1.0, alpha=0.9 - 0.2 * j, label=lab)

    for c in curves:
        args, kw = _style_kwargs(c.get("style"))
        kw.setdefault("label", c.get("label"))
        if not args:
            kw.setdefault("marker", "o")
        gam = np.asarray(c["gamma"], float) * 100.0
        axG.plot(gam, np.asarray(c["G_ratio"], float), *args, **kw)
        if c.get("damping") is not None:
            axD.plot(gam, 100.0 * np.asarray(c["damping"], float), *args, **kw)

    for ax in (axG, axD):
        ax.set_xscale("log")
        ax.set_xlim(1e-5, 1.0)
        ax.set_xlabel("shear strain γ (%)")
        ax.grid(True, which="both", alpha=0.3)
    axG.set_ylim(0.0, 1.05)
    axG.set_ylabel("G / G_max (–)")
    axD.set_ylabel("damping ratio λ (%)")
    axD.set_ylim(bottom=0.0)
    axG.legend(fontsize=6.5, loc="lower left")
    axD.legend(fontsize=6.5, loc="upper left")
    fig.suptitle(title or f"Dynamic properties, mean stress {mean_stress_kpa:.4g} kPa "
                 f"({mean_stress_kpa / KPA_PER_KGF_CM2:.3g} kgf/cm²)", fontsize=10)
    return save(fig, path, dpi=dpi)


def plot_monotonic_and_cyclic(path, monotonic, cyclic, mean_stress_kpa, title=None, **kwargs):
    """One figure: the monotonic G/G_max of pure-shear runs (the report's
    Fig. 68a measure,
    :func:`skfem_granular.packings.dynamic_curves.monotonic_secant`), the cyclic secants
    G_sec/G_max with their damping, and the Seed–Idriss (1970) bounds (with
    the other references of :func:`plot_dynamic`).

    monotonic : list of ``{"label", "tau", "gamma", "G_max"}`` (a pure-shear
        run's history and G_max).
    cyclic : list of ``{"label", "gamma", "G_ratio", "damping"}``, one point
        per amplitude (e.g. the last cycle of each cyclic-shear run).
    mean_stress_kpa : mean effective stress (kPa) of the references.
    Returns ``Path(path)``."""
    curves = []
    for m in monotonic:
        g, r = monotonic_secant(m["tau"], m["gamma"], m["G_max"])
        curves.append(dict(label=f"{m.get('label', 'pure shear')}: monotonic τ/γ / G_max (Fig. 68a)",
                           gamma=g, G_ratio=r, damping=None, style="-"))
    for c in cyclic:
        curves.append(dict(label=f"{c.get('label', 'cyclic shear')}: cyclic secant G_sec/G_max",
                           gamma=c["gamma"], G_ratio=c["G_ratio"], damping=c.get("damping"), style="o-"))
    return plot_dynamic(path, curves, mean_stress_kpa,
                        title=title or "G/G_max: monotonic secant (pure shear) and cyclic secants "
                                       "beside Seed & Idriss (1970)", **kwargs)
