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
# # Chapter 5 and Appendix B — regular arrays of spheres (Figs. 27–33)
#
# Simple cubic (sc), body-centred cubic (bcc) and face-centred cubic (fcc) arrays
# of equal quartz spheres (`QUARTZ_TABLE3`: E = 11·10⁶ psi, ν = 0.15, f = 0.5),
# stresses in psi as in the report's Chapter 5.  Everything here is closed form;
# `SKFEM_GRANULAR_FULL=1` only makes the curves denser.

# %%
# Resolution switch: SKFEM_GRANULAR_FULL=1 runs the report's full resolution;
# unset (or 0) runs the default, quick resolution used by the test suite.
# Figures go to $SKFEM_GRANULAR_NB_OUT/02_regular_arrays (or a temporary directory), with
# the key numbers this notebook records (results.json, asserted by the tests).
from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt

from nbhelpers import finish, record, setup, show, show_png, verdict

FULL, OUT = setup("02_regular_arrays")

# %%
from skfem_granular.packings import regular_arrays as arrays, dynamic_curves as dynamic
from skfem_granular.figures import arrays as figures_arrays
from skfem_granular import QUARTZ_TABLE3, QUARTZ_1964
M = arrays.psi_material(QUARTZ_TABLE3)
NPTS = 400 if FULL else 80
print(M)
paths = figures_arrays.write_array_figures(OUT)
for p in paths:
    print(p)

# %% [markdown]
# ## Threshold strain (Fig. 27; Eqs. B4–B5, B42)
#
# The report: sc array in pure shear, γ_t = 4.5·10⁻³ σ0^{2/3} % (σ0 in psi,
# Eq. B5); bcc array in triaxial compression, 3.438·10⁻³ σ0^{2/3} % (Eq. B42).

# %%
show_png(OUT / "fig27_threshold_strain.png")
s0 = np.array([1.0, 10.0, 100.0])
c_sc = 100 * arrays.threshold_strain("sc", s0, M) / s0 ** (2 / 3)
c_bcc = 100 * arrays.threshold_strain("bcc", s0, M) / s0 ** (2 / 3)
print("coefficient of σ0^(2/3) (σ0 psi, strain %) at σ0 = 1, 10, 100 psi:")
print(f"  sc : {c_sc}  report 4.5e-3   -> ratio ours/report {c_sc[0] / 4.5e-3:.4f}")
print(f"  bcc: {c_bcc}  report 3.438e-3 -> ratio ours/report {c_bcc[0] / 3.438e-3:.4f}")
SC_OK = abs(c_sc[0] / 4.5e-3 - 1) < 0.01
record("sc_threshold_ratio", c_sc[0] / 4.5e-3)
record("bcc_threshold_ratio", c_bcc[0] / 3.438e-3)
record("sc_threshold_coefficients", c_sc)
print(f"sc: {verdict(SC_OK, 'agrees with B5 to 1 %', 'differs from B5 by more than 1 %')}; "
      f"bcc differs from B42 by {100 * (c_bcc[0] / 3.438e-3 - 1):+.1f} %")

# %% [markdown]
# The sc threshold strain reproduces Eq. B5 (the cell prints the ratio, within
# 1 % when it says so), and it scales exactly as σ0^{2/3} (the three printed
# coefficients are equal).  For the bcc array our first-principles derivation
# (`arrays.bcc_triaxial_strain`: B26 with β = √2 and the √3/√2 projection of the
# tangential term) gives a larger coefficient than the printed 3.438·10⁻³ %; the
# cell prints the difference.  The printed B42 does not follow from the report's
# own B30/B41 either (see the docstring of `arrays.threshold_strain`).

# %% [markdown]
# ## The sc array in cyclic pure shear (Figs. 28–29): G/G_max and damping against γ/γ_t

# %%
for s0_kgf in (0.5, 1.0, 2.0):
    g, Gr, lam = dynamic.sc_array_curve(s0_kgf, QUARTZ_1964, n=NPTS)
    gt = g[-1]
    if s0_kgf == 1.0:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        a1.semilogx(g / gt, Gr); a2.semilogx(g / gt, 100 * lam)
        a1.set_ylabel("G_sec/G_max"); a2.set_ylabel("damping λ (%)")
        for a in (a1, a2):
            a.set_xlabel("γ/γ_t"); a.grid(alpha=0.3, which="both")
        fig.suptitle("sc array, cyclic pure shear along its axes (closed form), σ0 = 1 kgf/cm²")
        show(fig, "fig28_29_sc_dynamic.png")
    print(f"σ0 = {s0_kgf} kgf/cm²: γ_t = {gt:.3e}; at γ_t G/G_max = {Gr[-1]:.4f}, λ = {100 * lam[-1]:.2f} %")
    record(f"sc_at_threshold_{s0_kgf:g}", {"gamma_t": gt, "G_ratio": Gr[-1], "damping": lam[-1]})

# %% [markdown]
# G/G_max and damping of the sc array depend on γ/γ_t only: the printed values
# at γ = γ_t are the same for every σ0 (at the threshold G/G_max = 2/3 and
# λ = 2/(5π) ≈ 12.7 %, from Mindlin–Deresiewicz), while γ_t grows as σ0^{2/3}.

# %% [markdown]
# ## G_max against stress ratio (Fig. 30) and wave velocities of the sc array (Eqs. 22–23)

# %%
show_png(OUT / "fig30_gmax_vs_K.png")
for K in (1.0, 2.0, 4.0):
    print(f"K = {K}: Ĝ (m = 0.5) = {arrays.normalized_gmax(K, 0.5):.4f}, Ĝ (m = 1/3) = {arrays.normalized_gmax(K, 1/3):.4f}")
vp, vs = arrays.sc_wave_velocities(30.0, M)
print(f"sc array at σ0 = 30 psi: V_p = {vp[0]:.0f} m/s ({vp[0] / 0.3048:.0f} ft/s), "
      f"V_s = {vs[0, 1]:.0f} m/s ({vs[0, 1] / 0.3048:.0f} ft/s)")
S = arrays.stiffness("sc", 10.0, M)
print("sc stiffness at σ0 = 10 psi (psi, Voigt 11 22 33 12 13 23, engineering shear):")
print(np.array2string(S, precision=0, suppress_small=True))

# %% [markdown]
# Ĝ(K) = 2K^{m/2}/(1+K^m) is 1 at K = 1 and falls slowly with K: with the
# report's empirical exponent m = 0.5, G_max at constant (σ_v σ_h)^{1/2} is
# nearly independent of the stress ratio (printed above).

# %% [markdown]
# ## Poisson's ratio (Fig. 32)
#
# The report: the Poisson's ratio of the arrays rises with that of the spheres, up
# to 0.13.

# %%
show_png(OUT / "fig32_poisson.png")
nus = np.linspace(0.0, 0.499, NPTS)
nu_max = {k: float(np.max(arrays.poisson_ratio(k, nus, QUARTZ_TABLE3))) for k in arrays.KINDS}
nu_q = {k: float(arrays.poisson_ratio(k, 0.15, QUARTZ_TABLE3)) for k in arrays.KINDS}
print("largest array Poisson's ratio for ν_s in [0, 0.499]:", {k: round(v, 4) for k, v in nu_max.items()})
print("at ν_s = 0.15 (quartz):", {k: round(v, 4) for k, v in nu_q.items()})
top = max(nu_max.values())
record("poisson_max", nu_max)
print(f"largest of all {top:.4f}; report 'up to 0.13' -> "
      f"{verdict(round(top, 2) <= 0.13 and top > 0.1, 'agrees (rounds to at most 0.13)', 'differs')}")

# %% [markdown]
# The sc array has ν = 0 (its contacts lie along the axes); bcc and fcc rise with
# ν_s.  The cell prints the largest value over ν_s < 0.5 and whether it matches
# the report's "up to 0.13".

# %% [markdown]
# ## Obliquity at failure in triaxial compression (Fig. 33)

# %%
show_png(OUT / "fig33_obliquity.png")
for k in arrays.KINDS:
    print(f"{k}: σ_major/σ0 at failure, f = 0.5: {arrays.failure_obliquity(k, 0.5):.4f}")
    record(f"obliquity_{k}", arrays.failure_obliquity(k, 0.5))
print(f"Mohr–Coulomb, tan φ = 0.5: {arrays.mohr_coulomb_obliquity(0.5):.4f}")

# %% [markdown]
# At f = 0.5 the printed obliquities are sc (1+f)/(1−f) = 3, bcc 1 + 3f/(√2−f) ≈
# 2.64 and fcc 2(1+f)/(1−f) = 6, against 2.62 for a Mohr–Coulomb material with
# tan φ = f: the regular arrays are at least as strong as the frictional
# continuum, the fcc array twice the sc one.

# %%
finish()
