"""What the load paths' figures share (report Chapters 8–9): the panel layout
of a load-path figure (:func:`panels`) and the (σ1 − σ2)–γ curves of a set
of runs (:func:`plot_shear_curves`, like Fig. 50).  Each load path draws its
own figures in its module (:mod:`skfem_granular.loading`), on the package's
canvas (:mod:`skfem_granular.figures.canvas`).  Stress kgf/cm², strains
dimensionless, compression positive.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from skfem_granular.figures.canvas import DPI, new_figure, save

#: size (inches) of one panel of the load-path figures
_PANEL = (5.2, 4.0)


def panels(n=1):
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


def plot_shear_curves(path, runs, title: str | None = None, dpi: int = DPI, xlabel: str = "γ = ε1 − ε2",
                      ylabel: str = "σ1 − σ2 (kgf/cm²)") -> Path:
    """(σ1 − σ2) against γ = ε1 − ε2 for every run, like the report's Fig. 50.

    runs : list of dicts with ``label``, ``gamma`` (array), ``q`` (array,
        σ1 − σ2 in kgf/cm²) and optionally ``failure`` (dict with gamma and q
        or tau, or a (γ, q) pair) marked with a cross.
    xlabel, ylabel : the axis labels (a 3-D path: γ = ε1 − ε3, σ1 − σ3).
    Returns ``Path(path)``.
    """
    fig, ax = new_figure(size=(6.4, 4.8), layout="fixed")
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
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax.grid(True, alpha=0.3)
    if runs:
        ax.legend(fontsize="small", loc="lower right")
    if title:
        ax.set_title(title)
    return save(fig, path, dpi=dpi)
