"""The scene description and its XML reader.

``load`` / ``loads`` read the format of ``shared/spec/scene-format.md`` into the plain
dataclasses of ``description``; bad input raises :class:`SceneError` with the file, line
and column, and doubtful but legal input warns with :class:`SceneWarning`.
"""

from rtref.scene.description import (
    CSG,
    Background,
    Camera,
    Cylinder,
    Light,
    Mesh,
    Object,
    Plane,
    RenderSettings,
    Scene,
    Sphere,
    Transform,
    Vec3,
)
from rtref.scene.errors import SceneError
from rtref.scene.location import Location
from rtref.scene.surface import BumpMap, ImageMap, Surface
from rtref.scene.xml_reader import SceneWarning, load, loads

__all__ = [
    "CSG",
    "Background",
    "BumpMap",
    "Camera",
    "Cylinder",
    "ImageMap",
    "Light",
    "Location",
    "Mesh",
    "Object",
    "Plane",
    "RenderSettings",
    "Scene",
    "SceneError",
    "SceneWarning",
    "Sphere",
    "Surface",
    "Transform",
    "Vec3",
    "load",
    "loads",
]
