"""The compiled kernels of the contact laws, loaded on first use.

:mod:`.kernel` (the yield-cone law, T on a line: the FE element),
:mod:`.kernel_plane` (the yield-cone law, T in its plane: the public force
and displacement drives, the 3-D cell) and :mod:`.mdr_kernel` (the MDR law)
are numba modules.  Importing one imports numba (0.25–0.5 s on the
development machine, docs/startup.md), which jobs that never integrate a
compiled law — regular arrays, the self-consistent model, ``--help``, the
numpy reference paths — need not pay.  The laws ask for them here, by name,
at the first integration: the one place where the package defers an import
of its own modules, and why.
"""
from __future__ import annotations

import importlib

#: The compiled kernel modules of :mod:`skfem_granular.contact`.
KERNELS = ("kernel", "kernel_plane", "mdr_kernel")


def load(name: str):
    """The compiled kernel module ``name`` (one of :data:`KERNELS`),
    imported on its first use."""
    if name not in KERNELS:
        raise ValueError(f"compiled kernel must be one of {', '.join(KERNELS)}, got {name!r}")
    return importlib.import_module(f"skfem_granular.contact.{name}")
