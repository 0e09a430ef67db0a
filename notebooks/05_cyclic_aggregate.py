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
# # Chapters 8.3 and 9 — biaxial, cyclic and anisotropic response (Figs. 55–58, 65–70)
#
# Medium 1 unless noted, σ0 = 1 kgf/cm², quartz `QUARTZ_1964`, yield-cone law.
#
# **Resolution.** Default: cyclic pure shear at three amplitudes, 2 cycles of 24
# steps; constrained moduli on medium 2 at four stress ratios.
# `SKFEM_GRANULAR_FULL=1`: the report's five amplitudes (0.2, 0.3, 0.35, 0.4,
# 0.43 kgf/cm²), 3 cycles of 40 steps, and medium 4 at K = 1 … 2.5.

# %%
# Resolution switch: SKFEM_GRANULAR_FULL=1 runs the report's full resolution;
# unset (or 0) runs the default, quick resolution used by the test suite.
# Figures go to $SKFEM_GRANULAR_NB_OUT/05_cyclic_aggregate (or a temporary directory), with
# the key numbers this notebook records (results.json, asserted by the tests).
from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt

from nbhelpers import finish, record, setup, show, show_png, verdict

FULL, OUT = setup("05_cyclic_aggregate")

# %%
from skfem_granular.app.run import run_scene
from skfem_granular.packings import dynamic_curves as dynamic
from skfem_granular.figures.dynamic import plot_monotonic_and_cyclic
from skfem_granular import KPA_PER_KGF_CM2, QUARTZ_1964
if FULL:
    AMPS, CYCLES, SPC = [0.2, 0.3, 0.35, 0.4, 0.43], 3, 40
    MOD_MEDIUM, RATIOS = "medium4", [1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5]
else:
    AMPS, CYCLES, SPC = [0.2, 0.35, 0.43], 2, 24
    MOD_MEDIUM, RATIOS = "medium2", [1.0, 1.5, 2.0, 2.5]
print(f"cyclic shear τ_c = {AMPS}, {CYCLES} cycles × {SPC} steps; moduli on {MOD_MEDIUM} at K = {RATIOS}")

# %% [markdown]
# ## Biaxial loading: σ2 = σ0 held, σ1 raised to failure (Figs. 55–58)
#
# The report: Poisson's ratio of medium 1 between 0.02 and 0.05.

# %%
s, h = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "biaxial", "sigma0": 1.0}})
e = s["runs"][0]; hh = h[e["label"]]
nu, f_ = e["poisson_ratio"], e["failure"]
print(f"ν initial {nu['initial']:.4f}, mean to half failure {nu['mean_to_half_failure']:.4f}, "
      f"at failure {nu['at_failure']:.4f}; report 0.02–0.05")
inside = 0.02 <= nu["mean_to_half_failure"] <= 0.05
print(f"mean ν to half failure is {verdict(inside, 'inside', 'outside')} the report's range")
record("poisson_mean_to_half_failure", nu["mean_to_half_failure"])
record("biaxial_ratio_at_failure", f_["ratio"])
print(f"σ1/σ2 at failure {f_['ratio']:.4f}, (σ1−σ2)/(σ1+σ2) = {f_['obliquity']:.4f} "
      f"(pure shear of notebook 04: τ_f/σ0 ≈ 0.448); {e['wall_time_s']:.1f} s")
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
a1.plot(hh["eps1"] * 1e3, hh["sigma1"] / hh["sigma2"], label="ε1"); a1.plot(hh["eps2"] * 1e3, hh["sigma1"] / hh["sigma2"], label="ε2")
a1.set_xlabel("strain (1e-3)"); a1.set_ylabel("σ1/σ2"); a1.legend(); a1.grid(alpha=0.3)
a2.plot(hh["sigma1"] / hh["sigma2"], np.array(nu["along"])); a2.axhspan(0.02, 0.05, color="0.85", label="report 0.02–0.05")
a2.set_xlabel("σ1/σ2"); a2.set_ylabel("ν = −Δε2/Δε1"); a2.legend(); a2.grid(alpha=0.3)
fig.suptitle("Figs. 55–58 — medium 1, biaxial")
show(fig, "fig55_58_biaxial.png")

# %% [markdown]
# The cell prints the Poisson's ratio at the start, its mean up to half the
# failure load and its value at failure, and whether the mean lies in the report's
# 0.02–0.05; the obliquity at failure is printed beside the pure-shear strength.

# %% [markdown]
# ## Cyclic isotropic loading 3 ± 2 kgf/cm² (Fig. 65)
#
# The report: the response is nonlinear elastic, without a hysteresis loop.

# %%
s, h = run_scene({"medium": {"name": "medium1"},
                  "loading": {"path": "cyclic-isotropic", "sigma0": 3.0, "amplitude": 2.0,
                              "cycles": CYCLES, "steps_per_cycle": SPC}})
e = s["runs"][0]; hh = h[e["label"]]
lc = e["loop_closure"]
print(f"loop closure per cycle (|Δε_v| over a cycle / ε_v range): {lc['per_cycle']}; closed: {lc['closed']}")
record("iso_loop_closure", lc["per_cycle"])
fig, ax = plt.subplots(figsize=(5.5, 4))
ax.plot(-(hh["exx"] + hh["eyy"]) * 1e3, -hh["sxx"], "-o", ms=2)
ax.set_xlabel("ε_v (1e-3)"); ax.set_ylabel("σ0 (kgf/cm²)"); ax.set_title("Fig. 65 — cyclic isotropic, medium 1")
ax.grid(alpha=0.3)
show(fig, "fig65_cyclic_isotropic.png")

# %% [markdown]
# Loading and unloading follow one curve: the cell prints the strain mismatch
# after each cycle and `closed: True` when it is below 10⁻⁶ of the strain range,
# i.e. no loop, as in the report.

# %% [markdown]
# ## Cyclic pure shear, α = 45° (Figs. 66–69)
#
# G_sec/G_max and damping per amplitude beside the Seed & Idriss (1970) range for
# sand, Darendeli (2001) and the sc array's closed form.  The report: the
# aggregate's curves lie inside the Seed–Idriss range.

# %%
s, h = run_scene({"medium": {"name": "medium1"},
                  "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": 45, "amplitudes": AMPS,
                              "cycles": CYCLES, "steps_per_cycle": SPC}})
si = dynamic.seed_idriss_sand()
lg = np.log10(si["strain"])
interp = lambda arr, g: float(np.interp(np.log10(g), lg, arr))
print(f"Seed & Idriss source: {si['source']}")
print(f"{'τ_c':>5} {'γ_c':>10} {'G/Gmax':>7} {'S&I G mean–upper':>17} {'λ %':>6} {'S&I λ lower–mean %':>19} "
      f"{'sc G/Gmax':>9} {'sc λ %':>7}")
CYC = []
fig, ax = plt.subplots(figsize=(6, 4.5))
for e in s["runs"]:
    c = e["cycles"][-1]
    g = c["gamma_amplitude"]
    Gm, Gu = interp(si["G_ratio_mean"], g), interp(si["G_ratio_upper"], g)
    Dl, Dm = interp(si["damping_lower"], g), interp(si["damping_mean"], g)
    gsc, dsc = dynamic.sc_array_pure_shear(np.array([g]), 1.0, QUARTZ_1964)
    CYC.append(dict(g=g, G=c["G_ratio"], D=c["damping"], Gm=Gm, Gu=Gu, Dl=Dl, Dm=Dm))
    print(f"{c['amplitude']:5.2f} {g:10.3e} {c['G_ratio']:7.4f} {Gm:8.3f}–{Gu:.3f} {100 * c['damping']:6.2f} "
          f"{100 * Dl:9.2f}–{100 * Dm:.2f} {float(gsc[0]):9.4f} {100 * float(dsc[0]):7.2f}")
    hh = h[e["label"]]
    ax.plot(hh["gamma"] * 1e3, hh["tau"], lw=1, label=f"τ_c = {c['amplitude']:.2f}")
ax.set_xlabel("γ (1e-3)"); ax.set_ylabel("τ (kgf/cm²)"); ax.set_title("Figs. 66–67 — τ–γ loops, medium 1, α = 45°")
ax.grid(alpha=0.3); ax.legend(fontsize=8)
show(fig, "fig66_67_loops.png")
G_where = ["above the upper bound" if r["G"] > r["Gu"] else ("between mean and upper bound" if r["G"] >= r["Gm"]
           else "below the mean") for r in CYC]
D_where = ["above the mean" if r["D"] > r["Dm"] else ("between lower bound and mean" if r["D"] >= r["Dl"]
           else "below the lower bound") for r in CYC]
print("G/G_max relative to Seed & Idriss:", G_where)
print("damping relative to Seed & Idriss:", D_where)
record("cyclic", CYC)
record("cyclic_G_where", G_where)
record("cyclic_D_where", D_where)
# the report's Fig. 68a measure beside the cyclic secants: the monotonic secant
# of a pure-shear run (same medium, σ0, α) over its own G_max
sm, hm = run_scene({"medium": {"name": "medium1"}, "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 45}})
em = sm["runs"][0]
hmm = hm[em["label"]]
g_mono, r_mono = dynamic.monotonic_secant(hmm["tau"], hmm["gamma"], em["G_max"])
for r in CYC:
    r["G_monotonic"] = float(np.interp(r["g"], g_mono, r_mono)) if r["g"] <= g_mono[-1] else None
    print(f"γ_c = {r['g']:.3e}: cyclic secant G/G_max {r['G']:.4f}, monotonic secant at the same γ "
          f"{r['G_monotonic'] if r['G_monotonic'] is None else round(r['G_monotonic'], 4)}")
record("monotonic_at_cyclic_gamma", [r["G_monotonic"] for r in CYC])
plot_monotonic_and_cyclic(
    OUT / "fig68_dynamic.png",
    [dict(label="medium 1, α = 45°", tau=hmm["tau"], gamma=hmm["gamma"], G_max=em["G_max"])],
    [dict(label="medium 1, α = 45° (last cycle)", gamma=[r["g"] for r in CYC],
          G_ratio=[r["G"] for r in CYC], damping=[r["D"] for r in CYC])],
    mean_stress_kpa=1.0 * KPA_PER_KGF_CM2)
show_png(OUT / "fig68_dynamic.png")

# %% [markdown]
# The cell prints, per amplitude, where G/G_max and damping fall relative to the
# Seed–Idriss curves available here (mean and upper bound of G/G_max, lower bound
# and mean of damping).  The report places its curves inside the Seed–Idriss
# range.  Ours do not: when this notebook was written every amplitude printed
# G/G_max "above the upper bound" and damping "below the lower bound", i.e. the
# aggregate is more nearly linear (stiffer, less damped) than sand at the same
# strain, and also more linear than the single sc array (columns "sc").  This
# disagrees with the report.  Our strain amplitudes are also larger than the
# report's for the same τ_c (notebook 04: the report's strains fit a stiffer G),
# so the report's points sit at smaller strains than ours.
#
# The figure also shows the report's own Fig. 68a measure: the monotonic secant
# τ/γ of a pure-shear run over the G_max of that run (solid line), beside the
# cyclic secants (points).  They are two measures: for a Masing material they
# coincide at the same strain (the loop tip lies on the virgin curve); here the
# last cycle's secant is higher than the monotonic one at every amplitude (the
# cell prints both), by about 0.5–2.5 % when this notebook was written — the
# slip of the first loading is not repeated in the later cycles.

# %% [markdown]
# ## Constrained moduli against stress ratio (Fig. 70)
#
# σ2 = σ0 held, σ1 = K σ0; D11 = Δσ1/Δε1 and D22 = Δσ2/Δε2 from ±1 % probes.
# The report: D11/D11(1) rises with K like K^0.44 (Kopperman et al., V_p ∝ σ^0.22),
# D22 stays constant.

# %%
s, h = run_scene({"medium": {"name": MOD_MEDIUM},
                  "loading": {"path": "moduli", "sigma0": 1.0, "ratios": RATIOS, "probe": 0.01}})
e = s["runs"][0]
m = e["moduli"]
for x in m:
    print(f"K {x['K']:.2f}: D11 {x['D11']:.1f}, D22 {x['D22']:.1f} kgf/cm²; D11/D11(1) {x['D11_ratio']:.4f} "
          f"(K^0.44 {x['K'] ** 0.44:.4f}, K^(1/3) {x['K'] ** (1 / 3):.4f}), D22/D22(1) {x['D22_ratio']:.4f}")
Kk = np.array([x["K"] for x in m])
r11 = np.array([x["D11_ratio"] for x in m]); r22 = np.array([x["D22_ratio"] for x in m])
slope = np.polyfit(np.log(Kk), np.log(r11), 1)[0]
print(f"log-slope of D11/D11(1) against K: {slope:.3f} (report/Kopperman 0.44; sc array 1/3); "
      f"largest |D22/D22(1) − 1| = {np.max(np.abs(r22 - 1)):.3f}; {e['wall_time_s']:.1f} s")
print(f"slope {verdict(abs(slope - 0.44) < 0.1, 'agrees with 0.44 to within 0.1', 'differs from 0.44 by more than 0.1')}")
record("moduli_slope", slope)
record("moduli_D22_max_change", np.max(np.abs(r22 - 1)))
if e["message"]:
    print("message:", e["message"])
fig, ax = plt.subplots(figsize=(5.5, 4))
kk = np.linspace(1, max(Kk), 50)
ax.plot(Kk, r11, "o-", label="D11/D11(1)"); ax.plot(Kk, r22, "s-", label="D22/D22(1)")
ax.plot(kk, kk ** 0.44, "k--", lw=1, label="K^0.44 (Kopperman)"); ax.plot(kk, kk ** (1 / 3), "k:", lw=1, label="K^(1/3)")
ax.set_xlabel("K = σ1/σ2"); ax.set_ylabel("normalised constrained modulus"); ax.grid(alpha=0.3); ax.legend()
ax.set_title(f"Fig. 70 — {MOD_MEDIUM}")
show(fig, "fig70_moduli.png")

# %% [markdown]
# D11 rises with the stress along it and D22, at constant σ2, changes much less
# (the cell prints its largest change, a few per cent, growing at the largest K).
# The cell prints the log-slope of D11/D11(1) against K and whether it agrees
# with the report's 0.44; at the default resolution (medium 2) it was 0.19 when
# this notebook was written, below both 0.44 and the single sc array's 1/3, so
# D11 rises more slowly than the report's.  The full run (medium 4, the report's
# medium, K up to 2.5) gave 0.19 as well when this notebook was written.

# %%
finish()
