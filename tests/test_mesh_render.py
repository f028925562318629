"""Meshes rendered: against closed forms, the analytic shapes they approximate, and
the same surfaces as planes.

- An emitting mesh enclosing a white diffuse sphere is a furnace: every pixel is 1. Next-
  event estimation samples the mesh by area and MIS weighs it against BSDF sampling with
  the density ``pdf_hit`` gives the hit point; a density that does not match the sampling
  (a wrong area, the wrong triangle's share, a point not uniform in its triangle) makes
  the weights not sum to one and the image not 1.
- A tessellated sphere's image converges to the analytic sphere's as the tessellation is
  refined (positions and interpolated normals both converge).
- A square of two triangles with UVs equal to a plane's (u = x, v = y) renders a texture
  and a bump map exactly as the plane does: UV interpolation and the tangents from UV
  derivatives.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from helpers import at, render_np, scene_of, surface
from rtref.scene.description import Camera, Plane, Sphere, Transform
from rtref.scene.meshes import mesh_from_arrays
from rtref.scene.surface import BumpMap, ImageMap

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("make_meshes", ROOT / "scenes/make_meshes.py")
make_meshes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_meshes)


def sphere_mesh(n: int, radius: float = 1.0, inward: bool = False, **fields):
    """A closed sphere of 12 n^2 triangles (a cube's faces projected), smooth normals."""
    v, f, nrm = make_meshes.displaced_sphere(n, amplitude=0.0)
    if inward:
        f, nrm = f[:, ::-1].copy(), -nrm
    return mesh_from_arrays(v * radius, f, nrm, **fields)


# ---- The furnace: an emitting mesh around a white diffuse sphere ----
@pytest.mark.parametrize("smooth", [True, False])
def test_an_emitting_mesh_furnace_renders_one(smooth):
    """Inside a closed mesh emitting radiance 1 toward its inside, a white Lambert sphere
    reflects 1: every pixel's expectation is 1. The image mean over 64 x 48 pixels at
    64 spp has a standard error of about 1e-3 (measured from the film's variance); the
    test allows 5 of them, and every pixel within 6 of its own."""
    room = sphere_mesh(6, radius=4.0, inward=True, smooth=smooth,
                       surface=surface(color=(0, 0, 0), emission=(1, 1, 1)))
    ball = Sphere(radius=1.0, transform=at(2.5, 0, 0), surface=surface(color=(1, 1, 1)))
    from rtref.rendering.render import render_result

    r = render_result(scene_of(room, ball), integrator="path", width=64, height=48, spp=64,
                      max_depth=64, seed=3)
    img = np.asarray(r.film.image, np.float64)
    var = np.asarray(r.film.variance, np.float64)
    se = np.sqrt(var.sum()) / var.size
    assert abs(img.mean() - 1.0) < 5 * max(se, 1e-4), (img.mean(), se)
    assert np.all(np.abs(img - 1.0) <= 6 * np.sqrt(var) + 1e-5)


def test_the_furnace_fails_with_a_wrong_emitter_density(monkeypatch):
    """The control: report twice the mesh's area to next-event estimation (its density
    halves) and the furnace is no longer 1."""
    from rtref.geometry import sampling

    real = sampling.area

    def double(obj):
        a = real(obj)
        return 2 * a if type(obj).__name__ == "Mesh" else a

    monkeypatch.setattr("rtref.device.scene.area", double)
    room = sphere_mesh(6, radius=4.0, inward=True,
                       surface=surface(color=(0, 0, 0), emission=(1, 1, 1)))
    ball = Sphere(radius=1.0, transform=at(2.5, 0, 0), surface=surface(color=(1, 1, 1)))
    img = render_np(scene_of(room, ball), integrator="path", width=64, height=48, spp=64,
                    max_depth=64, seed=3)
    ball_pixels = img[18:30, 26:38]
    assert abs(ball_pixels.mean() - 1.0) > 0.02


# ---- A tessellated sphere converges to the sphere ----
def _lit(obj):
    return scene_of(obj, lights=[(60.0, (0.0, 3.0, 4.0))])


@pytest.mark.parametrize("smooth, factor, bound", [(True, 8, 2e-3), (False, 3, 1e-2)])
def test_a_tessellated_sphere_converges_to_the_sphere(smooth, factor, bound):
    """Whitted, one point light, 2 x 2 regular rays per pixel: the mean absolute
    difference from the analytic sphere's image, over the pixels either shows, falls by
    at least ``factor`` for every 4 times finer tessellation, and at n = 64 (49152
    triangles) is below ``bound`` times the sphere's mean radiance.

    Shaded with the interpolated vertex normals, the errors of the silhouette, of the
    hit points and of the normals are all second order in the edge length 1/n: 16 times
    per step of 4. Measured: 0.020, 0.0018, 0.00012 at n = 4, 16, 64 (11 and 15 times;
    0.05 % of the sphere's mean at 64). Shaded flat, the facets' normals are off by about
    an edge's angle, first order: 0.038, 0.0071, 0.00097 (5.4 and 7.3 times; 0.40 %).
    Shading a smooth mesh with its geometric normals fails the first case."""
    opts = dict(integrator="whitted", width=96, height=72, aa="super", plots=2, spp=4)
    ref = render_np(_lit(Sphere(radius=1.0, transform=at(4, 0, 0))), **opts)
    errors = []
    for n in (4, 16, 64):
        img = render_np(_lit(sphere_mesh(n, transform=at(4, 0, 0), smooth=smooth)), **opts)
        seen = (ref.sum(axis=2) > 0) | (img.sum(axis=2) > 0)
        errors.append(np.abs(img - ref)[seen].mean())
    assert errors[0] > factor * errors[1] > factor**2 * errors[2], errors
    sphere = ref[ref.sum(axis=2) > 0].mean()
    assert errors[2] < bound * sphere, (errors, sphere)


# ---- UVs: a textured, bump-mapped square equals the plane ----
def _square(**surf):
    """The square [0, 2]^2 of z = 0 as two triangles with u = x, v = y, normal +z."""
    v = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    return mesh_from_arrays(v, f, np.tile([0.0, 0.0, 1.0], (4, 1)), v[:, :2].copy(),
                            surface=surface(**surf))


def _looking_down(obj):
    cam = Camera(fov=40.0, transform=Transform(position=(1.0, 1.0, 3.0), rotate=(0, 0.25, 0)))
    return scene_of(obj, lights=[(20.0, (1.3, 0.6, 2.0))], camera=cam)


@pytest.mark.parametrize("kind", ["texture", "bumpmap"])
def test_a_square_with_uvs_renders_as_the_plane(kind):
    """Inside the square the mesh's uv equals the plane's, and so do the texture look-ups
    and (with tangents from the UV derivatives, dp/du = x, dp/dv = y) the bumped normals:
    the two images agree to float32 rounding where the camera sees the square."""
    from rtref.io import read_image

    pixels = read_image(ROOT / "scenes/textures" / ("checker.png" if kind == "texture"
                                                   else "bumps.png")).astype(np.float32)
    if kind == "texture":
        surf = dict(texture=ImageMap(Path("checker.png"), pixels, scale=(0.5, 0.5)))
    else:
        surf = dict(bumpmap=BumpMap(Path("bumps.png"), pixels, scale=(0.5, 0.5), height=0.02))
    opts = dict(integrator="whitted", width=64, height=64, aa="none")
    plane = render_np(_looking_down(Plane(surface=surface(**surf))), **opts)
    mesh = render_np(_looking_down(_square(**surf)), **opts)
    inside = mesh.sum(axis=2) > 0  # the square's pixels (the background is black)
    assert inside.mean() > 0.5
    np.testing.assert_allclose(mesh[inside], plane[inside], rtol=1e-4, atol=1e-5)
