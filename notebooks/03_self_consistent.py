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
# # Chapter 6 — random packing as a self-consistent three-phase medium (Figs. 40–44)
#
# Zones of sc, bcc and fcc arrays (ν_s = 0) mixed in the volume fractions given by
# Shahinpoor's void-ratio density; G\* and K\* by the Hill–Budiansky
# self-consistent scheme.  Table 3 quartz, stresses in psi.  Closed forms and
# one-dimensional root finding only; `SKFEM_GRANULAR_FULL=1` makes the curves
# denser.

# %%
# Resolution switch: SKFEM_GRANULAR_FULL=1 runs the report's full resolution;
# unset (or 0) runs the default, quick resolution used by the test suite.
# Figures go to $SKFEM_GRANULAR_NB_OUT/03_self_consistent (or a temporary directory), with
# the key numbers this notebook records (results.json, asserted by the tests).
from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt

from nbhelpers import finish, record, setup, show, show_png, verdict

FULL, OUT = setup("03_self_consistent")

# %%
from skfem_granular.packings import self_consistent as scm, regular_arrays as arrays
from skfem_granular.figures import arrays as figures_arrays
from skfem_granular import QUARTZ_TABLE3
M = arrays.psi_material(QUARTZ_TABLE3)
NPTS = 400 if FULL else 120

# %% [markdown]
# ## Phase fractions (Fig. 40)
#
# The report, for porosity n̄ = 0.35: c_sc = 0.1934, c_bcc = 0.5921,
# c_fcc = 0.2143.

# %%
REPORT = (0.1934, 0.5921, 0.2143)
c = scm.phase_fractions(0.35)
dev = np.abs(np.array(c) - REPORT)
record("phase_fractions", c)
for name, ours, rep, d in zip(scm.PHASES, c, REPORT, dev):
    print(f"c_{name}: ours {ours:.4f}, report {rep:.4f}, |difference| {d:.4f}")
print(f"largest difference {dev.max():.4f} -> "
      f"{verdict(dev.max() < 0.01, 'agrees to within 0.01', 'differs by more than 0.01')}")
lam = scm.solve_lambda(0.35, "porosity")
n = np.linspace(scm.N_MIN + 1e-6, scm.N_MAX - 1e-6, NPTS)
p = scm.porosity_density(n, lam)
nb = [e / (1 + e) for e in scm.SEGMENT_BOUNDS_E]
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(n, p)
for x in nb:
    ax.axvline(x, color="k", ls="--", lw=1)
ax.set_xlabel("porosity n"); ax.set_ylabel("density p(n)")
ax.set_title(f"Fig. 40 — porosity density, n̄ = 0.35 (λ = {lam:.3f}); cuts at n = {nb[0]:.4f}, {nb[1]:.4f}")
ax.grid(alpha=0.3)
show(fig, "fig40_porosity_density.png")

# %% [markdown]
# The bcc fraction agrees with the report to about 10⁻⁴; sc and fcc differ by
# about 0.005 (the cell prints each difference).  The report does not state its
# rule for cutting the density; the package's rule (midpoints in void ratio
# between the phases) is documented in `scm.phase_fractions`, together with the
# observation that the printed set has Σ c_i n_i = 0.338 rather than 0.35.

# %% [markdown]
# ## G\* against σ0 beside Hardin–Richart (Figs. 41–43) and isotropic compression (Fig. 44)
#
# The report: the model's G_max exceeds the Hardin–Richart correlation (uncycled
# sand, Eq. 1) by up to about 3.5 times.

# %%
paths, info = figures_arrays.write_scm_figures(OUT)
for pth in paths:
    show_png(pth)

# %%
ratio_all = np.array([[v for v in d.values()] for d in info["ratio"].values()])
s_list = np.array(figures_arrays.RATIO_SIGMA0_PSI)
print(f"G*/G_HR over e = {list(info['ratio'])} and σ0 = {s_list.tolist()} psi: "
      f"from {ratio_all.min():.2f} to {ratio_all.max():.2f}")
within = s_list[np.all(ratio_all <= 3.6, axis=0)]
record("hr_ratio_range", [ratio_all.min(), ratio_all.max()])
record("hr_ratio_within_3p6_sigma0_psi", within)
print(f"σ0 (psi) where every void ratio gives G*/G_HR <= 3.6 (report: up to ~3.5): {within.tolist()}")
for e, nu in info["nu_star"].items():
    print(f"e = {e}: ν* = {float(np.atleast_1d(nu)[0]):.4f}, fractions {tuple(round(float(x), 4) for x in info['fractions'][e])}")
G, K = scm.effective_moduli(0.54, 10.0, M)
print(f"e = 0.54, σ0 = 10 psi: G* = {float(G):.0f} psi, K* = {float(K):.0f} psi, "
      f"Hardin–Richart G = {float(scm.hardin_richart_G(0.54, 10.0, 'psi')):.0f} psi")
s_chk = np.array([1.0, 8.0])
Gc, _ = scm.effective_moduli(0.54, s_chk, M)
record("G_8_over_1", Gc[1] / Gc[0])
print(f"G*(8 psi)/G*(1 psi) = {Gc[1] / Gc[0]:.4f} (σ0^(1/3) scaling: 2); "
      f"Hardin–Richart scales as σ0^0.5, so the ratio falls as σ0^(-1/6)")

# %% [markdown]
# The model/correlation ratio falls with σ0 as σ0^{-1/6} (G\* ∝ σ0^{1/3} against
# σ0^{1/2} in Eq. 1).  The cell prints its range over the report's void ratios and
# the confining pressures at which it stays within about 3.5 (3.6 allowed for the
# "about"): there the model agrees with the report's statement; at the lower
# pressures of the printed set our ratio is larger (about 5 at 1 psi when this
# notebook was written).  The bounds shaded in Figs. 41–43 are the Voigt and
# Reuss averages with the same phase moduli, which bracket G\*.  Fig. 44 shows
# both the integrated volumetric strain 1.5 σ0/K\* and the report's σ0/K\*.

# %%
finish()
