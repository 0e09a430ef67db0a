"""Load paths of the FE aggregate (report Chapters 8–9): one module per path
(keys, runners for every control, summary fields, figures, PVD clock), the
registry they enter (:mod:`.registry`), the legs they are made of
(:mod:`.legs`), what they record (:mod:`.history`), the path axes
(:mod:`.axes`) and the failure record of strain control (:mod:`.failure`).

The functions scripts call are importable from here: ``pure_shear``,
``biaxial``, ``isotropic``, ``cyclic_isotropic``, ``cyclic_shear``,
``cyclic_shear_strain``, ``moduli``, ``modulus_reduction``, the strain-controlled variants, the 3-D
pure shear ``pure_shear_3d`` and ``strain_controlled_pure_shear_3d``, and ``StepControl``.
"""
from skfem_granular.fe.stepping import LoadHistory, StepControl
from skfem_granular.loading import registry
from skfem_granular.loading.axes import (directions, first_slip_prediction, gamma_weights, principal_strains,
                                         principal_to_fe, strain_vector)
from skfem_granular.loading.biaxial import biaxial, poisson_along, strain_controlled_biaxial
from skfem_granular.loading.cyclic_isotropic import cyclic_isotropic
from skfem_granular.loading.cyclic_shear import cyclic_shear, cyclic_shear_strain, loop_measures
from skfem_granular.loading.failure import classify
from skfem_granular.loading.history import (HISTORY_COLUMNS, BiaxialHistory, CyclicIsotropicHistory,
                                            CyclicShearHistory, ModuliHistory, ShearHistory, hertz_strain,
                                            small_strain_shear_modulus)
from skfem_granular.loading.isotropic import isotropic
from skfem_granular.loading.legs import shear_under_strain, straight_leg, stress_leg, strain_leg
from skfem_granular.loading.moduli import moduli, uniform_stress_moduli
from skfem_granular.loading.modulus_reduction import modulus_reduction
from skfem_granular.loading.pure_shear import pure_shear, strain_controlled_pure_shear
from skfem_granular.loading.pure_shear_3d import pure_shear_3d, strain_controlled_pure_shear_3d

__all__ = ["registry", "StepControl", "LoadHistory", "HISTORY_COLUMNS", "ShearHistory", "BiaxialHistory",
           "CyclicIsotropicHistory", "CyclicShearHistory", "ModuliHistory", "directions", "principal_to_fe",
           "principal_strains", "gamma_weights", "strain_vector", "first_slip_prediction", "isotropic",
           "pure_shear", "strain_controlled_pure_shear", "pure_shear_3d", "strain_controlled_pure_shear_3d", "biaxial", "strain_controlled_biaxial", "poisson_along",
           "cyclic_isotropic", "cyclic_shear", "cyclic_shear_strain", "loop_measures", "moduli",
           "uniform_stress_moduli", "modulus_reduction", "classify", "hertz_strain", "small_strain_shear_modulus", "stress_leg",
           "straight_leg", "shear_under_strain", "strain_leg"]
