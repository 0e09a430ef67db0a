"""The 3-D sc-array cell's ``integrate`` against another version of the
module, call by call on the strains of a real triaxial run (docs/cost3d.md).

    python benchmarks/cell3d_speed.py --reference /path/to/old/sc_array_3d.py [--cells 8] [--q 1.0]

A run (random n³ box, σ0 = 1 kgf/cm², triaxial compression under stress
control with the default stepping to q = ``--q`` σ0, ``linear_solver =
"amg"``) is followed with this package's cell while every call of
``integrate``, ``commit`` and ``revert`` is recorded; the recorded sequence
is then replayed on a cell of this module and on one of the reference
module side by side (the two calls of each integrate back to back, so the
machine's load hits both alike).  Printed: the summed time of each, their
ratio, the largest difference of the stress and the tangent between the
two (relative to the largest entry), and the share of contacts in gross slip
at the end of the run (the active-set updates are exercised only there).  Units kgf/cm².
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

import numpy as np

os.environ.setdefault("SKFEM_GRANULAR_THREADS", "1")

from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D  # noqa: E402
from skfem_granular.fe.media3d import build_mesh_3d, random_medium_3d  # noqa: E402
from skfem_granular.fe.newton import Solver  # noqa: E402
from skfem_granular.fe.stepping import StepControl  # noqa: E402
from skfem_granular.loading.history3d import observer_3d  # noqa: E402
from skfem_granular.loading.legs import stress_leg  # noqa: E402
from skfem_granular.loading.triaxial import triaxial_stress  # noqa: E402


def load_reference(path):
    spec = importlib.util.spec_from_file_location("sc_array_3d_reference", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod                 # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod.ArrayElementMaterial3D


def record(n, seed, q):
    mm = build_mesh_3d(random_medium_3d(cells=(n, n, n), seed=seed))
    basis = mm.basis(reduced=True)
    mat = ArrayElementMaterial3D(mm.rotations, basis.X.shape[1])
    solver = Solver(basis, mat, mm.L, linear_solver="amg")
    calls = []
    for name in ("integrate", "commit", "revert"):
        f = getattr(mat, name)

        def g(*a, _f=f, _name=name):
            calls.append((_name, np.array(a[0], copy=True) if a else None))
            return _f(*a)

        setattr(mat, name, g)
    solver.set_isotropic(1.0)
    stress_leg(solver, lambda lam: triaxial_stress(1.0, lam, "compression"), q, StepControl(), 1.0, 0.0,
               tau_of=lambda lam: lam, observe=observer_3d(solver), label="triaxial")
    return mm, basis, calls, float(np.mean(mat.fields()["slip"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reference", required=True, help="path of the other sc_array_3d.py")
    ap.add_argument("--cells", type=int, default=8)
    ap.add_argument("--q", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    Ref = load_reference(args.reference)
    mm, basis, calls, slid = record(args.cells, args.seed, args.q)
    nqp = basis.X.shape[1]
    new, old = ArrayElementMaterial3D(mm.rotations, nqp), Ref(mm.rotations, nqp)
    for m in (new, old):
        m.set_isotropic(1.0)
    t_new = t_old = 0.0
    ds = dd = 0.0
    k = 0
    for name, arg in calls:
        if name != "integrate":
            getattr(new, name)()
            getattr(old, name)()
            continue
        k += 1
        first = (new, old) if k % 2 else (old, new)       # alternate which goes first
        out = {}
        for m in first:
            t0 = time.perf_counter()
            out[id(m)] = m.integrate(arg)
            dt = time.perf_counter() - t0
            if m is new:
                t_new += dt
            else:
                t_old += dt
        (sn, Dn), (so, Do) = out[id(new)], out[id(old)]
        ds = max(ds, float(np.abs(sn - so).max() / np.abs(so).max()))
        dd = max(dd, float(np.abs(Dn - Do).max() / np.abs(Do).max()))
    print(f"{args.cells}³, {new.n} points, {k} integrate calls (triaxial to q = {args.q:g} σ0): "
          f"this module {t_new:.2f} s, reference {t_old:.2f} s, reference / this = {t_old / t_new:.2f}; "
          f"max |Δσ|/|σ| = {ds:.1e}, max |ΔD|/|D| = {dd:.1e}; contacts in gross slip at the end {100 * slid:.1f} %")


if __name__ == "__main__":
    main()
