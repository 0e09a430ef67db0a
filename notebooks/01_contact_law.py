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
# # Chapter 4 — the contact law of two elastic rough spheres (Figs. 15–22)
#
# Two identical quartz spheres (`QUARTZ_1964`, R = 1 cm) under histories of normal
# force N and tangential force T.  The package follows each force path with the
# report's nested yield cones (`"yield-cone"`) and with the method of
# dimensionality reduction (`"mdr"`), and compares both with the Mindlin (1949) /
# Mindlin–Deresiewicz (1953) closed forms.  Units: kgf, cm.
#
# **Resolution.** Default: the package defaults (mdr 1000 springs, 0.05 kgf per
# plotted segment).  `SKFEM_GRANULAR_FULL=1`: 4000 springs, 0.02 kgf per segment
# and a denser Masing loop.

# %%
# Resolution switch: SKFEM_GRANULAR_FULL=1 runs the report's full resolution;
# unset (or 0) runs the default, quick resolution used by the test suite.
# Figures go to $SKFEM_GRANULAR_NB_OUT/01_contact_law (or a temporary directory), with
# the key numbers this notebook records (results.json, asserted by the tests).
from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt

from nbhelpers import finish, record, setup, show, show_png, verdict

FULL, OUT = setup("01_contact_law")

# %%
from skfem_granular import QUARTZ_1964
from skfem_granular.contact import follow_force_path, closed_forms as cf
from skfem_granular.figures.contact import verification_figure

MAT, R = QUARTZ_1964, 1.0
LAW_OPTIONS = {"springs": 4000, "segment": 0.02} if FULL else None
MDR_SPRINGS = 4000 if FULL else 1000
N_LOOP = 200 if FULL else 100          # points per leg of the Masing loop
print(MAT)

# %% [markdown]
# ## The six verification paths of §4.1.2 (Figs. 17–22)
#
# `verification_figure` follows the six force paths of the report with both laws
# and draws them beside the constant-N Mindlin curves (case 1 also beside the
# Masing loop).  The report shows these paths graphically and prints no
# deviations; the table below gives, per case, the largest deviation from the
# closed form (case 1: along the whole path; other cases: on the constant-N
# reference curves) and between the two laws, relative to the largest δ.

# %%
vf = verification_figure(OUT / "fig17_22_verification.png", law_options=LAW_OPTIONS)
show_png(vf["outpath"])
print(f"wall time {vf['wall_time_s']:.1f} s")
print(f"{'case':>4} {'yield-cone vs closed':>21} {'mdr vs closed':>14} {'yield-cone vs mdr':>18} {'max δ (cm)':>11}")
for k, r in vf["cases"].items():
    fmt = lambda x: f"{x:.2e}" if x is not None else "—"
    print(f"{k:>4} {fmt(r['yield-cone_vs_closed']):>21} {fmt(r['mdr_vs_closed']):>14} "
          f"{fmt(r['yield-cone_vs_mdr']):>18} {r['max_delta_cm']:11.3e}")
dev_closed = max(max(r[f"{law}_vs_closed"] or 0.0 for law in ("yield-cone", "mdr")) for r in vf["cases"].values())
dev_laws = max(r["yield-cone_vs_mdr"] for r in vf["cases"].values())
c2 = vf["cases"]["2"]
print(f"largest deviation from the closed forms, both laws, all cases: {dev_closed:.2e} "
      f"-> {verdict(dev_closed < 1e-3, 'agreement to better than 0.1 %', 'deviation above 0.1 %')}")
print(f"largest yield-cone vs mdr difference: {dev_laws:.2e}")
print(f"case 2 (oblique oscillation, dT/dN < f): branch gap first cycle {c2['loop_first_cycle']:.3f}, "
      f"last cycle {c2['loop_last_cycle']:.1e} -> "
      f"{verdict(c2['loop_last_cycle'] < 1e-6, 'the loop closes (no dissipation after the first cycle)', 'the loop stays open')}")
record("dev_closed", dev_closed)
record("dev_laws", dev_laws)
record("case2_loop_last_cycle", c2["loop_last_cycle"])

# %% [markdown]
# Both laws reproduce the constant-N Mindlin curves and the Masing loop of case 1;
# the cell above prints the largest relative deviation (and whether it is below
# 0.1 %).  In case 2 (oblique oscillation with dT/dN below f) the first cycle is
# open and the cell prints whether the last cycle's loop has closed, the
# shakedown Mindlin & Deresiewicz predict.  Where the two laws differ (cases 2 and
# 6, legs where N falls during slip) the difference is the yield-cone law's
# first-order substep error, printed in the last column but one.

# %% [markdown]
# ## A Mindlin / Masing loop at constant N (Figs. 15–16)
#
# N = 1.61 kgf held; T rises 0 → T\* (virgin Mindlin curve, Eq. B1), falls to
# −T\* (Masing unloading) and rises back to T\* (Masing reloading).  Closed forms:
# `mindlin_loading`, `md_unloading`, `md_reloading`; the loop area against
# `md_energy_per_cycle`.

# %%
N0 = 1.61
f = MAT.friction
Tstar = 0.6 * f * N0
up = np.linspace(0.0, Tstar, N_LOOP)
down = np.linspace(Tstar, -Tstar, 2 * N_LOOP)[1:]
re = np.linspace(-Tstar, Tstar, 2 * N_LOOP)[1:]
T = np.concatenate([up, down, re])
N = np.full_like(T, N0)
i1, i2 = len(up), len(up) + len(down)
d_closed = np.concatenate([cf.mindlin_loading(up, N0, MAT, R), cf.md_unloading(down, Tstar, N0, MAT, R),
                           cf.md_reloading(re, Tstar, N0, MAT, R)])
res = {law: follow_force_path(N, T, law=law, material=MAT, radius=R,
                              **({"springs": MDR_SPRINGS} if law == "mdr" else {}))
       for law in ("yield-cone", "mdr")}
W_closed = float(cf.md_energy_per_cycle(Tstar, N0, MAT, R))
fig, ax = plt.subplots(figsize=(6, 4.5))
ax.plot(d_closed * 1e4, T, color="k", lw=4, alpha=0.25, label="Mindlin / Masing (closed form)")
for (law, r), st in zip(res.items(), ("-", "o")):
    d = np.asarray(r.tangential)
    ax.plot(d[::(1 if st == "-" else 8)] * 1e4, T[::(1 if st == "-" else 8)], st, ms=3, mfc="none", label=law)
    loop_T, loop_d = T[i1 - 1:], d[i1 - 1:]
    W = float(np.sum(0.5 * (loop_T[1:] + loop_T[:-1]) * np.diff(loop_d)))
    dev = np.max(np.abs(d - d_closed)) / np.max(np.abs(d_closed))
    record(f"loop_dev_{law}", dev)
    record(f"loop_area_rel_{law}", abs(W - W_closed) / W_closed)
    print(f"{law:>10}: max |δ − δ_closed| / max|δ| = {dev:.2e};  loop area {W:.4e} kgf·cm vs "
          f"md_energy_per_cycle {W_closed:.4e} (relative difference {abs(W - W_closed) / W_closed:.2e}); "
          f"{r.wall_time_s:.2f} s")
ax.set_xlabel("tangential displacement δ (1e-4 cm)"); ax.set_ylabel("T (kgf)")
ax.set_title(f"N = {N0} kgf, T* = {Tstar / (f * N0):.1f} fN"); ax.grid(alpha=0.3); ax.legend(fontsize=8)
show(fig, "mindlin_masing_loop.png")

# %% [markdown]
# The cell prints each law's largest deviation from the closed-form loop and its
# loop area against the Mindlin–Deresiewicz energy per cycle.  At constant N the
# yield-cone law is exact for any step size (deviation at round-off), while the
# mdr law converges with the number of springs (the printed deviation is its
# discretisation error at this spring count; the loop area from the trapezoidal
# rule carries, in addition, the quadrature error of the sampled path).

# %% [markdown]
# ## Energy dissipated per cycle against amplitude

# %%
ratios = np.array([0.1, 0.2, 0.4, 0.6, 0.8, 0.95])
rows = []
for t in ratios:
    Ts = t * f * N0
    TT = np.concatenate([np.linspace(0, Ts, N_LOOP), np.linspace(Ts, -Ts, 2 * N_LOOP)[1:],
                         np.linspace(-Ts, Ts, 2 * N_LOOP)[1:]])
    r = follow_force_path(np.full_like(TT, N0), TT, law="yield-cone", material=MAT, radius=R)
    d = np.asarray(r.tangential)
    a = N_LOOP - 1
    W = float(np.sum(0.5 * (TT[a + 1:] + TT[a:-1]) * np.diff(d[a:])))
    rows.append((t, W, float(cf.md_energy_per_cycle(Ts, N0, MAT, R))))
rows = np.array(rows)
worst = np.max(np.abs(rows[:, 1] - rows[:, 2]) / rows[:, 2])
for t, W, Wc in rows:
    print(f"T*/fN = {t:4.2f}: loop area {W:.4e}, closed form {Wc:.4e} kgf·cm")
print(f"largest relative difference {worst:.2e} (trapezoidal rule on {N_LOOP} points per leg)")
record("energy_worst", worst)
fig, ax = plt.subplots(figsize=(5.5, 4))
ax.loglog(rows[:, 0], rows[:, 2], "k-", label="md_energy_per_cycle")
ax.loglog(rows[:, 0], rows[:, 1], "o", mfc="none", label="yield-cone loop area")
ax.set_xlabel("T*/(fN)"); ax.set_ylabel("ΔW per cycle (kgf·cm)"); ax.grid(alpha=0.3, which="both"); ax.legend()
show(fig, "energy_per_cycle.png")

# %% [markdown]
# The loop areas follow the closed form over the whole range of amplitudes
# (ΔW ∝ (T\*)³ at small amplitude); the cell prints the largest relative
# difference, which is the quadrature error of the sampled loop.

# %%
finish()
