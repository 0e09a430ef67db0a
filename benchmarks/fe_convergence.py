"""Convergence and cost of the FE aggregate (report Chapters 7–9).

Run:  python benchmarks/fe_convergence.py [--quick] [--sub8]

Prints plain-text tables:

1. Step size and mesh refinement: the default scene (medium 2, σ0 = 1 kgf/cm²,
   pure shear at α = 0° to failure) for several load steps
   (``loading.initial_step = max_step = h``, plus the scene's default stepping
   0.02 → 0.05) and ``medium.subdivide`` = 1, 2, 4: τ_f/σ0, γ_f, slid fraction
   at failure, steps, Newton iterations (converged steps only, as the summary
   counts them), cut steps, wall time, and the curve's deviation from the
   finest run (largest subdivide, smallest h).  The same for α = 45°, where
   refinement can localise sliding into a band so τ_f need not converge.
2. The report's 16- vs 64-element comparison: medium 2 at subdivide 1
   (16 elements) and 2 (64 elements, same orientations) against medium 4
   (64 different elements), α = 0° and 45°.
3. Reduced (2×2) against full (3×3) integration, α = 0° and 45°.
4. Speed: the default scene's wall time to failure; the time of one Newton
   iteration, split into material integration / assembly / LU, against one
   linear-elastic assemble + solve of the same mesh with plain scikit-fem
   forms, all in the same run (medians of repeats; only ratios are
   meaningful across machines).

At the end a "findings" paragraph is computed from the numbers.

Curve deviation of a run from a reference: max over 0 < τ ≤ 0.9·min(τ_f,
τ_f,ref) of |γ(τ) − γ_ref(τ)| / γ_ref(τ), both curves linearly interpolated
in τ (γ as a function of τ, the origin (0, 0) prepended), evaluated at the
union of both runs' τ points.  For coarse steps it therefore includes the
error of drawing the curve with few points, as a plot of the history would.

Units: stress kgf/cm², strain dimensionless.  No asserts: the numbers are
reported, not checked.
"""
from __future__ import annotations

import argparse
import functools
import statistics
import time

import numpy as np
import scipy.sparse.linalg as spla

from skfem_granular.app.run import run_scene
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.assembly import support_dofs
from skfem_granular.loading import StepControl, pure_shear
from skfem_granular.fe.media import build_mesh, load_medium
from skfem_granular.materials import QUARTZ_1964

print = functools.partial(print, flush=True)  # tables appear as they are computed

SIGMA0 = 1.0

# Count every element-material integration (= every Newton iteration,
# including those of failed, cut steps) by wrapping the class method in this
# process only; the package is not modified.
_INTEGRATIONS = [0]
_orig_integrate = ArrayElementMaterial.integrate


def _counted_integrate(self, strain):
    _INTEGRATIONS[0] += 1
    return _orig_integrate(self, strain)


ArrayElementMaterial.integrate = _counted_integrate


# --------------------------------------------------------------------- runs
def make_scene(medium="medium2", subdivide=1, alpha=0.0, h=None, integration="reduced"):
    """A pure-shear-to-failure scene; h = None keeps the scene's default
    stepping (initial_step 0.02, max_step 0.05), else initial = max = h."""
    loading = {"path": "pure-shear", "sigma0": SIGMA0, "alpha": float(alpha), "to_failure": True}
    if h is not None:
        loading.update(initial_step=float(h), max_step=float(h), min_step=min(1e-5, float(h)))
    return {"medium": {"name": medium, "subdivide": int(subdivide), "integration": integration},
            "loading": loading, "output": {"plots": False}}


def run(medium="medium2", subdivide=1, alpha=0.0, h=None, integration="reduced"):
    sc = make_scene(medium, subdivide, alpha, h, integration)
    n0 = _INTEGRATIONS[0]
    summary, hists = run_scene(sc)
    n_all = _INTEGRATIONS[0] - n0
    e = summary["runs"][0]
    hist = hists[e["label"]]
    f = e["failure"] or {}
    return dict(medium=medium, subdivide=subdivide, alpha=alpha, h=h, integration=integration,
                n_el=e["n_elements"],
                tau_f=f.get("tau", np.nan), ratio=f.get("ratio", np.nan), gamma_f=f.get("gamma", np.nan),
                slid=f.get("slid_fraction", np.nan), opened=f.get("opened", np.nan),
                failed=bool(f), steps=e["steps"], iters=e["newton_iterations"], cuts=e["cut_steps"], iters_all=n_all,
                wall=e["wall_time_s"], message=e["message"], max_residual=e["max_residual"],
                first_slip=e.get("first_slip_tau_ratio"),
                tau=np.asarray(hist["tau"], float), gamma=np.asarray(hist["gamma"], float))


def deviation(r, ref):
    """max |γ(τ) − γ_ref(τ)|/γ_ref(τ) for 0 < τ ≤ 0.9 min(τ_f, τ_f,ref)."""
    if r is ref:
        return 0.0
    tmax = 0.9 * min(r["tau_f"], ref["tau_f"])
    if not np.isfinite(tmax) or tmax <= 0:
        return np.nan
    t1 = np.concatenate([[0.0], r["tau"]])
    g1 = np.concatenate([[0.0], r["gamma"]])
    t2 = np.concatenate([[0.0], ref["tau"]])
    g2 = np.concatenate([[0.0], ref["gamma"]])
    grid = np.union1d(t1, t2)
    grid = np.union1d(grid[(grid > 0) & (grid <= tmax)], [tmax])
    a = np.interp(grid, t1, g1)
    b = np.interp(grid, t2, g2)
    return float(np.max(np.abs(a - b) / np.abs(b)))


def hlabel(h):
    return "0.02→0.05" if h is None else f"{h:g}"


def print_table(title, rows, cols):
    """cols: list of (header, function row -> str)."""
    print()
    print(title)
    heads = [c[0] for c in cols]
    cells = [[c[1](r) for c in cols] for r in rows]
    w = [max(len(hd), *(len(c[i]) for c in cells)) if cells else len(hd) for i, hd in enumerate(heads)]
    print("  ".join(hd.rjust(w[i]) for i, hd in enumerate(heads)))
    print("  ".join("-" * w[i] for i in range(len(heads))))
    for c in cells:
        print("  ".join(c[i].rjust(w[i]) for i in range(len(heads))))


def fmt(x, spec):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


CONV_COLS = [
    ("sub", lambda r: str(r["subdivide"])),
    ("n_el", lambda r: str(r["n_el"])),
    ("step h", lambda r: hlabel(r["h"])),
    ("tau_f/s0", lambda r: fmt(r["ratio"], ".5f")),
    ("gamma_f", lambda r: fmt(r["gamma_f"], ".4e")),
    ("slid", lambda r: fmt(r["slid"], ".4f")),
    ("1st slip", lambda r: fmt(r["first_slip"], ".4f")),
    ("steps", lambda r: str(r["steps"])),
    ("newton", lambda r: str(r["iters"])),
    ("cuts", lambda r: str(r["cuts"])),
    ("all its", lambda r: str(r["iters_all"])),
    ("wall s", lambda r: f"{r['wall']:.2f}"),
    ("ms/it", lambda r: f"{1e3 * r['wall'] / max(r['iters_all'], 1):.1f}"),
    ("dev vs ref", lambda r: fmt(r.get("dev"), ".2e")),
]


# ------------------------------------------------------------------ part 1
def part1(subs, steps, alpha, label, extra_default=True):
    """steps: a tuple of h for every subdivide, or a dict subdivide -> tuple."""
    rows = []
    for s in subs:
        hs = list(steps[s] if isinstance(steps, dict) else steps) + ([None] if extra_default else [])
        for h in hs:
            rows.append(run(subdivide=s, alpha=alpha, h=h))
    ref = min((r for r in rows if r["h"] is not None and r["subdivide"] == max(subs)), key=lambda r: r["h"])
    for r in rows:
        r["dev"] = deviation(r, ref)
    print_table(f"{label}: medium 2, σ0 = {SIGMA0:g} kgf/cm², pure shear α = {alpha:g}° to failure "
                f"(ref = subdivide {ref['subdivide']}, h = {ref['h']:g}; dev = max rel. |γ − γ_ref| "
                f"for τ ≤ 0.9 min τ_f)", rows, CONV_COLS)
    return rows, ref


# ------------------------------------------------------------------ part 2
def part2(alphas):
    out = {}
    table = []
    for a in alphas:
        r16 = run("medium2", 1, a)
        r64s = run("medium2", 2, a)
        r64 = run("medium4", 1, a)
        for r, name in ((r16, "medium2, 4×4 (16)"), (r64s, "medium2 sub 2 (64, same β)"),
                        (r64, "medium4, 8×8 (64 diff. β)")):
            r["name"] = name
            r["dev16"] = deviation(r, r16)
            r["dev_m2s2"] = deviation(r, r64s)
            table.append(r)
        out[a] = (r16, r64s, r64)
    print_table("2. 16 vs 64 elements (default stepping 0.02→0.05; dev16 = curve deviation from medium 2 "
                "with 16 elements, dev(m2s2) = from medium 2 subdivided to 64)", table, [
                    ("alpha", lambda r: f"{r['alpha']:g}"),
                    ("medium", lambda r: r["name"]),
                    ("tau_f/s0", lambda r: fmt(r["ratio"], ".5f")),
                    ("gamma_f", lambda r: fmt(r["gamma_f"], ".4e")),
                    ("slid", lambda r: fmt(r["slid"], ".4f")),
                    ("1st slip", lambda r: fmt(r["first_slip"], ".4f")),
                    ("dev16", lambda r: fmt(r["dev16"], ".2e")),
                    ("dev(m2s2)", lambda r: fmt(r["dev_m2s2"], ".2e")),
                    ("wall s", lambda r: f"{r['wall']:.2f}"),
                ])
    return out


# ------------------------------------------------------------------ part 3
def part3(alphas, subs):
    out = {}
    table = []
    for a in alphas:
        for s in subs:
            rr = run("medium2", s, a, integration="reduced")
            rf = run("medium2", s, a, integration="full")
            rr["dev_rf"] = 0.0
            rf["dev_rf"] = deviation(rf, rr)
            table += [rr, rf]
            out[(a, s)] = (rr, rf)
    print_table("3. Reduced (2×2, the report's CPE8R) vs full (3×3) integration, medium 2, default stepping "
                "(dev = curve deviation of full from reduced)", table, [
                    ("alpha", lambda r: f"{r['alpha']:g}"),
                    ("sub", lambda r: str(r["subdivide"])),
                    ("integration", lambda r: r["integration"]),
                    ("tau_f/s0", lambda r: fmt(r["ratio"], ".5f")),
                    ("gamma_f", lambda r: fmt(r["gamma_f"], ".4e")),
                    ("slid", lambda r: fmt(r["slid"], ".4f")),
                    ("1st slip", lambda r: fmt(r["first_slip"], ".4f")),
                    ("steps", lambda r: str(r["steps"])),
                    ("newton", lambda r: str(r["iters"])),
                    ("dev", lambda r: fmt(r["dev_rf"], ".2e")),
                    ("wall s", lambda r: f"{r['wall']:.2f}"),
                ])
    return out


# ------------------------------------------------------------------ part 4
def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def build_solver(subdivide=1, reduced=True):
    mm = build_mesh(load_medium("medium2"), L=1.0, subdivide=subdivide)
    basis = mm.basis(reduced=reduced)
    mat = ArrayElementMaterial(mm.beta, basis.X.shape[1], material=QUARTZ_1964, law="yield-cone", shear=True)
    solver = Solver(basis, mat, mm.L, tol=1e-8, max_iterations=30)
    return mm, basis, solver


class CountingMaterial:
    """Wraps the element material to count (and time) integrate() calls,
    i.e. every Newton iteration including those of failed, cut steps."""

    def __init__(self, mat):
        self._m = mat
        self.calls = 0
        self.time = 0.0

    def integrate(self, eps):
        self.calls += 1
        t0 = time.perf_counter()
        try:
            return self._m.integrate(eps)
        finally:
            self.time += time.perf_counter() - t0

    def __getattr__(self, k):
        return getattr(self._m, k)


def elastic_solve_fn(basis, L):
    """One linear-elastic (plane strain, isotropic) assemble + solve with
    plain scikit-fem forms, uniform traction (isotropic compression 1
    kgf/cm²) on the boundary, the driver's 3 support DOFs fixed.  The bases
    are set up once, outside the timing (the Solver too precomputes its basis
    and traction vectors)."""
    import skfem as fe
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    E = 1000.0
    lam, mu = lame_parameters(E, 0.2)
    form = linear_elasticity(lam, mu)
    mesh, elem = basis.mesh, basis.elem
    fixed = support_dofs(basis, L)

    @fe.LinearForm
    def traction(v, w):
        return -SIGMA0 * (w.n[0] * v[0] + w.n[1] * v[1])

    fb = fe.FacetBasis(mesh, elem, facets=mesh.boundary_facets(), intorder=4)

    def go():
        K = form.assemble(basis)
        f = traction.assemble(fb)
        return fe.solve(*fe.condense(K, f, D=fixed))

    return go


def part4(repeats, subs):
    print()
    print("4. Speed (medians of repeats; same process, same machine)")
    # (a) default scene wall time to failure
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        s, _h = run_scene(make_scene())
        walls.append(time.perf_counter() - t0)
    wall_default = statistics.median(walls)
    print(f"  default scene (medium 2, α = 0°, to failure): wall time {wall_default:.2f} s "
          f"(median of {repeats}; target ≤ 3 s) -> {'meets' if wall_default <= 3 else 'misses'} target")

    rows = []
    for sub in subs:
        mm, basis, solver = build_solver(sub)
        # a full run with counted integrations: time per Newton iteration
        cm = CountingMaterial(solver.material)
        solver.material = cm
        ctl = StepControl(initial_step=0.02, max_step=0.05, min_step=1e-5, failure_resolution=1e-3,
                          max_steps=10000)
        t0 = time.perf_counter()
        res = pure_shear(solver, SIGMA0, 0.0, ctl)
        wall = time.perf_counter() - t0
        per_iter_run = wall / cm.calls
        solver.material = cm._m
        # a representative state: load to 0.8 τ_f (some contacts sliding) and time one Newton iteration's pieces
        tau_f = res.failure["tau"] if res.failure else 0.4
        mm, basis, solver = build_solver(sub)
        ctl2 = StepControl(initial_step=0.02, max_step=0.05, min_step=1e-5, max_steps=10000)
        pure_shear(solver, SIGMA0, 0.0, ctl2, tau_max=0.8 * tau_f, to_failure=False)
        from skfem_granular.loading import principal_to_fe
        sig0 = principal_to_fe(SIGMA0 + 0.82 * tau_f, SIGMA0 - 0.82 * tau_f, 0.0)
        f_ext = solver.external(sig0)
        u = solver.u.copy()
        asm, mat, fr = solver.asm, solver.material, solver.free
        eps = asm.strain(u)
        sig, D = mat.integrate(eps)
        r = asm.force(sig) - f_ext
        K = asm.stiffness(D)
        Kff = K[fr][:, fr].tocsc()
        t_strain = median_time(lambda: asm.strain(u), 3 * repeats)
        t_mat = median_time(lambda: mat.integrate(eps), repeats)
        root_its = getattr(mat, "last_root_iterations", None)
        t_force = median_time(lambda: asm.force(sig), 3 * repeats)
        t_stiff = median_time(lambda: asm.stiffness(D), 3 * repeats)
        t_slice = median_time(lambda: K[fr][:, fr].tocsc(), 3 * repeats)
        t_lu = median_time(lambda: spla.splu(Kff).solve(-r[fr]), 3 * repeats)
        mat.revert()
        t_iter = t_strain + t_mat + t_force + t_stiff + t_slice + t_lu
        t_el = median_time(elastic_solve_fn(basis, mm.L), 3 * repeats)
        rows.append(dict(sub=sub, n_el=mm.n_elements, ndof=basis.N, nqp=mat.n, wall=wall, calls=cm.calls,
                         mat_frac_run=cm.time / wall, per_iter_run=per_iter_run, t_iter=t_iter,
                         t_strain=t_strain, t_mat=t_mat, t_force=t_force, t_stiff=t_stiff, t_slice=t_slice,
                         t_lu=t_lu, t_el=t_el, root_its=root_its, conv_iters=res.newton_iterations))
    print_table("  4a. Newton iteration vs one linear-elastic scikit-fem assemble+solve of the same mesh "
                "(ms; 'iter/run' = run wall / all integrate() calls incl. failed attempts)", rows, [
                    ("sub", lambda r: str(r["sub"])),
                    ("n_el", lambda r: str(r["n_el"])),
                    ("dofs", lambda r: str(r["ndof"])),
                    ("run s", lambda r: f"{r['wall']:.2f}"),
                    ("iters all", lambda r: str(r["calls"])),
                    ("iters conv", lambda r: str(r["conv_iters"])),
                    ("iter/run", lambda r: f"{1e3 * r['per_iter_run']:.2f}"),
                    ("iter parts", lambda r: f"{1e3 * r['t_iter']:.2f}"),
                    ("elastic", lambda r: f"{1e3 * r['t_el']:.2f}"),
                    ("ratio", lambda r: f"{r['per_iter_run'] / r['t_el']:.1f}x"),
                    ("target", lambda r: "≤2x " + ("ok" if r["per_iter_run"] / r["t_el"] <= 2 else "missed")),
                ])
    print_table("  4b. One Newton iteration broken down (ms, at τ ≈ 0.82 τ_f, some contacts sliding; "
                "root = element root-solve iterations of that call)", rows, [
                    ("sub", lambda r: str(r["sub"])),
                    ("strain", lambda r: f"{1e3 * r['t_strain']:.2f}"),
                    ("material", lambda r: f"{1e3 * r['t_mat']:.2f}"),
                    ("force", lambda r: f"{1e3 * r['t_force']:.2f}"),
                    ("stiffness", lambda r: f"{1e3 * r['t_stiff']:.2f}"),
                    ("K_ff slice", lambda r: f"{1e3 * r['t_slice']:.2f}"),
                    ("LU+solve", lambda r: f"{1e3 * r['t_lu']:.2f}"),
                    ("material %", lambda r: f"{100 * r['t_mat'] / r['t_iter']:.0f}"),
                    ("mat % (run)", lambda r: f"{100 * r['mat_frac_run']:.0f}"),
                    ("root its", lambda r: str(r["root_its"])),
                    ("qp", lambda r: str(r["nqp"])),
                ])
    return wall_default, rows


# ----------------------------------------------------------------- findings
def spread(vals):
    v = [x for x in vals if np.isfinite(x)]
    return (max(v) - min(v)) if v else np.nan


def findings(p1, p1_45, p2, p3, speed):
    rows, ref = p1
    subs = sorted({r["subdivide"] for r in rows})
    hs = sorted({r["h"] for r in rows if r["h"] is not None})
    out = []
    # step size at each subdivide
    parts = []
    for s in subs:
        rs = [r for r in rows if r["subdivide"] == s]
        hh = sorted(r["h"] for r in rs if r["h"] is not None)
        sp = spread([r["ratio"] for r in rs])
        parts.append(f"subdivide {s}: τ_f/σ0 spans {sp:.2e} over h = {hh[-1]:g} … {hh[0]:g} "
                     f"and the default stepping")
    rs1 = sorted((r for r in rows if r["subdivide"] == subs[0] and r["h"] is not None), key=lambda r: r["h"])
    cost = ", ".join(f"h = {r['h']:g}: {r['wall']:.1f} s / {1e3 * r['wall'] / max(r['iters_all'], 1):.0f} ms per it"
                     for r in rs1)
    out.append(f"Cost vs step at subdivide {subs[0]} ({cost}): the time per Newton iteration grows with the "
               "number of load steps taken, because every monotonic step adds a yield-circle group to every "
               "contact's history that later integrations replay.")
    out.append("α = 0°, step size: " + "; ".join(parts)
               + f" — compare the bracket resolution 1e-3·τ_f ≈ {1e-3 * ref['tau_f']:.1e}.")
    # mesh at the finest step
    hcommon = min(set.intersection(*({r["h"] for r in rows if r["subdivide"] == s and r["h"] is not None}
                                      for s in subs)))
    fine = {s: next(r for r in rows if r["subdivide"] == s and r["h"] == hcommon) for s in subs}
    seq = ", ".join(f"{fine[s]['ratio']:.5f}" for s in subs)
    d = max(abs(fine[s]["ratio"] - fine[subs[-1]]["ratio"]) for s in subs)
    devs = ", ".join(f"{fine[s]['dev']:.1e}" for s in subs)
    out.append(f"α = 0°, mesh (h = {hcommon:g}): τ_f/σ0 = {seq} for subdivide = {', '.join(map(str, subs))} "
               f"(largest change {d:.2e}, {100 * d / fine[subs[-1]]['ratio']:.2f} %); curve deviations from the "
               f"reference {devs}; slid fraction at failure "
               + ", ".join(f"{fine[s]['slid']:.3f}" for s in subs) + ".")
    worst = max((r for r in rows if r is not ref), key=lambda r: r["dev"])
    out.append(f"Largest curve deviation at α = 0°: {worst['dev']:.2e} (subdivide {worst['subdivide']}, "
               f"h = {hlabel(worst['h'])}).")
    # alpha 45
    rows45, ref45 = p1_45
    subs45 = sorted({r["subdivide"] for r in rows45})
    h45 = sorted({r["h"] for r in rows45 if r["h"] is not None})
    f45 = {s: next(r for r in rows45 if r["subdivide"] == s and r["h"] == h45[0]) for s in subs45}
    ratios = [f45[s]["ratio"] for s in subs45]
    mono = all(b < a for a, b in zip(ratios, ratios[1:]))
    step_note = ("; at fixed mesh it is insensitive to the step (spread "
                 + ", ".join(f"{spread([r['ratio'] for r in rows45 if r['subdivide'] == s]):.1e}" for s in subs45)
                 + f" over h = {', '.join(f'{h:g}' for h in h45)})") if len(h45) > 1 else ""
    out.append(f"α = 45°, mesh (h = {h45[0]:g}): τ_f/σ0 = " + ", ".join(f"{x:.5f}" for x in ratios)
               + f" for subdivide = {', '.join(map(str, subs45))}"
               + (" — it falls with every refinement (" if mono else " — (")
               + f"{100 * (ratios[-1] - ratios[0]) / ratios[0]:+.1f} % from the coarsest to the finest mesh) "
               "while the slid fraction at failure drops to "
               + ", ".join(f"{f45[s]['slid']:.3f}" for s in subs45)
               + ": failure localises into a few sliding elements, so τ_f at α = 45° does NOT converge "
               "under refinement in this range" + step_note + ".")
    # 16 vs 64
    s = []
    for a, (r16, r64s, r64) in p2.items():
        s.append(f"α = {a:g}°: τ_f/σ0 = {r16['ratio']:.4f} (16) / {r64s['ratio']:.4f} (64 same β) / "
                 f"{r64['ratio']:.4f} (medium 4), curve deviation of medium 4 from the 16-element curve "
                 f"{r64['dev16']:.1e}")
    out.append("16 vs 64 elements: " + "; ".join(s) + ".")
    s = []
    for (a, sub), (rr, rf) in p3.items():
        s.append(f"α = {a:g}°, subdivide {sub}: τ_f/σ0 {rr['ratio']:.4f} → {rf['ratio']:.4f} "
                 f"({100 * (rf['ratio'] - rr['ratio']) / rr['ratio']:+.1f} %), γ_f {rr['gamma_f']:.3e} → "
                 f"{rf['gamma_f']:.3e} ({100 * (rf['gamma_f'] - rr['gamma_f']) / rr['gamma_f']:+.0f} %), "
                 f"slid {rr['slid']:.3f} → {rf['slid']:.3f}")
    out.append("Reduced → full integration: " + "; ".join(s) + ".")
    wall, srows = speed
    s0 = srows[0]
    out.append(f"Speed: default scene {wall:.2f} s to failure (target 3 s); a Newton iteration costs "
               f"{1e3 * s0['per_iter_run']:.1f} ms on {s0['n_el']} elements vs {1e3 * s0['t_el']:.2f} ms for a "
               f"linear-elastic scikit-fem assemble+solve ({s0['per_iter_run'] / s0['t_el']:.1f}x, target ≤ 2x); "
               f"the material integration takes {100 * s0['t_mat'] / s0['t_iter']:.0f} % of an iteration; "
               f"{s0['calls'] - s0['conv_iters']} of the run's {s0['calls']} iterations are spent in steps "
               "that fail (bracketing the limit load).")
    print()
    print("Findings")
    print("--------")
    for line in out:
        print("* " + line)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer step sizes and meshes (< 90 s)")
    ap.add_argument("--sub8", action="store_true", help="also α = 45° at subdivide 8 (~2 min more)")
    ap.add_argument("--json", help="also write table 1a's error/time series to this file")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.quick:
        subs, steps, steps45, repeats, speed_subs = (1, 2), (0.1, 0.05, 0.02), (0.05,), 3, (1,)
        p3_subs = (1,)
    else:
        # h = 0.005 only at subdivide 1: the yield-cone history grows by a group per
        # step, so the cost of a run grows faster than the number of steps
        subs, repeats, speed_subs = (1, 2, 4), 5, (1, 4)
        steps = {1: (0.1, 0.05, 0.02, 0.01, 0.005), 2: (0.1, 0.05, 0.02, 0.01), 4: (0.1, 0.05, 0.02, 0.01)}
        steps45 = (0.05, 0.02)
        p3_subs = (1, 2)
    subs45 = subs + ((8,) if args.sub8 else ())
    print(f"fe_convergence: {'quick' if args.quick else 'default'} run; medium 2 unless stated; "
          "yield-cone law, QUARTZ_1964; failure bracket 1e-3·τ_f")
    p1 = part1(subs, steps, 0.0, "1a")
    if args.json:       # error (curve deviation from the reference) against wall time, one line per subdivide
        import json
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"1a": [dict(line=f"subdivide {r['subdivide']} ({r['n_el']} elements)"
                                   + ("" if r["h"] is not None else ", default stepping"),
                                   setting=hlabel(r["h"]), error=r["dev"], time=r["wall"]) for r in p1[0]]},
                      fh, indent=1)
    p1_45 = part1(subs45, steps45, 45.0, "1b", extra_default=False)
    p2 = part2((0.0, 45.0))
    p3 = part3((0.0, 45.0), p3_subs)
    sp = part4(repeats, speed_subs)
    findings(p1, p1_45, p2, p3, sp)
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
