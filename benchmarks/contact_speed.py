"""Speed of the yield-cone contact drives on the compiled plane kernel
(skfem_granular.contact.kernel_plane) against the numpy law, in one run.

1. One 161-point force path through ``follow_force_path`` (N = 1.61 kgf
   constant, T cycling to ±0.8 fN along a direction turned by 30°, four
   cycles; 20 substeps per leg, the default): first call (compile or load of
   the numba cache) reported separately, then the warm median; the numpy law
   on the same path.  Target: ≤ 50 ms warm.
2. ``force_step`` updates per second at 10^5 contacts on random plane legs
   (one substep per leg, after 10 legs of history; one thread).  Target
   ≥ 10^6 /s/core.  The numpy law on the same legs.
3. ``skfem-granular contact`` as a whole process, warm (second run), and how
   much of it the figure (matplotlib) and the mdr law take.  Target ≤ 2 s.

Run:  OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/contact_speed.py
Timings on a shared machine are noisy: the ratios measured back to back in
this one process are the reliable figures.  Units: kgf, cm.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

os.environ.setdefault("SKFEM_GRANULAR_THREADS", "1")

from skfem_granular import QUARTZ_1964  # noqa: E402
from skfem_granular.contact.drives import follow_force_path  # noqa: E402
from skfem_granular.contact.yield_cone import YieldConeLaw  # noqa: E402
from skfem_granular.figures import contact as fig_contact  # noqa: E402


def _median_time(fn, reps):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def force_path_case(reps=7):
    f = QUARTZ_1964.friction
    N0 = 1.61
    k = np.arange(161)
    amp = 0.8 * f * N0 * np.sin(2 * np.pi * k / 40)
    e = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    N = np.full(161, N0)
    T = amp[:, None] * e[None, :]
    t0 = time.perf_counter()
    rk = follow_force_path(N, T)                       # compiles or loads the cache
    first = time.perf_counter() - t0
    warm = _median_time(lambda: follow_force_path(N, T), reps)
    t_np = _median_time(lambda: follow_force_path(N, T, backend="numpy"), 2)
    rn = follow_force_path(N, T, backend="numpy")
    dev = np.max(np.abs(rk.tangential - rn.tangential)) / np.max(np.abs(rn.tangential))
    return dict(first=first, warm=warm, numpy=t_np, dev=dev)


def _random_legs(rng, n, N, T, f):
    N = np.clip(N + rng.normal(0, 0.1, n), 0.3, 3.0)
    T = T + rng.normal(0, 0.2, (n, 2))
    r = np.linalg.norm(T, axis=1)
    T = T * np.minimum(1.0, 0.9 * f * N / np.maximum(r, 1e-300))[:, None]
    return N, T


def updates_case(n=100_000, reps=5):
    law = YieldConeLaw(material=QUARTZ_1964, substeps=1)
    ref = YieldConeLaw(material=QUARTZ_1964, substeps=1, backend="numpy")
    f = law.f
    rng = np.random.default_rng(0)
    s = law.initial_state(n, 1.0)
    N = np.full(n, 1.0)
    T = np.zeros((n, 2))
    for _ in range(10):                                # some history
        N, T = _random_legs(rng, n, N, T, f)
        s = law.force_step(s, N, T)
    sn = s.copy()
    N1, T1 = _random_legs(rng, n, N, T, f)
    t_k = _median_time(lambda: law.force_step(s, N1, T1), reps)
    t_n = _median_time(lambda: ref.force_step(sn, N1, T1), 2)
    dk = law.force_step(s, N1, T1).delta
    dn = ref.force_step(sn, N1, T1).delta
    # the line kernel (FE element) on legs of the same statistics along x
    ls = law.line_state(n, 1.0)
    NL = np.full(n, 1.0)
    TL = np.zeros((n, 2))
    for _ in range(10):
        NL, TL = _random_legs(rng, n, NL, TL * np.array([1.0, 0.0]), f)
        ls, _ = law.line_force_step(ls, NL, TL[:, 0])
    NL1, TL1 = _random_legs(rng, n, NL, TL * np.array([1.0, 0.0]), f)
    t_l = _median_time(lambda: law.line_force_step(ls, NL1, TL1[:, 0]), reps)
    return dict(kernel=n / t_k, numpy=n / t_n, line=n / t_l, groups=float(s.ng.mean()),
                dev=float(np.max(np.abs(dk - dn)) / np.max(np.abs(dn))))


def cli_case():
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "skfem_granular", "contact", "--out", out]
        env = dict(os.environ)
        ts = []
        for _ in range(2):                             # the first may compile or warm the disk cache
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
            ts.append(time.perf_counter() - t0)
    # in process: the share of the path followers (per law) in the figure
    spent = {}
    orig = fig_contact.follow_force_path

    def timed(*a, **kw):
        t0 = time.perf_counter()
        r = orig(*a, **kw)
        law = kw.get("law", "yield-cone")
        spent[law] = spent.get(law, 0.0) + time.perf_counter() - t0
        return r

    fig_contact.follow_force_path = timed
    try:
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            fig_contact.verification_figure(os.path.join(out, "c.png"), law_options={"springs": 1000})
            total = time.perf_counter() - t0
    finally:
        fig_contact.follow_force_path = orig
    return dict(first=ts[0], warm=ts[1], in_process=total, paths=spent)


def main():
    print("yield-cone contact drives: compiled plane kernel against the numpy law "
          f"(threads: SKFEM_GRANULAR_THREADS={os.environ['SKFEM_GRANULAR_THREADS']})")
    p = force_path_case()
    print(f"1. 161-point force path (N = 1.61 kgf, T to ±0.8 fN, 20 substeps/leg) through follow_force_path:")
    print(f"   first call (compile or cache load) {p['first']:.2f} s; warm {1e3 * p['warm']:.1f} ms "
          f"(target ≤ 50 ms); numpy {1e3 * p['numpy']:.0f} ms; numpy/kernel = {p['numpy'] / p['warm']:.0f}×; "
          f"max |Δδ|/max|δ| = {p['dev']:.1e}")
    u = updates_case()
    print(f"2. force_step at 10^5 contacts, random plane legs, 1 substep, one thread "
          f"(mean groups {u['groups']:.1f}):")
    print(f"   kernel {u['kernel']:.3g} updates/s (target ≥ 1e6); numpy {u['numpy']:.3g} /s; "
          f"kernel/numpy = {u['kernel'] / u['numpy']:.0f}×; max |Δδ|/max|δ| = {u['dev']:.1e}")
    print(f"   the line kernel (T on one line, the FE element's) on like legs: {u['line']:.3g} /s; "
          f"plane/line = {u['kernel'] / u['line']:.2f}")
    c = cli_case()
    paths = ", ".join(f"{k} {v:.2f} s" for k, v in sorted(c["paths"].items()))
    print(f"3. skfem-granular contact, whole process: first {c['first']:.2f} s, warm {c['warm']:.2f} s "
          f"(target ≤ 2 s)")
    print(f"   in process: verification_figure {c['in_process']:.2f} s, of which path following {paths}; "
          f"the rest (closed forms, matplotlib) {c['in_process'] - sum(c['paths'].values()):.2f} s")


if __name__ == "__main__":
    main()
