"""A helper of the scene tests: the SceneError a bad scene raises."""
import pytest

from skfem_granular.scene import SceneError, validate_scene


def scene_error(sc, key):
    """validate_scene(sc) raises SceneError naming ``key``; returns its message."""
    with pytest.raises(SceneError) as exc:
        validate_scene(sc)
    assert key in str(exc.value), str(exc.value)
    return str(exc.value)
