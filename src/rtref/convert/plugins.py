"""The converter's neutral form of a Mitsuba 3 scene: nested plugin dictionaries.

The converter (:mod:`rtref.convert.mitsuba`) builds one tree and two writers read it:
:mod:`rtref.convert.to_dict` turns it into what ``mitsuba.load_dict`` takes (Mitsuba
objects for transforms, tensors and meshes), :mod:`rtref.convert.xml_writer` into an XML
file with PLY meshes and EXR images next to it. The tree needs no Mitsuba import, so
``rtref convert`` works where Mitsuba is not installed.

A plugin is a ``dict`` with a ``"type"`` key, as in ``mitsuba.load_dict``. Its values are
Python scalars (``float``, ``int``, ``bool``, ``str``), nested plugins, or one of the
small value types below, which say what a bare list could not (a point or a colour, a
2D or 3D transform, a mesh or an image that becomes a file).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RGB", "ImageData", "MeshData", "Point", "Transform3", "Transform4", "rgb"]


@dataclass(frozen=True)
class RGB:
    """A linear Rec. 709 colour (Mitsuba's ``rgb``), e.g. a reflectance or a radiance."""

    value: tuple[float, float, float]


def rgb(value) -> RGB:
    return RGB(tuple(float(v) for v in value))


@dataclass(frozen=True)
class Point:
    """A 3D point (Mitsuba's ``point``)."""

    value: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Transform4:
    """A 4x4 affine ``to_world`` matrix (float64, row-major)."""

    matrix: np.ndarray


@dataclass(frozen=True, eq=False)
class Transform3:
    """A 3x3 affine map of texture coordinates (a bitmap's ``to_uv``)."""

    matrix: np.ndarray


@dataclass(frozen=True, eq=False)
class ImageData:
    """Linear float32 texels for a ``bitmap`` (its ``data``, or an EXR file in XML).

    ``pixels`` has shape (H, W, C), C = 1 (grey, a bump map's heights) or 3 (RGB), row 0
    the image's *top* row (Mitsuba's ``v = 0``).
    """

    name: str
    pixels: np.ndarray


@dataclass(frozen=True, eq=False)
class MeshData:
    """A triangle mesh in world space with per-vertex normals and UVs.

    ``positions`` (V, 3), ``normals`` (V, 3) or None, ``uvs`` (V, 2) or None, all
    float32; ``faces`` (F, 3) uint32, counter-clockwise seen from the side the face
    normal points to (Mitsuba's front side, the side an ``area`` emitter lights).
    Without ``normals`` the mesh is shaded flat (Mitsuba's ``face_normals``); without
    ``uvs`` it has no texture coordinates.
    """

    name: str
    positions: np.ndarray
    normals: np.ndarray | None
    uvs: np.ndarray | None
    faces: np.ndarray

    def __post_init__(self):
        def f32(a):
            return None if a is None else np.ascontiguousarray(a, np.float32)

        object.__setattr__(self, "positions", f32(self.positions))
        object.__setattr__(self, "normals", f32(self.normals))
        object.__setattr__(self, "uvs", f32(self.uvs))
        object.__setattr__(self, "faces", np.ascontiguousarray(self.faces, np.uint32))

    @property
    def face_count(self) -> int:
        return int(self.faces.shape[0])

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])


# Mitsuba's XML tag of each plugin type the converter emits (xml_writer, to_dict).
CATEGORY = {
    "scene": "scene",
    "perspective": "sensor",
    "hdrfilm": "film",
    "box": "rfilter",
    "independent": "sampler",
    "path": "integrator",
    "direct": "integrator",
    "point": "emitter",
    "spot": "emitter",
    "directional": "emitter",
    "constant": "emitter",
    "envmap": "emitter",
    "area": "emitter",
    "sphere": "shape",
    "rectangle": "shape",
    "cylinder": "shape",
    "disk": "shape",
    "mesh": "shape",  # a MeshData under "data": a PLY file in XML, a mitsuba.Mesh in a dict
    "twosided": "bsdf",
    "diffuse": "bsdf",
    "conductor": "bsdf",
    "roughconductor": "bsdf",
    "roughdielectric": "bsdf",
    "roughplastic": "bsdf",
    "dielectric": "bsdf",
    "plastic": "bsdf",
    "thindielectric": "bsdf",
    "blendbsdf": "bsdf",
    "bumpmap": "bsdf",
    "mask": "bsdf",
    "normalmap": "bsdf",
    "rtref_blend": "bsdf",  # rtref.convert.mitsuba_plugins
    "rtref_phong": "bsdf",
    "bitmap": "texture",
}
