"""The chapter notebooks: ``notebooks/NN_*.py`` (jupytext percent scripts)
are turned into notebooks with jupytext, executed top to bottom (default
resolution) and the key numbers each one records (``results.json``, through
``nbhelpers.record``, notebooks/nbhelpers.py) are asserted against the statements of
its text: the "agrees / differs" verdicts it prints beside the report's
numbers.  The .ipynb files are not kept in git (they are built from the
scripts: ``jupytext --to ipynb notebooks/NN_*.py``), so nothing can drift.

Needs jupytext, nbclient and ipykernel (the ``test`` extra); skipped with the
reason otherwise.  ``SKFEM_GRANULAR_FULL=1`` in the environment makes the
notebooks run at the report's full resolution (much slower); the checks
below hold at both resolutions unless marked.
"""
from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from pathlib import Path

import pytest

NB_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("[0-9][0-9]_*.py"))
CELL_TIMEOUT = 600  # s
FULL = os.environ.get("SKFEM_GRANULAR_FULL", "0").strip() == "1"


def test_notebooks_are_scripts_with_their_own_tag():
    assert len(NOTEBOOKS) >= 5, f"expected the chapter notebooks in {NB_DIR}, found {NOTEBOOKS}"
    for p in NOTEBOOKS:
        text = p.read_text(encoding="utf-8")
        assert "format_name: percent" in text and "# %%" in text, f"{p.name}: not a jupytext percent script"
        # the output directory (and results.json) is named after the file
        assert re.search(rf'setup\("{re.escape(p.stem)}"\)', text), f"{p.name}: setup() tag is not {p.stem!r}"
        assert "finish()" in text


def _execute(path, tmp_path, monkeypatch):
    jupytext = pytest.importorskip("jupytext", reason="jupytext builds the notebooks from the scripts (test extra)")
    nbclient = pytest.importorskip("nbclient", reason="nbclient is needed to run the notebooks (test extra)")
    pytest.importorskip("ipykernel", reason="ipykernel is needed to run the notebooks (test extra)")
    out = tmp_path / "figures"
    # figures and results.json into the test's temporary directory; the kernel
    # inherits the environment (and imports this checkout's package)
    monkeypatch.setenv("SKFEM_GRANULAR_NB_OUT", str(out))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # this checkout's package and the notebooks' helpers (notebooks/nbhelpers.py)
    root = os.pathsep.join([str(NB_DIR.parent), str(NB_DIR)])
    monkeypatch.setenv("PYTHONPATH", root + os.pathsep + os.environ.get("PYTHONPATH", "") if
                       os.environ.get("PYTHONPATH") else root)
    nb = jupytext.read(str(path))
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    t0 = time.perf_counter()
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as exc:   # names the cell and the traceback
        pytest.fail(f"{path.name}: a cell raised:\n{exc}")
    errors = [(i, o.get("ename"), o.get("evalue")) for i, c in enumerate(nb.cells) if c.cell_type == "code"
              for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors, f"{path.name}: cells with errors {errors}"
    print(f"{path.name}: executed in {time.perf_counter() - t0:.1f} s (python {sys.version.split()[0]}, "
          f"SKFEM_GRANULAR_FULL={os.environ.get('SKFEM_GRANULAR_FULL', '0')})")
    res = json.loads((out / path.stem / "results.json").read_text(encoding="utf-8"))
    assert res.get("full") is FULL, "the notebook did not reach finish()"
    return res


# ------------------------------------------------------------------ checks
def check_01(r):
    # Both laws on the constant-N reference curves of Figs. 17-22.  mdr's
    # discretisation error is ∝ 1/springs² (4e-7 at 1000 springs on a Masing
    # loop, docs/accuracy.md), yield-cone is exact there: 1e-5 is 25x that and
    # far inside the printed verdict's 0.1 %.
    assert r["dev_closed"] < 1e-5
    # yield-cone vs mdr where N falls during slip: yield-cone's first-order
    # substep error (≈1.6e-2/k on the worst leg, docs/accuracy.md; 20 substeps
    # per segment here) -> about 1e-3; 3e-3 allows the other legs
    assert r["dev_laws"] < 3e-3
    # case 2 shakes down: after the first cycle the legs are elastic, which
    # yield-cone integrates exactly (round-off); the verdict's threshold is 1e-6
    assert r["case2_loop_last_cycle"] < 1e-10
    # Masing loop at constant N: yield-cone exact for any step (round-off of
    # ~100 closed-form drags), mdr at 1000 springs ~1e-6 (∝ 1/springs²: the
    # bound 4e-6 fails at half the springs)
    assert r["loop_dev_yield-cone"] < 1e-12
    assert r["loop_dev_mdr"] < 4e-6
    # loop areas by the trapezoidal rule on N_LOOP >= 100 points per leg:
    # quadrature error O(1/N²) = 1e-4 bounds it (measured ~3e-5)
    for law in ("yield-cone", "mdr"):
        assert r[f"loop_area_rel_{law}"] < 1e-4
    assert r["energy_worst"] < 1e-4


def check_02(r):
    # Eq. B5: the report prints 4.5e-3 to two digits, i.e. ±1.1 %
    assert abs(r["sc_threshold_ratio"] - 1) < 0.012
    c = r["sc_threshold_coefficients"]
    assert max(c) - min(c) <= 1e-12 * max(c)                # exactly ∝ σ0^(2/3)
    # bcc: our first-principles B42 is larger than the printed 3.438e-3 by more
    # than the print's precision (the notebook's "differs")
    assert r["bcc_threshold_ratio"] > 1 + 1e-3
    # sc array at its threshold (Mindlin-Deresiewicz): G/G_max = 2/3 and
    # λ = 2/(5π) for every σ0, γ_t ∝ σ0^(2/3)  (closed forms: round-off)
    for s in ("0.5", "1", "2"):
        x = r[f"sc_at_threshold_{s}"]
        assert x["G_ratio"] == pytest.approx(2 / 3, rel=1e-12)
        assert x["damping"] == pytest.approx(2 / (5 * math.pi), rel=1e-12)
    assert r["sc_at_threshold_2"]["gamma_t"] / r["sc_at_threshold_1"]["gamma_t"] == pytest.approx(2 ** (2 / 3),
                                                                                                  rel=1e-12)
    # Fig. 32: sc has ν = 0; the largest array ν rounds to at most 0.13 ("up to 0.13") and exceeds 0.1
    nu = r["poisson_max"]
    assert nu["sc"] == 0.0
    top = max(nu.values())
    assert round(top, 2) <= 0.13 and top > 0.1
    # Fig. 33 at f = 0.5: (1+f)/(1−f), 1 + 3f/(√2 − f), 2(1+f)/(1−f)
    assert r["obliquity_sc"] == pytest.approx(3.0, rel=1e-12)
    assert r["obliquity_bcc"] == pytest.approx(1 + 1.5 / (math.sqrt(2) - 0.5), rel=1e-12)
    assert r["obliquity_fcc"] == pytest.approx(6.0, rel=1e-12)


def check_03(r):
    c = r["phase_fractions"]
    rep = (0.1934, 0.5921, 0.2143)
    assert sum(c) == pytest.approx(1.0, abs=1e-12)
    # the notebook's verdict: every fraction within 0.01 of the report; bcc
    # "to about 1e-4" (the report prints four digits: 5e-4 allows the rounding
    # and the unstated cut of the density)
    assert max(abs(a - b) for a, b in zip(c, rep)) < 0.01
    assert abs(c[1] - rep[1]) < 5e-4
    # G* ∝ σ0^(1/3): G*(8)/G*(1) = 2 (root finding to ~1e-12)
    assert r["G_8_over_1"] == pytest.approx(2.0, rel=1e-9)
    # G*/G_HR falls as σ0^(-1/6): "about 5 at 1 psi", within the report's
    # "up to ~3.5" (3.6 allowed) from 10 psi up
    lo, hi = r["hr_ratio_range"]
    assert 4.5 < hi < 5.5 and lo < 3.6
    within = r["hr_ratio_within_3p6_sigma0_psi"]
    assert within and 100.0 in within and 1.0 not in within


def check_04(r):
    # isotropic compression is Hertzian: ε_v ∝ σ^(2/3) to the Newton tolerance
    # (relative 1e-8); the verdict's threshold is 1e-3
    assert abs(r["iso_strain_ratio_over_hertz"] - 1) < 1e-6
    # τ_f/σ0 "close to the report's 0.448 for every medium and direction": the
    # FE carries load past first slip by an amount that depends on medium, α,
    # mesh and integration rule (3.5-3.9 % between the rules, docs/accuracy.md):
    # each within 7 %, the mean within 3 %
    tf = r["tau_f_ratios"]
    assert all(abs(t / 0.448 - 1) < 0.07 for t in tf)
    assert abs(sum(tf) / len(tf) / 0.448 - 1) < 0.03
    # failure strains larger than the report's 0.16e-3 (its strains fit a stiffer G)
    assert min(r["gamma_f"]) > 0.16e-3
    # first slip near the uniform-stress estimate; the measured value is the
    # first converged step with a sliding element, so it carries the step
    # (initial step 0.02 σ0 of τ ≈ 0.45 σ0: 4.4 %)
    assert r["first_slip_dev"] < 0.05
    # medium 5: "about 0.50", the stiff block raises τ_f to about f σ0 = 0.5
    assert abs(r["medium5_tau_f_ratio"] - 0.5) < 0.01
    assert r["medium5_vtus_match_steps"] is True
    # Figs. 62-64 at τ = 0.3 σ0, below the first slip (≈ 0.447 σ0): no element
    # slides and every element's stress is within 10 % of τ of the applied
    # stress resolved in its axes
    for a in ("0", "45"):
        assert r[f"fig62_slid_alpha{a}"] == 0.0
        assert max(r[f"fig62_dev_alpha{a}"]) < 0.1


def check_05(r):
    # biaxial: Poisson's ratio to half failure inside the report's 0.02-0.05
    assert 0.02 <= r["poisson_mean_to_half_failure"] <= 0.05
    # cyclic isotropic loading is nonlinear elastic (no loop): the strain
    # mismatch per cycle is round-off of the exact elastic legs (verdict 1e-6)
    assert max(r["iso_loop_closure"]) < 1e-9
    # cyclic shear: the notebook's text — every amplitude stiffer and less
    # damped than Seed & Idriss sand ("above the upper bound", "below the lower
    # bound"), which disagrees with the report
    assert set(r["cyclic_G_where"]) == {"above the upper bound"}
    assert set(r["cyclic_D_where"]) == {"below the lower bound"}
    for c in r["cyclic"]:
        assert 0 < c["G"] <= 1 and c["D"] > 0
    # the cyclic secant and the monotonic secant (Fig. 68a's measure) are two
    # measures: a Masing material would give the same value at the same γ
    # (the loop tip lies on the virgin curve); the aggregate's last-cycle
    # secant is higher, as the notebook states
    mono = r["monotonic_at_cyclic_gamma"]
    assert len(mono) == len(r["cyclic"])
    for m, c in zip(mono, r["cyclic"]):
        if m is not None:
            assert 0 < m < c["G"]
    assert any(m is not None for m in mono)
    # constrained moduli: D11/D11(1) rises with K, more slowly than the sc
    # array's K^(1/3), and differs from Kopperman's 0.44 by more than 0.1 (the
    # verdict) — true of loading, unloading and central probes alike; D22
    # changes by a few per cent
    assert 0 < r["moduli_slope"] < 1 / 3 and abs(r["moduli_slope"] - 0.44) > 0.1
    assert r["moduli_D22_max_change"] < 0.1


CHECKS = {"01": check_01, "02": check_02, "03": check_03, "04": check_04, "05": check_05}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_its_numbers_hold(path, tmp_path, monkeypatch):
    res = _execute(path, tmp_path, monkeypatch)
    CHECKS[path.stem[:2]](res)
