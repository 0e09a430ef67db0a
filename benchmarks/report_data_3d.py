"""What the report's data say about the 3-D aggregate: wave-velocity exponents
under anisotropic stress (report Ch. 2, Eqs. 3–5; §5.1, Eqs. 22–23) and
triaxial friction angles and q_TE/q_TC, against the measured sands and the
2-D model's τ_f/σ0 = 0.448 (§8.4).

    python benchmarks/report_data_3d.py [--cache out/report_data_3d.json] [--doc docs/report_data_3d.md]
                                        [--parts sc,ico,triaxial,random,triaxial-strain] [--doc-only]

Media: one sc array in its axes (a 1-cell box), the icosahedral 5×4×3 box
(seed 0: every icosahedral rotation once) and the random 4³ box (seed 1),
QUARTZ_1964 (E = 295 182 kgf/cm², ν = 0.15, f = 0.5).  Exponents: the
elastic (reversed, central-difference) tangent of the ``anisotropic-moduli``
path (skfem_granular/loading/anisotropic_moduli.py) at the 27 states
σx, σy, σz ∈ {0.7, 1.0, 1.4} kgf/cm² (ratios ≤ 2), fitted by
:func:`~skfem_granular.loading.anisotropic_moduli.fit_exponents`.
Consolidation stepping: initial_step 0.1, max_step 0.25 of the deviator.
Triaxial: stress control (loading/triaxial.py) at σ0 = 1 kgf/cm², default
stepping; then the same under strain control through the peak of q.  Results are cached per part in ``--cache`` (a part already there
is not run again); the document is written from the cache.
"""
import argparse
import itertools
import json
import math
import time
from pathlib import Path

import numpy as np

from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.media3d import Medium3D, build_mesh_3d, random_medium_3d
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.stepping import StepControl
from skfem_granular.loading.anisotropic_moduli import (anisotropic_moduli, fit_exponents, moduli_of, sc_density,
                                                       velocity_record)
from skfem_granular.loading.triaxial import strain_controlled_triaxial, triaxial
from skfem_granular.materials import QUARTZ_1964, kgf_cm2_to_psi
from skfem_granular.packings.regular_arrays import sc_wave_velocities

MAT = QUARTZ_1964
LEVELS = (0.7, 1.0, 1.4)
STATES = [tuple(s) for s in itertools.product(LEVELS, repeat=3)]
CONSOLIDATION = StepControl(initial_step=0.1, max_step=0.25)
MEDIA = {
    "sc": ("one sc array in its axes (1 cell)", lambda: Medium3D(name="sc", cells=(1, 1, 1),
                                                                  rotations=np.eye(3)[None])),
    "ico": ("icosahedral 5×4×3, seed 0", lambda: random_medium_3d(cells=[5, 4, 3], seed=0,
                                                                  orientations="icosahedral")),
    "random": ("random 4³, seed 1", lambda: random_medium_3d(cells=[4, 4, 4], seed=1, orientations="random")),
}
#: The measured sands (report Ch. 2): V_s exponents (n_a propagation, n_b polarisation, n_c out of plane)
#: and V_p (n_a; n_b = n_c), with their ranges of stress and σ1/σ3.
MEASURED = [
    ("Roesler (1979), Eq. 3", "0.149", "0.107", "0", "—", "—", "5.8–23 psi, σ1/σ3 = 1–1.8"),
    ("Knox et al. (1982), Eq. 4", "0.09–0.12", "0.09–0.12", "0–0.01", "—", "—", "10–40 psi, σ1/σ3 = 1–4"),
    ("Kopperman et al. (1982), Eq. 5", "—", "—", "—", "0.22", "0", "V_p independent of σb, σc"),
]
SIN_PHI_2D = 0.448        # τ_f/σ0 of the 2-D aggregate in pure shear (§8.4)


def solver_of(medium):
    mm = build_mesh_3d(medium)
    b = mm.basis()
    return Solver(b, ArrayElementMaterial3D(mm.rotations, b.X.shape[1], material=MAT), mm.L)


def run_moduli(key):
    solver = solver_of(MEDIA[key][1]())
    t0 = time.perf_counter()
    runs = []
    for s in STATES:
        t = time.perf_counter()
        r = anisotropic_moduli(solver, s, CONSOLIDATION)
        m = r.moduli
        runs.append(dict(state=list(s), message=r.message, slid_fraction=m["slid_fraction"],
                         iterations=r.newton_iterations, elastic=m["elastic"], loading=m["loading"],
                         wall=time.perf_counter() - t))
        print(f"  {key} {s}: {runs[-1]['wall']:.1f} s, slid {m['slid_fraction']}, {r.message or 'ok'}", flush=True)
    return dict(runs=runs, wall=time.perf_counter() - t0, density=sc_density())


def run_triaxial(key):
    out = {}
    for mode in ("compression", "extension"):
        solver = solver_of(MEDIA[key][1]())
        t = time.perf_counter()
        r = triaxial(solver, 1.0, mode, StepControl())
        f = r.failure or {}
        out[mode] = dict(q=f.get("q"), p=f.get("p"), phi=f.get("phi"), sigma1=f.get("sigma1"),
                         sigma3=f.get("sigma3"), slid_fraction=f.get("slid_fraction"), reason=f.get("reason"),
                         bracket=f.get("bracket"), steps=len(r.rows), G_max=r.G_max,
                         wall=time.perf_counter() - t)
        print(f"  triaxial {key} {mode}: q_f {out[mode]['q']}, φ {out[mode]['phi']}, {out[mode]['wall']:.0f} s",
              flush=True)
    return out


def run_triaxial_strain(key):
    """The same tests under strain control (ε_z prescribed, q an unknown) through the peak of q."""
    out = {}
    for mode in ("compression", "extension"):
        solver = solver_of(MEDIA[key][1]())
        t = time.perf_counter()
        r = strain_controlled_triaxial(solver, 1.0, mode, StepControl())
        f = r.failure or {}
        out[mode] = dict(q=f.get("q"), phi=f.get("phi"), peak=f.get("peak"), eps_z=f.get("eps_z"),
                         slid_fraction=f.get("slid_fraction"), reason=f.get("reason"), steps=len(r.rows),
                         wall=time.perf_counter() - t)
        print(f"  triaxial (strain) {key} {mode}: q_f {out[mode]['q']}, φ {out[mode]['phi']}, peak {out[mode]['peak']}, "
              f"{out[mode]['wall']:.0f} s", flush=True)
    return out


def closed_form_fit():
    recs = []
    for s in STATES:
        vp, vs = sc_wave_velocities(np.array(s), MAT)
        recs.append((s, vp, vs))
    return fit_exponents(recs)


def fit_of(part, which="elastic"):
    """The exponents of a cached part; the velocities derived again from the cached compliances (the
    Christoffel step is cheap and may have changed since the part was run)."""
    recs = []
    for r in part["runs"]:
        if r[which] is not None:
            m = dict(r[which], **moduli_of(np.array(r[which]["compliance"]), part["density"]))
            recs.append(velocity_record({which: m}, which))
    return fit_exponents(recs), len(recs)


def _why(reason):
    """A short form of why the step beyond the limit failed."""
    r = reason or ""
    return "point solve" if "point solve" in r else "Newton stalled" if "stalled" in r else r[:40]


def _n(fit, kind, i):
    return f"{fit[kind]['n'][i]:.4f} ± {fit[kind]['se'][i]:.4f}"


def document(cache):
    cf = closed_form_fit()
    L = ["# The report's data and the 3-D aggregate", "",
         "Generated by `python benchmarks/report_data_3d.py` (do not edit by hand; the prose below the tables is",
         "the script's too).  Material QUARTZ_1964 (E = 295 182 kgf/cm², ν = 0.15, f = 0.5); stresses kgf/cm²,",
         "compression positive; velocities m/s with the sc packing's bulk density ρ = 2.65·π/6 = "
         f"{sc_density():.4f} g/cm³ (quartz spheres; the exponents do not depend on ρ).", "",
         "## Wave-velocity exponents under anisotropic stress", "",
         "V = B σa^n_a σb^n_b σc^n_c: for V_s, a is the direction of propagation, b of polarisation, c the third",
         "axis (all six (a, b) pairs pooled); for V_p, a is the propagation and (b, c) the two other axes (both",
         "orders pooled, so n_b = n_c).  Model: the elastic tangent (the `anisotropic-moduli` path: proportional",
         "consolidation from isotropic, a reversal of 10⁻³ p of the deviator, central stress probes of 10⁻⁴ p of",
         "the six components) at the 27 states σx, σy, σz ∈ {0.7, 1.0, 1.4} kgf/cm² "
         f"({kgf_cm2_to_psi(0.7):.1f}–{kgf_cm2_to_psi(1.4):.1f} psi, σ1/σ3 ≤ 2), Christoffel velocities along the "
         "principal axes, least squares in log V (± one standard error of ordinary least squares over the pooled",
         "rows, a lower bound: the pooled rows are not independent; rms: the RMS residual of log V).", "",
         "| source | V_s n_a | V_s n_b | V_s n_c | V_s rms | V_p n_a | V_p n_b = n_c | V_p rms | range |",
         "|---|---|---|---|---|---|---|---|---|"]
    for name, a, b, c, pa, pb, rng in MEASURED:
        L.append(f"| {name} | {a} | {b} | {c} | | {pa} | {pb} | | {rng} |")
    L.append(f"| sc array, closed form (Eqs. 22–23) | {cf['V_s']['n'][0]:.4f} | {cf['V_s']['n'][1]:.4f} | "
             f"{abs(cf['V_s']['n'][2]):.4f} | {cf['V_s']['rms']:.1e} | {cf['V_p']['n'][0]:.4f} | "
             f"{abs(cf['V_p']['n'][1]):.4f} | {cf['V_p']['rms']:.1e} | same 27 states |")
    fits = {}
    for key in ("sc", "ico", "random"):
        if key not in cache:
            continue
        fit, n = fit_of(cache[key])
        fits[key] = fit
        slid = [r["slid_fraction"] for r in cache[key]["runs"] if r["slid_fraction"] is not None]
        L.append(f"| model: {MEDIA[key][0]} | {_n(fit, 'V_s', 0)} | {_n(fit, 'V_s', 1)} | {_n(fit, 'V_s', 2)} | "
                 f"{fit['V_s']['rms']:.1e} | {_n(fit, 'V_p', 0)} | {_n(fit, 'V_p', 1)} | {fit['V_p']['rms']:.1e} | "
                 f"{n} states, {cache[key]['wall']:.0f} s |")
    for key in ("ico", "random"):
        if key not in cache:
            continue
        fit, n = fit_of(cache[key], "loading")
        L.append(f"| (loading-sign tangent, not a wave speed: {MEDIA[key][0]}) | {_n(fit, 'V_s', 0)} | "
                 f"{_n(fit, 'V_s', 1)} | {_n(fit, 'V_s', 2)} | {fit['V_s']['rms']:.1e} | {_n(fit, 'V_p', 0)} | "
                 f"{_n(fit, 'V_p', 1)} | {fit['V_p']['rms']:.1e} | {n} states |")
    L += ["", "Sum of the exponents (V ∝ p^(n_a + n_b + n_c) when all stresses scale together):", "",
          "| source | V_s | V_p |", "|---|---|---|",
          "| Roesler (1979) | 0.256 | — |", "| Knox et al. (1982) | 0.18–0.25 | — |",
          "| Kopperman et al. (1982) | — | 0.22 |",
          f"| sc closed form | {sum(cf['V_s']['n']):.4f} | {sum(cf['V_p']['n']):.4f} |"]
    for key, fit in fits.items():
        L.append(f"| model: {MEDIA[key][0]} | {sum(fit['V_s']['n']):.4f} | {sum(fit['V_p']['n']):.4f} |")
    # consolidation slip and the loading-sign tangent
    L += ["", "Slip at consolidation (fraction of elements with a sliding contact at the end of the proportional",
          "path) and the loading-sign tangent (one-sided probes continuing the deviator) against the elastic one:",
          "The loading-sign probes are of 10⁻³ p (the reversal's size), taken again at 2 and 10 × that when one of",
          "the six did not converge; the column gives the states where one size converged and the sizes used.",
          "The D ratio includes the reversal's move of the stress (10⁻³ p, ≤ 5·10⁻⁴ in D).", "",
          "| medium | states with slip | largest slid fraction (state) | loading probes converged (size / 10⁻³ p) | "
          "loading/elastic D (min … max) | loading/elastic G (min … max) | asymmetry of C, elastic (max) | "
          "loading (max) |",
          "|---|---|---|---|---|---|---|---|"]
    for key in ("sc", "ico", "random"):
        if key not in cache:
            continue
        allr = [r for r in cache[key]["runs"] if r["slid_fraction"] is not None]
        runs = [r for r in allr if r["elastic"] and r["loading"]]
        slid = [(r["slid_fraction"], r["state"]) for r in allr]
        ns = sum(1 for s, _ in slid if s > 0)
        mx = max(slid)
        most = f"{mx[0]:.3f} ({mx[1]})" if mx[0] > 0 else "none"
        sizes = sorted({round(r["loading"].get("probe_size", 0.0) / (1e-3 * sum(r["state"]) / 3), 3) for r in runs})
        rD = [r["loading"]["D"][c] / r["elastic"]["D"][c] for r in runs for c in "xyz"]
        rG = [r["loading"]["G"][c] / r["elastic"]["G"][c] for r in runs for c in ("yz", "xz", "xy")]
        L.append(f"| {MEDIA[key][0]} | {ns} of {len(allr)} | {most} | {len(runs)} of {len(allr)} "
                 f"(× {', '.join(f'{s:g}' for s in sizes)}) | {min(rD):.4f} … {max(rD):.4f} | "
                 f"{min(rG):.4f} … {max(rG):.4f} | {max(r['elastic']['asymmetry'] for r in runs):.1e} | "
                 f"{max(r['loading']['asymmetry'] for r in runs):.1e} |")
    if "ico" in cache:
        iso = [r for r in cache["ico"]["runs"] if r["state"] == [1.0, 1.0, 1.0]][0]["elastic"]
        vp, vs = list(iso["V_p"].values()), list(iso["V_s"].values())
        L += ["", f"At σ = (1, 1, 1) the icosahedral box has V_p = {min(vp):.2f} … {max(vp):.2f} m/s and V_s = "
              f"{min(vs):.2f} … {max(vs):.2f} m/s (D = {iso['D']['x']:.1f} kgf/cm², G = {iso['G']['xz']:.1f} kgf/cm²)."]
    # triaxial
    L += ["", "## Triaxial compression and extension at σ0 = 1 kgf/cm² (stress control)", "",
          "TC: σx = σy = σ0 held, σz raised; TE: σx = σy = σ0 held, σz lowered; sin φ = (σ1 − σ3)/(σ1 + σ3) at the",
          "limit load (the last converged step, bracketed to 10⁻³ q).  Mohr–Coulomb with one φ: "
          "q_TE/q_TC = (1 − sin φ)/(1 + sin φ).", "",
          "| medium | φ_TC (°) | q_TC | φ_TE (°) | q_TE | q_TE/q_TC | (1 − sin φ_TC)/(1 + sin φ_TC) | slid at failure "
          "TC, TE | reason the next step failed TC; TE | wall TC, TE (s) |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for key in ("ico", "random"):
        t = cache.get("triaxial", {}).get(key)
        if not t:
            continue
        c, e = t["compression"], t["extension"]
        sp = math.sin(math.radians(c["phi"]))
        L.append(f"| {MEDIA[key][0]} | {c['phi']:.2f} | {c['q']:.4f} | {e['phi']:.2f} | {e['q']:.4f} | "
                 f"{e['q'] / c['q']:.4f} | {(1 - sp) / (1 + sp):.4f} | {c['slid_fraction']:.2f}, "
                 f"{e['slid_fraction']:.2f} | {_why(c['reason'])}; {_why(e['reason'])} | "
                 f"{c['wall']:.0f}, {e['wall']:.0f} |")
    for key in ("ico", "random"):
        t = cache.get("triaxial_strain", {}).get(key)
        if not t:
            continue
        c, e = t["compression"], t["extension"]
        sp = math.sin(math.radians(c["phi"]))
        pk = lambda x: "peak" if x["peak"] else "no peak: " + _why(x["reason"])
        L.append(f"| {MEDIA[key][0]}, strain control | {c['phi']:.2f} | {c['q']:.4f} | {e['phi']:.2f} | {e['q']:.4f} | "
                 f"{e['q'] / c['q']:.4f} | {(1 - sp) / (1 + sp):.4f} | {c['slid_fraction']:.2f}, "
                 f"{e['slid_fraction']:.2f} | {pk(c)}; {pk(e)} | {c['wall']:.0f}, {e['wall']:.0f} |")
    r2 = (1 - SIN_PHI_2D) / (1 + SIN_PHI_2D)
    L.append(f"| 2-D aggregate (report §8.4, pure shear, τ_f/σ0 = 0.448) | {math.degrees(math.asin(SIN_PHI_2D)):.2f} "
             f"| | | | | {r2:.4f} | | | |")
    L += ["", prose(cf, fits, cache)]
    return "\n".join(L) + "\n"




def prose(cf, fits, cache):
    """The reading of the tables, with the numbers of this run."""
    P = ["## Reading the tables", ""]
    P += ["*What the model gets right.*  The single sc array is the limit case: its closed form (Eqs. 22–23)",
          "has V_p ∝ σa^(1/6) and a V_s independent of σc, and the FE measurement of one array reproduces both",
          f"(V_p: n = {fits['sc']['V_p']['n'][0]:.4f}, {fits['sc']['V_p']['n'][1]:+.1e}; V_s n_c = "
          f"{fits['sc']['V_s']['n'][2]:+.1e}; tests/test_anisotropic_moduli.py)." if "sc" in fits else ""]
    for key in ("ico", "random"):
        if key not in fits:
            continue
        s, p = fits[key]["V_s"]["n"], fits[key]["V_p"]["n"]
        P += [f"The {MEDIA[key][0]} box: V_s n_a = {s[0]:.3f}, n_b = {s[1]:.3f}, n_c = {s[2]:.3f}; V_p n_a = {p[0]:.3f}, "
              f"n_b = n_c = {p[1]:.3f}."]
    if "ico" in fits:
        s, p = fits["ico"]["V_s"]["n"], fits["ico"]["V_p"]["n"]
        P += ["",
              "As in the sands, V_s depends mostly on the stresses in the plane of the wave (n_a, n_b > n_c) and V_p "
              "mostly on the stress along the propagation (n_a the largest).  Propagation and polarisation play "
              f"equal roles in V_s (n_a = n_b to {abs(s[0] - s[1]):.0e}: G_ab is symmetric in a, b, Eq. 23, and the "
              "tangent of the box is symmetric), as Knox et al. found (m_a = m_b), not Roesler (0.149 against 0.107).",
              "",
              "*What it does not.*  (1) The sum of the exponents: every aggregate of Hertzian spheres is homogeneous "
              "of degree 1/3 in the stress (k_n, k_t ∝ N^(1/3)), so its moduli scale as p^(1/3) and its velocities as "
              f"p^(1/6): the sums are {sum(s):.4f} (V_s) and {sum(p):.4f} (V_p) against 1/6 = 0.1667 (the fit over "
              "a non-power law, G_ij of Eq. 23, moves them by < 10⁻³), for any medium, orientation set or state.  "
              "The sands give 0.18–0.26 (Roesler 0.256, Kopperman et al. 0.22, Knox et al. 0.18–0.25): the classic "
              "shortfall of Hertz–Mindlin theory (G_max ∝ p^0.5 measured against p^(1/3)), which no orientation "
              "average can repair (the report's m = 0.5 of §5.1 is empirical; nothing here is tuned).  "
              f"(2) The split: the rotated arrays spread the dependence over all three stresses, so n_c of V_s is "
              f"{s[2]:.3f} against the sands' 0–0.01, and V_p's n_a = {p[0]:.3f} is below both the sc array's 1/6 "
              f"and Kopperman's 0.22, with n_b = n_c = {p[1]:.3f} where Kopperman found none.  A Hertzian aggregate "
              "whose V_p depends on σa alone is the single array in its axes (its contacts normal to a carry σa "
              "alone); in these boxes the orientation average moves part of the exponent from n_a to n_b and n_c "
              "at a constant sum (1/6, 0, 0 for the array).  The report's Fig. 70 agreement with Kopperman (D ∝ σ^0.44 along σ1) is therefore not "
              "an elastic (unloading-probe) property of this model: its elastic D exponent is "
              f"2 n_a = {2 * p[0]:.3f}."]
        fl, nl = fit_of(cache["ico"], "loading")
        P += ["", f"The loading-sign tangent (one-sided probes continuing the deviator, with slip) gives V_p n_a = "
              f"{fl['V_p']['n'][0]:.3f} (D ∝ σa^{2 * fl['V_p']['n'][0]:.2f}) and n_b = n_c = {fl['V_p']['n'][1]:.3f} on "
              f"the icosahedral box: nearer Kopperman's V_p ∝ σa^0.22 (D ∝ σ^0.44) than the elastic tangent, as the "
              "report's remark on the probe signs of Fig. 70 suggests.  It is not a wave speed (a wave is an "
              f"oscillation, both signs), and its fit covers only the {nl} of 27 states whose loading probes "
              "converged (the table above)."]
    t = cache.get("triaxial", {})
    if t:
        P += ["", "*Triaxial.*"]
        for key in ("ico", "random"):
            if key not in t:
                continue
            c, e = t[key]["compression"], t[key]["extension"]
            sp = math.sin(math.radians(c["phi"]))
            P += [f"The {MEDIA[key][0]} box fails at φ_TC = {c['phi']:.2f}° and φ_TE = {e['phi']:.2f}° "
                  f"(q_TE/q_TC = {e['q'] / c['q']:.4f}; Mohr–Coulomb at φ_TC: {(1 - sp) / (1 + sp):.4f})."]
        keys = [k for k in ("ico", "random") if k in t]
        runs = [t[k][m] for k in keys for m in ("compression", "extension")]
        dphi = [t[k]["extension"]["phi"] - t[k]["compression"]["phi"] for k in keys]
        dmc = [abs(t[k]["extension"]["q"] / t[k]["compression"]["q"]
                   - (1 - math.sin(math.radians(t[k]["compression"]["phi"])))
                   / (1 + math.sin(math.radians(t[k]["compression"]["phi"])))) for k in keys]
        d2 = [r["phi"] - math.degrees(math.asin(SIN_PHI_2D)) for r in runs]
        n_point = sum(1 for r in runs if "point solve" in (r["reason"] or ""))
        slid = [r["slid_fraction"] for r in runs]
        P += [f"φ_TE − φ_TC = {', '.join(f'{x:+.2f}°' for x in dphi)} ({', '.join(MEDIA[k][0] for k in keys)}): "
              "below a degree or two, of either sign (two small boxes, one draw each: a b-dependence of that size "
              "is not resolved), and q_TE/q_TC lies within "
              f"{max(dmc):.4f} of (1 − sin φ_TC)/(1 + sin φ_TC): close to a Mohr–Coulomb material with one "
              f"friction angle.  φ is {min(d2):+.2f}° … {max(d2):+.2f}° from the 2-D aggregate's 26.6° (sin φ = "
              "0.448 in pure shear).  True-triaxial tests on sands usually give φ_TE a few degrees above φ_TC; "
              "these boxes show no difference of that size.",
              "",
              "Caveat: under stress control the failure is the last load at which a step converged, the next one "
              f"cut to 10⁻³ q.  In {n_point} of the {len(runs)} runs the step beyond failed because a 3-D cell point "
              f"solve did not converge, in the {'other' if len(runs) - n_point == 1 else 'others'} by a stalled global "
              "Newton (the `reason` column): a point-"
              "solve failure says where the solver stopped, a lower bound of the limit load, not that the box "
              f"has none beyond.  {100 * min(slid):.0f}–{100 * max(slid):.0f} % of the elements slide there."]
        ts = cache.get("triaxial_strain", {})
        for key in ("ico", "random"):
            if key not in ts or key not in t:
                continue
            for mode, tag in (("compression", "TC"), ("extension", "TE")):
                a, b = t[key][mode], ts[key][mode]
                P += [f"Strain control, {MEDIA[key][0]}, {tag}: q = {b['q']:.4f} against {a['q']:.4f} under stress "
                      f"control (φ {b['phi']:.2f}° against {a['phi']:.2f}°), "
                      + ("a peak of q inside the path." if b["peak"] else
                         f"no peak: the path ended first ({_why(b['reason'])}), so this q is a lower bound too.")]
    return "\n".join(x for x in P if x is not None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", default="out/report_data_3d.json")
    ap.add_argument("--doc", default="docs/report_data_3d.md")
    ap.add_argument("--parts", default="sc,ico,triaxial,random,triaxial-strain")
    ap.add_argument("--doc-only", action="store_true")
    args = ap.parse_args(argv)
    cp = Path(args.cache)
    cache = json.loads(cp.read_text()) if cp.exists() else {}
    if not args.doc_only:
        for part in args.parts.split(","):
            if part in ("triaxial", "triaxial-strain"):
                name, fn = (("triaxial", run_triaxial) if part == "triaxial" else
                            ("triaxial_strain", run_triaxial_strain))
                for key in ("ico", "random"):
                    if key not in cache.get(name, {}):
                        cache.setdefault(name, {})[key] = fn(key)
                        cp.parent.mkdir(parents=True, exist_ok=True)
                        cp.write_text(json.dumps(cache))
            elif part not in cache:
                cache[part] = run_moduli(part)
                cp.parent.mkdir(parents=True, exist_ok=True)
                cp.write_text(json.dumps(cache))
    text = document(cache)
    Path(args.doc).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
