"""The b-sweep figure of 3-D pure-shear runs: the mobilised friction angle
at failure against b = (σ2 − σ3)/(σ1 − σ3) and the failure points in the
π-plane, beside the Mohr–Coulomb hexagon and the Matsuoka–Nakai curve
through the triaxial-compression (b = 0) failure (the curves are computed
by :mod:`skfem_granular.loading.failure_criteria` and handed in as arrays).
Stresses divided by σ0 (dimensionless), compression positive; φ in degrees.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from skfem_granular.figures.aggregate import panels
from skfem_granular.figures.canvas import DPI, save

__all__ = ["plot_b_sweep"]


def plot_b_sweep(path, series, title: str | None = None, dpi: int = DPI) -> Path:
    """φ against b (left) and the π-plane (right) of the failure points.

    series : list of dicts, one per (σ0, α) group: ``label``, ``b`` and
        ``phi`` (arrays, degrees), ``pi`` ((x, y) arrays of the failure
        points in the π-plane, stress/σ0), and ``reference`` (None or a dict
        with ``phi_tc``, ``b`` and ``mn_phi`` (arrays: Matsuoka–Nakai's φ(b)),
        ``mc_pi`` and ``mn_pi`` ((x, y) closed curves)).
    Returns ``Path(path)``.
    """
    fig, (ax1, ax2) = panels(2)
    for i, s in enumerate(series):
        b = np.asarray(s["b"], dtype=float)
        phi = np.asarray(s["phi"], dtype=float)
        if b.shape != phi.shape:
            raise ValueError(f"series {s.get('label', i)!r}: b and phi differ in shape {b.shape} vs {phi.shape}")
        (line,) = ax1.plot(b, phi, "o-", lw=1.2, label=str(s.get("label", f"series {i}")))
        c = line.get_color()
        x, y = (np.asarray(v, dtype=float) for v in s["pi"])
        ax2.plot(x, y, "o", color=c, label=str(s.get("label", f"series {i}")))
        ref = s.get("reference")
        if ref is not None:
            ax1.axhline(ref["phi_tc"], color=c, ls="--", lw=1.0, label="Mohr–Coulomb (φ of b = 0)")
            ax1.plot(ref["b"], ref["mn_phi"], ":", color=c, lw=1.4, label="Matsuoka–Nakai")
            ax2.plot(*ref["mc_pi"], "--", color=c, lw=1.0, label="Mohr–Coulomb")
            ax2.plot(*ref["mn_pi"], ":", color=c, lw=1.4, label="Matsuoka–Nakai")
    ax1.set_xlabel("b = (σ2 − σ3)/(σ1 − σ3)")
    ax1.set_ylabel("φ at failure (degrees)")
    ax1.set_xlim(0.0, 1.0)
    ax1.grid(True, alpha=0.3)
    ax1.legend(fontsize="small")
    r = 1.15 * max([float(np.hypot(*(np.asarray(v) for v in s["pi"])).max()) for s in series] + [1e-12])
    for k, name in enumerate(("σ1", "σ2", "σ3")):
        ang = np.pi / 2 - k * 2 * np.pi / 3
        ax2.plot([0, r * np.cos(ang)], [0, r * np.sin(ang)], color="0.6", lw=0.8)
        ax2.text(1.05 * r * np.cos(ang), 1.05 * r * np.sin(ang), name, ha="center", va="center", fontsize="small")
    ax2.set_aspect("equal")
    ax2.set_xlabel("(σ2 − σ3)/(√2 σ0)")
    ax2.set_ylabel("(2σ1 − σ2 − σ3)/(√6 σ0)")
    ax2.set_title("π-plane", fontsize="medium")
    ax2.legend(fontsize="small", loc="upper left")
    if title:
        fig.suptitle(title)
    return save(fig, path, dpi=dpi)
