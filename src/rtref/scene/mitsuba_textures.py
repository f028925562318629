"""Pass 2 of the Mitsuba reader, textures: ``bitmap`` to :class:`ImageMap` (bilinear or
nearest), ``checkerboard`` to a 2 x 2 nearest :class:`ImageMap`, ``bumpmap`` heights to
:class:`BumpMap`, ``normalmap`` to :class:`NormalMap`.

Texels come from the bitmap object itself (``mitsuba.traverse``: the data Mitsuba
filters), decoded as Mitsuba decodes them at lookup: 8-bit data through the sRGB curve
unless ``raw``, float data as stored. Mitsuba's ``to_uv`` acts on the shape's uv and puts
``v = 0`` at the image's top row, rtref's ``t = 0`` at the bottom (rtref.materials.texture),
so ``to_uv = [[sx, 0, ox], [0, e, f]]`` is rtref's ``scale = (sx, -e)``,
``offset = (ox, 1 - f)``: the identity is ``scale (1, -1)``, ``offset (0, 1)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rtref.io.srgb import srgb_decode
from rtref.scene.mitsuba_values import arr, matrix, rgb
from rtref.scene.surface import BumpMap, ImageMap, NormalMap
from rtref.scene.textured import GreyMap

__all__ = ["TextureMapping"]


class TextureMapping:
    """The texture part of :class:`rtref.scene.mitsuba_objects.SceneMapper` (a mixin:
    ``self.nodes``, ``self.problem``, ``self.note`` are the mapper's)."""

    def is_image(self, t: int | None) -> bool:
        """Whether texture node ``t`` becomes an image (a ``bitmap`` or ``checkerboard``)."""
        return t is not None and self.nodes.plugins[t] in ("bitmap", "checkerboard")

    def grey(self, t: int, params, prefix: str) -> GreyMap | None:
        """Texture node ``t`` (a ``bitmap`` or ``checkerboard``) read as Mitsuba's
        ``eval_1`` reads it, a grey value per point (rtref.scene.textured), or None after
        recording why not."""
        return self.bitmap(t, params, prefix, GreyMap)

    def bitmap(self, t: int | None, params, prefix: str, kind: type[ImageMap]):
        """The ``bitmap`` (or ``checkerboard``) node ``t`` as ``kind`` (ImageMap or
        BumpMap), or None after recording why not."""
        if t is not None and self.nodes.plugins[t] == "checkerboard":
            return self.checkerboard(t, params, prefix, kind)
        props = self.nodes.props[t] if t is not None else {}
        problems = []
        filter_type = str(props.get("filter_type", "bilinear"))
        if filter_type not in ("bilinear", "nearest"):
            problems.append(f"'filter_type' {filter_type}: expected bilinear or nearest")
        if str(props.get("wrap_mode", "repeat")) != "repeat":
            problems.append(f"'wrap_mode' {props['wrap_mode']}: rtref's textures are repeat")
        M = matrix(params[prefix + "to_uv"])
        if M[0, 1] != 0.0 or M[1, 0] != 0.0 or M[0, 0] == 0.0 or M[1, 1] == 0.0:
            problems.append(f"'to_uv' {M[:2].tolist()} rotates, shears or collapses the "
                            "texture; rtref's is scaled and offset along u and v only")
        data = np.array(params[prefix + "data"])
        if data.ndim != 3 or data.shape[2] not in (1, 3):
            problems.append(f"the image has shape {data.shape}, expected 1 (grey) or 3 "
                            "(RGB) channels")
        elif data.dtype == np.uint8:
            data = data.astype(np.float64) / 255.0
            data = (data if props.get("raw", False) else srgb_decode(data)).astype(np.float32)
        elif data.dtype != np.float32:
            problems.append(f"texels of type {data.dtype}: rtref reads 8-bit and float "
                            "images only")
        if not problems and not (np.all(np.isfinite(data)) and data.min() >= 0.0
                                 and data.max() <= 1.0):
            problems.append(f"texel values in [{data.min():g}, {data.max():g}], expected "
                            "[0, 1] (a reflectance or a grey height)")
        for p in problems:
            self.problem(t, p)
        if problems:
            return None
        return self._placed(kind, Path(str(props.get("filename", "<bitmap>"))), data, M, t,
                            filter_type)

    def _placed(self, kind, file: Path, data: np.ndarray, M: np.ndarray, t: int | None,
                filter_type: str):
        # Mitsuba's to_uv [[sx, 0, ox], [0, e, f]] with v = 0 at the top row (module).
        return kind(file=file, pixels=data, scale=(float(M[0, 0]), float(-M[1, 1])),
                    offset=(float(M[0, 2]), float(1.0 - M[1, 2])), location=self.loc(t),
                    filter=filter_type)

    def checkerboard(self, t: int, params, prefix: str, kind: type[ImageMap]):
        """``checkerboard`` as a 2 x 2 image of nearest texels under the same ``to_uv``:
        Mitsuba's ``color0`` where ``frac(u) > 1/2`` equals ``frac(v) > 1/2``, else
        ``color1`` (``src/textures/checkerboard.cpp``, ``eval``), the texels of a 2 x 2
        ``bitmap`` read ``floor(2 frac)`` along each axis. The two differ on the cell
        edges only (Mitsuba's cell of ``frac = 1/2`` is the lower one, a floor's the
        upper), a set of zero area. Not as a bump height: Mitsuba's ``eval_1`` swaps
        the two colours and its gradient is not defined. As a grey value
        (:class:`GreyMap`) the image is that of ``eval_1``: ``color0`` where the two
        halves differ, each colour's channel mean (Mitsuba's ``srgb`` ``eval_1`` in RGB
        variants; a float's value)."""
        if issubclass(kind, BumpMap):
            self.problem(t, "a checkerboard as a bump height: Mitsuba's checkerboard has "
                            "no gradient (eval_1_grad) and its eval_1 swaps color0 and "
                            "color1 (use a bitmap)")
            return None
        c0, c1 = (rgb(arr(params[k]) if (k := f"{prefix}color{n}.value") in params.keys()
                      else None) for n in (0, 1))
        problems = [f"'color{n}': found {'a texture' if c is None else c}, expected a "
                    "constant RGB colour with each channel in [0, 1] (rtref's checkerboard "
                    "is a 2 x 2 image)"
                    for n, c in enumerate((c0, c1))
                    if c is None or c.size != 3 or not np.all(np.isfinite(c))
                    or np.any(c < 0) or np.any(c > 1)]
        M = matrix(params[prefix + "to_uv"])
        if M[0, 1] != 0.0 or M[1, 0] != 0.0 or M[0, 0] == 0.0 or M[1, 1] == 0.0:
            problems.append(f"'to_uv' {M[:2].tolist()} rotates, shears or collapses the "
                            "texture; rtref's is scaled and offset along u and v only")
        for p in problems:
            self.problem(t, p)
        if problems:
            return None
        if kind is GreyMap:  # eval_1 swaps the colours, and a colour's is its mean
            c0, c1 = np.full(3, c1.mean()), np.full(3, c0.mean())
        data = np.array([[c0, c1], [c1, c0]], dtype=np.float32)  # row 0: v in [0, 1/2)
        return self._placed(kind, Path("checkerboard"), data, M, t, "nearest")

    def _perturbed_normal_flags(self, i: int, what: str, measured: str) -> None:
        """Refuse or note the flags Mitsuba's ``bumpmap`` and ``normalmap`` share."""
        props = self.nodes.props[i]
        if not props.get("flip_invalid_normals", True):
            self.problem(i, f"'flip_invalid_normals' false: rtref's {what} always "
                            "mirrors a normal that faces away from the viewer")
        if props.get("use_shadowing_function", True):
            self.note(i, f"'use_shadowing_function' true (Mitsuba's default): rtref's {what} "
                         "has no shadowing term, so Mitsuba's render is darker toward the "
                         f"shadow terminator ({measured}; set it false for equality)")

    def bump(self, i: int, params) -> BumpMap | None:
        self._perturbed_normal_flags(
            i, "bump map", "measured on scenes/mitsuba/bumpmap-sphere.xml with it on: 1.9% "
            "less light over the image, about half in pixels at the terminator")
        kids = self.nodes.kids(i, "Texture")
        t = kids[0] if len(kids) == 1 else None
        if t is None or self.nodes.plugins[t] not in ("bitmap", "checkerboard"):
            self.problem(i, "the height must be a bitmap texture")
            return None
        bump = self.bitmap(t, params, "nested_texture.", BumpMap)
        if bump is not None:
            bump.height = float(params["scale"])
        return bump

    def normal_map(self, i: int, params) -> NormalMap | None:
        """``normalmap``: its bitmap as a :class:`NormalMap` (rtref.materials.bump,
        ``normal_map_normal``), refused where its normals can point below the surface."""
        self._perturbed_normal_flags(
            i, "normal map", "measured on scenes/mitsuba/normalmap-sphere.xml with it on: "
            "5.1% less light over the image")
        t = self.nodes.named(i, "normalmap")
        if t is None or self.nodes.plugins[t] != "bitmap":
            self.problem(i, "the normals must be a bitmap texture")
            return None
        nm = self.bitmap(t, params, "normalmap.", NormalMap)
        if nm is not None and nm.pixels.shape[2] == 3 and np.any(nm.pixels[..., 2] <= 0.5):
            self.problem(t, f"{int(np.sum(nm.pixels[..., 2] <= 0.5))} texels of blue <= 0.5: "
                            "normals on or below the surface, which Mitsuba's flip of "
                            "invalid normals does not turn toward the viewer (expected "
                            "blue > 0.5 everywhere)")
            return None
        if nm is not None and nm.pixels.shape[2] != 3:
            self.problem(t, "a grey normal map: expected RGB normals")
            return None
        return nm
