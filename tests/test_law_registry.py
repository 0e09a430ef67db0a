"""One contact-law interface, one registry, one place per option check:
every registered law answers the same state constructors, a law registered
from outside works in the FE element unchanged, the scene's law names are the
registry's, and the scene and the law accept and reject the same option
values."""
import inspect

import numpy as np
import pytest

from skfem_granular.contact import law_registry, make_law, LAWS, YieldConeLaw, MDRLaw
from skfem_granular.contact.drives import follow_force_path
from skfem_granular.fe.cells.sc_array import ArrayElementMaterial
import skfem_granular.scene.schema as schema


@pytest.mark.parametrize("name", law_registry.names())
def test_every_law_answers_one_state_signature(name):
    cls = law_registry.law_class(name)
    ref = inspect.signature(law_registry.law_class(law_registry.names()[0]).initial_state)
    assert inspect.signature(cls.initial_state) == ref
    assert inspect.signature(cls.series_state) == ref
    assert list(ref.parameters) == ["self", "n", "N0"]
    law = make_law(name, substeps=1, **({"springs": 50} if "springs" in cls.option_names() else {}))
    for make in (law.initial_state, law.series_state):
        s = make(3, np.array([1.0, 2.0, 1.5]))
        np.testing.assert_array_equal(np.real(s.N), [1.0, 2.0, 1.5])


def test_registry_is_the_contact_packages_laws():
    assert LAWS is law_registry.LAWS
    assert law_registry.names() == ("yield-cone", "mdr")
    assert law_registry.name_of(YieldConeLaw) == "yield-cone" and law_registry.name_of(MDRLaw) == "mdr"
    with pytest.raises(ValueError, match=r"contact\.law must be one of \['mdr', 'yield-cone'\], got 'coulomb'"):
        make_law("coulomb")
    with pytest.raises(ValueError, match="already registered"):
        law_registry.register(MDRLaw, "yield-cone")


class _CopiedCone(YieldConeLaw):
    """A law defined outside the package: the yield-cone law unchanged."""


def test_law_registered_from_outside_runs_in_the_element():
    law_registry.register(_CopiedCone, "copied-cone")
    try:
        out = {}
        for name in ("yield-cone", "copied-cone"):
            mat = ArrayElementMaterial([30.0], 1, law=name, law_options={"substeps": 2})
            assert type(mat.law) is (YieldConeLaw if name == "yield-cone" else _CopiedCone)
            e = mat.set_isotropic(1.0)
            e[0] -= 2e-6
            e[2] = 1e-5
            out[name] = mat.integrate(e)
        np.testing.assert_array_equal(out["yield-cone"][0], out["copied-cone"][0])
        np.testing.assert_array_equal(out["yield-cone"][1], out["copied-cone"][1])
        r = follow_force_path([1.61, 1.61], [0.0, 0.4], law="copied-cone", substeps=2)
        assert r.tangential[1] > 0
    finally:
        law_registry.unregister("copied-cone")
    assert "copied-cone" not in law_registry.names()
    with pytest.raises(ValueError, match=r"contact\.law"):
        ArrayElementMaterial([0.0], 1, law="copied-cone")


def test_scene_law_names_are_the_registrys():
    assert schema.LAWS == law_registry.names()
    assert set(schema._CONTACTS) == set(law_registry.names())
    for name, table in schema._CONTACTS.items():
        assert table.model_fields["law"].default == name
        assert table.model_fields["law"].annotation.__args__ == (name,)
        # every key of a law's [contact] table is an option of that law
        assert set(table.model_fields) - {"law"} <= set(law_registry.law_class(name).option_names())


def _scene_accepts(law, key, value):
    try:
        schema.validate_scene({"contact": {"law": law, key: value}})
        return True
    except ValueError as exc:
        assert f"contact.{key}" in str(exc)
        return False


def _law_accepts(law, key, value):
    try:
        make_law(law, **{key: value})
        return True
    except ValueError as exc:
        assert f"contact.{key}" in str(exc)
        return False


@pytest.mark.parametrize("law,key,value", [
    *[(law, "substeps", v) for law in ("yield-cone", "mdr")
      for v in (0, -1, 1, 2, 10**6, 10**6 + 1, 2.0, 2.5, True, "2")],
    *[("mdr", "grid_factor", v) for v in (0, 0.5, 0.999, 1, 1.0, 4, 999999.9, 1e6, float("nan"), float("inf"), True)],
    *[("mdr", "springs", v) for v in (1, 2, 10**7, 10**7 + 1)],
    *[("yield-cone", "capacity", v) for v in (1, 2, 10**5, 10**5 + 1)],
    *[("yield-cone", "merge_tol", v) for v in (-1e-9, 0.0, 0.5, 1.0)],
    *[(law, "newton_tol", v) for law in ("yield-cone", "mdr") for v in (0.0, 1e-12, 1e-3)],
])
def test_scene_and_law_accept_the_same_option_values(law, key, value):
    assert _scene_accepts(law, key, value) == _law_accepts(law, key, value)


def test_grid_factor_one_is_the_physical_bound():
    """A grid covering exactly the initial normal force (grid_factor = 1) is
    valid in the scene and in the element; below 1 both reject it, the law's
    message naming the scene's key."""
    assert _scene_accepts("mdr", "grid_factor", 1.0)
    mat = ArrayElementMaterial([0.0], 1, law="mdr", law_options={"springs": 50, "grid_factor": 1.0})
    mat.set_isotropic(1.0)
    with pytest.raises(ValueError, match=r"contact\.grid_factor must be a number in \[1\.0, "):
        ArrayElementMaterial([0.0], 1, law="mdr", law_options={"grid_factor": 0.9})
    with pytest.raises(ValueError, match=r"contact\.substeps must be an integer in \[1, 1000000\], got 0"):
        ArrayElementMaterial([0.0], 1, law_options={"substeps": 0})
