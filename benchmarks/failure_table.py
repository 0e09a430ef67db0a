"""Failure of media 1–5 in pure shear at constant mean stress (report §8.2,
§8.4, Figs. 50, 54, 59–61): τ_f/σ0, γ_f, which elements slide first, what
limits the load.

    python benchmarks/failure_table.py [--media medium1,medium2] [--sigma0 1.0]
    python benchmarks/failure_table.py --control strain [--alphas 0,45] [--subdivide 1,2,4,8]

Stress control (default): for every medium and α it prints τ_f/σ0 (the
report: 0.448 for all), γ_f, the uniform-stress first-slip estimate
f/(|sin θ| + f|cos θ|) minimised over the medium's elements, the τ/σ0 at
which the first element slid (bracketed by the step before), the β of the
first elements to slide, the fractions slid and opened at failure, and the
smallest singular value of the global tangent at the last converged step
relative to the initial one (→ 0: the tangent turns singular, the report's
failure mechanism).

Strain control (``--control strain``, :mod:`skfem_granular.control`): the
path is followed through the peak of τ to twice γ at the peak; it prints the
peak τ/σ0 and γ on that path, the stress-control limit found on the same
path (its first local maximum of τ), how the first sign change of det K_ff
is classified (limit point / bifurcation by |ψ·g|), the fractions slid and
opened at the peak and at the end, the slid area at the end / (L h), the
width of the sliding zone at the end in element sizes h and its direction
(:func:`sliding_band`), and — with ``--compare`` — today's stress-control τ_f/σ0
of the same mesh.  ``--eig-every`` sets how often the symmetric part's
eigenvalue nearest zero is computed (0: never; it costs one extra LU).
Last line: the cost per Newton iteration under strain control relative to
stress control, measured in the same run on the same meshes (stress control
below its limit, the same number of steps).
"""
import argparse
import json
import time

import numpy as np
import scipy.linalg as sla

from skfem_granular.loading import strain_controlled_pure_shear
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import StepControl, pure_shear
from skfem_granular.fe.media import build_mesh, load_medium
from skfem_granular.loading.axes import first_slip_prediction

ALPHAS = [0, 22.5, 45, 67.5, 90]


def smallest_sv(sol):
    eps = sol.asm.strain(sol.u)
    _, D = sol.material.integrate(eps)
    sol.material.revert()
    K = sol.asm.stiffness(D)[sol.free][:, sol.free].toarray()
    return sla.svdvals(K)[-1]


def sliding_band(sol):
    """Width and direction of the zone of elements in gross slip at the
    committed state: the slid elements' centroids, their principal direction
    v (largest spread), the zone's length = extent of the centroids along v
    plus one element size h; width = slid area / length, in units of h.  A
    straight band one element wide gives ≈ 1 (0.7–1 for a staircase at 45°),
    sliding spread over the sample gives about the slid area / L.  Returns
    (width / h, angle of v from the x axis in degrees, elements slid)."""
    mesh = sol.asm.basis.mesh
    slid = sol.material.fields()["slip"].any(axis=1)
    n = int(slid.sum())
    h = float(np.sqrt(sol.asm.area / sol.material.n_el))
    if n == 0:
        return 0.0, float("nan"), 0
    c = mesh.p[:, mesh.t[:4]].mean(axis=1)[:, slid]           # (2, n) centroids
    if n == 1:
        return 1.0, float("nan"), 1
    v = np.linalg.eigh(np.cov(c))[1][:, -1]
    proj = v @ c
    length = proj.max() - proj.min() + h
    return n * h / length, float(np.degrees(np.arctan2(v[1], v[0])) % 180.0), n


def make(med, integration, subdivide=1):
    mm = build_mesh(load_medium(med), subdivide=subdivide)
    b = mm.basis(reduced=integration == "reduced")
    mat = ArrayElementMaterial(mm.beta, b.X.shape[1])
    return Solver(b, mat, mm.L), mm


class TimedSolver:
    """Counts the wall time and iterations of Solver.solve_step (stress control)."""

    def __init__(self, sol):
        self.sol, self.seconds, self.iterations = sol, 0.0, 0
        orig = sol.solve_step

        def timed(*a, **k):
            t = time.perf_counter()
            try:
                rec = orig(*a, **k)
            finally:
                self.seconds += time.perf_counter() - t
            self.iterations += rec["iterations"]
            return rec
        sol.solve_step = timed


def stress_table(a):
    print(f"pure shear at constant mean stress, σ0 = {a.sigma0} kgf/cm², QUARTZ_1964, yield-cone, "
          f"{a.integration} integration; compression positive")
    print(f"{'medium':8} {'α':>5} {'τf/σ0':>7} {'γf':>9} {'pred':>6} {'1st slip in':>15} {'β first':>12} "
          f"{'slid':>5} {'open':>5} {'svmin/sv0':>9} {'steps':>5} {'newton':>6} {'time s':>6}")
    ratios = []
    for med in a.media.split(","):
        for al in a.alphas:
            t0 = time.perf_counter()
            sol, mm = make(med, a.integration)
            sol.set_isotropic(a.sigma0)
            sv0 = smallest_sv(sol)
            r = pure_shear(sol, a.sigma0, al, StepControl(max_step=0.05))
            svf = smallest_sv(sol)
            f = r.failure
            tau = r.array("tau") / a.sigma0
            slid = r.array("slid_fraction") > 0
            i = int(np.argmax(slid)) if np.any(slid) else None
            lo = tau[i - 1] if i else 0.0
            hi = tau[i] if i is not None else np.nan
            first = r.element_first_slip
            step1 = first[first > 0].min() if np.any(first > 0) else -1
            bfirst = sorted(set(np.round(mm.beta[first == step1]).astype(int).tolist())) if step1 > 0 else []
            pred = first_slip_prediction(mm.beta, al, 0.5)
            ratios.append(f["ratio"])
            print(f"{med:8} {al:5.1f} {f['ratio']:7.4f} {f['gamma']:9.3e} {pred:6.4f} "
                  f"{'[%.4f,%.4f]' % (lo, hi):>15} {str(bfirst):>12} {f['slid_fraction']:5.2f} "
                  f"{f['opened']:5.2f} {svf / sv0:9.2e} {r.steps:5d} {r.newton_iterations:6d} "
                  f"{time.perf_counter() - t0:6.2f}", flush=True)
    ratios = np.array(ratios)
    print(f"τf/σ0 over {ratios.size} runs: min {ratios.min():.4f}, max {ratios.max():.4f}, "
          f"mean {ratios.mean():.4f} (report 0.448)")


def strain_table(a):
    print(f"pure shear at constant mean stress under STRAIN control, σ0 = {a.sigma0} kgf/cm², QUARTZ_1964, "
          f"yield-cone, {a.integration} integration, max_step {a.max_step} σ0/G_max in γ, eig every "
          f"{a.eig_every} steps; compression positive")
    print(f"{'medium':8} {'α':>5} {'sub':>3} {'peak/σ0':>8} {'γ peak':>9} {'passed':>6} {'scl/σ0':>7} {'γ scl':>9} "
          f"{'kind':>12} {'|ψ·g|':>7} {'slid pk':>7} {'slid end':>8} {'open':>5} {'A/Lh':>6} {'band/h':>6} {'dir':>5} {'uniq':>5} "
          f"{'stress':>7} {'steps':>5} {'newton':>6} {'time s':>6}")
    rows = []
    ratio_cost = []
    for med in a.media.split(","):
        for al in a.alphas:
            for sub in a.subdivide:
                t0 = time.perf_counter()
                sol, mm = make(med, a.integration, sub)
                ctl = StepControl(max_step=a.max_step, initial_step=min(0.02, a.max_step))
                h = strain_controlled_pure_shear(sol, a.sigma0, al, ctl, eig_every=a.eig_every)
                f = h.failure
                n_side = int(round(np.sqrt(sol.material.n_el)))
                last = h.rows[-1]
                band = last["slid_fraction"] * n_side          # slid area / (L h): band width in h
                bw, bdir, _ = sliding_band(sol)
                scl = f.get("stress_control_limit") or {}
                cmp_ = np.nan
                if a.compare:
                    s2, _ = make(med, a.integration, sub)
                    cmp_ = pure_shear(s2, a.sigma0, al, StepControl(max_step=0.05)).failure["ratio"]
                wall = time.perf_counter() - t0
                # cost per Newton iteration: stress control over the same number of steps below the limit
                if a.timing and sub == a.subdivide[0]:
                    s3, _ = make(med, a.integration, sub)
                    T = TimedSolver(s3)
                    pure_shear(s3, a.sigma0, al, StepControl(max_step=a.max_step, initial_step=min(0.02, a.max_step)),
                               tau_max=0.9 * scl.get("tau", f["tau"]), to_failure=False)
                    s4, _ = make(med, a.integration, sub)
                    f4 = strain_controlled_pure_shear(s4, a.sigma0, al, ctl, eig_every=0,
                                                      gamma_max=0.9 * scl.get("gamma", f["gamma"])).failure
                    ratio_cost.append(f4["newton_seconds_per_iteration"] / (T.seconds / max(T.iterations, 1)))
                rows.append(dict(medium=med, alpha=al, subdivide=sub, peak_ratio=f["ratio"], gamma_peak=f["gamma"],
                                 peak_passed=f["peak_passed"], stress_control_limit=scl,
                                 slid_peak=f["slid_fraction"], slid_end=last["slid_fraction"],
                                 open_peak=f["opened"], band_h=band, band_width_h=bw, band_angle=bdir, uniqueness_lost_at_step=f["uniqueness_lost_at_step"],
                                 stress_ratio=cmp_, steps=h.steps, newton=h.newton_iterations, time_s=wall,
                                 corner_iterations=h.corner_iterations, corner_retries=h.corner_retries,
                                 retry_failed_iterations=h.retry_failed_iterations,
                                 retries_polished=h.retries_polished, retries_continued=h.retries_continued,
                                 cap_error=h.cap_error, gamma_end=float(h.rows[-1]["gamma"]), message=h.message,
                                 tau=(h.array("tau") / a.sigma0).tolist(), gamma=h.array("gamma").tolist()))
                print(f"{med:8} {al:5.1f} {sub:3d} {f['ratio']:8.4f} {f['gamma']:9.3e} {str(f['peak_passed']):>6} "
                      f"{scl.get('ratio', np.nan):7.4f} {scl.get('gamma', np.nan):9.3e} {str(scl.get('kind')):>12} "
                      f"{scl.get('mode_load') or np.nan:7.3f} {f['slid_fraction']:7.2f} {last['slid_fraction']:8.3f} "
                      f"{f['opened']:5.2f} {band:6.1f} {bw:6.1f} {bdir:5.0f} {str(f['uniqueness_lost_at_step']):>5} {cmp_:7.4f} "
                      f"{h.steps:5d} {h.newton_iterations:6d} {wall:6.1f} corners {h.corner_iterations} "
                      f"retries {h.corner_retries} (+{h.retry_failed_iterations} it, {h.retries_polished} polished, "
                      f"{h.retries_continued} continued) cap_error {h.cap_error:.1e} γ_end/γ_peak "
                      f"{h.rows[-1]['gamma'] / f['gamma']:.2f}", flush=True)
    pk = np.array([r["peak_ratio"] for r in rows])
    print(f"peak τ/σ0 over {pk.size} runs: min {pk.min():.4f}, max {pk.max():.4f}, mean {pk.mean():.4f}")
    if ratio_cost:
        print(f"cost per Newton iteration, strain / stress control (same meshes, same run): "
              f"median {np.median(ratio_cost):.3f}, range {min(ratio_cost):.3f}–{max(ratio_cost):.3f} "
              f"over {len(ratio_cost)} meshes")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(dict(rows=rows, cost_ratio=ratio_cost), fh)


def markdown(json_path):
    """The docs' table (docs/failure.md) of a --json file."""
    rows = json.load(open(json_path))["rows"]
    sub = len({r["subdivide"] for r in rows}) > 1
    print("| medium | α (°) |" + (" subdivide |" if sub else "") + " peak τ/σ0 | γ at peak | passed | first local max "
          "τ/σ0 (det K sign change: kind, \\|ψ·g\\|) | stress control τ_f/σ0 | slid at peak / end | opened | "
          "slid area/(L h), end | band width/h, direction (°), end |")
    print("|---|---|" + ("---|" if sub else "") + "---|---|---|---|---|---|---|---|---|")
    for r in rows:
        scl = r["stress_control_limit"] or {}
        if scl:
            kind = scl.get("kind") or "no sign change"
            first = f"{scl['ratio']:.4f} ({kind}" + (f", {scl['mode_load']:.3f})" if scl.get("mode_load") is not None
                                                    else ")")
        else:
            first = "— (none reached)"
        bw, bd = r.get("band_width_h"), r.get("band_angle")
        band = "—" if bw is None else (f"{bw:.1f}, {bd:.0f}" if bd == bd else f"{bw:.1f}")
        print(f"| {r['medium']} | {r['alpha']:g} |" + (f" {r['subdivide']} |" if sub else "") +
              f" {r['peak_ratio']:.4f} | {r['gamma_peak']:.3e} | {'yes' if r['peak_passed'] else 'no'} | {first} | "
              f"{r['stress_ratio']:.4f} | {r['slid_peak']:.2f} / {r['slid_end']:.2f} | {r['open_peak']:.2f} | "
              f"{r['band_h']:.1f} | {band} |")


def plot(json_path, out, media=("medium1", "medium2", "medium3", "medium4")):
    """τ/σ0 against γ through and past the peak (strain control), one panel
    per medium, one curve per α, the peak marked (from a --json file)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = json.load(open(json_path))["rows"]
    fig, axs = plt.subplots(1, len(media), figsize=(4 * len(media), 3.4), sharey=True)
    for ax, med in zip(np.atleast_1d(axs), media):
        for r in rows:
            if r["medium"] != med or r["subdivide"] != 1:
                continue
            (ln,) = ax.plot(np.array(r["gamma"]) * 1e4, r["tau"], lw=1.2, label=f"α = {r['alpha']:g}°")
            ax.plot(r["gamma_peak"] * 1e4, r["peak_ratio"], "o", color=ln.get_color(), ms=4)
        ax.set_title(f"{med}: strain control, σ0 = 1 kgf/cm²", fontsize=9)
        ax.set_xlabel("γ = ε1 − ε2 (1e-4)")
        ax.grid(alpha=0.3)
        ax.set_ylim(0.3, 0.5)
    np.atleast_1d(axs)[0].set_ylabel("τ/σ0")
    np.atleast_1d(axs)[0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plot", default=None, help="plot the curves of a --json file (to --out) and exit")
    ap.add_argument("--markdown", default=None, help="print the docs' table of a --json file and exit")
    ap.add_argument("--out", default="docs/figures/failure_tau_gamma.png")
    ap.add_argument("--media", default="medium1,medium2,medium3,medium4,medium5")
    ap.add_argument("--alphas", default=",".join(map(str, ALPHAS)))
    ap.add_argument("--sigma0", type=float, default=1.0)
    ap.add_argument("--integration", default="reduced", choices=["reduced", "full"])
    ap.add_argument("--control", default="stress", choices=["stress", "strain"])
    ap.add_argument("--subdivide", default="1")
    ap.add_argument("--max-step", type=float, default=0.02, help="strain control: largest Δγ, in σ0/G_max")
    ap.add_argument("--eig-every", type=int, default=1)
    ap.add_argument("--compare", action="store_true", help="strain control: also run stress control")
    ap.add_argument("--timing", action="store_true", help="strain control: cost per iteration vs stress")
    ap.add_argument("--json", default=None, help="strain control: write the rows and curves here")
    a = ap.parse_args()
    if a.plot:
        return plot(a.plot, a.out)
    if a.markdown:
        return markdown(a.markdown)
    a.alphas = [float(x) for x in a.alphas.split(",")]
    a.subdivide = [int(x) for x in a.subdivide.split(",")]
    (strain_table if a.control == "strain" else stress_table)(a)


if __name__ == "__main__":
    main()
