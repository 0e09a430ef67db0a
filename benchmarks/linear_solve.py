"""The linear solve at scale: assembly and the Newton correction K du = −r
against the bare linear-elastic scikit-fem assemble + splu solve of the same
mesh (issue 9, deliverable 4).

Run:  python benchmarks/linear_solve.py [--quick] [--sizes 16 32 ...] [--repeats R]

For random N×N media (``random_medium(cells=(N, N), seed=2)``, 8-node
serendipity quads, 2×2 reduced Gauss, σ0 = 1 kgf/cm² isotropic), N = 16, 32,
64, 128 (``--quick``: N ≤ 64), in one run:

(a) reference: the bare linear-elastic scikit-fem assemble
    (``BilinearForm`` of ``skfem.models.elasticity.linear_elasticity``, plane
    strain, E = 1000, ν = 0.2), then ``skfem.condense`` with the driver's 3
    support DOFs and ``scipy.sparse.linalg.splu`` (scipy's default COLAMD
    ordering) factor + solve — the "physical limit" of one Newton iteration;
(b) our tangent assembly of the free-free block: old (einsum element
    matrices, COO → CSR, then ``K[fr][:, fr]``) and new (batched element
    matrices summed by ``np.bincount`` into the pattern precomputed once);
(c) factor + solve of two consistent tangents of the aggregate: at a
    uniform shear strain where nothing slides (``sym?`` column gives the
    relative asymmetry) and at a larger one where contacts slide:
    ``splu-colamd`` (the former solver), ``splu`` (MMD_AT_PLUS_A), ``pardiso``
    (numerical factorisation with the analysis cached, analysis timed
    apart), and GMRES / BiCGSTAB on the current tangent preconditioned by the
    factors of an earlier tangent (at 0.9 of the shear increment, as a
    previous load step or Newton iterate), to a relative residual of 1e-8,
    with each direct backend (iterations in brackets, "!" = more than the
    driver's 10, where it would refactor).

Then the time of one Newton iteration's linear part (assembly + factor +
solve) for each choice, as a ratio to (a); the PARDISO thread count (MKL, 1 vs
2 threads on the largest N); the cost of importing pypardiso and loading
MKL; and a Newton path (medium 2 subdivided to 32×32 elements, pure shear at α
= 0° to τ/σ0 = 0.4 in 5 steps) with every ``linear_solver`` option:
iterations, factorisations, Krylov iterations, time in the linear solves and
the largest difference of the final displacement from ``splu-colamd``'s.

Times are minima over repeats in seconds (wall); only ratios measured in the
same run mean anything on a shared machine.  No asserts: the numbers are
reported, not checked (tests/test_driver.py checks the behaviour).
"""
from __future__ import annotations

import argparse
import ctypes
import subprocess
import sys
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem as fe
from skfem.models.elasticity import lame_parameters, linear_elasticity

from skfem_granular.fe import linear_solve
from skfem_granular.fe.newton import NewtonFailure
from skfem_granular.fe.linear_solve import LinearSolver, pardiso_available
from skfem_granular.fe.newton import Solver
from skfem_granular.fe.assembly import support_dofs
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.loading import principal_to_fe
from skfem_granular.fe.media import build_mesh, load_medium, random_medium

SIGMA0 = 1.0            # kgf/cm²
SHEAR_STICK = 0.30      # uniform shear strain increments (× the isotropic strain)
SHEAR_SLIDE = 0.50      #   where nothing slides / where contacts slide
PREV = 0.9              # the preconditioner's tangent: at PREV × that increment


def best(fn, repeats):
    t, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def old_stiffness_free(asm, D, fr):
    """The driver's assembly before issue 9: einsum, COO → CSR, then slicing."""
    nloc, nel = asm.dofs.shape
    rows = np.broadcast_to(asm.dofs[:, None, :], (nloc, nloc, nel)).ravel()
    cols = np.broadcast_to(asm.dofs[None, :, :], (nloc, nloc, nel)).ravel()
    DB = np.einsum("abeq,bjeq,eq->ajeq", D, asm.B, asm.dx, optimize=True)
    Ke = np.einsum("aieq,ajeq->ije", asm.B, DB, optimize=True)
    K = sp.coo_matrix((Ke.ravel(), (rows, cols)), shape=(asm.N, asm.N)).tocsr()
    return K[fr][:, fr].tocsc()


def reference_fn(basis, L):
    lam, mu = lame_parameters(1000.0, 0.2)
    form = linear_elasticity(lam, mu)
    fixed = support_dofs(basis, L)

    @fe.LinearForm
    def traction(v, w):
        return -SIGMA0 * (w.n[0] * v[0] + w.n[1] * v[1])

    fb = fe.FacetBasis(basis.mesh, basis.elem, facets=basis.mesh.boundary_facets(), intorder=4)
    f = traction.assemble(fb)
    K = form.assemble(basis)
    A, rhs = fe.condense(K, f, D=fixed)[:2]

    def solve():
        Ac, bc = fe.condense(K, f, D=fixed)[:2]
        return spla.splu(Ac.tocsc()).solve(bc)

    return (lambda: form.assemble(basis)), solve


def tangents(sol):
    """Consistent tangents (free block) at uniform strains ε_iso + k·ε0·(1, −1, 0)."""
    u = sol.set_isotropic(SIGMA0)
    e_iso = sol.asm.strain(u)
    e0 = e_iso[0, 0, 0]
    out = {}
    for name, k in (("stick", SHEAR_STICK), ("slide", SHEAR_SLIDE),
                    ("stick-prev", PREV * SHEAR_STICK), ("slide-prev", PREV * SHEAR_SLIDE)):
        eps = e_iso.copy()
        eps[0] += k * e0
        eps[1] -= k * e0
        _, D = sol.material.integrate(eps)
        try:
            slip = float(np.mean(sol.material.fields("trial")["slip"]))
        except Exception:
            slip = float("nan")
        sol.material.revert()
        out[name] = (D, slip)
    return out


def direct_time(name, K, b, repeats):
    """(factor, solve, analysis) seconds; for pardiso the factor time is with
    the analysis of this pattern already done."""
    ls = linear_solve._direct(name)
    t_an = np.nan
    if name == "pardiso":
        t0 = time.perf_counter()
        ls.factor(K)
        t_an = time.perf_counter() - t0
    tf, _ = best(lambda: ls.factor(K), repeats)
    ts, x = best(lambda: ls.solve(b), repeats)
    if name == "pardiso":
        t_an -= tf              # first call = analysis + factor
    return tf, ts, t_an, x, ls


def krylov_time(method, base, Kprev, K, b, repeats):
    ls = LinearSolver.__new__(LinearSolver)
    LinearSolver.__init__(ls, method, n=K.shape[0])
    ls.direct = linear_solve._direct(base)
    ls.direct.factor(Kprev)
    ls._M = K.shape

    def go():
        ls.stats["krylov_iterations"] = 0
        x = ls._krylov(K, b, 1e-8)
        return x, ls.stats["krylov_iterations"]

    t, (x, its) = best(go, repeats)
    return t, x, its


def size_row(N, repeats, have_pardiso):
    mm = build_mesh(random_medium(cells=(N, N), seed=2))
    basis = mm.basis()
    mat = ArrayElementMaterial(mm.beta, basis.X.shape[1])
    sol = Solver(basis, mat, mm.L, linear_solver="splu")
    fr = sol.free
    asm_fn, solve_fn = reference_fn(basis, mm.L)
    t_ref_asm, _ = best(asm_fn, repeats)
    t_ref_solve, _ = best(solve_fn, repeats)
    t_ref = t_ref_asm + t_ref_solve
    T = tangents(sol)
    D = T["slide"][0]
    t_old, K_old = best(lambda: old_stiffness_free(sol.asm, D, fr), repeats)
    t0 = time.perf_counter()
    sol.asm.pattern(fr)
    t_pat = time.perf_counter() - t0
    t_new, K_new = best(lambda: sol.asm.stiffness(D, fr), repeats)
    asm_err = abs(K_new - K_old).max() / abs(K_old).max()
    r = dict(N=N, ndof=basis.N, t_ref=t_ref, t_ref_asm=t_ref_asm, t_ref_solve=t_ref_solve,
             t_old=t_old, t_new=t_new, t_pat=t_pat, asm_err=asm_err, mats={})
    rng = np.random.default_rng(0)
    b = rng.standard_normal(fr.size)
    names = ["splu-colamd", "splu"] + (["pardiso"] if have_pardiso else [])
    for which in ("stick", "slide"):
        Dw, slip = T[which]
        K = sol.asm.stiffness(Dw, fr)
        asym = abs(K - K.T).max() / abs(K).max()
        m = dict(slip=slip, asym=asym, direct={}, krylov={})
        x_ref = None
        for name in names:
            tf, ts, t_an, x, _ = direct_time(name, K, b, repeats)
            if x_ref is None:
                x_ref = x
            m["direct"][name] = dict(factor=tf, solve=ts, analysis=t_an,
                                     dx=float(np.abs(x - x_ref).max() / np.abs(x_ref).max()))
        Kprev = sol.asm.stiffness(T[which + "-prev"][0], fr)
        for method in ("gmres", "bicgstab"):
            for base in names[1:]:
                t, x, its = krylov_time(method, base, Kprev, K, b, repeats)
                dx = np.nan if x is None else float(np.abs(x - x_ref).max() / np.abs(x_ref).max())
                m["krylov"][f"{method}+{base}"] = dict(time=t, its=its, ok=x is not None, dx=dx)
        r["mats"][which] = m
    if have_pardiso and N == max(ARGS.sizes):
        K = sol.asm.stiffness(T["slide"][0], fr)
        th = {}
        for n_threads in (1, 2):
            ls = linear_solve._direct("pardiso")
            ls._s.libmkl.MKL_Set_Num_Threads(ctypes.c_int(n_threads))
            ls.factor(K)
            th[n_threads] = best(lambda: (ls.factor(K), ls.solve(b)), repeats)[0]
            ls._s.libmkl.MKL_Set_Num_Threads(ctypes.c_int(2))
        r["threads"] = th
    return r


def import_cost():
    code = ("import time, scipy.sparse.linalg; t = time.perf_counter(); import pypardiso; t1 = time.perf_counter(); "
            "pypardiso.PyPardisoSolver(); t2 = time.perf_counter(); print(t1 - t, t2 - t1)")
    ts = []
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        if out.returncode != 0:
            return None
        ts.append([float(v) for v in out.stdout.split()])
    return np.min(np.array(ts), axis=0)


TAUS = (0.1, 0.2, 0.3, 0.36, 0.4)      # τ/σ0 of the Newton path's load steps


def newton_path(have_pardiso):
    rows = []
    ref = None
    for name in linear_solve.LINEAR_SOLVERS:
        if name == "pardiso" and not have_pardiso:
            continue
        mm = build_mesh(load_medium("medium2"), subdivide=8)
        basis = mm.basis()
        sol = Solver(basis, ArrayElementMaterial(mm.beta, basis.X.shape[1]), mm.L, linear_solver=name)
        u0 = sol.set_isotropic(SIGMA0).copy()
        t_lin = [0.0]
        inner = sol.linear.solve

        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return inner(*a, **k)
            finally:
                t_lin[0] += time.perf_counter() - t0

        sol.linear.solve = timed
        its = fact = kits = 0
        for tau in TAUS:
            try:
                rec = sol.solve_step(principal_to_fe(SIGMA0 + tau, SIGMA0 - tau, 0.0))
            except NewtonFailure as exc:
                print(f"  {name}: step tau/sigma0 = {tau} failed: {exc}")
                break
            sol.commit()
            its += rec["iterations"]
            fact += rec["linear"]["factorizations"]
            kits += rec["linear"]["krylov_iterations"]
        du = sol.u - u0
        if ref is None:
            ref = du
        rows.append(dict(name=name, resolved=sol.linear_solver, its=its, fact=fact, kits=kits, t=t_lin[0],
                         dx=float(np.abs(du - ref).max() / np.abs(ref).max()),
                         slip=float(np.mean(sol.material.fields()["slip"]))))
    return rows


def main(argv=None):
    global ARGS
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="N <= 64 only")
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ARGS = ap.parse_args(argv)
    if ARGS.sizes is None:
        ARGS.sizes = [16, 32, 64] if ARGS.quick else [16, 32, 64, 128]
    have_pardiso = pardiso_available()
    print(f"# linear solve benchmark; pypardiso {'available' if have_pardiso else 'NOT available'}; "
          f"times in s (min of {ARGS.repeats}), ratios to (a) = bare elastic scikit-fem assemble + splu solve")
    res = []
    for N in ARGS.sizes:
        r = size_row(N, ARGS.repeats, have_pardiso)
        res.append(r)
        print(f"# N={N} done", flush=True)

    print("\n(a) reference and (b) assembly of the free-free tangent block")
    print(f"{'N':>4} {'DOFs':>7} {'(a) asm':>8} {'(a) solve':>9} {'(a) s':>8} {'old asm':>8} {'new asm':>8}"
          f" {'old/(a)':>8} {'new/(a)':>8} {'old/new':>8} {'pattern':>8} {'|new-old|':>9}")
    for r in res:
        print(f"{r['N']:>4} {r['ndof']:>7} {r['t_ref_asm']:8.3f} {r['t_ref_solve']:9.3f} {r['t_ref']:8.3f} "
              f"{r['t_old']:8.3f} {r['t_new']:8.3f} {r['t_old'] / r['t_ref']:8.3f} {r['t_new'] / r['t_ref']:8.3f} "
              f"{r['t_old'] / r['t_new']:8.1f} {r['t_pat']:8.3f} {r['asm_err']:9.1e}")

    print("\n(c) factor + solve of the consistent tangent, ratio to (a) [seconds]; Krylov: "
          "preconditioned by the factors of an earlier tangent, rtol 1e-8 (iterations)")
    for which in ("stick", "slide"):
        m0 = res[0]["mats"][which]
        print(f"  tangent '{which}' (slid fraction of points at N={res[0]['N']}: {m0['slip']:.2f}, "
              f"asymmetry |K-Kᵀ|/|K| {m0['asym']:.2g})")
        names = list(m0["direct"]) + list(m0["krylov"])
        print(f"  {'N':>4} " + " ".join(f"{n:>22}" for n in names))
        for r in res:
            m = r["mats"][which]
            cells = []
            for n in names:
                if n in m["direct"]:
                    d = m["direct"][n]
                    t = d["factor"] + d["solve"]
                    cells.append(f"{t / r['t_ref']:6.3f} [{t:7.3f}]")
                else:
                    k = m["krylov"][n]
                    cells.append(f"{k['time'] / r['t_ref']:6.3f} [{k['time']:6.3f}] ({k['its']}{'' if k['ok'] else '!'})")
            print(f"  {r['N']:>4} " + " ".join(f"{c:>22}" for c in cells))
        print(f"  {'N':>4} PARDISO analysis (once per pattern) s; largest |x - x_splu-colamd|/|x|")
        for r in res:
            m = r["mats"][which]
            an = m["direct"].get("pardiso", {}).get("analysis", np.nan)
            dxs = {n: d["dx"] for n, d in m["direct"].items()}
            dxs.update({n: k["dx"] for n, k in m["krylov"].items()})
            print(f"  {r['N']:>4} {an:8.3f}  " + "  ".join(f"{n} {v:.1e}" for n, v in dxs.items()))

    print("\nOne Newton iteration's linear part (assembly + factor + solve, sliding tangent), ratio to (a)")
    for r in res:
        m = r["mats"]["slide"]
        old = r["t_old"] + m["direct"]["splu-colamd"]["factor"] + m["direct"]["splu-colamd"]["solve"]
        parts = [f"before issue 9 (old asm + splu-colamd) {old / r['t_ref']:.2f}"]
        for n, d in m["direct"].items():
            parts.append(f"{n} {(r['t_new'] + d['factor'] + d['solve']) / r['t_ref']:.2f}")
        for n, k in m["krylov"].items():
            parts.append(f"{n} {(r['t_new'] + k['time']) / r['t_ref']:.2f}")
        print(f"  N={r['N']:>3}: " + "; ".join(parts))
    for r in res:
        if "threads" in r:
            print(f"\nPARDISO factor + solve at N={r['N']} with MKL threads 1: {r['threads'][1]:.3f} s, "
                  f"2: {r['threads'][2]:.3f} s (ratio {r['threads'][1] / r['threads'][2]:.2f})")
    if have_pardiso:
        ic = import_cost()
        if ic is not None:
            print(f"import pypardiso (scipy already imported): {ic[0]:.3f} s; first PyPardisoSolver() "
                  f"(loads MKL): {ic[1]:.3f} s")

    print("\nNewton path: medium 2 subdivided 8x (32x32 elements), pure shear α = 0° to τ/σ0 = 0.4 in 5 steps")
    print(f"  {'option':>12} {'resolved':>15} {'iterations':>10} {'factors':>8} {'Krylov its':>10} "
          f"{'linear s':>9} {'|du-du_ref|':>11} {'slid':>6}")
    for p in newton_path(have_pardiso):
        print(f"  {p['name']:>12} {p['resolved']:>15} {p['its']:>10} {p['fact']:>8} {p['kits']:>10} "
              f"{p['t']:9.3f} {p['dx']:11.1e} {p['slip']:6.3f}")


if __name__ == "__main__":
    main()
