"""The pinhole camera of the scene format and the antialiasing patterns.

The camera looks along its local +x with +z up and +y to the image's left; the image
plane lies at distance 1, ``2 tan(fov/2)`` wide and ``width * H / W`` high; pixel (0, 0)
is the top-left (the report's 4.2.2 and 11.6.3-4). A film position ``(x, y)`` in pixel
units maps to the local direction ``(1, (W/2 - x) s, (H/2 - y) s)`` with
``s = 2 tan(fov/2) / W``. A film crop (the Mitsuba reader's) shows a window of a larger
film: the direction is ``(1, c_x + (W/2 - x) p, c_y + (H/2 - y) p)`` with the window's
centre ``c`` on the image plane and its pitch ``p`` (``FilmCrop``).

Antialiasing (the report's chapter 9) decides the film positions of a pixel's camera
rays; :func:`sample_offsets` gives the offset inside the pixel of ray ``j`` of ``spp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rtref.core.backend import NUMPY_FLOAT, Array2f, Array3f, Float, Matrix3f, UInt32, dr
from rtref.device.aa_modes import AA_MODES  # noqa: F401  (the modes sample_offsets has)
from rtref.geometry.ray import INF, Ray
from rtref.scene.description import Camera as CameraDescription


@dataclass
class Camera:
    rotation: Matrix3f  # to world
    position: Array3f
    scale: Float  # 2 tan(fov/2) / W: image-plane units per pixel
    width: int
    height: int
    # A film crop (rtref.scene.description.FilmCrop): the image-plane point at the
    # image's centre, which is 0 without one.
    centre: Array2f | None = None

    @classmethod
    def from_description(cls, cam: CameraDescription, width: int, height: int) -> Camera:
        R = cam.transform.rotation_matrix().astype(NUMPY_FLOAT)
        tan = math.tan(math.radians(cam.horizontal_fov(width, height)) / 2.0)
        scale, centre = 2.0 * tan / width, None
        c = cam.crop
        if c is not None:
            # Full-film pitch s; the window [x, x + w) of the full film at the image's size.
            s = 2.0 * tan / c.full_width
            scale = s * c.width / width
            centre = dr.opaque(Array2f, ((0.5 * c.full_width - c.x - 0.5 * c.width) * s,
                                         (0.5 * c.full_height - c.y - 0.5 * c.height) * s))
        # Opaque, so that moving the camera reuses the compiled kernel.
        rotation, position = Matrix3f(R), Array3f(*cam.transform.position)
        dr.make_opaque(rotation, position)
        return cls(rotation, position, dr.opaque(Float, scale), width, height, centre)

    def ray(self, film: Array2f) -> Ray:
        """The camera ray through film position ``film`` (pixels, from the top-left)."""
        x = (0.5 * self.width - film.x) * self.scale
        y = (0.5 * self.height - film.y) * self.scale
        if self.centre is not None:
            x, y = x + self.centre.x, y + self.centre.y
        d = Array3f(1.0, x, y)
        return Ray(Array3f(self.position), dr.normalize(self.rotation @ d), Float(INF))


def grid_size(spp: int, rays: int) -> int:
    """The default number of cells per pixel side: the largest g with g^2 r <= spp."""
    return max(1, math.isqrt(max(1, spp // max(1, rays))))


def sample_offsets(mode: str, j: UInt32, plots: int, rays: int, u: Array2f,
                   spp: int | None = None) -> Array2f:
    """Offset inside the pixel ([0, 1)^2) of camera ray ``j`` of a pixel's ``spp``.

    ``none``: the pixel centre. ``super``: the centre of cell ``j mod g^2`` of a regular
    g x g grid. ``stochastic``: a uniform point (from ``u``) in cell ``(j // r) mod g^2``,
    so each full run of ``g^2 r`` rays puts ``r`` jittered rays in every cell; rays past
    the last full run (when ``spp`` is not a multiple of ``g^2 r``) are uniform over the
    whole pixel, since cells visited more often than others would bias the pixel's mean.
    """
    if mode == "none":
        return Array2f(0.5, 0.5)
    # Opaque: a change of grid reuses the compiled kernel.
    g = dr.opaque(UInt32, plots)
    g2 = dr.opaque(UInt32, plots * plots)
    if mode == "super":
        cell = j % g2
        u = Array2f(0.5, 0.5)
    else:
        cell = (j // dr.opaque(UInt32, rays)) % g2
    inv_g = dr.opaque(Float, 1.0 / plots)
    o = Array2f((Float(cell % g) + u.x) * inv_g, (Float(cell // g) + u.y) * inv_g)
    if mode == "stochastic" and spp is not None:
        run = plots * plots * rays
        full = dr.opaque(UInt32, (spp // run) * run)
        o = dr.select(j >= full, u, o)
    return o


# Lanes run through the image in bands of this many rows, a band's column at a time.
TILE = 4


def lane_pixels(lane: UInt32, width: int, height: int) -> tuple[UInt32, UInt32]:
    """The pixel ``(x, y)`` that lane ``lane`` of a ``width`` x ``height`` film renders.

    Lanes run through bands of :data:`TILE` rows, column by column within a band (the
    last band may be lower), so that ``TILE^2`` consecutive lanes, an AVX-512 packet,
    are a square of pixels rather than a run of one row: their rays, and the bounces
    from where those land, take more nearly the same way through a BVH, and a packet
    waits less for its slowest lane (3-20 % less time a sample in the mesh and sphere
    benchmarks, README "Meshes and the BVH"). A bijection onto the pixels for every size;
    :func:`pixel_lanes` inverts it."""
    band = lane // (TILE * width)
    rows = _rows(band, height)
    i = lane - band * (TILE * width)
    return i // rows, band * TILE + i % rows


def pixel_lanes(x: UInt32, y: UInt32, width: int, height: int) -> UInt32:
    """The lane that renders pixel ``(x, y)`` (the inverse of :func:`lane_pixels`)."""
    band = y // TILE
    return band * (TILE * width) + x * _rows(band, height) + (y - band * TILE)


def _rows(band: UInt32, height: int) -> UInt32:
    """The rows of band ``band``: TILE, fewer in the last. Never 0, not even past the
    last band, where the lanes that pad a SIMD packet beyond the image land: a vector
    division by 0 there traps (SIGFPE) although the lane is masked."""
    left = height - band * TILE  # wraps past the last band
    return dr.select(left - 1 < TILE, left, TILE)


