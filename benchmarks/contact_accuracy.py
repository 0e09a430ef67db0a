"""Accuracy and cost of the two contact laws (report §4.1.1).

Run:  python benchmarks/contact_accuracy.py [--quick]

Prints plain-text tables:

a. Convergence at constant N = 1.61 kgf against the closed form (Mindlin's
   Eq. B1 for the first loading, Masing's rule for a loop T = ±0.8 kgf):
   yield-cone against its substep count, mdr against its spring count, with
   run times.
b. The report's increment-size claim (§4.1.1: δ insensitive to the force
   increment when the normal/tangential increment ratio is < 1/50, error < 2 %
   at 1/30): paths with N and T changing together, followed with more and more
   substeps and compared with a fine reference.
c. Throughput (contact updates per second) on many contacts, force drive and
   displacement drive, both laws, all measured in the same run; only ratios
   between them are meaningful across machines.

Units: kgf, cm.  Errors are max |δ − δ_ref| / max |δ_ref| over the points of a
path (relative to the largest displacement of the path, so that the error near
δ = 0 is not blown up).
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from skfem_granular import QUARTZ_1964
from skfem_granular.contact import follow_force_path, follow_displacement_path, make_law, hertz
from skfem_granular.contact import closed_forms as cf

MAT = QUARTZ_1964
R = 1.0


# ----------------------------------------------------------------- closed forms
def mindlin_delta(T, N, material=MAT, radius=R):
    """Mindlin (Eq. B1): δ at constant N for monotonic T from 0 (cm); signed
    (the package's closed form, :func:`closed_forms.mindlin_loading`)."""
    return cf.mindlin_loading(T, N, material, radius)


def masing_loop(N, Tamp, npts_leg, material=MAT, radius=R):
    """Force path and closed-form δ: 0 → +Tamp (Mindlin), → −Tamp (Masing
    unloading), → +Tamp (Masing reloading), at constant N."""
    up = np.linspace(0.0, Tamp, npts_leg + 1)
    down = np.linspace(Tamp, -Tamp, 2 * npts_leg + 1)[1:]
    re = np.linspace(-Tamp, Tamp, 2 * npts_leg + 1)[1:]
    T = np.concatenate([up, down, re])
    dM = lambda t: mindlin_delta(t, N, material, radius)
    d = np.concatenate([dM(up),
                        dM(Tamp) - 2.0 * dM((Tamp - down) / 2.0),
                        -dM(Tamp) + 2.0 * dM((Tamp + re) / 2.0)])
    return np.full_like(T, N), T, d


#: error-against-time series for the accuracy page's plots (written with --json):
#: {table: [{"line", "setting", "error", "time"}]}
SERIES = {}


def _series(table, line, setting, error, time_s):
    SERIES.setdefault(table, []).append(dict(line=line, setting=str(setting), error=float(error),
                                             time=float(time_s)))


def rel_err(d, ref):
    d = np.asarray(d, dtype=float)
    ref = np.asarray(ref, dtype=float)
    return float(np.max(np.abs(d - ref)) / np.max(np.abs(ref)))


def _table(title, header, rows, note=None):
    print()
    print(title)
    print("-" * len(title))
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    print("  ".join(str(h).rjust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  ".join(str(c).rjust(w) for c, w in zip(r, widths)))
    if note:
        for line in note.strip().splitlines():
            print("  " + line)
    sys.stdout.flush()


def _e(x):
    return f"{x:.2e}"


# ------------------------------------------------------------------- section a
def section_a(quick):
    N = 1.61
    Nn, T, dref = masing_loop(N, 0.8, 8)
    rows = []
    for k in ([1, 5, 20] if quick else [1, 2, 5, 20, 100]):
        r = follow_force_path(Nn, T, law="yield-cone", material=MAT, radius=R, substeps=k)
        rows.append(["yield-cone", f"substeps={k}", _e(rel_err(r.tangential, dref)), f"{r.wall_time_s:.3f}"])
        _series("a", "yield-cone (substeps)", k, rel_err(r.tangential, dref), r.wall_time_s)
    springs = [50, 100, 200, 500, 1000] if quick else [50, 100, 200, 500, 1000, 2000, 4000]
    prev = None
    for S in springs:
        r = follow_force_path(Nn, T, law="mdr", material=MAT, radius=R, springs=S)
        e = rel_err(r.tangential, dref)
        order = "" if prev is None else f"{np.log(prev[1] / e) / np.log(S / prev[0]):.2f}"
        prev = (S, e)
        rows.append(["mdr", f"springs={S}", _e(e), f"{r.wall_time_s:.3f}", order])
        _series("a", "mdr (springs)", S, e, r.wall_time_s)
    for r_ in rows:
        if len(r_) == 4:
            r_.append("")
    _table("a. Constant N = 1.61 kgf: Mindlin loading to 0.8 kgf + Masing loop ±0.8 kgf "
           f"({len(T)} points, legs of 0.1 kgf)",
           ["law", "setting", "max err δ (rel)", "time (s)", "obs. order"], rows,
           note="mdr runs with 20 substeps per leg; 'obs. order' = -d log(err)/d log(springs).\n"
                "yield-cone integrates each drag at constant N in closed form: its error is "
                "round-off for any substep count.")


# ------------------------------------------------------------------- section b
def _reference_force(N, T, quick):
    """Fine reference for a force path: Richardson-extrapolated yield-cone
    (first order in the substep) checked against a fine mdr."""
    k = 500 if quick else 1000
    y1 = follow_force_path(N, T, law="yield-cone", substeps=k).tangential
    y2 = follow_force_path(N, T, law="yield-cone", substeps=k // 2).tangential
    ref = 2.0 * y1 - y2
    S, ks = (2000, 50) if quick else (4000, 100)
    md = follow_force_path(N, T, law="mdr", springs=S, substeps=ks).tangential
    return ref, rel_err(md, ref), f"yield-cone Richardson({k // 2},{k}); mdr({S} springs, {ks} substeps) vs it"


def section_b(quick):
    ks = [1, 2, 5, 10, 30, 50, 100] if quick else [1, 2, 5, 10, 30, 50, 100, 300]
    # b1: N and T rising together from (1.61, 0) with dN/dT = r, T 0 -> 0.7 kgf
    Tend = 0.7
    rows = []
    for r in [1 / 10, 1 / 30, 1 / 50, 1 / 100, -1 / 100, -1 / 50, -1 / 30, -1 / 10]:
        N = np.array([1.61, 1.61 + r * Tend])
        T = np.array([0.0, Tend])
        ref, emdr, _ = _reference_force(N, T, quick)
        errs = [rel_err(follow_force_path(N, T, law="yield-cone", substeps=k).tangential, ref) for k in ks]
        md = follow_force_path(N, T, law="mdr", springs=1000, substeps=20).tangential
        rows.append([f"{'+' if r > 0 else '-'}1/{round(1 / abs(r))}"] + [_e(e) for e in errs]
                    + [_e(rel_err(md, ref)), _e(emdr)])
    _table("b1. Leg (1.61, 0) -> (1.61 + r·0.7, 0.7) kgf, dN/dT = r: yield-cone error vs substeps "
           "(ΔT per substep = 0.7/k kgf)",
           ["r = dN/dT"] + [f"k={k}" for k in ks] + ["mdr 1000/20", "mdr fine"], rows,
           note="reference: yield-cone at many substeps, Richardson-extrapolated; 'mdr fine' = "
                "mdr with many springs and substeps against that reference (independent check).")

    # b2: legs with varying N (after a constant-N start), error at the end vs substeps
    legs = {
        "N 1.61→2.01, T 0.4→1.0": ([1.61, 1.61, 2.01], [0.0, 0.4, 1.0]),
        "N 2.01→1.61, T 0.5→0.8": ([2.01, 2.01, 1.61], [0.0, 0.5, 0.8]),
        "N 1.61→2.01, T 0.4→0.2": ([1.61, 1.61, 2.01], [0.0, 0.4, 0.2]),
        "N 2.01→1.61, T 0.5→0.3": ([2.01, 2.01, 1.61], [0.0, 0.5, 0.3]),
    }
    rows = []
    detail = []
    for name, (N, T) in legs.items():
        N = np.array(N)
        T = np.array(T)
        ref, emdr, how = _reference_force(N, T, quick)
        errs = []
        for k in ks:
            d = follow_force_path(N, T, law="yield-cone", substeps=k).tangential
            errs.append(rel_err(d, ref))
        dF = np.hypot(N[2] - N[1], T[2] - T[1])
        md = follow_force_path(N, T, law="mdr", springs=1000, substeps=20).tangential
        rows.append([name] + [_e(e) for e in errs] + [_e(rel_err(md, ref)), _e(emdr)])
        detail.append((name, dF, errs))
    _table("b2. Two-leg force paths (T from 0 at constant N, then a leg with varying N; "
           "k substeps per leg): yield-cone error vs k",
           ["leg (kgf)"] + [f"k={k}" for k in ks] + ["mdr 1000/20", "mdr fine"], rows)
    rows = []
    for name, dF, errs in detail:
        for k, e in zip(ks, errs):
            if k in (1, 5, 30, 50, 100):
                rows.append([name, k, f"{(dF / k):.4f}", f"1/{1.61 * k / dF:.0f}", _e(e)])
    _table("b3. Same legs: error against the force increment per substep",
           ["leg (kgf)", "k", "|ΔF|/substep (kgf)", "|ΔF|/N", "max err δ (rel)"], rows,
           note="|ΔF| = |(ΔN, ΔT)| of the leg; N = 1.61 kgf.")

    # b4: displacement-driven leg, α halving while δ grows by 20 %
    a0 = float(hertz.approach(1.61, MAT, R))
    d0 = float(mindlin_delta(0.4, 1.61))
    al = np.concatenate([[a0, a0], np.linspace(a0, 0.5 * a0, 9)[1:]])
    de = np.concatenate([[0.0, d0], np.linspace(d0, 1.2 * d0, 9)[1:]])
    Sref, kref = (4000, 100) if quick else (8000, 200)
    ref = follow_displacement_path(al, de, law="mdr", springs=Sref, substeps=kref).T
    rows = []
    for k in ([1, 5, 20] if quick else [1, 5, 20, 100]):
        r = follow_displacement_path(al, de, law="yield-cone", substeps=k)
        rows.append(["yield-cone", k, _e(rel_err(r.T, ref)), f"{r.wall_time_s:.3f}"])
        _series("b4", "yield-cone (substeps/leg)", k, rel_err(r.T, ref), r.wall_time_s)
    for S, k in [(200, 20), (1000, 20), (2000, 50)]:
        r = follow_displacement_path(al, de, law="mdr", springs=S, substeps=k)
        rows.append([f"mdr {S} springs", k, _e(rel_err(r.T, ref)), f"{r.wall_time_s:.3f}"])
        _series("b4", "mdr (springs, substeps/leg)", f"{S}/{k}", rel_err(r.T, ref), r.wall_time_s)
    _table(f"b4. Displacement drive: α {a0:.4e} cm → α/2 while δ {d0:.4e} → {1.2 * d0:.4e} cm "
           f"(8 legs; N 1.61 → {1.61 * 0.5 ** 1.5:.3f} kgf): error in T vs substeps per leg",
           ["law", "substeps/leg", "max err T (rel)", "time (s)"], rows,
           note=f"reference: mdr, {Sref} springs, {kref} substeps per leg (T relative to max |T|).")

    print("""
Finding (§4.1.1).  The report's CONTACT integrated with the tangent modulus of
the active circle (forward Euler), hence its sensitivity to the increment.  Our
yield-cone integrates each drag in closed form, so
  * at constant N (table a) the error is round-off for any step;
  * with N increasing (only births of cones: b1 r > 0, b2 rows 1 and 3) and on
    elastic legs (no drag: b2 row 4, N and T both falling) one substep is
    already exact to round-off;
  * with N decreasing while circles are dragged (deaths of circles: b1 r < 0,
    b2 row 2, b4) the error is first order in the substep (err·k ≈ const):
    about 1.6e-2/k on the leg N 2.01→1.61, T 0.5→0.8.
So the report's thresholds (insensitive below an increment ratio of 1/50,
< 2 % at 1/30) describe forward Euler, not this implementation: here 1
substep per leg is already < 2 % on all these legs and 1/30 of the leg gives
~5e-4.  mdr's error is set by its spring count (table a), not by the substep.
""")


# ------------------------------------------------------------------- section c
def _random_targets(n, rng, Nlo=1.2, Nhi=2.0, frac=0.6):
    N1 = rng.uniform(Nlo, Nhi, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    mag = rng.uniform(0, frac, n) * MAT.friction * N1
    T1 = np.stack([mag * np.cos(ang), mag * np.sin(ang)], axis=1)
    return N1, T1


def _bench(fn, reps):
    best = np.inf
    out = None
    for i in range(reps):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        if best > 2.0:      # slow drives: one timing is enough
            break
    return best, out


def section_c(quick):
    n = 10000 if quick else 100000
    springs = 50
    rng = np.random.default_rng(0)
    N0 = rng.uniform(1.4, 1.8, n)
    Na, Ta = _random_targets(n, rng)
    Nb, Tb = _random_targets(n, rng)
    reps = 2
    rows = []
    rates = {}
    for name, opts in [("yield-cone", {}), ("mdr", {"springs": springs, "N_max": 2.2})]:
        law = make_law(name, MAT, R, **opts)
        s0 = law.initial_state(n, N0)
        if name == "yield-cone":
            s1 = law.force_step(s0, Na, Ta, substeps=1)          # a history
            hist = (s1.alpha, s1.delta)
        else:   # same history by the (much cheaper) displacement drive
            s1, _ = law.displacement_step(s0, hist[0], hist[1], substeps=1)
        t, s2 = _bench(lambda: law.force_step(s1, Nb, Tb, substeps=1), reps)
        rates[(name, "force")] = n / t
        rows.append([name, "force", f"{t:.3f}", f"{n / t:.3e}"])
        a1 = s2.alpha
        d1 = s2.delta
        t, _ = _bench(lambda: law.displacement_step(s1, a1, d1, substeps=1), reps)
        rates[(name, "displacement")] = n / t
        rows.append([name, "displacement", f"{t:.3f}", f"{n / t:.3e}"])
        # consistency: the displacement drive lands on the force drive's T
        sd, _ = law.displacement_step(s1, a1, d1, substeps=1)
        dev = float(np.max(np.abs(sd.T - s2.T)) / np.max(np.abs(s2.T)))
        rows[-1].append(_e(dev))
        rows[-2].append("")
        if not quick:
            m = n // 10      # the tangent costs 3 more legs: time it on a tenth
            sub = np.arange(m)
            st, at, dt_ = s1.take(sub), a1[sub], d1[sub]
            t, _ = _bench(lambda: law.displacement_step(st, at, dt_, substeps=1, tangent=True), 1)
            rates[(name, "displacement+tangent")] = m / t
            rows.append([name, f"displacement+tangent (n={m:.0e})", f"{t:.3f}", f"{m / t:.3e}", ""])
    _table(f"c. Throughput: one substep on n = {n:.0e} contacts with a history (mdr: {springs} springs; "
           "best of repeats)",
           ["law", "drive", "time (s)", "updates/s", "disp. vs force |ΔT|/max|T|"], rows,
           note="random targets: N in [1.2, 2.0] kgf, |T| < 0.6 fN, random direction in the plane.")
    base = rates[("yield-cone", "force")]
    rows = [[f"{k[0]} {k[1]}", f"{v / base:.3f}"] for k, v in rates.items()]
    _table("c'. Rates relative to yield-cone force drive", ["law / drive", "rate ratio"], rows)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="smaller run (< ~30 s)")
    p.add_argument("--only", choices=["a", "b", "c"], help="run one section")
    p.add_argument("--json", help="also write the error/time series of tables a and b4 to this file")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    print(f"contact accuracy benchmark ({'quick' if args.quick else 'full'}); material E = "
          f"{MAT.E:.0f} kgf/cm², ν = {MAT.nu}, f = {MAT.friction}; R = {R} cm")
    if args.only in (None, "a"):
        section_a(args.quick)
    if args.only in (None, "b"):
        section_b(args.quick)
    if args.only in (None, "c"):
        section_c(args.quick)
    print(f"\ntotal wall time {time.perf_counter() - t0:.1f} s")
    if args.json:
        import json
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(SERIES, fh, indent=1)


if __name__ == "__main__":
    main()
