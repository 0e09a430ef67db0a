"""The few helpers the chapter notebooks (``notebooks/*.py``) share.

``FULL, OUT = setup(tag)`` reads the resolution switch (``SKFEM_GRANULAR_FULL=1``
for the report's full resolution, else the quick default the test suite
runs) and makes the figure directory ``$SKFEM_GRANULAR_NB_OUT/<tag>`` (or a
temporary directory).  ``show(fig, name)`` saves a matplotlib figure there
and displays the PNG; ``show_png(path)`` displays a PNG; ``verdict(ok, yes,
no)`` picks the sentence a notebook prints beside the report's number;
``record(name, value)`` keeps a key number in ``OUT/results.json`` so that
``tests/test_notebooks.py`` can assert it; ``finish()`` prints the wall time.

Nothing here models anything: the notebooks call the package for that.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import time
from pathlib import Path

__all__ = ["setup", "show", "show_png", "verdict", "record", "finish", "RESULTS_FILE"]

#: name of the file, in the notebook's output directory, holding its recorded numbers
RESULTS_FILE = "results.json"

_state = {"out": None, "full": False, "t0": None, "results": {}}


def setup(tag: str):
    """Resolution switch and output directory; returns ``(FULL, OUT)``."""
    full = os.environ.get("SKFEM_GRANULAR_FULL", "0").strip() == "1"
    base = os.environ.get("SKFEM_GRANULAR_NB_OUT")
    out = Path(base) / tag if base else Path(tempfile.mkdtemp(prefix=f"skfem_granular_{tag}_"))
    out.mkdir(parents=True, exist_ok=True)
    _state.update(out=out, full=full, t0=time.perf_counter(), results={})
    (out / RESULTS_FILE).write_text("{}\n", encoding="utf-8")
    print(f"resolution: {'FULL' if full else 'default'} (SKFEM_GRANULAR_FULL=1 for the full run); figures in {out}")
    return full, out


def _out() -> Path:
    if _state["out"] is None:
        raise RuntimeError("call nbhelpers.setup(tag) first")
    return _state["out"]


def show(fig, name: str) -> Path:
    """Save a matplotlib figure into OUT, close it and display the PNG
    (works whatever the backend)."""
    import matplotlib.pyplot as plt

    p = _out() / name
    fig.savefig(p, dpi=100, bbox_inches="tight")
    plt.close(fig)
    show_png(p)
    return p


def show_png(path) -> None:
    """Display a PNG in the notebook (nothing outside IPython)."""
    try:
        from IPython.display import Image, display
    except ImportError:                      # plain python: the file is written, nothing to show
        return
    display(Image(filename=str(path)))


def verdict(ok, yes: str = "agrees", no: str = "differs") -> str:
    """``yes`` if ``ok`` else ``no``."""
    return yes if ok else no


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, str) or value is None or isinstance(value, bool):
        return value
    try:
        import numpy as np

        if isinstance(value, np.ndarray):
            return _plain(value.tolist())
        if isinstance(value, np.bool_):
            return bool(value)
    except ImportError:  # pragma: no cover
        pass
    x = float(value)
    return x if math.isfinite(x) else None


def record(name: str, value):
    """Keep a key number (or a list, dict, string, bool) under ``name`` in
    ``OUT/results.json``; returns ``value``."""
    _state["results"][str(name)] = _plain(value)
    (_out() / RESULTS_FILE).write_text(json.dumps(_state["results"], indent=1, ensure_ascii=False) + "\n",
                                       encoding="utf-8")
    return value


def finish() -> None:
    """Print the notebook's wall time."""
    t0 = _state["t0"] if _state["t0"] is not None else time.perf_counter()
    record("full", _state["full"])
    print(f"notebook wall time {time.perf_counter() - t0:.1f} s "
          f"({'FULL' if _state['full'] else 'default'} resolution)")
