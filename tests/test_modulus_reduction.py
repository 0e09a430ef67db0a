"""The modulus-reduction job (path "modulus-reduction", report §9.2,
Figs. 68–69): its keys (the log-range spelling and its errors), the elastic
limit at strains far below the sc threshold strain (G_sec/G_max → 1 and
damping → 0, both linearly in γ_c as Mindlin's microslip gives), Masing's
memory erasure (the continued specimen gives the loop of a fresh one),
monotonic curves, dissipation ≥ 0 per loop, every requested amplitude in
the table, stopped amplitudes recorded, and the band over a sweep's runs."""
import math

import numpy as np
import pandas as pd
import pytest

from skfem_granular.app import curves, sweep
from skfem_granular.app.run import run_scene
from skfem_granular.key_types import SceneError, log_range
from skfem_granular.loading.modulus_reduction import FIGURE_NAME, TABLE_COLUMNS, TABLE_NAME, read_table
from skfem_granular.packings.dynamic_curves import sc_array_constants
from skfem_granular.scene.schema import load_scene

SIGMA0 = 1.0
GAMMA_T = sc_array_constants(SIGMA0)["gamma_t"]         # sc array, quartz, σ0 = 1: 5.03e-4 (Eq. B5)
FAST = dict(cycles=2, steps_per_cycle=16)


def _scene(amplitudes, medium="medium1", **kw):
    return {"medium": {"name": medium},
            "loading": dict(path="modulus-reduction", sigma0=SIGMA0, amplitudes=amplitudes, **{**FAST, **kw})}


def _run(amplitudes, out=None, **kw):
    s, h = run_scene(_scene(amplitudes, **kw), out=out)
    return s, s["runs"][0]


# ------------------------------------------------------------------ keys
def test_log_range_spelling_gives_the_decades():
    sc = load_scene(_scene({"from": 1e-6, "to": 1e-2, "per_decade": 3}))
    a = np.array(sc.loading.amplitudes)
    assert len(a) == 13 and a[0] == 1e-6 and a[-1] == 1e-2
    np.testing.assert_allclose(a[1:] / a[:-1], 10 ** (1 / 3), rtol=1e-10)
    assert a[3] == 1e-5 and a[6] == 1e-4                     # whole decades land exactly
    # the same amplitudes as a list: the same scene, the same sweep key
    listed = load_scene(_scene(list(a)))
    assert listed.loading.amplitudes == sc.loading.amplitudes
    r1, = sweep.expand(_scene({"from": 1e-6, "to": 1e-2, "per_decade": 3}))
    r2, = sweep.expand(_scene(list(a)))
    assert r1.key == r2.key
    # a `to` off the grid: the grid values up to it
    assert log_range(1e-6, 5e-3, 2)[-1] == pytest.approx(10 ** -2.5)
    assert len(load_scene(_scene(1e-4)).loading.amplitudes) == 1        # a bare number: one amplitude


@pytest.mark.parametrize("amplitudes,key,text", [
    ({"from": 0, "to": 1e-2, "per_decade": 3}, "loading.amplitudes.from", "(0, 0.01]"),
    ({"from": 1e-6, "to": 0.05, "per_decade": 3}, "loading.amplitudes.to", "(0, 0.01]"),
    ({"from": 1e-4, "to": 1e-5, "per_decade": 3}, "loading.amplitudes.to", "> from"),
    ({"from": 1e-6, "to": 1e-2, "per_decade": 2.5}, "loading.amplitudes.per_decade", "[1, 100]"),
    ({"from": 1e-6, "to": 1e-2, "per_decade": 0}, "loading.amplitudes.per_decade", "[1, 100]"),
    ({"from": 1e-6, "to": 1e-2}, "loading.amplitudes.per_decade", "required"),
    ({"from": 1e-6, "to": 1e-2, "per_decade": 3, "step": 2}, "loading.amplitudes.step", "unknown key"),
    ({"from": 1e-6, "to": 1e-2, "per_decade": 100}, "loading.amplitudes.per_decade", "more than 200"),
    ([1e-4, 1e-5], "loading.amplitudes", "increasing"),
    ([1e-4, 0.02], "loading.amplitudes[1]", "0.01"),
    ([], "loading.amplitudes", "at least 1"),
])
def test_bad_amplitudes_name_the_key_and_the_range(amplitudes, key, text):
    with pytest.raises(SceneError) as exc:
        load_scene(_scene(amplitudes))
    msg = str(exc.value)
    assert msg.startswith(key), msg
    assert text in msg, msg


def test_other_keys_are_checked():
    with pytest.raises(SceneError, match=r"^loading\.cycles"):
        load_scene(_scene([1e-4], cycles=0))
    with pytest.raises(SceneError, match=r"^loading\.after_stop"):
        load_scene(_scene([1e-4], after_stop="later"))
    with pytest.raises(SceneError, match=r"^loading\.stable_tol"):
        load_scene(_scene([1e-4], stable_tol=0.0))


def test_a_sweep_keeps_the_list_and_still_splits_cyclic_shear():
    runs = sweep.expand({"medium": {"name": ["medium1", "medium2"]}, **{"loading": _scene([1e-5, 1e-4])["loading"]}})
    assert len(runs) == 2 and all(r.scene["loading"]["amplitudes"] == [1e-5, 1e-4] for r in runs)
    cyc = sweep.expand({"medium": {"name": "medium1"}, "loading": {"path": "cyclic-shear", "sigma0": 1.0,
                                                                   "alpha": 0.0, "amplitudes": [0.1, 0.2]}})
    assert [r.scene["loading"]["amplitudes"] for r in cyc] == [[0.1], [0.2]]


# ------------------------------------------------------------------ physics
@pytest.fixture(scope="module")
def elastic():
    """Two amplitudes a decade apart, three decades below the threshold strain."""
    return _run([GAMMA_T / 1000, GAMMA_T / 100])[1]


def test_far_below_the_threshold_the_aggregate_is_elastic(elastic):
    a, b = elastic["modulus_reduction"]
    assert a["status"] == b["status"] == "ok"
    Gmax = elastic["G_max"]
    # G_sec/G_max → 1 and λ → 0
    for r in (a, b):
        assert r["G_ratio"] <= 1.0 + 1e-9 and r["damping"] > 0
    assert 1.0 - a["G_ratio"] < 2e-4 and a["damping"] < 5e-5
    # Mindlin's microslip: 1 − G_sec/G0 and λ grow linearly in γ_c (t/(9π), t ∝ γ_c): the
    # damping of ten times the strain is ten times the damping ...
    assert b["damping"] / a["damping"] == pytest.approx(10.0, rel=0.03)
    # ... and G_sec extrapolated linearly to γ_c = 0 is the small-strain modulus of the
    # probe (a stress increment of 1e-4 σ0 from the consolidated state: another measurement)
    G0 = a["G_sec"] + (a["G_sec"] - b["G_sec"]) / 9.0
    assert G0 / Gmax == pytest.approx(1.0, abs=1e-4)
    # the loops are closed and centred (strain control, no ratcheting)
    for r in (a, b):
        for c in r["loops"]:
            assert abs(c["gamma_center"]) < 1e-9 * r["gamma_c"] + 1e-15
            assert c["gamma_amplitude"] == pytest.approx(r["gamma_c"], rel=1e-9)


def test_memory_of_smaller_amplitudes_is_erased():
    """Masing: the loop at γ_c after the smaller amplitudes on one specimen is
    the loop at γ_c from the consolidated state (what the continuation rests on)."""
    g = GAMMA_T / 5
    _, cont = _run([g / 10, g])
    _, fresh = _run([g])
    c, f = cont["modulus_reduction"][-1], fresh["modulus_reduction"][0]
    assert c["G_sec"] == pytest.approx(f["G_sec"], rel=1e-6)
    assert c["damping"] == pytest.approx(f["damping"], rel=1e-5)


@pytest.fixture(scope="module")
def curve(tmp_path_factory):
    out = tmp_path_factory.mktemp("mr")
    amps = [1e-5, 3e-5, 1e-4, 3e-4]
    s, e = _run(amps, out=out, cycles=3)
    return amps, s, e, out


def test_modulus_falls_and_damping_grows_with_amplitude(curve):
    amps, _, e, _ = curve
    rows = e["modulus_reduction"]
    assert e["status"] == "ok" and [r["status"] for r in rows] == ["ok"] * len(amps)
    G = np.array([r["G_sec"] for r in rows])
    D = np.array([r["damping"] for r in rows])
    assert np.all(np.diff(G) <= 0), G
    assert np.all(np.diff(D) >= 0), D
    assert G[-1] < G[0]                        # it does reduce over the range


def test_every_loop_dissipates_and_the_last_cycles_are_stable(curve):
    _, _, e, _ = curve
    for r in e["modulus_reduction"]:
        assert r["cycles_done"] == 3 and len(r["loops"]) == 3
        for c in r["loops"]:
            assert c["loop_area"] >= 0 and c["damping"] >= 0
        # shakedown: the loop settles cycle by cycle (the first one, from the virgin branch,
        # dissipates ~20 % more), so each change is smaller than the one before ...
        ch = [c["damping_change"] for c in r["loops"][1:]]
        assert all(b < a for a, b in zip(ch, ch[1:])), (r["gamma_c"], ch)
        assert r["damping_change"] == ch[-1]
        # ... and well below the threshold strain three cycles are stable to 1 %
        if r["gamma_c"] <= GAMMA_T / 5:
            assert r["stable"] is True and r["G_change"] < 0.01 and r["damping_change"] < 0.01, r


def test_the_scatter_of_the_loops_is_over_the_cycles_after_the_first(curve):
    """G_ratio_mean/std and damping_mean/std: mean and sample standard
    deviation over cycles 2 … n (the first starts at the previous tip); with
    the default 3 cycles that is the last two, and the std is then
    |x3 − x2|/√2, which the stabilisation measure bounds."""
    _, _, e, out = curve
    for r in e["modulus_reduction"]:
        lp = r["loops"][1:]
        for k in ("G_ratio", "damping"):
            v = np.array([c[k] for c in lp])
            assert r[k + "_mean"] == pytest.approx(v.mean(), rel=1e-12)
            assert r[k + "_std"] == pytest.approx(v.std(ddof=1), rel=1e-12, abs=1e-15)
        assert r["damping_std"] == pytest.approx(r["damping_change"] * lp[-1]["damping"] / math.sqrt(2), rel=1e-9)
    rows = read_table(out / e["label"] / TABLE_NAME)
    assert [x["damping_mean"] for x in rows] == [pytest.approx(r["damping_mean"]) for r in e["modulus_reduction"]]
    _, one = _run([1e-5], cycles=2)
    assert one["modulus_reduction"][0]["damping_mean"] is None          # one cycle after the first: no spread


def test_the_table_has_every_amplitude(curve):
    amps, s, e, out = curve
    rows = read_table(out / e["label"] / TABLE_NAME)
    assert [r["gamma_c"] for r in rows] == amps
    with open(out / e["label"] / TABLE_NAME, encoding="utf-8") as f:
        assert f.readline().strip().split(",") == list(TABLE_COLUMNS)
    for r, m in zip(rows, e["modulus_reduction"]):
        assert r["status"] == m["status"] and r["G_ratio"] == m["G_ratio"] and r["iterations"] == m["iterations"]
    assert (out / FIGURE_NAME).is_file() and str(out / FIGURE_NAME) in s["figures"]
    from PIL import Image
    with Image.open(out / FIGURE_NAME) as im:
        assert round(im.info["dpi"][0]) == 150
    assert e["gamma_threshold_sc"] == pytest.approx(GAMMA_T)


@pytest.mark.parametrize("after_stop,last,said", [("next", "stopped", "2 of 3 amplitudes stopped"),
                                                   ("stop", "skipped", "1 of 3 amplitudes stopped")])
def test_a_stopped_amplitude_is_recorded_not_dropped(after_stop, last, said):
    """One Newton iteration per step (two in the corner retry of a failed
    step) suffices only where the aggregate is nearly elastic: at the larger
    amplitudes steps are cut until a leg's 12 steps (max_steps) are spent;
    each amplitude keeps its row."""
    amps = [1e-6, 3e-4, 1e-3]
    _, e = _run(amps, max_iterations=1, after_stop=after_stop, max_steps=12)
    rows = e["modulus_reduction"]
    assert [r["gamma_c"] for r in rows] == amps
    assert rows[0]["status"] == "ok" and rows[1]["status"] == "stopped" and rows[2]["status"] == last
    assert rows[1]["reason"] == "stopped: max_steps = 12 reached" and rows[1]["cycles_done"] == 0
    assert e["status"] == "stopped" and e["reason"].startswith(said)
    assert ("1 skipped" in e["reason"]) == (after_stop == "stop")
    assert e["amplitudes_ok"] == 1 and e["amplitudes_stopped"] == amps[1:]
    assert rows[1]["G_ratio"] is None or math.isfinite(rows[1]["G_ratio"])


# ------------------------------------------------------------------ band
def test_band_over_runs_is_their_min_and_max():
    """The band of a sweep table: rows as a sweep writes them (its column
    formatting), two runs whose curves are known."""
    def entry(key, G, D, status=("ok", "ok", "ok")):
        rows = [dict(gamma_c=g, status=st, G_ratio=(x if st == "ok" else None), damping=(d if st == "ok" else None))
                for g, x, d, st in zip((1e-5, 1e-4, 1e-3), G, D, status)]
        cols = sweep._entry_columns({"status": "ok", "modulus_reduction": rows, "gamma_threshold_sc": GAMMA_T})
        return {"key": key, "loading.path": "modulus-reduction", "loading.sigma0": 1.0, "loading.alpha": 0.0,
                "medium.name": "medium1", "medium.seed": None, **cols}
    df = pd.DataFrame([entry("a", (0.99, 0.9, 0.5), (0.001, 0.02, 0.1)),
                       entry("b", (0.98, 0.8, 0.4), (0.002, 0.03, 0.2), status=("ok", "ok", "stopped"))])
    cs = curves.sweep_curves(df)
    assert len(cs) == 2 and len(cs[1]["gamma"]) == 2
    b = curves.band(cs)[1.0]
    np.testing.assert_array_equal(b["gamma_c"], [1e-5, 1e-4, 1e-3])
    np.testing.assert_array_equal(b["n"], [2, 2, 1])
    np.testing.assert_array_equal(b["n_stopped"], [0, 0, 1])
    np.testing.assert_allclose(b["G_ratio_min"], [0.98, 0.8, 0.5])
    np.testing.assert_allclose(b["G_ratio_max"], [0.99, 0.9, 0.5])
    np.testing.assert_allclose(b["damping_max"], [0.002, 0.03, 0.1])


# ------------------------------------------------------- cycles until stable, graded reversals
def test_max_cycles_and_reversal_step_are_checked():
    with pytest.raises(SceneError, match=r"^loading\.max_cycles.*>= loading\.cycles = 3"):
        load_scene(_scene([1e-4], cycles=3, max_cycles=2))
    with pytest.raises(SceneError, match=r"^loading\.max_cycles"):
        load_scene(_scene([1e-4], max_cycles=0))
    for bad in (0.0, -1e-5, 0.02):
        with pytest.raises(SceneError, match=r"^loading\.reversal_step"):
            load_scene(_scene([1e-4], reversal_step=bad))


def test_an_unstable_amplitude_gets_cycles_until_it_is_stable():
    """With `max_cycles` an amplitude that is not stable after the minimum
    `cycles` gets more cycles, up to the first whose change from the one
    before is below `stable_tol` (or `max_cycles`).  Two cycles are never
    enough here: the first, from the virgin branch, dissipates ~20 % more
    than the steady loop."""
    amps = [GAMMA_T / 10, 0.6 * GAMMA_T]
    _, e = _run(amps, cycles=2, max_cycles=8)
    _, e2 = _run(amps, cycles=2)
    for r, r2 in zip(e["modulus_reduction"], e2["modulus_reduction"]):
        assert r["status"] == r2["status"] == "ok"
        loops = r["loops"]
        assert len(loops) == r["cycles_done"] and 2 < r["cycles_done"] <= 8
        changes = [max(c["damping_change"], abs(c["G_secant"] - p["G_secant"]) / p["G_secant"])
                   for p, c in zip(loops, loops[1:])]
        if r["stable"]:                                    # stopped at the first stable cycle
            assert changes[-1] < 0.01 and all(x >= 0.01 for x in changes[:-1]), changes
        else:
            assert r["cycles_done"] == 8 and all(x >= 0.01 for x in changes), changes
        # the minimum alone: reported unstable
        assert r2["cycles_done"] == 2 and r2["stable"] is False
    # the first amplitude's first two cycles are those of the minimum-only run
    for a, b in zip(e2["modulus_reduction"][0]["loops"], e["modulus_reduction"][0]["loops"][:2]):
        assert a["damping"] == pytest.approx(b["damping"], rel=1e-9)


def test_a_graded_reversal_starts_each_half_cycle_small():
    """`reversal_step`: every half cycle starts with that Δγ and grows ×1.5 a
    step up to the nominal 2γ_c/(steps_per_cycle/2), landing on ∓γ_c; the
    quarter cycle to the first tip (no reversal) keeps equal steps."""
    g = GAMMA_T / 10
    nominal = 2 * g / (FAST["steps_per_cycle"] // 2)
    first = nominal / 20
    s, h = run_scene(_scene([g], reversal_step=first))
    gam = np.concatenate([[0.0], h[s["runs"][0]["label"]]["gamma"]])   # from the consolidated start
    tips = np.flatnonzero(np.isclose(np.abs(gam), g, rtol=1e-9, atol=0))
    assert len(tips) >= 1 + 2 * FAST["cycles"]
    for a, b in zip(tips[1:], tips[2:]):                # the half cycles, tip to tip
        d = np.abs(np.diff(gam[a:b + 1]))
        assert d.sum() == pytest.approx(2 * g, rel=1e-9)
        assert d[0] == pytest.approx(first, rel=1e-9)
        for x, y in zip(d[:-2], d[1:-1]):                # the last step is clipped onto the tip
            assert y == pytest.approx(min(1.5 * x, nominal), rel=1e-9)
        assert d[-1] <= nominal * (1 + 1e-9)
    q = np.abs(np.diff(gam[:tips[0] + 1]))[-(FAST["steps_per_cycle"] // 4):]
    np.testing.assert_allclose(q, g / (FAST["steps_per_cycle"] // 4), rtol=1e-9)


def test_graded_reversals_remove_the_step_error_of_a_large_loop():
    """At γ_c = 10⁻² a nominal step of 16–24 per cycle (Δγ = 1.7–2.5·10⁻³) is
    larger than the stretch after a reversal over which τ(γ) turns from
    the elastic slope to the sliding plateau, so the trapezoids of ∮τ dγ cut
    the loop's corners and λ comes out low.  Starting each half cycle at
    Δγ = γ_t/20 and growing ×1.5 a step gives the loop of 128 equal steps
    per cycle.  One cycle from the consolidated state.  Single runs scatter
    by a few tenths of a point (the stick–slip events of the sliding
    aggregate fall at different steps), so the test compares the means of
    three coarse step counts: the graded mean must be within 0.3× the
    equal-step mean's distance from the fine loop."""
    def lam(**kw):
        _, e = _run([1e-2], cycles=1, **kw)
        r = e["modulus_reduction"][0]
        assert r["status"] == "ok"
        return r["damping"]
    ref = lam(steps_per_cycle=128)
    equal = np.mean([lam(steps_per_cycle=n) for n in (16, 20, 24)])
    graded = np.mean([lam(steps_per_cycle=n, reversal_step=GAMMA_T / 20) for n in (16, 20, 24)])
    assert equal < ref                                     # the cut corners lose area
    assert abs(graded - ref) < 0.3 * abs(equal - ref), (ref, equal, graded)
