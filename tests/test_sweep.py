"""Parameter sweeps on Dask (skfem_granular.sweep): the expansion and its keys,
bad input rejected before any task, numbers identical to sequential
run_scene, resume, a killed worker, an erroring run, an interrupted sweep,
the CLI, and a script without a main guard.

Runs use random 2 × 2 media (about 1 s each); one LocalCluster of 2 workers
serves the module.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from functools import partial
from pathlib import Path

import pytest

from child_process import default_sigint


pd = pytest.importorskip("pandas")
pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
import cloudpickle  # noqa: E402  (a dependency of distributed)

import skfem_granular  # noqa: E402
from skfem_granular.app.run import run_scene  # noqa: E402
from skfem_granular.app.sweep import (COLUMNS, CSV, TABLE, SweepError, expand, local_cluster,  # noqa: E402
                                      read_results, sweep)

ROOT = Path(__file__).resolve().parents[1]
# the runners below travel to the workers by value (the workers need not import this file)
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def tiny(seeds=(0, 1), alphas=(0.0, 45.0), **medium):
    return {"medium": {"name": "random", "cells": [2, 2], "rule": "list", "seed": list(seeds), **medium},
            "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": list(alphas)},
            "output": {"plots": False}}


@pytest.fixture(scope="module")
def client():
    with local_cluster(2) as c:
        yield c


# --------------------------------------------------------------------------
# runners that count, fail or kill (executed on the workers)

def counting_runner(log_dir, scene, out=None):
    Path(log_dir, uuid.uuid4().hex).write_text(json.dumps(scene["medium"]))
    return run_scene(scene, out=out)


def failing_runner(bad_seed, scene, out=None):
    if scene["medium"]["seed"] == bad_seed:
        raise RuntimeError(f"boom at seed {bad_seed}")
    return run_scene(scene, out=out)


def killing_runner(marker, kill_seed, scene, out=None):
    """Kill this worker process the first time the run with kill_seed starts."""
    if scene["medium"]["seed"] == kill_seed and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return run_scene(scene, out=out)


def executions(log_dir):
    return len(list(Path(log_dir).iterdir()))


def _env():
    """Subprocesses import this checkout of skfem_granular."""
    return {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


# --------------------------------------------------------------------------
# expansion (no cluster)

def test_expansion_is_the_product_and_keys_are_unique():
    sc = tiny(seeds=(3, 1, 1), alphas=(0, 45, 90))
    sc["medium"]["cells"] = [[2, 2], [2, 3]]
    sc["material"] = {"friction": [0.3, 0.5]}
    runs = expand(sc)
    assert len(runs) == 2 * 3 * 2 * 3
    # outer to inner: cells, seed, friction, alpha
    assert [json.loads(r.params["medium.cells"]) for r in runs[:18]] == [[2, 2]] * 18
    assert [r.params["medium.seed"] for r in runs[:6]] == [3] * 6
    assert [r.params["loading.alpha"] for r in runs[:3]] == [0.0, 45.0, 90.0]
    assert [r.params["material.friction"] for r in runs[:6]] == [0.3] * 3 + [0.5] * 3
    # the repeated seed gives identical runs: same hash, distinct keys
    keys = [r.key for r in runs]
    assert len(set(keys)) == len(keys)
    dup = [r for r in runs if r.params["medium.seed"] == 1]
    assert len(dup) == 2 * 2 * 2 * 3
    by_hash = {}
    for r in dup:
        by_hash.setdefault(r.hash, []).append(r.occurrence)
    assert all(sorted(v) == [0, 1] for v in by_hash.values())
    # every run is one plain scene with one run in it
    for r in runs:
        assert isinstance(r.scene["medium"]["seed"], int)
        assert len(skfem_granular.scene.load_scene(r.scene).runs()) == 1


def test_key_is_the_normalised_parameters():
    a = expand(tiny(seeds=[2], alphas=[0]))[0]
    b = expand({**tiny(seeds=[2], alphas=[0.0]), "title": "other title",
                "contact": {"law": "yield-cone"}, "output": {"plots": True, "dir": "x"}})[0]
    b2 = tiny(seeds=[2], alphas=[0.0])
    b2["medium"]["subdivide"] = 1                         # the default, spelled out
    assert a.key == b.key == expand(b2)[0].key
    c = tiny(seeds=[2], alphas=[0.0])
    c["material"] = {"nu": 0.2}
    assert expand(c)[0].hash != a.hash


def test_cyclic_amplitudes_are_swept_one_per_run():
    sc = {"medium": {"name": "medium2"},
          "loading": {"path": "cyclic-shear", "sigma0": 1.0, "alpha": 0.0, "amplitudes": [0.1, 0.2, 0.3]}}
    runs = expand(sc)
    assert [r.scene["loading"]["amplitudes"] for r in runs] == [[0.1], [0.2], [0.3]]


class _NoTasks:
    """A client that fails the test if anything is submitted."""

    def submit(self, *a, **k):
        raise AssertionError("a task was submitted")


@pytest.mark.parametrize("change,key", [
    (lambda s: s["medium"].update(seed=[]), "medium.seed"),
    (lambda s: s["loading"].update(alpha=[]), "loading.alpha"),
    (lambda s: s["medium"].update(colour=[1, 2]), "medium.colour"),
    (lambda s: s.update(extra={"a": 1}), "extra"),
    (lambda s: s["medium"].update(subdivide=[1, 2]), "medium.subdivide"),
    (lambda s: s["medium"].update(cells=[[2, 2], 3]), "medium.cells"),
    (lambda s: s["material"].update(nu=[0.2, 0.7]), "material.nu"),          # second value out of range
    (lambda s: s["medium"].update(name=["medium1", "random"]), "medium.cells"),  # a bad combination
    (lambda s: s["loading"].update(sigma0=[1.0, -1.0]), "loading.sigma0"),
])
def test_bad_sweep_input_errors_before_any_task(change, key, tmp_path):
    sc = tiny()
    sc["material"] = {}
    change(sc)
    with pytest.raises(SweepError, match=key.replace(".", r"\.")):
        sweep(sc, client=_NoTasks(), out=tmp_path, progress=False)
    assert not any(tmp_path.iterdir())


def test_named_media_have_the_medium_columns():
    """medium.cells (from the medium file), medium.seed, ... in every run's
    parameters; not part of the key."""
    named = expand({"medium": {"name": "medium1"}, "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0}})
    rnd = expand(tiny(seeds=[0], alphas=[0.0]))
    for r in named + rnd:
        assert {"medium.cells", "medium.seed", "medium.rule", "medium.angles"} <= set(r.params)
    assert named[0].params["medium.cells"] == "[4, 4]" and named[0].params["medium.seed"] is None
    assert rnd[0].params["medium.cells"] == "[2, 2]" and rnd[0].params["medium.seed"] == 0
    assert named[0].key == expand({"medium": {"name": "medium1"}, "loading": {
        "path": "pure-shear", "sigma0": 1.0, "alpha": 0.0}})[0].key


@pytest.mark.parametrize("address", ["notanaddress", "tcp://nohost:1"])
def test_bad_scheduler_address_is_a_sweep_error_and_leaves_nothing(address, tmp_path):
    out = tmp_path / "o"
    t0 = time.time()
    with pytest.raises(SweepError, match=f"cannot connect to the Dask scheduler at '{address}'") as e:
        sweep(tiny(), client=address, out=out, progress=False, connect_timeout=1)
    assert "\n" not in str(e.value) and time.time() - t0 < 30
    assert not out.exists()


def test_cli_bad_scheduler_exits_2_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text('[medium]\nname = "random"\ncells = [2, 2]\nseed = [0, 1]\n')
    p = subprocess.run([sys.executable, "-m", "skfem_granular", "sweep", str(scene), "--out",
                        str(tmp_path / "o"), "--scheduler", "notanaddress"],
                       capture_output=True, text=True, env=_env(), cwd=tmp_path, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    err = [ln for ln in p.stderr.splitlines() if "error" in ln]
    assert len(err) == 1 and "cannot connect to the Dask scheduler at 'notanaddress'" in err[0], p.stderr
    assert not (tmp_path / "o").exists()
    # an address that does not answer: the same, after the (short) connect timeout
    from skfem_granular.app import sweep as sweep_module
    from skfem_granular.app.cli import main
    monkeypatch.setattr(sweep_module, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(SystemExit) as ex:
        main(["sweep", str(scene), "--out", str(tmp_path / "o2"), "--scheduler", "tcp://nohost:1"])
    assert ex.value.code == 2
    assert "cannot connect to the Dask scheduler at 'tcp://nohost:1'" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()


def test_cli_bad_sweep_input_exits_2(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[medium]\nname = "random"\ncells = [2, 2]\nseed = []\n')
    p = subprocess.run([sys.executable, "-m", "skfem_granular", "sweep", str(scene), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, env=_env(), cwd=tmp_path)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "medium.seed is an empty list" in p.stderr
    assert not (tmp_path / "o" / TABLE).exists()


# --------------------------------------------------------------------------
# on the cluster

def test_numbers_identical_to_sequential_runs(client, tmp_path):
    sc = tiny()
    df = sweep(sc, client=client, out=tmp_path, progress=False)
    runs = expand(sc)
    assert list(df["key"]) == [r.key for r in runs] and (df["status"] == "ok").all()
    for r, (_, row) in zip(runs, df.iterrows()):
        summary, hists = run_scene(r.scene)
        e = summary["runs"][0]
        # same code, same inputs, one BLAS thread or many: bit-identical results
        assert row["failure.ratio"] == e["failure"]["ratio"]
        assert row["failure.gamma"] == e["failure"]["gamma"]
        assert row["G_max"] == e["G_max"]
        assert row["steps"] == e["steps"] and row["newton_iterations"] == e["newton_iterations"]
        assert row["failed_iterations"] == e["failed_iterations"] and "failed_solves" not in row
        assert row["max_residual"] == e["max_residual"]
        assert row["medium.seed"] == r.scene["medium"]["seed"]
        assert row["loading.alpha"] == r.scene["loading"]["alpha"]
        # the run's own files, as `run` writes them
        hist = pd.read_csv(Path(row["dir"]) / "history.csv")
        assert hist["step"].tolist() == list(range(e["steps"] + 1))      # step 0: the isotropic start
        assert hist["gamma"].tolist()[1:] == pytest.approx(hists[e["label"]]["gamma"].tolist(), rel=1e-15)
        assert (tmp_path / "runs" / row["key"] / "summary.json").exists()
    # the table on disk is the returned one (parquet and csv)
    disk = read_results(tmp_path)
    assert list(disk["key"]) == list(df["key"])
    assert disk["failure.ratio"].tolist() == df["failure.ratio"].tolist()
    csv = pd.read_csv(tmp_path / CSV)
    assert list(csv["key"]) == list(df["key"])
    assert csv["failure.ratio"].tolist() == pytest.approx(df["failure.ratio"].tolist(), rel=1e-15)


def test_resume_recomputes_nothing(client, tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    out = tmp_path / "out"
    runner = partial(counting_runner, str(log))
    first = sweep(tiny(seeds=(0, 0)), client=client, out=out, runner=runner, progress=False)
    assert executions(log) == 4 and len(first) == 4 and first["key"].is_unique
    again = sweep(tiny(seeds=(0, 0)), client=client, out=out, runner=runner, progress=False)
    assert executions(log) == 4                      # nothing recomputed
    pd.testing.assert_frame_equal(again.reset_index(drop=True), first.reset_index(drop=True),
                                  check_dtype=False)
    # one more seed: only its two runs are computed; the table keeps every row once
    more = sweep(tiny(seeds=(0, 0, 5)), client=client, out=out, runner=runner, progress=False)
    assert executions(log) == 6 and len(more) == 6
    assert read_results(out)["key"].is_unique and len(read_results(out)) == 6


def test_erroring_run_becomes_a_row_and_reruns(client, tmp_path):
    df = sweep(tiny(), client=client, out=tmp_path, runner=partial(failing_runner, 1), progress=False)
    assert len(df) == 4
    bad = df[df["medium.seed"] == 1]
    assert (bad["status"] == "error").all()
    assert all(m == "RuntimeError: boom at seed 1" for m in bad["error"])
    assert (df[df["medium.seed"] == 0]["status"] == "ok").all()
    assert read_results(tmp_path)["status"].tolist() == df["status"].tolist()
    # error rows are not "finished": a rerun computes them (and only them)
    log = tmp_path / "log"
    log.mkdir()
    df2 = sweep(tiny(), client=client, out=tmp_path, runner=partial(counting_runner, str(log)), progress=False)
    assert executions(log) == 2 and (df2["status"] == "ok").all()


def test_stopped_run_is_stopped_with_its_reason_and_kept(client, tmp_path):
    """A run that ends before its last target is "stopped", with the
    message as its reason, in the table and in its summary.json; a rerun
    keeps it (the same inputs stop the same way)."""
    sc = tiny(seeds=(0, 0), alphas=(0.0,))
    sc["loading"].update(to_failure=False, targets=[0.3, 0.9])    # fails near τ/σ0 = 0.45
    ok = tiny(seeds=(0,), alphas=(0.0,))
    ok["loading"].update(to_failure=False, targets=[0.1])
    log = tmp_path / "log"
    log.mkdir()
    out = tmp_path / "out"
    df = sweep(sc, client=client, out=out, runner=partial(counting_runner, str(log)), progress=False)
    assert executions(log) == 2 and (df["status"] == "stopped").all()
    assert all(r.startswith("step below min_step at λ = ") for r in df["reason"])
    assert df["error"].isna().all() and df["traceback"].isna().all()
    assert df["failure.tau"].isna().all()                   # no failure record: the columns are there, empty
    disk = read_results(out)
    assert disk["status"].tolist() == ["stopped"] * 2 and disk["reason"].tolist() == df["reason"].tolist()
    s = json.loads((out / "runs" / df["key"][0] / "summary.json").read_text())["runs"][0]
    assert (s["status"], s["reason"]) == ("stopped", df["reason"][0])
    sweep(sc, client=client, out=out, runner=partial(counting_runner, str(log)), progress=False)
    assert executions(log) == 2                             # stopped rows are finished: not rerun
    df_ok = sweep(ok, client=client, progress=False)
    assert df_ok["status"].tolist() == ["ok"] and df_ok["reason"].isna().all()


def test_column_set_is_the_same_whatever_happened(client, tmp_path):
    sc = tiny(seeds=(0, 1), alphas=(0.0,))
    ok = sweep(sc, client=client, out=tmp_path / "ok", progress=False)
    bad = sweep(sc, client=client, out=tmp_path / "bad", runner=partial(failing_runner, 1), progress=False)
    assert (ok["status"] == "ok").all() and bad["status"].tolist() == ["ok", "error"]
    assert set(COLUMNS) <= set(ok.columns)
    assert set(ok.columns) == set(bad.columns)
    assert set(read_results(tmp_path / "ok").columns) == set(read_results(tmp_path / "bad").columns)
    assert list(pd.read_csv(tmp_path / "ok" / CSV).columns) == list(ok.columns)
    # only errors: still every column of COLUMNS
    worse = sweep(tiny(seeds=(1,), alphas=(0.0,)), client=client, runner=partial(failing_runner, 1), progress=False)
    assert set(COLUMNS) <= set(worse.columns)


def test_relative_out_is_resolved_on_the_client(client, tmp_path, monkeypatch):
    """The workers run in another directory; a relative out still lands
    where the caller is (the tasks carry the absolute path)."""
    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    before = client.run(os.getcwd)
    client.run(os.chdir, str(there))
    try:
        assert set(client.run(os.getcwd).values()) == {str(there)}
        monkeypatch.chdir(here)
        df = sweep(tiny(seeds=(0,), alphas=(0.0, 45.0)), client=client, out="rel", progress=False)
    finally:
        for w, d in before.items():
            client.run(os.chdir, d, workers=[w])
    assert (df["status"] == "ok").all()
    assert not any(there.iterdir())                         # nothing written in the workers' directory
    for d, key in zip(df["dir"], df["key"]):
        assert Path(d).is_absolute() and Path(d).parent == here / "rel" / "runs" / key
        assert (Path(d) / "history.csv").exists()
    assert (here / "rel" / TABLE).exists()


def test_killed_worker_every_row_exactly_once(client, tmp_path):
    marker, kill_seed = tmp_path / "killed", 1
    df = sweep(tiny(seeds=(0, 1, 2)), client=client, out=tmp_path / "out",
               runner=partial(killing_runner, str(marker), kill_seed), progress=False)
    assert marker.exists()                              # a worker did die
    killed_pid = marker.read_text()
    assert len(df) == 6 and df["key"].is_unique and (df["status"] == "ok").all()
    # the killed run ran elsewhere: every run of the kill seed started after the kill (the first
    # start of one kills its worker), while runs of other seeds may have finished on that worker before
    killed_seed = df[df["medium.seed"] == kill_seed]
    assert len(killed_seed) == 2
    assert all(not w.endswith(":" + killed_pid) for w in killed_seed["worker"])
    disk = read_results(tmp_path / "out")
    assert sorted(disk["key"]) == sorted(df["key"])
    # the cluster heals: both workers back for the tests that follow
    deadline = time.time() + 60
    while len(client.scheduler_info()["workers"]) < 2 and time.time() < deadline:
        time.sleep(0.5)
    assert len(client.scheduler_info()["workers"]) == 2


def test_workers_have_one_blas_thread(client):
    envs = client.run(lambda: {k: os.environ.get(k) for k in
                               ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")})
    assert len(envs) == 2
    for env in envs.values():
        assert set(env.values()) == {"1"}


def test_workers_keep_glibc_malloc_defaults(client):
    """Dask's MALLOC_TRIM_THRESHOLD_ (which makes every large array a fresh,
    page-faulted mmap) is not set in the local cluster's workers, unless the
    caller's own environment sets it."""
    if "MALLOC_TRIM_THRESHOLD_" in os.environ:
        pytest.skip("MALLOC_TRIM_THRESHOLD_ is set in this environment (the workers inherit it)")
    envs = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert len(envs) == 2 and set(envs.values()) == {None}


def test_workers_run_without_the_profiler_and_warm(client):
    """The local cluster's workers carry WORKER_CONFIG (the profiler that
    samples the task thread under the GIL is off) and did the warm-up run
    (the compiled kernel is loaded before the first task)."""
    from skfem_granular.app.sweep import WORKER_CONFIG

    def probe():
        import sys

        import dask
        kernel = sys.modules.get("skfem_granular.contact.kernel")
        return ({k: dask.config.get(k) for k in WORKER_CONFIG},
                kernel is not None and len(kernel.series_shear.signatures) > 0)

    got = client.run(probe)
    assert len(got) == 2
    for cfg, warm in got.values():
        assert cfg == WORKER_CONFIG
        assert cfg["distributed.worker.profile.enabled"] is False
        assert warm


def start_recording_runner(scene, out=None):
    t = time.time()
    summary, hist = run_scene(scene, out=out)
    summary["runs"][0]["t_start"] = t
    return summary, hist


def test_largest_meshes_run_first(tmp_path):
    """Tasks carry their FE element count as priority: on one worker the runs
    start in decreasing mesh size, whatever the expansion order."""
    scene = tiny(seeds=(0,), alphas=(0.0,))
    scene["medium"]["cells"] = [[2, 2], [4, 4], [3, 3], [2, 3]]
    runs = expand(scene)
    assert [r.elements for r in runs] == [4, 16, 9, 6]
    with local_cluster(1) as c:
        df = sweep(scene, client=c, progress=False, runner=start_recording_runner)
    assert (df["status"] == "ok").all()
    order = df.sort_values("t_start")["medium.cells"].tolist()
    assert order == ["[4, 4]", "[3, 3]", "[2, 3]", "[2, 2]"]


def test_cli_sweep_on_a_running_scheduler(client, tmp_path, capsys):
    from skfem_granular.app.cli import main
    scene = tmp_path / "s.toml"
    scene.write_text(textwrap.dedent("""
        [medium]
        name = "random"
        cells = [[2, 2]]
        seed = [4, 5]
        rule = "list"
        [loading]
        path = "pure-shear"
        sigma0 = 1.0
        alpha = 22.5
        [output]
        plots = false
    """))
    addr = client.scheduler.address
    assert main(["sweep", str(scene), "--out", str(tmp_path / "o"), "--scheduler", addr]) == 0
    out = capsys.readouterr().out
    assert "2 runs: 2 ok, 0 stopped, 0 errors" in out
    assert len(pd.read_csv(tmp_path / "o" / CSV)) == 2
    with pytest.raises(SystemExit) as e:
        main(["sweep", str(scene), "--scheduler", addr, "--workers", "2"])
    assert e.value.code == 2


# --------------------------------------------------------------------------
# in a subprocess: no main guard, an interrupted sweep


def test_script_without_main_guard(tmp_path):
    script = tmp_path / "plain.py"
    script.write_text(textwrap.dedent(f"""
        import os
        import skfem_granular
        print("START", flush=True)
        scene = {{"medium": {{"name": "random", "cells": [2, 2], "rule": "list", "seed": [0, 1]}},
                  "loading": {{"path": "pure-shear", "sigma0": 1.0, "alpha": 0.0}}, "output": {{"plots": False}}}}
        omp = os.environ.get("OMP_NUM_THREADS")
        df = skfem_granular.sweep(scene, workers=2, out={str(tmp_path / 'o')!r}, progress=False)
        print("ROWS", len(df), sorted(df["status"]), os.path.basename(__file__),
              os.environ.get("OMP_NUM_THREADS") == omp, flush=True)
    """))
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=240,
                       env=_env(), cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    # the script ran once (workers did not re-import it), __file__ and the environment restored
    assert p.stdout.count("START") == 1
    assert "ROWS 2 ['ok', 'ok'] plain.py True" in p.stdout
    assert "bootstrapping phase" not in p.stderr


def test_interrupted_sweep_leaves_a_table_and_resumes(client, tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(textwrap.dedent("""
        [medium]
        name = "random"
        cells = [2, 2]
        rule = "list"
        seed = [0, 1, 2, 3]
        [loading]
        path = "pure-shear"
        sigma0 = 1.0
        alpha = [0.0, 45.0]
        [output]
        plots = false
    """))
    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, "-m", "skfem_granular", "sweep", str(scene), "--out", str(out),
                          "--workers", "1"], env=_env(), cwd=tmp_path, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=default_sigint)
    try:
        deadline = time.time() + 180
        while not (out / TABLE).exists() and time.time() < deadline and p.poll() is None:
            time.sleep(0.2)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err[-3000:]
    part = read_results(out)                         # readable, what finished
    assert 1 <= len(part) < 8 and (part["status"] == "ok").all()
    df = sweep(scene, client=client, out=out, progress=False)
    assert len(df) == 8 and df["key"].is_unique and (df["status"] == "ok").all()
    kept = df.set_index("key").loc[part["key"], "started"]
    assert kept.tolist() == part["started"].tolist()   # the finished ones were not rerun
