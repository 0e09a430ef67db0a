"""numpy's rarely used submodules (``numpy.f2py``, ``numpy.testing``,
``numpy.matlib``) made lazy before scipy is imported.

scipy ≥ 1.17 builds its array-API namespace for numpy with ``from numpy
import *`` and ``hasattr(numpy, name)`` over ``dir(numpy)``
(``scipy._lib.array_api_compat``), which imports every submodule numpy keeps
lazy: f2py (with charset_normalizer), testing and matlib, 0.15–0.2 s of
every ``import scipy.sparse`` on this machine, never used by the package.
:func:`defer_numpy_submodules` puts each of them into ``sys.modules`` and
onto ``numpy`` as a module whose code runs on its first attribute access
(:class:`importlib.util.LazyLoader`), so ``numpy.testing.assert_allclose``
and ``import numpy.f2py`` behave as before, only later.  It is called by the
package's ``__init__`` and changes nothing that is already imported.
"""
from __future__ import annotations

import importlib.util
import sys

import numpy

#: the submodules made lazy: the ones scipy's namespace probe would import
DEFERRED = ("numpy.f2py", "numpy.testing", "numpy.matlib")


def defer_numpy_submodules(names=DEFERRED) -> list:
    """Make each of ``names`` (submodules of numpy) a lazy module unless it is
    imported already; returns the names made lazy."""
    done = []
    for name in names:
        parent, _, child = name.rpartition(".")
        if parent != "numpy" or not child:
            raise ValueError(f"names must be submodules of numpy ('numpy.<name>'), got {name!r}")
        if name in sys.modules or child in vars(numpy):
            continue
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            continue
        spec.loader = importlib.util.LazyLoader(spec.loader)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)       # lazy: the module's code runs on first attribute access
        setattr(numpy, child, module)         # as the import system does for a loaded submodule
        done.append(name)
    return done
