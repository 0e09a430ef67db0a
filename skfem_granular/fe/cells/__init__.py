"""Cells: the constitutive laws at the quadrature points, behind one protocol
(:class:`Cell`, :mod:`skfem_granular.fe.cells.protocol`)."""
from skfem_granular.fe.cells.protocol import Cell, HISTORY_KEYS, empty_history
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
from skfem_granular.fe.cells.sc_array_3d import ArrayElementMaterial3D
from skfem_granular.fe.cells.linear_elastic import LinearElasticCell, isotropic_stiffness
from skfem_granular.fe.cells.mixed import MixedCell
from skfem_granular.fe.cells.anisotropic_elastic import AnisotropicElasticCell, oriented_stiffness

#: the sc-array cell (report §7.2) under its protocol name
ScArrayCell = ArrayElementMaterial

__all__ = ["Cell", "HISTORY_KEYS", "empty_history", "ArrayElementMaterial", "ScArrayCell", "ArrayElementMaterial3D",
           "LinearElasticCell", "isotropic_stiffness", "MixedCell",
           "AnisotropicElasticCell", "oriented_stiffness"]
