"""Sphere materials and unit conversions.

Units throughout the package follow the report (Petrakis & Dobry 1987):
stress and moduli in kgf/cm², force in kgf, length in cm.  Conversions for the
units users meet elsewhere are named constants here.

Two quartz presets are used side by side in the report (docs/conventions.md):

* :data:`QUARTZ_1964` — E = 295 182 kgf/cm², ν = 0.15, f = 0.5 (White 1964):
  the contact law (Chapter 4) and the FE aggregate (Chapters 7–9).
* :data:`QUARTZ_TABLE3` — E = 11.0e6 psi, ν = 0.15, f = 0.5 (Table 3):
  the regular arrays and the self-consistent model (Chapter 6, Appendix B).

The two E values differ by a factor of about 2.6.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

#: 1 kgf/cm² in psi (lbf/in²).
PSI_PER_KGF_CM2 = 14.223343334
#: 1 kgf/cm² in kPa.
KPA_PER_KGF_CM2 = 98.0665
#: 1 psi in kgf/cm².
KGF_CM2_PER_PSI = 1.0 / PSI_PER_KGF_CM2


def psi_to_kgf_cm2(x):
    """Convert psi to kgf/cm²."""
    return x * KGF_CM2_PER_PSI


def kgf_cm2_to_psi(x):
    """Convert kgf/cm² to psi."""
    return x * PSI_PER_KGF_CM2


def kgf_cm2_to_kpa(x):
    """Convert kgf/cm² to kPa."""
    return x * KPA_PER_KGF_CM2


def _check_finite(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def check_radius(radius, name="radius"):
    """Validate a sphere radius R (cm): finite and > 0."""
    r = _check_finite(name, radius)
    if r <= 0.0:
        raise ValueError(f"{name} must be > 0 (cm), got {radius!r}")
    return r


@dataclass(frozen=True)
class Material:
    """Elastic rough sphere material.

    Parameters
    ----------
    E : float
        Young's modulus of the sphere material, kgf/cm², E > 0.
    nu : float
        Poisson's ratio, −1 < ν < 0.5.
    friction : float
        Coefficient of friction f between spheres, f ≥ 0.
    name : str
        A label used in output headers.
    stress_unit : str
        Label of the stress unit of E (default "kgf/cm²").  The laws are
        unit-agnostic; the label only travels to output.
    """

    E: float
    nu: float
    friction: float
    name: str = field(default="custom", compare=False)
    stress_unit: str = field(default="kgf/cm²", compare=False)

    def __post_init__(self):
        E = _check_finite("E", self.E)
        nu = _check_finite("nu", self.nu)
        f = _check_finite("friction", self.friction)
        if E <= 0.0:
            raise ValueError(f"E must be > 0 (kgf/cm²), got {self.E!r}")
        if not (-1.0 < nu < 0.5):
            raise ValueError(f"nu must lie in the open interval (-1, 0.5), got {self.nu!r}")
        if f < 0.0:
            raise ValueError(f"friction must be >= 0, got {self.friction!r}")
        object.__setattr__(self, "E", E)
        object.__setattr__(self, "nu", nu)
        object.__setattr__(self, "friction", f)

    @property
    def G(self) -> float:
        """Shear modulus G = E / (2(1+ν)), same unit as E."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def f(self) -> float:
        """Alias of :attr:`friction`."""
        return self.friction

    def with_(self, **changes) -> "Material":
        """A copy with some fields changed (validated again)."""
        d = dict(E=self.E, nu=self.nu, friction=self.friction, name=self.name,
                 stress_unit=self.stress_unit)
        d.update(changes)
        return Material(**d)

    @classmethod
    def from_G(cls, G, nu, friction, **kw) -> "Material":
        """Make a material from the shear modulus G (Appendix C takes G, not E)."""
        G = _check_finite("G", G)
        if G <= 0:
            raise ValueError(f"G must be > 0, got {G!r}")
        nu = _check_finite("nu", nu)
        return cls(E=2.0 * G * (1.0 + nu), nu=nu, friction=friction, **kw)


#: White (1964) quartz, the report's Chapters 4 and 7–9: E in kgf/cm².
QUARTZ_1964 = Material(E=295182.0, nu=0.15, friction=0.5, name="QUARTZ_1964")

#: Table 3 quartz, the report's Chapter 6 and Appendix B: E = 11.0e6 psi,
#: expressed in kgf/cm² (≈ 773 377 kgf/cm²).
QUARTZ_TABLE3 = Material(E=psi_to_kgf_cm2(11.0e6), nu=0.15, friction=0.5, name="QUARTZ_TABLE3")
