"""Stiff and extreme cases: run every case of :mod:`skfem_granular.extremes`
(the cases ``tests/test_extremes.py`` asserts) and print a summary table — case, outcome
(completed / stopped / CRASH), the invariants checked with their values, the
run's message and the wall time.

    python benchmarks/extremes_table.py [--markdown] [--slow] [--only SUBSTRING]

--markdown prints a Markdown table (for a docs page); --slow adds the long
cases (100 cycles of cyclic shear on medium 1, ~6 min).  The case functions
and their checks are defined once, in skfem_granular/extremes.py.
"""
import argparse
import sys
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from extreme_cases import CASES  # noqa: E402  (the cases the tests run: tests/extreme_cases.py)


def short(msg, n=90):
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= n else msg[: n - 1] + "…"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    ap.add_argument("--slow", action="store_true", help="include the slow cases")
    ap.add_argument("--only", default="", help="run only cases whose name contains this")
    a = ap.parse_args()
    rows = []
    for name, (fn, slow) in CASES.items():
        if a.only and a.only not in name:
            continue
        if slow and not a.slow:
            continue
        t0 = time.perf_counter()
        try:
            res = fn()
            outcome = res.outcome if res.ok else f"{res.outcome}, INVARIANT FAILED"
            checks = "; ".join(str(c) for c in res.checks)
            message = res.message
        except Exception as exc:  # noqa: BLE001 - a crash is a result here
            tb = traceback.extract_tb(exc.__traceback__)[-1]
            outcome = "CRASH"
            checks = f"{type(exc).__name__} at {Path(tb.filename).name}:{tb.lineno}"
            message = str(exc)
        wall = time.perf_counter() - t0
        rows.append((name, outcome, checks, message, wall))
        if not a.markdown:
            print(f"{name:40} {outcome:24} {wall:7.2f} s\n    checks : {checks}\n    message: {short(message, 200)}",
                  flush=True)
    if a.markdown:
        print("| case | outcome | invariants checked (value) | message | wall s |")
        print("|---|---|---|---|---:|")
        for name, outcome, checks, message, wall in rows:
            esc = lambda s: str(s).replace("|", "\\|")
            print(f"| {esc(name)} | {esc(outcome)} | {esc(checks)} | {esc(short(message))} | {wall:.2f} |")
    bad = [r for r in rows if r[1] != "completed" and r[1] != "stopped"]
    print(f"\n{len(rows)} cases, {len(rows) - len(bad)} ok, {len(bad)} crashed or failed an invariant"
          f"{': ' + ', '.join(r[0] for r in bad) if bad else ''}; total {sum(r[4] for r in rows):.1f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
