"""A run killed mid-path keeps what it computed: history.csv and the PVD
collection are readable up to the last completed step (issue 6, item 4)."""
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from child_process import default_sigint


SCENE = """
[medium]
name = "medium1"
[loading]
path = "cyclic-shear"
sigma0 = 1.0
alpha = 45
amplitudes = [0.3]
cycles = 200
steps_per_cycle = 16
[output]
vtu = true
every = 1
"""


def _wait_for_steps(p, hist, *also):
    """Wait (at most 120 s) until the running process p has written more than
    12 lines of history (and the files ``also``); fail if it ends first."""
    t0 = time.time()
    while time.time() - t0 < 120:
        if hist.exists() and all(f.exists() for f in also) and len(hist.read_text().splitlines()) > 12:
            return
        if p.poll() is not None:
            pytest.fail("the run ended before it could be interrupted")
        time.sleep(0.2)
    pytest.fail("no history written within 120 s")


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
def test_killed_run_leaves_readable_history_and_pvd(tmp_path):
    scene = tmp_path / "long.toml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "skfem_granular", "run", str(scene), "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    hist = out / "cyclic-shear_s1_a45_tc0.3" / "history.csv"
    pvd = hist.parent / "solution.pvd"
    try:
        _wait_for_steps(p, hist, pvd)
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == -signal.SIGKILL
    # history: every complete line parses; steps are 0, 1, 2, … without gaps
    # (0: the isotropic start); the file has no comment lines
    lines = hist.read_text().splitlines()
    assert lines[0].split(",")[0] == "step"
    body = lines[1:] if lines[-1].count(",") == lines[0].count(",") else lines[1:-1]
    rows = np.genfromtxt(body, delimiter=",")
    rows = np.atleast_2d(rows)
    assert rows.shape[0] >= 10 and np.all(np.isfinite(rows))
    np.testing.assert_array_equal(rows[:, 0], np.arange(rows.shape[0]))
    # the PVD index is valid XML and lists only VTU files that exist and read
    import meshio
    root = ET.parse(pvd).getroot()
    files = [d.get("file") for d in root.iter("DataSet")]
    assert len(files) >= 5
    for f in files:
        m = meshio.read(hist.parent / f)
        assert "sigma11_axes_compression" in m.cell_data
    # summary.json names the run that was interrupted
    import json
    s = json.loads((out / "summary.json").read_text())
    assert s.get("in_progress") == "cyclic-shear_s1_a45_tc0.3"


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
def test_ctrl_c_exits_130_with_what_was_kept(tmp_path):
    """Ctrl-C (SIGINT) during `run`: exit 130, no traceback, one line naming
    the step and the run it stopped in and what is left; history.csv holds
    at least that many steps and summary.json names the run in progress."""
    scene = tmp_path / "long.toml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "skfem_granular", "run", str(scene), "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         preexec_fn=default_sigint)
    hist = out / "cyclic-shear_s1_a45_tc0.3" / "history.csv"
    try:
        _wait_for_steps(p, hist)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "Traceback" not in err
    line = [ln for ln in err.splitlines() if ln.startswith("interrupted")]
    assert len(line) == 1 and "of cyclic-shear_s1_a45_tc0.3; kept: " in line[0], err
    step = int(line[0].split("after step ")[1].split()[0])
    assert step >= 10 and "history.csv" in line[0] and "summary.json" in line[0] and "solution.pvd" in line[0]
    rows = [ln for ln in hist.read_text().splitlines()[2:] if ln.count(",") == hist.read_text().splitlines()[1].count(",")]
    assert len(rows) >= step
    import json
    assert json.loads((out / "summary.json").read_text()).get("in_progress") == "cyclic-shear_s1_a45_tc0.3"
