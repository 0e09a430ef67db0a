"""What a command's start-up imports, and that the start-up savings change no
result: numpy's deferred submodules behave as before, the PVD attribute
quoting is xml.sax's, the fixed figure margins are where they say, the PNG
level changes no pixel, the scm table is the one of separate solves.  (No
timings here: benchmarks/startup.py measures them.)"""
from __future__ import annotations

import json
import subprocess
import sys
from xml.sax.saxutils import quoteattr as sax_quoteattr

import numpy as np
import pytest

from skfem_granular.figures import arrays as fig_arrays
from skfem_granular.figures.canvas import FIXED_MARGINS, new_figure, save
from skfem_granular.io.vtk import quoteattr
from skfem_granular.lazy_numpy import defer_numpy_submodules
from skfem_granular.packings import self_consistent as scm


def _fresh(code):
    """Run ``code`` in a fresh interpreter; its last stdout line as JSON."""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_the_command_line_imports_no_fe_stack_numba_or_matplotlib():
    # --help, arrays, scm, schema never need scipy.sparse, scikit-fem, numba,
    # matplotlib or xml.sax; importing the command line must not load them
    heavy = ["scipy", "scipy.sparse", "skfem", "numba", "matplotlib", "xml.sax", "urllib.request"]
    got = _fresh("import sys, json, skfem_granular.app.cli\n"
                 f"print(json.dumps([m for m in {heavy!r} if m in sys.modules]))")
    assert got == []


def test_numpy_submodules_are_deferred_through_scipy_and_still_work():
    got = _fresh(
        "import sys, json, skfem_granular, scipy.sparse, numpy\n"
        "lazy = {m: type(sys.modules[m]).__name__ for m in ('numpy.f2py', 'numpy.testing', 'numpy.matlib')}\n"
        "cn = 'charset_normalizer' in sys.modules\n"
        "numpy.testing.assert_allclose(1.0, 1.0 + 1e-12)\n"
        "try:\n"
        "    numpy.testing.assert_allclose(1.0, 2.0)\n"
        "    raised = False\n"
        "except AssertionError:\n"
        "    raised = True\n"
        "from numpy.testing import assert_array_equal\n"
        "import numpy.f2py\n"
        "print(json.dumps(dict(lazy=lazy, cn=cn, raised=raised, same=numpy.testing is sys.modules['numpy.testing'],"
        " f2py=callable(numpy.f2py.run_main), m=numpy.matlib.eye(2).tolist(),"
        " ae=assert_array_equal is numpy.testing.assert_array_equal)))")
    # scipy's namespace probe did not run them (charset_normalizer comes with f2py)
    assert set(got["lazy"].values()) == {"_LazyModule"} and not got["cn"]
    # first use runs the real module: same objects, same behaviour
    assert got["raised"] and got["same"] and got["f2py"] and got["ae"]
    assert got["m"] == [[1.0, 0.0], [0.0, 1.0]]


def test_defer_numpy_submodules_names_and_idempotence():
    with pytest.raises(ValueError, match="submodules of numpy"):
        defer_numpy_submodules(["scipy.sparse"])
    with pytest.raises(ValueError, match="submodules of numpy"):
        defer_numpy_submodules(["numpy"])
    import numpy.linalg  # noqa: F401  (imported already: left alone)
    assert defer_numpy_submodules(["numpy.linalg"]) == []


def test_quoteattr_is_xml_sax_quoteattr():
    rng = np.random.default_rng(19)
    alphabet = list("ab_0.-&<>\"'\n\r\t é")
    cases = ["solution_000012.vtu", "", "a\"b", "a'b", "a\"b'c"]
    cases += ["".join(rng.choice(alphabet, size=rng.integers(0, 12))) for _ in range(300)]
    for s in cases:
        assert quoteattr(s) == sax_quoteattr(s), s


def test_fixed_layout_margins_in_inches():
    for size in ((6.0, 4.5), (6.4, 4.8), (3.0, 2.0)):
        fig, ax = new_figure(size=size, layout="fixed")
        assert fig.get_layout_engine() is None
        x0, y0, x1, y1 = ax.get_position().extents
        w, h = size
        np.testing.assert_allclose([x0 * w, (1 - x1) * w, y0 * h, (1 - y1) * h],
                                   [FIXED_MARGINS[k] for k in ("left", "right", "bottom", "top")], rtol=1e-12)
    with pytest.raises(ValueError, match="layout must be"):
        new_figure(layout="tight-ish")
    with pytest.raises(ValueError, match="size must exceed the fixed margins"):
        new_figure(size=(0.9, 3.0), layout="fixed")


def test_png_level_changes_no_pixel(tmp_path):
    from PIL import Image
    fig, ax = new_figure(size=(3, 2), layout="fixed")
    x = np.linspace(0, 1, 50)
    ax.plot(x, np.sin(7 * x), label="sin")
    ax.legend()
    ours = save(fig, tmp_path / "ours.png")
    default = save(fig, tmp_path / "default.png", pil_kwargs={"compress_level": 6})
    a, b = np.asarray(Image.open(ours)), np.asarray(Image.open(default))
    assert a.shape == b.shape == (300, 450, 4)
    assert np.array_equal(a, b) and a.std() > 0


def test_scm_table_is_that_of_separate_solves(tmp_path):
    # write_scm_figures solves once per void ratio for the plotted and the
    # table's σ0 together; the scaled solution is σ0-free (G*, K* ∝ σ0^{1/3})
    _, info = fig_arrays.write_scm_figures(tmp_path, verbose=False)
    sig = np.array(fig_arrays.RATIO_SIGMA0_PSI)
    for e in fig_arrays.SCM_VOID_RATIOS:
        ratio = np.array([info["ratio"][e][s] for s in fig_arrays.RATIO_SIGMA0_PSI])
        assert np.array_equal(ratio, fig_arrays.model_to_correlation_ratio(e, sig))
        assert info["fractions"][e] == scm.phase_fractions(e / (1 + e))
        nu = scm.self_consistent(e, 1.0, fig_arrays.arrays.psi_material(fig_arrays.QUARTZ_TABLE3))["nu"]
        assert info["nu_star"][e] == nu
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fig41_gmax_e0.46.png", "fig42_gmax_e0.54.png", "fig43_gmax_e0.58.png", "fig44_volumetric_e0.54.png"]
