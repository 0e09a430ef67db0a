# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Chapters 7–8 — the 2-D aggregate under monotonic loading (Figs. 48, 50, 54–64)
#
# The media of Appendix D: square arrays of 2-D sc-array elements with orientations
# β, on a scikit-fem mesh (8-node quadrilaterals, 2×2 Gauss), quartz
# `QUARTZ_1964`, yield-cone contact law.  Stresses kgf/cm², compression positive.
#
# **Resolution.** Default: pure shear on media 1 and 2 (five α each).
# `SKFEM_GRANULAR_FULL=1`: media 1–4, as in the report.  Biaxial loading
# (Poisson's ratio, Figs. 55–58) is in notebook `05_cyclic_aggregate`.

# %%
# Resolution switch: SKFEM_GRANULAR_FULL=1 runs the report's full resolution;
# unset (or 0) runs the default, quick resolution used by the test suite.
# Figures go to $SKFEM_GRANULAR_NB_OUT/04_monotonic_aggregate (or a temporary directory), with
# the key numbers this notebook records (results.json, asserted by the tests).
from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt

from nbhelpers import finish, record, setup, show, show_png, verdict

FULL, OUT = setup("04_monotonic_aggregate")

# %%
from skfem_granular.app.run import run_scene
from skfem_granular.fe.media import load_medium
from skfem_granular.figures.stress_map import read_vtu_cells, resolved_stress
from skfem_granular import QUARTZ_1964
MEDIA = ["medium1", "medium2", "medium3", "medium4"] if FULL else ["medium1", "medium2"]
ALPHAS = [0, 22.5, 45, 67.5, 90]
print("media:", MEDIA, " α:", ALPHAS)

# %% [markdown]
# ## Isotropic compression of medium 1 to 3 then 5 kgf/cm² (Fig. 48)

# %%
s, h = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "isotropic", "targets": [3.0, 5.0]}})
e = s["runs"][0]; hh = h[e["label"]]
sig = -hh["sxx"]; ev = -(hh["exx"] + hh["eyy"])
fig, ax = plt.subplots(figsize=(5.5, 4))
ax.plot(ev * 1e3, sig, "o-", ms=3)
ax.set_xlabel("volumetric strain ε_v (1e-3)"); ax.set_ylabel("σ0 (kgf/cm²)")
ax.set_title("Fig. 48 — medium 1, isotropic compression"); ax.grid(alpha=0.3)
show(fig, "fig48_isotropic.png")
i3 = np.argmin(np.abs(sig - 3.0)); i5 = np.argmin(np.abs(sig - 5.0))
r = ev[i5] / ev[i3]
record("iso_strain_ratio_over_hertz", r / (5 / 3) ** (2 / 3))
print(f"σ0 = {sig[i3]:.3f}: ε_v = {ev[i3]:.4e};  σ0 = {sig[i5]:.3f}: ε_v = {ev[i5]:.4e}")
print(f"ε_v(5)/ε_v(3) = {r:.4f}; Hertz (5/3)^(2/3) = {(5 / 3) ** (2 / 3):.4f} "
      f"-> {verdict(abs(r / (5 / 3) ** (2 / 3) - 1) < 1e-3, 'Hertzian to 0.1 %', 'not Hertzian to 0.1 %')}; "
      f"{e['steps']} steps, {e['wall_time_s']:.2f} s")

# %% [markdown]
# Under isotropic stress every element's contacts carry normal force only, so the
# aggregate is Hertzian: the cell prints ε_v(5)/ε_v(3) against (5/3)^{2/3}.

# %% [markdown]
# ## Pure shear at constant mean stress, σ0 = 1 kgf/cm² (Fig. 50)
#
# The report: τ_f/σ0 = 0.448 for all media and directions α, and a failure strain
# γ_f ≈ 0.16·10⁻³.

# %%
PS = {}
for med in MEDIA:
    s, h = run_scene({"medium": {"name": med},
                      "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": ALPHAS}})
    PS[med] = (s, h)
print(f"{'medium':>8} {'α':>5} {'τ_f/σ0':>7} {'γ_f':>10} {'G_max':>9} {'1st slip τ/σ0':>13} {'uniform':>8} {'s':>5}")
tf, gf = [], []
for med, (s, h) in PS.items():
    for e in s["runs"]:
        f_ = e["failure"]
        a = e["parameters"]["alpha"]
        tf.append(f_["ratio"]); gf.append(f_["gamma"])
        fs = e["first_slip_tau_ratio"]
        print(f"{med:>8} {a:5.1f} {f_['ratio']:7.4f} {f_['gamma']:10.3e} {e['G_max']:9.1f} "
              f"{(fs if fs is not None else float('nan')):13.4f} {e['first_slip_uniform_prediction']:8.4f} "
              f"{e['wall_time_s']:5.1f}")
tf, gf = np.array(tf), np.array(gf)
fs_dev = [abs(e["first_slip_tau_ratio"] / e["first_slip_uniform_prediction"] - 1)
          for s, _ in PS.values() for e in s["runs"] if e["first_slip_tau_ratio"] is not None]
print(f"first slip vs uniform-stress prediction: largest relative difference {max(fs_dev):.3f}")
record("tau_f_ratios", tf)
record("gamma_f", gf)
record("first_slip_dev", max(fs_dev))
print(f"τ_f/σ0: mean {tf.mean():.4f}, range {tf.min():.4f}–{tf.max():.4f}; report 0.448 "
      f"-> mean differs by {100 * (tf.mean() / 0.448 - 1):+.1f} %, largest {100 * np.max(np.abs(tf / 0.448 - 1)):.1f} %")
g_ratio = gf.mean() / 0.16e-3
print(f"γ_f: mean {gf.mean():.3e}, range {gf.min():.3e}–{gf.max():.3e}; report 0.16e-3 -> ours/report {g_ratio:.2f}")
print(f"Hertz–Mindlin strains scale as G^(-2/3): the report's γ_f corresponds to a sphere G "
      f"{g_ratio ** 1.5:.1f}× that of {QUARTZ_1964.name} (G = {QUARTZ_1964.G:.0f} kgf/cm²)")

# %%
fig, axes = plt.subplots(1, len(PS), figsize=(5 * len(PS), 4), squeeze=False)
for ax, (med, (s, h)) in zip(axes[0], PS.items()):
    for e in s["runs"]:
        hh = h[e["label"]]
        ax.plot(hh["gamma"] * 1e3, hh["sigma1"] - hh["sigma2"], label=f"α = {e['parameters']['alpha']:g}°")
    ax.axhline(2 * 0.448, color="k", ls=":", lw=1, label="report: 2τ_f = 0.896")
    ax.set_xlabel("γ = ε1 − ε2 (1e-3)"); ax.set_ylabel("σ1 − σ2 (kgf/cm²)"); ax.set_title(f"Fig. 50 — {med}")
    ax.grid(alpha=0.3); ax.legend(fontsize=7)
show(fig, "fig50_pure_shear.png")
fig, ax = plt.subplots(figsize=(6, 4))
for med, (s, h) in PS.items():
    for e in s["runs"]:
        hh = h[e["label"]]
        ax.plot(hh["tau"], hh["slid_fraction"], label=f"{med}, α = {e['parameters']['alpha']:g}°")
ax.set_xlabel("τ/σ0"); ax.set_ylabel("fraction of elements sliding"); ax.grid(alpha=0.3); ax.legend(fontsize=6, ncol=2)
ax.set_title("progress of sliding in pure shear")
show(fig, "sliding_progress.png")

# %% [markdown]
# The failure stress ratio is close to the report's 0.448 for every medium and
# direction (the cell prints the mean and the largest relative difference).  The
# failure strains are larger than the report's 0.16·10⁻³ by the printed factor:
# the report's strains fit a stiffer sphere shear modulus G than the one of its
# own quartz (QUARTZ_1964, used here), and since Hertz–Mindlin strains scale as
# G^{-2/3}, the cell prints the stiffness factor that would reconcile them.  The
# stress ratios, which do not depend on G, are unaffected.  The first slip occurs
# near the uniform-stress prediction (columns "1st slip" and "uniform"; the cell
# prints the largest relative difference; the measured value is the first
# converged step with a sliding element, so it carries the step size).

# %% [markdown]
# ## Medium 5: a stiff block in a soft medium (Figs. 59–61)
#
# Medium 5: β = 45° everywhere except a 2×2 block of β = 0° elements (E28, E29,
# E36, E37).  Element stresses along the pure-shear path (α = 0°), for E36 (stiff,
# β = 0°) and E44, E50 (soft, β = 45°), against the applied stress resolved in
# each element's axes.

# %%
d5 = OUT / "medium5"
s5, h5 = run_scene({"medium": {"name": "medium5"}, "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0},
                    "output": {"dir": str(d5), "vtu": True, "plots": False}}, out=d5)
e5 = s5["runs"][0]; hh5 = h5[e5["label"]]
record("medium5_tau_f_ratio", e5["failure"]["ratio"])
print(f"medium 5, α = 0: τ_f/σ0 = {e5['failure']['ratio']:.4f} (report for media 1–4: 0.448), "
      f"γ_f = {e5['failure']['gamma']:.3e}, {e5['wall_time_s']:.1f} s")
AXES_FIELDS = ("sigma11_axes_compression", "sigma22_axes_compression", "sigma12_axes_compression")  # kgf/cm²
vtus = sorted(Path(e5["dir"]).glob("solution_*.vtu"))[1:]      # solution_00000.vtu: step 0, the isotropic start
record("medium5_vtus_match_steps", len(vtus) == e5["steps"])      # one VTU per load step (every = 1)
ELS = {"E36 (β = 0°)": 35, "E44 (β = 45°)": 43, "E50 (β = 45°)": 49}
hist = {k: [] for k in ELS}
for v, (i, row) in zip(vtus, enumerate(zip(hh5["sxx"], hh5["syy"], hh5["sxy"]))):
    _, _, cd = read_vtu_cells(v)
    app = (-row[0], -row[1], -row[2])
    for k, j in ELS.items():
        beta = float(np.ravel(cd["beta"])[j])
        res_ = resolved_stress(beta, app)
        hist[k].append([np.ravel(cd[n])[j] for n in AXES_FIELDS] + list(res_))
tau5 = hh5["tau"][:len(vtus)]
fig, axes = plt.subplots(1, 3, figsize=(15, 4))
for ax, (k, rows_) in zip(axes, hist.items()):
    a = np.array(rows_)
    for c, (n, col) in enumerate(zip(("σ11", "σ22", "σ12"), ("C0", "C1", "C2"))):
        ax.plot(tau5, a[:, c], "-", color=col, label=f"{n} element")
        ax.plot(tau5, a[:, c + 3], ":", color=col, label=f"{n} uniform")
    dev = np.max(np.abs(a[:, :3] - a[:, 3:]), axis=0)
    record(f"medium5_dev_{k.split()[0]}", dev)
    print(f"{k}: largest |element − uniform| along the path (kgf/cm²): σ11 {dev[0]:.3f}, σ22 {dev[1]:.3f}, "
          f"σ12 {dev[2]:.3f}")
    ax.set_title(f"Figs. 59–61 — medium 5, {k}"); ax.set_xlabel("τ/σ0"); ax.set_ylabel("stress (kgf/cm²)")
    ax.grid(alpha=0.3); ax.legend(fontsize=7)
show(fig, "fig59_61_medium5.png")

# %% [markdown]
# The figure shows each element's stress (solid) beside the applied stress
# resolved in its axes (dotted); the cell prints, per element, the largest
# departure along the path, in kgf/cm² (σ0 = 1).  The failure stress ratio of
# medium 5 is printed beside the report's 0.448 for media 1–4; when this notebook
# was written it was about 0.50, i.e. the stiff block raised the strength of the
# medium at α = 0°.

# %% [markdown]
# ## Element stresses against the applied stress resolved in element axes (Figs. 62–64)
#
# Pure shear to τ = 0.3 σ0 (before general sliding), α = 0° and 45°; each
# element's stress in its own axes, as 2σ11/(σ1−σ2), 2σ22/(σ1−σ2) and
# 2σ12/(σ1−σ2), against β, beside the uniform-stress curves (the applied stress
# resolved in axes at angle β).

# %%
TAU = 0.3
MED62 = "medium2"
d62 = OUT / "fig62_64"
s62, h62 = run_scene({"medium": {"name": MED62},
                      "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": [0, 45], "to_failure": False,
                                  "targets": [TAU]},
                      "output": {"dir": str(d62), "vtu": True, "plots": False}}, out=d62)
bb = np.linspace(0, 180, 361)
fig, axes = plt.subplots(2, 3, figsize=(15, 8))
for row_ax, e in zip(axes, s62["runs"]):
    hh = h62[e["label"]]
    v = sorted(Path(e["dir"]).glob("solution_*.vtu"))[-1]
    _, _, cd = read_vtu_cells(v)
    beta = np.ravel(cd["beta"]).astype(float)
    sax = np.stack([np.ravel(cd[n]) for n in AXES_FIELDS])
    app = (-hh["sxx"][-1], -hh["syy"][-1], -hh["sxy"][-1])
    q = hh["sigma1"][-1] - hh["sigma2"][-1]
    uni = resolved_stress(bb, app)
    uni_el = resolved_stress(beta, app)
    dev = np.max(np.abs(sax - uni_el), axis=1) / (q / 2)
    a = e["parameters"]["alpha"]
    record(f"fig62_dev_alpha{a:g}", dev)
    record(f"fig62_slid_alpha{a:g}", hh["slid_fraction"][-1])
    print(f"{MED62}, α = {a:g}°, τ = {hh['tau'][-1]:.3f}: largest |element − uniform| / τ: "
          f"σ11 {dev[0]:.3f}, σ22 {dev[1]:.3f}, σ12 {dev[2]:.3f}; sliding elements {hh['slid_fraction'][-1]:.2f}")
    for c, (ax, n) in enumerate(zip(row_ax, ("σ11", "σ22", "σ12"))):
        ax.plot(bb, 2 * uni[c] / q, "k-", lw=1, label="uniform stress")
        ax.plot(beta, 2 * sax[c] / q, "o", mfc="none", label="elements")
        ax.set_xlabel("β (degrees)"); ax.set_ylabel(f"2{n}/(σ1 − σ2)")
        ax.set_title(f"Figs. 62–64 — {MED62}, α = {a:g}°, {n}"); ax.grid(alpha=0.3); ax.legend(fontsize=7)
show(fig, "fig62_64_element_stresses.png")

# %% [markdown]
# Before general sliding the element stresses lie on the uniform-stress curves,
# whatever the element's position: the cell prints the largest departure relative
# to τ for each component (the package's tests hold it below 10 % of τ).  The
# aggregate is therefore close to a uniform-stress (Reuss) medium at this stage,
# which is what the report's Figs. 62–64 show (element stresses close to the
# resolved applied stress, independent of location).

# %%
finish()
