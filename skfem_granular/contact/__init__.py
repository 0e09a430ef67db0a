"""Contact of two identical elastic rough spheres under any history of normal
and tangential force (report §4.1, §7.2, Appendix C).

Two laws behind one interface (:class:`~.law.ContactLaw`):

* ``"yield-cone"`` — :class:`YieldConeLaw`, the report's nested yield cones with
  kinematic hardening (Eqs. 9–17);
* ``"mdr"`` — :class:`MDRLaw`, the method of dimensionality reduction, exact for
  any history of N and T (fixed tangential direction) as the spring count grows.

Laws are made by name with :func:`make_law` from one registry,
:mod:`.law_registry` (:data:`LAWS`: name → class).  Entry points for scripts:
:func:`follow_force_path`, :func:`follow_displacement_path`.  Units: kgf, cm.
"""
from skfem_granular.contact.law import ContactLaw
from skfem_granular.contact.yield_cone import YieldConeLaw, YieldConeState
from skfem_granular.contact.mdr import MDRLaw, MDRState
from skfem_granular.contact.law_registry import make_law, LAWS
from skfem_granular.contact.drives import follow_force_path, follow_displacement_path, PathResult
from skfem_granular.contact import hertz

__all__ = [
    "ContactLaw", "YieldConeLaw", "YieldConeState", "MDRLaw", "MDRState",
    "follow_force_path", "follow_displacement_path", "make_law", "PathResult", "LAWS", "hertz",
]
