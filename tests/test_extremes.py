"""Stiff and extreme cases: every case of :mod:`skfem_granular.extremes`
completes with its invariants (scale-free ratios, closed forms, loop closure,
energy >= 0, the Coulomb limit in every element) or stops with a message.

The long case (100 cycles of cyclic shear on medium 1, ~6 min) is marked
``slow``: excluded by default, run with ``python -m pytest -m slow``.
"""
import pytest

from extreme_cases import CASES


@pytest.mark.parametrize("name", [pytest.param(k, marks=(pytest.mark.slow,) if slow else (), id=k)
                                  for k, (fn, slow) in CASES.items()])
def test_extreme_case(name):
    fn, _ = CASES[name]
    res = fn()
    assert res.outcome in ("completed", "stopped")
    if res.outcome == "stopped":
        assert res.message, "stopped without a message"
    assert res.ok, "; ".join(res.failed()) + f" | message: {res.message}"
