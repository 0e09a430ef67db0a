"""The contact laws by name: one registry, the only list of the law names.

:data:`LAWS` maps a name (the scene's ``contact.law``) to a law class, a
subclass of :class:`~skfem_granular.contact.law.ContactLaw`.  Every consumer
(the contact drives, the FE element, the figures, the scene's ``[contact]``
table) takes the names from here and makes a law with :func:`make_law`;
nobody branches on a law's name, since every law answers the same interface
(``initial_state(n, N0)``, ``series_state(n, N0)``, the force and
displacement drives) and takes its own settings as constructor options.

A law defined elsewhere becomes usable everywhere a name is taken (except a
scene, whose ``[contact]`` tables are declared per law) by
``register(MyLaw, "my-law")``.
"""
from __future__ import annotations

from skfem_granular.materials import QUARTZ_1964
from skfem_granular.contact.law import ContactLaw
from skfem_granular.contact.yield_cone import YieldConeLaw
from skfem_granular.contact.mdr import MDRLaw

#: The registry: law name → law class (registration order).
LAWS: dict = {}


def register(cls, name=None):
    """Register the law class ``cls`` under ``name`` (default ``cls.name``);
    returns ``cls``.  ValueError if the name is taken by another class."""
    if not (isinstance(cls, type) and issubclass(cls, ContactLaw)):
        raise ValueError(f"a contact law must be a subclass of ContactLaw, got {cls!r}")
    name = cls.name if name is None else name
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"a contact law's name must be a non-empty string, got {name!r}")
    if LAWS.get(name, cls) is not cls:
        raise ValueError(f"contact law name {name!r} is already registered to {LAWS[name].__name__}")
    LAWS[name] = cls
    return cls


def unregister(name):
    """Remove the law registered under ``name``; returns its class."""
    if name not in LAWS:
        raise ValueError(f"no contact law {name!r} is registered")
    return LAWS.pop(name)


def names():
    """The registered law names, in registration order."""
    return tuple(LAWS)


def law_class(name):
    """The class registered under ``name``; ValueError naming ``contact.law``
    and the allowed names otherwise."""
    if not isinstance(name, str) or name not in LAWS:
        raise ValueError(f"contact.law must be one of {sorted(LAWS)}, got {name!r}")
    return LAWS[name]


def name_of(cls):
    """The name ``cls`` is registered under (the first, if several)."""
    for k, v in LAWS.items():
        if v is cls:
            return k
    raise ValueError(f"{cls.__name__} is not a registered contact law")


def make_law(law="yield-cone", material=QUARTZ_1964, radius=1.0, **options):
    """The law registered as ``law`` ("yield-cone": the report's nested yield
    cones, Eqs. 9–17; "mdr": the method of dimensionality reduction) for
    spheres of ``material`` and ``radius`` (cm), with its constructor
    ``options`` (checked by the law).  ValueError for an unknown name (naming
    ``contact.law``), an option the law does not take, or a bad value."""
    cls = law_class(law)
    try:
        return cls(material=material, radius=radius, **options)
    except TypeError as exc:
        raise ValueError(f"bad option for law {law!r}: {exc} (it takes {', '.join(cls.option_names())})") \
            from None


register(YieldConeLaw)
register(MDRLaw)
