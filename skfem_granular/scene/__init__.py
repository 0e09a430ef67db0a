"""Scenes: the TOML description of a job, its pydantic schema and its errors
(docs/scenes.md).

:mod:`skfem_granular.key_types` holds the key types every table is built
from (and :class:`SceneError`); :mod:`.schema` the tables, the scene and
its loaders.  ``load_scene``, ``validate_scene``, ``default_scene``,
``schema_text`` … are reached from here; the schema is imported on first
use (it builds its [loading] union from the load paths' registry).
"""
import importlib

from skfem_granular.key_types import SceneError  # noqa: F401  (re-exported)


def __getattr__(name):
    schema = importlib.import_module("skfem_granular.scene.schema")
    if name in schema.__all__:
        return getattr(schema, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
