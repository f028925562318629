"""Images as Mitsuba 3 ``bitmap`` textures, for the converter's surfaces, bump and normal
maps and a spot's projected image: each distinct image written once (:class:`Images`),
its texels as rtref reads them (``raw``, bilinear or nearest, repeat), and rtref's
``scale`` and ``offset`` as Mitsuba's ``to_uv`` (:func:`texture_to_uv`).
"""

from __future__ import annotations

import numpy as np

from rtref.convert.plugins import ImageData, Transform3
from rtref.materials.texture import LUMINANCE
from rtref.scene.surface import ImageMap

__all__ = ["Images", "bitmap", "texture_to_uv"]


def texture_to_uv(image_map: ImageMap, uv_map: np.ndarray | None = None) -> np.ndarray:
    """Mitsuba's ``to_uv`` for a ``<texture>`` or ``<bumpmap>`` (rtref.materials.texture):
    ``[[sx, 0, ox], [0, -sy, 1 - oy], [0, 0, 1]] @ uv_map``, where ``uv_map`` takes the
    Mitsuba shape's own uv to rtref's (u, v) (identity by default)."""
    sx, sy = image_map.scale
    ox, oy = image_map.offset
    m = np.array([[sx, 0.0, ox], [0.0, -sy, 1.0 - oy], [0.0, 0.0, 1.0]])
    return m @ uv_map if uv_map is not None else m


class Images:
    """One ImageData per distinct image (file and texels), shared by every shape and
    surface that uses it, so that an image is written once."""

    def __init__(self) -> None:
        self.items: list[tuple[tuple[str, bool], np.ndarray, ImageData]] = []

    def get(self, image_map: ImageMap, grey: bool) -> ImageData:
        key = (str(image_map.file), grey)
        for k, pixels, data in self.items:
            if k == key and (pixels is image_map.pixels
                             or np.array_equal(pixels, image_map.pixels)):
                return data
        from rtref.materials.texture import as_rgb

        px = as_rgb(image_map.pixels)
        if grey:
            # The same rounding as rtref's ImageTexture: a float64 sum, rounded once.
            px = (px.astype(np.float64) @ np.array(LUMINANCE))[..., None]
        name = f"{'bump' if grey else 'tex'}{len(self.items)}_{image_map.file.stem}"
        data = ImageData(name, np.ascontiguousarray(px, np.float32))
        self.items.append((key, image_map.pixels, data))
        return data


def bitmap(image_map: ImageMap, images: Images, uv_map: np.ndarray | None,
           grey: bool = False) -> dict:
    # accel = false: exact float bilinear weights on CUDA too, as rtref (texture.py).
    return {"type": "bitmap", "data": images.get(image_map, grey), "raw": True,
            "filter_type": getattr(image_map, "filter", "bilinear"), "wrap_mode": "repeat",
            "accel": False,
            "to_uv": Transform3(texture_to_uv(image_map, uv_map))}
