"""Isotropy of a random 3-D box: does rotating the loading frame move the
triaxial strength?  (docs/cost3d.md, target (e): ≤ 2 % in τ_f.)

    python benchmarks/frame_rotation_3d.py                 # 8³, 4 rotations, seeds 0, 1, 2
    python benchmarks/frame_rotation_3d.py --cells 4 --rotations 2 --seeds 0,1
    python benchmarks/frame_rotation_3d.py --cells 8 --rotations 3 --control strain --only 0,1,3   # the peaks

One global rotation R applied to every element's array, Q_e → Q_e Rᵀ (the
array axes a_i → R a_i: the medium turned by R inside the fixed box and
fixed loading axes), is the same as loading the original medium along the
frame turned by Rᵀ (up to the box's faces, which do not turn: that is the
finite-box part of the spread).  R = identity and ``--rotations − 1``
uniformly random rotations (seeded, ``scipy.spatial.transform.Rotation``),
all on the medium ``random_medium_3d(cells=(n, n, n), seed=seeds[0])``;
then the identity on the media of the other seeds: their spread is the
seed-to-seed (statistical) noise the rotation spread is read against.

Every run: isotropic σ0 = 1 kgf/cm², triaxial compression under stress
control with the default stepping (``StepControl()``) to failure (the limit
load bracketed to ``failure_resolution``), the Solver's default linear
solver ("auto": AMG above 10 000 free DOFs in 3-D).  ``--control strain``
raises ε_z instead, through the peak of q to twice its strain: the peak is
the material's strength, where a stress-controlled end can be a false limit
(a Newton failure below it).  Printed per run: q_f,
φ_f (degrees), ε_z at q_f, the steps, the Newton iterations, the CPU time of
the run and why it ended (stress: why the first step beyond failed; strain:
whether q fell past its peak); then the
spread (max − min)/mean of q_f and the range of φ_f over the rotations and
over the seeds.  Units kgf/cm².
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.spatial.transform import Rotation

os.environ.setdefault("SKFEM_GRANULAR_THREADS", "1")

from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D  # noqa: E402
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d  # noqa: E402
from skfem_granular.fe.newton import Solver  # noqa: E402
from skfem_granular.fe.stepping import StepControl  # noqa: E402
from skfem_granular.loading.triaxial import strain_controlled_triaxial, triaxial  # noqa: E402

SIGMA0 = 1.0                 # kgf/cm²


def run(n, seed, R, control="stress", strain_max=None):
    """Triaxial compression to failure of the n³ medium of ``seed`` with every
    array turned by R, under stress control (the limit load bracketed) or
    strain control (through the peak of q, or to ``strain_max``); returns
    (history, CPU s, linear solver)."""
    mm = build_mesh_3d(random_medium_3d(cells=(n, n, n), seed=seed))
    basis = mm.basis(reduced=True)
    Q = np.einsum("eij,kj->eik", mm.rotations, R)            # Q_e Rᵀ
    mat = ArrayElementMaterial3D(Q, basis.X.shape[1])
    solver = Solver(basis, mat, mm.L)
    t0 = time.process_time()
    if control == "stress":
        r = triaxial(solver, SIGMA0, "compression", StepControl())
    else:
        r = strain_controlled_triaxial(solver, SIGMA0, "compression", StepControl(), strain_max=strain_max)
    return r, time.process_time() - t0, solver.linear_solver


def spread(x):
    x = np.asarray(x, dtype=float)
    return (x.max() - x.min()) / x.mean()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, default=8)
    ap.add_argument("--rotations", type=int, default=4, help="identity + this − 1 random rotations")
    ap.add_argument("--seeds", default="0,1,2", help="media; the rotations are applied to the first")
    ap.add_argument("--rotation-seed", type=int, default=12345)
    ap.add_argument("--control", choices=("stress", "strain"), default="stress",
                    help="stress: the limit load bracketed; strain: ε_z raised through the peak of q")
    ap.add_argument("--strain-max", type=float, default=None, help="strain control: end |Δε_z| (default: 2× the peak's)")
    ap.add_argument("--only", default=None, help="run only these cases of the interleaved list (0-based, comma-separated)")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    Rs = [np.eye(3)] + list(Rotation.random(args.rotations - 1, random_state=args.rotation_seed).as_matrix()
                            if args.rotations > 1 else [])
    n = args.cells
    print(f"{n}³ random box, triaxial compression to failure ({args.control} control), σ0 = {SIGMA0} kgf/cm²")
    print("| medium seed | rotation R (rotation vector, deg) | q_f kgf/cm² | φ_f deg | ε_z at q_f | steps | "
          "Newton its | solver | CPU s | end |")
    print("|---:|---|---:|---:|---:|---:|---:|---|---:|---|")
    out_rot, out_seed = [], []
    # interleaved (rotation, other seed, rotation, ...) so that a run cut short
    # still has both spreads
    rot = [(seeds[0], R, "rotation") for R in Rs]
    oth = [(s, np.eye(3), "seed") for s in seeds[1:]]
    cases = [rot[0]]
    for k in range(max(len(rot) - 1, len(oth))):
        cases += rot[k + 1:k + 2] + oth[k:k + 1]
    only = None if args.only is None else {int(k) for k in args.only.split(",")}
    for k, (seed, R, kind) in enumerate(cases):
        if only is not None and k not in only:
            continue
        r, wall, lin = run(n, seed, R, args.control, args.strain_max)
        f = r.failure or {}
        q, phi = f.get("q", float("nan")), f.get("phi", float("nan"))
        rv = np.degrees(Rotation.from_matrix(R).as_rotvec())
        if args.control == "stress":
            end = f.get("reason") or r.message or ""
        else:
            end = ("past the peak" if f.get("peak") else "no peak") + (f": {r.message}" if r.message else "")
        end = " ".join(str(end).split())[:160]
        eps_z = f.get("eps_z")
        print(f"| {seed} | ({rv[0]:.1f}, {rv[1]:.1f}, {rv[2]:.1f}) | {q:.4f} | {phi:.3f} | "
              f"{float('nan') if eps_z is None else eps_z:.4e} | {r.steps} | "
              f"{r.newton_iterations + r.retry_failed_iterations} | {lin} | {wall:.0f} | {end} |", flush=True)
        (out_rot if kind == "rotation" else out_seed).append((q, phi))
        if k == 0:
            out_seed.append((q, phi))
    if len(out_rot) > 1:          # a spread needs two runs (not so with --only a single case)
        qr, pr = np.array(out_rot).T
        print(f"rotations ({len(out_rot)}) of seed {seeds[0]}: q_f spread (max−min)/mean = {100 * spread(qr):.2f} %, "
              f"φ_f {pr.min():.3f}–{pr.max():.3f} deg (range {pr.max() - pr.min():.3f}); std/mean "
              f"{100 * qr.std(ddof=1) / qr.mean():.2f} %")
    if len(out_seed) > 1:
        qs, ps = np.array(out_seed).T
        print(f"seeds {seeds} (identity): q_f spread {100 * spread(qs):.2f} %, φ_f {ps.min():.3f}–{ps.max():.3f} "
              f"deg (range {ps.max() - ps.min():.3f}); std/mean {100 * qs.std(ddof=1) / qs.mean():.2f} %")


if __name__ == "__main__":
    main()
