"""The package's one matplotlib policy (skfem_granular.figures.canvas): no
figure function changes the global backend or imports pyplot, no module of
the package imports pyplot or calls matplotlib.use, every PNG is written at
the package's DPI."""
from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from skfem_granular.figures.canvas import DPI, new_figure, save

PKG = Path(__file__).resolve().parent.parent / "skfem_granular"

# Run in a fresh interpreter: set a backend that is not Agg, call every figure
# function of the package on small inputs, report the backend afterwards and
# whether pyplot was imported.
_SCRIPT = r"""
import json, sys
from pathlib import Path
import matplotlib
matplotlib.rcParams["backend"] = "svg"
before = matplotlib.get_backend()
import numpy as np
from skfem_granular.figures import aggregate, arrays, contact, dynamic, stress_map
from skfem_granular.packings.dynamic_curves import sc_array_curve

out = Path(sys.argv[1])
g = np.linspace(0.0, 2e-4, 12)
tau = 0.4 * (1 - np.exp(-g / 4e-5))
hists = {"a": dict(gamma=g, tau=tau, sigma1=1 + tau, sigma2=1 - tau, eps1=g / 2, eps2=-g / 2,
                   exx=-g / 3, eyy=-g / 4)}
entries = [dict(label="a", parameters={"sigma0": 1.0, "loading": {}}, G_max=3000.0,
                failure={"gamma": g[-1], "tau": tau[-1]}, poisson_ratio={"along": list(0.03 + 0 * g)},
                cycles=[{"gamma_amplitude": 1e-4, "G_ratio": 0.7, "damping": 0.03}],
                moduli=[{"K": k, "D11_ratio": k ** 0.4, "D22_ratio": 1.0} for k in (1, 2)])]
paths = []
paths += contact.verification_figure(out / "contact.png",
                                     law_options={"springs": 50, "segment": 0.2, "substeps": 1})["outpath"],
paths += arrays.write_array_figures(out / "arrays")
paths += arrays.write_scm_figures(out / "scm", verbose=False)[0]
gam, G, lam = sc_array_curve(1.0, n=8)
paths.append(dynamic.plot_dynamic(out / "dyn.png", [dict(label="sc", gamma=gam, G_ratio=G, damping=lam)],
                                  98.0665, include_references=False))
paths.append(dynamic.plot_monotonic_and_cyclic(
    out / "mc.png", [dict(label="m", tau=tau, gamma=g, G_max=3000.0)],
    [dict(label="c", gamma=[1e-4], G_ratio=[0.7], damping=[0.03])], 98.0665))
paths.append(aggregate.plot_shear_curves(out / "shear.png", [dict(label="a", gamma=g, q=2 * tau)]))
from skfem_granular.loading import registry   # each path draws its figures in its own module
for name in ("pure-shear", "biaxial", "cyclic-isotropic", "cyclic-shear", "moduli"):
    (out / name).mkdir(parents=True, exist_ok=True)
    paths += registry.get(name).figures(out / name, entries, hists)
pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
paths.append(stress_map.stress_map_png(out / "map.png", pts, [[0, 1, 2, 3]], {"sigma11_ratio": [1.0]},
                                       backend="matplotlib")[0])
print(json.dumps({"before": before, "after": matplotlib.get_backend(),
                  "pyplot": "matplotlib.pyplot" in sys.modules, "paths": [str(p) for p in paths]}))
"""


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    for name in ("pure_shear", "biaxial", "cyclic_isotropic", "cyclic_shear", "moduli"):
        (out / name).mkdir()
    p = subprocess.run([sys.executable, "-W", "ignore", "-c", _SCRIPT, str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_figure_functions_keep_the_backend_and_avoid_pyplot(drawn):
    assert drawn["before"] == "svg"
    assert drawn["after"] == "svg"
    assert drawn["pyplot"] is False


def test_every_png_has_the_package_dpi(drawn):
    from PIL import Image
    paths = drawn["paths"]
    # 19: pure shear draws shear_curves.png only (dynamic_properties.png is the cyclic-shear path's)
    assert len(paths) == 19 and len(set(paths)) == 19
    for p in paths:
        with Image.open(p) as im:
            assert im.format == "PNG", p
            dx, dy = im.info["dpi"]
        assert round(dx) == DPI and round(dy) == DPI, (p, dx, dy)


def _offences(src, name="<src>"):
    """pyplot imports and matplotlib.use calls in one source text."""
    found = []
    for node in ast.walk(ast.parse(src, filename=name)):
        what = None
        if isinstance(node, ast.Import):
            if any(a.name.startswith("matplotlib.pyplot") for a in node.names):
                what = "imports pyplot"
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.startswith("matplotlib.pyplot") or (
                    node.module == "matplotlib" and any(a.name in ("pyplot", "use") for a in node.names)):
                what = f"from {node.module} import ..."
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use":
            v = node.func.value
            if isinstance(v, ast.Name) and v.id in ("matplotlib", "mpl"):
                what = f"calls {v.id}.use"
        if what:
            found.append(f"{name}:{node.lineno}: {what}")
    return found


def test_no_module_imports_pyplot_or_calls_matplotlib_use():
    files = sorted(PKG.rglob("*.py"))
    assert len(files) > 20
    offences = [o for f in files for o in _offences(f.read_text(encoding="utf-8"), str(f.relative_to(PKG)))]
    assert offences == []


_BAD = '''import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib import pyplot
import matplotlib as mpl
mpl.use("Agg", force=True)
from matplotlib.figure import Figure
"""matplotlib.use("Agg") and import matplotlib.pyplot in a docstring"""
'''


def test_the_checker_sees_offences():
    assert sorted(int(o.split(":")[1]) for o in _offences(_BAD)) == [2, 3, 4, 6]


def test_new_figure_and_save(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig, ax = new_figure(size=(2, 1.5))
    assert isinstance(fig, Figure) and isinstance(fig.canvas, FigureCanvasAgg)
    assert fig.get_layout_engine() is not None
    ax.plot([0, 1], [0, 1])
    p = save(fig, tmp_path / "a" / "b" / "x.png")
    assert p == tmp_path / "a" / "b" / "x.png" and p.read_bytes()[:4] == b"\x89PNG"
    fig, axes = new_figure(2, 3, size=(3, 2))
    assert axes.shape == (2, 3)
    fig, axes = new_figure(1, 1, squeeze=False)
    assert axes.shape == (1, 1)


def test_a_figure_displays_through_ipython():
    pylabtools = pytest.importorskip("IPython.core.pylabtools")
    fig, ax = new_figure(size=(2, 1.5))
    ax.plot([0, 1], [1, 0])
    assert pylabtools.print_figure(fig, "png")[:4] == b"\x89PNG"
