"""Speed-up of a 20-run sweep on a 2-worker LocalCluster against the same runs
one after the other in this process.

    python benchmarks/sweep_speedup.py [--workers 2] [--cells 16] [--runs 20]

The runs: random media of cells × cells (rule "list"), seeds 0 … runs/2 − 1,
pure shear at constant mean stress σ0 = 1 kgf/cm² to failure at α = 0° and
45° (about 1–3 s each).  Sequential: ``run_scene`` on each expanded scene in
this process (imports warm).  Sweep: ``skfem_granular.sweep`` on a started
cluster (workers warmed at its start, as the sequential process is warmed by
one tiny run before its clock starts), and the same with the cluster start-up
included.  Both give the same numbers (checked).  Beside them, the ceiling the
machine offers: the same runs on as many plain processes (``concurrent.futures``
with "spawn", threads pinned as in the workers, no Dask) — what two cores
computing side by side give when nothing schedules, serialises or monitors.
The sweep's efficiency is its speed-up over the ceiling's.  The target
is a speed-up >= 1.7 on 2 workers; the machine may be shared, so the load
average and the CPU each side obtained (process CPU time over wall time) are
printed beside the times: on a machine shared with other jobs the speed-up is
roughly (cores the sweep obtained) / (cores the sequential run obtained).
"""
import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from skfem_granular.app.run import run_scene
from skfem_granular.app.sweep import _WARM_UP_SCENE, _pinned_env, expand, local_cluster, sweep


def _pool_init():
    run_scene(_WARM_UP_SCENE)


def _pool_run(scene):
    c0 = time.process_time()
    ratio = run_scene(scene)[0]["runs"][0]["failure"]["ratio"]
    return ratio, time.process_time() - c0


def plain_processes(runs, workers):
    """The runs on ``workers`` plain spawned processes (warmed first), one
    run per task; returns (wall s of the runs, CPU s per run, ratios)."""
    # the sweep workers' pinned threads, inherited by the spawned processes
    with _pinned_env(), ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                                            initializer=_pool_init) as ex:
        list(ex.map(time.sleep, [1.0] * workers))   # every process started (and warmed) first
        t0 = time.perf_counter()
        out = list(ex.map(_pool_run, [r.scene for r in runs]))
        t = time.perf_counter() - t0
    return t, sum(c for _, c in out) / len(out), [x for x, _ in out]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cells", type=int, default=16)
    ap.add_argument("--runs", type=int, default=20)
    a = ap.parse_args(argv)
    scene = {"medium": {"name": "random", "cells": [a.cells, a.cells], "rule": "list",
                        "seed": list(range(a.runs // 2))},
             "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": [0.0, 45.0]},
             "output": {"plots": False}}
    runs = expand(scene)
    print(f"{len(runs)} runs: random {a.cells}x{a.cells} media, pure shear to failure; "
          f"load average before {os.getloadavg()[0]:.2f}")
    tw = time.perf_counter()
    run_scene(_WARM_UP_SCENE)                    # the warm-up the workers do at cluster start
    t_warm = time.perf_counter() - tw
    t0, c0 = time.perf_counter(), time.process_time()
    seq = [run_scene(r.scene)[0]["runs"][0]["failure"]["ratio"] for r in runs]
    t_seq, c_seq = time.perf_counter() - t0, time.process_time() - c0
    print(f"sequential in this process: {t_seq:7.2f} s ({t_seq / len(runs):.2f} s per run; CPU {c_seq:.2f} s = "
          f"{c_seq / t_seq:.2f} cores; its warm-up {t_warm:.2f} s before)")
    t_pool, c_pool, pool = plain_processes(runs, a.workers)
    print(f"ceiling, {a.workers} plain processes: {t_pool:7.2f} s   speed-up {t_seq / t_pool:.2f}x   "
          f"(CPU per run {c_pool:.2f} s; tau_f identical: {pool == seq})")
    t0 = time.perf_counter()
    with local_cluster(a.workers) as client:
        t_start = time.perf_counter() - t0
        t1 = time.perf_counter()
        df = sweep(scene, client=client, progress=False)
        t_sweep = time.perf_counter() - t1
    t_all = time.perf_counter() - t0
    assert (df["status"] == "ok").all(), df["error"].dropna().tolist()
    same = df["failure.ratio"].tolist() == seq
    print(f"sweep on {a.workers} workers (cluster started): {t_sweep:7.2f} s   speed-up {t_seq / t_sweep:.2f}x   "
          f"= {t_pool / t_sweep:.0%} of the ceiling")
    print(f"sweep including the cluster start ({t_start:.2f} s) and stop: {t_all:7.2f} s   "
          f"speed-up {(t_seq + t_warm) / t_all:.2f}x (against the sequential run with its warm-up)")
    busy = df["task_wall_s"].sum() / (a.workers * t_sweep)
    cpu = df["task_cpu_s"].sum()
    print(f"CPU obtained: sequential {c_seq / t_seq:.2f} cores, sweep {cpu / t_sweep:.2f} cores "
          f"(of {a.workers} on an idle machine); workers busy {busy:.0%} of the sweep; "
          f"CPU per run {c_seq / len(runs):.2f} s sequential, {cpu / len(df):.2f} s in the workers")
    print(f"tau_f/sigma0 identical to the sequential runs: {same}; load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
