"""The modulus-reduction curves of a sweep: every "modulus-reduction" run of
a sweep table (``skfem-granular sweep`` over media, seeds, α …) overlaid,
with the min/max band over the runs at each strain amplitude γ_c, beside
Seed & Idriss (1970) and Darendeli (2001) (report §9.2, Fig. 68).

``band_figure(out)`` reads ``out/results.parquet`` (or ``results.csv``),
writes ``out/modulus_reduction_band.png`` and
``out/modulus_reduction_band.csv`` and returns the bands; on the command
line ``python -m skfem_granular.app.curves OUT``.

A band is taken per σ0 (the references depend on it) over the runs that
completed the amplitude (status "ok" in the run's table); ``n`` says how
many did, ``n_stopped`` how many did not.  Units: σ0 kgf/cm², strain and
damping fractions.
"""
from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

from skfem_granular.app.sweep import read_results
from skfem_granular.figures.dynamic import plot_dynamic
from skfem_granular.loading.modulus_reduction import curve_points
from skfem_granular.materials import KPA_PER_KGF_CM2

__all__ = ["sweep_curves", "band", "band_figure", "BAND_FIGURE", "BAND_TABLE", "BAND_COLUMNS"]

BAND_FIGURE = "modulus_reduction_band.png"
BAND_TABLE = "modulus_reduction_band.csv"
BAND_COLUMNS = ("sigma0", "gamma_c", "n", "n_stopped", "G_ratio_min", "G_ratio_max", "G_ratio_median",
                "damping_min", "damping_max", "damping_median")


def _key(g) -> float:
    return float(f"{float(g):.10g}")


def sweep_curves(df) -> list:
    """The curves of the modulus-reduction rows of a sweep table (a pandas
    DataFrame, :func:`skfem_granular.sweep.read_results`): one dict per run
    with ``label`` (the run's label and swept medium / seed / α), ``sigma0``,
    ``rows`` (its per-amplitude table) and ``gamma``, ``G_ratio``,
    ``damping`` of its completed amplitudes."""
    if "loading.path" not in df.columns or "modulus_reduction" not in df.columns:
        return []
    out = []
    for _, r in df[df["loading.path"] == "modulus-reduction"].iterrows():
        text = r["modulus_reduction"]
        if not isinstance(text, str):
            continue                                   # an error row: no table
        rows = json.loads(text)
        parts = [str(r.get("medium.name"))]
        seed = r.get("medium.seed")
        if seed is not None and not (isinstance(seed, float) and math.isnan(seed)):
            parts.append(f"seed {int(seed)}")
        parts.append(f"α = {float(r['loading.alpha']):g}")
        g, G, D = curve_points(rows)
        out.append(dict(label=", ".join(parts), key=r.get("key"), sigma0=float(r["loading.sigma0"]), rows=rows,
                        gamma=g, G_ratio=G, damping=D))
    return out


def band(curves) -> dict:
    """{σ0: band} over ``curves`` (:func:`sweep_curves`): per γ_c requested
    by any run (sorted), ``n`` runs that completed it, ``n_stopped`` that
    did not, and min / max / median of G/G_max and of the damping over the
    ``n`` (NaN where n = 0)."""
    out = {}
    for s0 in sorted({c["sigma0"] for c in curves}):
        cs = [c for c in curves if c["sigma0"] == s0]
        gam = sorted({_key(r["gamma_c"]) for c in cs for r in c["rows"]})
        b = {k: [] for k in BAND_COLUMNS if k != "sigma0"}
        for g in gam:
            G, D, stopped = [], [], 0
            for c in cs:
                for r in c["rows"]:
                    if _key(r["gamma_c"]) != g:
                        continue
                    if r["status"] == "ok" and r.get("G_ratio") is not None:
                        G.append(r["G_ratio"])
                        D.append(r["damping"])
                    else:
                        stopped += 1
            f = lambda fn, v: float(fn(v)) if v else float("nan")     # noqa: E731
            b["gamma_c"].append(g)
            b["n"].append(len(G))
            b["n_stopped"].append(stopped)
            for name, v in (("G_ratio", G), ("damping", D)):
                b[f"{name}_min"].append(f(np.min, v))
                b[f"{name}_max"].append(f(np.max, v))
                b[f"{name}_median"].append(f(np.median, v))
        out[s0] = {k: np.array(v) for k, v in b.items()}
    return out


def band_figure(out, png=None, table=None) -> dict:
    """Read the sweep table in ``out``, draw every modulus-reduction run
    (thin lines) and the min/max band per σ0 (shaded, median dashed) beside
    Seed & Idriss and Darendeli at each σ0, and the sc threshold strain of
    the first σ0; write the band table.  Returns {"figure", "table",
    "bands", "curves"}.  Raises ValueError when the table has no
    modulus-reduction run."""
    out = Path(out)
    df = read_results(out)
    curves = sweep_curves(df)
    if not curves:
        raise ValueError(f"{out}: the sweep table has no modulus-reduction run with a table")
    bands = band(curves)
    png = out / BAND_FIGURE if png is None else Path(png)
    table = out / BAND_TABLE if table is None else Path(table)
    with open(table, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(BAND_COLUMNS)
        for s0, b in bands.items():
            for i in range(len(b["gamma_c"])):
                w.writerow([s0] + [b[k][i] for k in BAND_COLUMNS[1:]])
    draw = []
    for i, c in enumerate(curves):
        draw.append(dict(label=None if i else "runs of the sweep", gamma=c["gamma"], G_ratio=c["G_ratio"],
                         damping=c["damping"], style=dict(color="C0", lw=0.6, alpha=0.6, marker=".", ms=3)))
    shaded = []
    for j, (s0, b) in enumerate(bands.items()):
        ok = b["n"] > 0
        shaded.append(dict(label=f"min-max over {len(curves)} runs, σ0 = {s0:g} kgf/cm²", gamma=b["gamma_c"][ok],
                           G_lo=b["G_ratio_min"][ok], G_hi=b["G_ratio_max"][ok], D_lo=b["damping_min"][ok],
                           D_hi=b["damping_max"][ok], color=f"C{j + 1}"))
        draw.append(dict(label=f"median, σ0 = {s0:g}", gamma=b["gamma_c"][ok], G_ratio=b["G_ratio_median"][ok],
                         damping=b["damping_median"][ok], style=dict(color=f"C{j + 1}", ls="--", marker="")))
    s0s = list(bands)
    from_sc = None
    if "gamma_threshold_sc" in df.columns:
        at = df[(df["loading.path"] == "modulus-reduction") & (df["loading.sigma0"] == s0s[0])]["gamma_threshold_sc"]
        from_sc = next((float(v) for v in at if v is not None and np.isfinite(v)), None)
    p = plot_dynamic(png, draw, s0s[0] * KPA_PER_KGF_CM2, bands=shaded,
                     darendeli_kpa=[s * KPA_PER_KGF_CM2 for s in s0s[1:]],
                     thresholds=[(f"sc array γ_t (first sliding), σ0 = {s0s[0]:g} kgf/cm²", from_sc)],
                     title=f"modulus reduction and damping: {len(curves)} runs of the sweep in {out.name}")
    return dict(figure=str(p), table=str(table), bands=bands, curves=curves)


if __name__ == "__main__":                      # python -m skfem_granular.app.curves OUT
    if len(sys.argv) != 2:
        sys.exit("usage: python -m skfem_granular.app.curves SWEEP_OUT_DIR")
    res = band_figure(sys.argv[1])
    print(res["figure"])
    print(res["table"])
