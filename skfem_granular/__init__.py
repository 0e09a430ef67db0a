"""skfem-granular: dry granular soil at small strain as an aggregate of elastic
rough spheres (Petrakis & Dobry 1987, RPI CE-87-02), built on scikit-fem.

Units: stress in kgf/cm², force in kgf, length in cm (as in the report).
"""
from skfem_granular.lazy_numpy import defer_numpy_submodules

defer_numpy_submodules()      # before anything imports scipy (0.15-0.2 s of every start; lazy_numpy says why)

from skfem_granular.materials import (Material, QUARTZ_1964, QUARTZ_TABLE3, PSI_PER_KGF_CM2, KPA_PER_KGF_CM2, KGF_CM2_PER_PSI, psi_to_kgf_cm2, kgf_cm2_to_psi, kgf_cm2_to_kpa)  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "Material",
    "QUARTZ_1964",
    "QUARTZ_TABLE3",
    "PSI_PER_KGF_CM2",
    "KPA_PER_KGF_CM2",
    "KGF_CM2_PER_PSI",
    "psi_to_kgf_cm2",
    "kgf_cm2_to_psi",
    "kgf_cm2_to_kpa",
    "__version__",
    "sweep",
    "run_scene",
]


def __getattr__(name):
    # skfem_granular.sweep(...) without importing dask at package import:
    # the submodule is callable (it calls skfem_granular.sweep.sweep)
    # skfem_granular.run_scene(...) likewise, without importing the FE stack
    # (scikit-fem, numba) at package import
    import importlib
    if name == "sweep":
        return importlib.import_module(".app.sweep", __name__)
    if name == "run_scene":
        return importlib.import_module(".app.run", __name__).run_scene
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
