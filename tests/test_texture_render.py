"""Textures and bump maps in renders: the textured colour replaces C, bump maps tilt the
shading normal by the analytic angle, and kernels are shared across values."""

import math

import numpy as np
import pytest

from helpers import at, render_np, scene_of, surface
from rtref.scene.description import Camera, Plane, Sphere, Transform
from rtref.scene.surface import BumpMap, ImageMap

W = H = 33
C = (H // 2, W // 2)


def facing_plane(texture=None, bumpmap=None, color=(0.8, 0.8, 0.8)):
    """A plane facing the camera at distance 4 (normal -x), lit from the camera."""
    return Plane(transform=at(4, 0, 0, rotate=(0, -0.25, 0)),
                 surface=surface(color=color, texture=texture, bumpmap=bumpmap))


def image_map(pixels, cls=ImageMap, **kw):
    return cls(file="<test>", pixels=np.asarray(pixels, np.float32), **kw)


def test_texture_replaces_the_diffuse_colour():
    # A uniform texture of colour T: L = T/pi * I / r^2 at the centre, whatever C is.
    T = (0.2, 0.5, 0.9)
    tex = image_map(np.tile(T, (4, 4, 1)))
    s = scene_of(facing_plane(texture=tex, color=(1, 0, 0)), lights=[(16.0, (0, 0, 0))])
    img = render_np(s, width=W, height=H, aa="none")
    assert img[C] == pytest.approx(np.array(T) / math.pi * 16 / 16, rel=1e-5)


def test_texture_orientation_on_a_plane():
    """t = 0 is the image's bottom row; u = x, v = y of the plane's frame."""
    pix = np.zeros((2, 2, 3), np.float32)
    pix[1, 0] = (1, 0, 0)  # bottom-left texel: s, t in [0, 0.5)
    floor = Plane(transform=at(0, 0, -1), surface=surface(texture=image_map(pix)))
    cam = Camera(fov=40, transform=Transform(position=(0.25, 0.25, 3), rotate=(0, 0.25, 0)))
    s = scene_of(floor, lights=[(50.0, (0.25, 0.25, 3))], camera=cam)
    img = render_np(s, width=W, height=H, aa="none")
    # Looking straight down from above (0.25, 0.25): the centre sees texel (s, t) = (0.25,
    # 0.25), the bottom-left one, which is red (texel centre: no filtering).
    assert img[C][0] > 0 and img[C][1] == pytest.approx(0) and img[C][2] == pytest.approx(0)


def test_constant_bump_map_changes_nothing():
    plain = scene_of(Sphere(radius=1, transform=at(4, 0.2, 0.1),
                            surface=surface(ks=0.3)),
                     lights=[(10.0, (0, 1, 1))])
    bumped = scene_of(Sphere(radius=1, transform=at(4, 0.2, 0.1), surface=surface(
        ks=0.3, bumpmap=image_map(np.full((8, 8, 3), 0.6), BumpMap, height=3.0))),
        lights=[(10.0, (0, 1, 1))])
    a = render_np(plain, width=W, height=H, aa="none")
    b = render_np(bumped, width=W, height=H, aa="none")
    # The bumped normal is rebuilt as dp/du x dp/dv, equal to n up to float32 rounding
    # (a few ulps), which the Phong lobe's cos^20 multiplies by 20.
    assert b == pytest.approx(a, rel=20 * 2**-21, abs=1e-6)


@pytest.mark.parametrize("height", [0.1, 0.5])
def test_linear_ramp_tilts_the_normal_by_atan_height_slope(height):
    """g rises linearly along s: dh/du = height * dg/du, the normal tilts by
    atan(height * slope) and the head-on radiance falls by its cosine."""
    n = 64
    ramp = np.tile(np.linspace(0, 1, n, dtype=np.float32)[None, :, None], (n, 1, 3))
    # The ramp covers s in [0.5/n, 1 - 0.5/n]: slope dg/ds = (1 - 0) / (1 - 1/n).
    slope = 1.0 / (1.0 - 1.0 / n)
    bump = image_map(ramp, BumpMap, height=height, scale=(0.25, 0.25), offset=(0.5, 0.5))
    s = scene_of(facing_plane(bumpmap=bump), lights=[(16.0, (0, 0, 0))])
    img = render_np(s, width=W, height=H, aa="none")
    flat = 0.8 / math.pi  # C/pi * I/r^2 with I = 16, r = 4
    # dh/du = height * slope * 0.25 (s = 0.25 u + 0.5), dp/du = 1 on a plane.
    tilt = math.atan(height * slope * 0.25)
    assert img[C][0] == pytest.approx(flat * math.cos(tilt), rel=1e-4)


def test_texture_values_reuse_the_kernel():
    from test_kernel_reuse import _kernel_hashes

    def scene(value):
        tex = image_map(np.full((4, 4, 3), value))
        return scene_of(facing_plane(texture=tex), lights=[(16.0, (0, 0, 0))])

    assert _kernel_hashes(scene(0.3)) == _kernel_hashes(scene(0.7))
