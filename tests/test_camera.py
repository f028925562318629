"""Camera orientation and the antialiasing patterns."""

import numpy as np
import pytest

from helpers import at, render_np, scene_of, surface
from rtref.core.backend import Array2f, Float, UInt32, dr
from rtref.device.camera import TILE, grid_size, lane_pixels, pixel_lanes, sample_offsets
from rtref.rendering.options import resolve_options
from rtref.scene.description import Camera, Scene, Sphere, Transform

W, H = 40, 30


def lit_sphere(pos, camera=None):
    return scene_of(Sphere(radius=0.5, transform=at(*pos), surface=surface(color=(1, 1, 1))),
                    lights=[(50.0, (0, 0, 0))], camera=camera)


def centroid(img):
    m = img.sum(axis=2)
    ys, xs = np.nonzero(m > 0)
    return xs.mean(), ys.mean()


def test_object_at_plus_y_appears_on_the_left():
    x, y = centroid(render_np(lit_sphere((5, 1.5, 0)), width=W, height=H, aa="none"))
    assert x < W / 2 - 5 and abs(y - H / 2) < 1


def test_object_at_plus_z_appears_at_the_top():
    x, y = centroid(render_np(lit_sphere((5, 0, 1.2)), width=W, height=H, aa="none"))
    assert y < H / 2 - 3 and abs(x - W / 2) < 1


def test_rotated_camera_looks_along_plus_y():
    # Rz(0.25 turn) maps +x to +y: the camera looks along +y.
    cam = Camera(transform=Transform(rotate=(0, 0, 0.25)))
    img = render_np(lit_sphere((0, 5, 0), cam), width=W, height=H, aa="none")
    x, y = centroid(img)
    assert abs(x - (W - 1) / 2) < 0.5 and abs(y - (H - 1) / 2) < 0.5
    assert render_np(lit_sphere((5, 0, 0), cam), width=W, height=H, aa="none").max() == 0


def test_camera_position_shifts_the_view():
    cam = Camera(transform=Transform(position=(0, -1.5, 0)))
    x, _ = centroid(render_np(lit_sphere((5, 0, 0), cam), width=W, height=H, aa="none"))
    assert x < W / 2 - 5  # the sphere is now to the camera's left


def test_fov_is_horizontal():
    """A sphere of angular radius a fills a disc of radius tan(a) W / (2 tan(fov/2))."""
    img = render_np(lit_sphere((10, 0, 0)), width=201, height=101, aa="none")
    width_px = (img.sum(axis=2)[50] > 0).sum()
    a = np.arcsin(0.5 / 10)
    expect = 2 * np.tan(a) * 201 / (2 * np.tan(np.radians(22.5)))
    assert width_px == pytest.approx(expect, abs=2)


def test_stochastic_offsets_stratify_and_super_is_regular():
    g, r = 2, 3
    j = UInt32(np.arange(g * g * r))
    u = Array2f(Float(np.full(12, 0.25)), Float(np.full(12, 0.75)))
    o = sample_offsets("stochastic", j, g, r, u)
    cells = np.floor(np.stack([np.asarray(o.x), np.asarray(o.y)], 1) * g)
    # Every cell receives exactly r rays.
    _, counts = np.unique(cells, axis=0, return_counts=True)
    assert list(counts) == [r] * (g * g)
    s = sample_offsets("super", UInt32(np.arange(4)), 2, 1, u)
    assert sorted(zip(np.asarray(s.x), np.asarray(s.y), strict=True)) == [
        (0.25, 0.25), (0.25, 0.75), (0.75, 0.25), (0.75, 0.75)]
    assert grid_size(16, 1) == 4 and grid_size(18, 2) == 3 and grid_size(1, 4) == 1


def test_seeds_reproduce_and_differ():
    s = lit_sphere((4, 0.3, 0.2))
    a = render_np(s, width=W, height=H, spp=4, seed=1)
    b = render_np(s, width=W, height=H, spp=4, seed=1)
    c = render_np(s, width=W, height=H, spp=4, seed=2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_antialiasing_modes_agree_on_the_edge_coverage():
    """Every mode estimates the same pixel integral: the sphere's total image radiance."""
    s = lit_sphere((6, 0.2, 0.1))
    ref = render_np(s, width=W, height=H, aa="super", plots=8).sum()
    for aa, kw in (("stochastic", {"spp": 64}), ("adaptive", {"aa_depth": 3}),
                   ("none", {})):
        assert render_np(s, width=W, height=H, aa=aa, **kw).sum() == pytest.approx(
            ref, rel=0.02), aa


def test_adaptive_on_a_smooth_image_traces_only_corners():
    from rtref.rendering.render import render_result

    s = scene_of(background=(0.3, 0.3, 0.3))
    r = render_result(s, integrator="whitted", width=W, height=H, aa="adaptive")
    assert r.film.timing.samples == (W + 1) * (H + 1)
    assert np.asarray(r.film.image) == pytest.approx(0.3)


def test_options_precedence_and_defaults():
    s = Scene()
    s.render.width, s.render.spp = 100, 9
    o = resolve_options(s, width=50)
    assert (o.width, o.height, o.spp, o.plots, o.aa, o.max_depth) == (
        50, 192, 9, 3, "stochastic", 8)


def test_stochastic_rays_past_the_last_full_grid_are_uniform():
    """spp = 5 on a 2 x 2 grid: rays 0-3 cover the cells, ray 4 is uniform over the
    pixel (a fifth ray in cell 0 would weight it twice)."""
    u = Array2f(Float(np.full(5, 0.9)), Float(np.full(5, 0.9)))
    o = sample_offsets("stochastic", UInt32(np.arange(5)), 2, 1, u, spp=5)
    assert (float(o.x[4]), float(o.y[4])) == pytest.approx((0.9, 0.9))
    assert (float(o.x[0]), float(o.y[0])) == pytest.approx((0.45, 0.45))


@pytest.mark.parametrize("spp,plots", [(5, 2), (512, 22), (7, 2), (10, 3)])
def test_stochastic_offsets_are_uniform_over_the_pixel_for_any_spp(spp, plots):
    """Each ray's offset, averaged over the pixel's rays, must be uniform on the pixel:
    the fraction in the left half is 1/2 (it was 3/5 for spp = 5 on a 2 x 2 grid, as the
    fifth ray went to cell 0 again). 4000 pixels' worth of random u, 5-sigma bound."""
    rng = np.random.default_rng(4)
    n = 4000
    j = UInt32(np.tile(np.arange(spp), n))
    u = Array2f(Float(rng.random(n * spp).astype(np.float32)),
                Float(rng.random(n * spp).astype(np.float32)))
    o = sample_offsets("stochastic", j, plots, 1, u, spp=spp)
    left = (np.asarray(o.x) < 0.5).mean()
    top = (np.asarray(o.y) < 0.5).mean()
    se = 0.5 / np.sqrt(n * spp)
    assert abs(left - 0.5) < 5 * se and abs(top - 0.5) < 5 * se


@pytest.mark.parametrize("w,h", [(40, 30), (24, 18), (7, 5), (1, 1), (5, 3), (3, 9),
                                 (10, 4), (5, 8)])
def test_lanes_cover_every_pixel_once_in_squares(w, h):
    """The lanes' pixels are a permutation of the film's, ``pixel_lanes`` is its
    inverse, and every ``TILE^2`` lanes of a full band on a film whose width TILE
    divides form a ``TILE`` x ``TILE`` square. Fails if a size leaves a pixel out or
    renders one twice (its image would have a hole and a doubled sample). Sizes whose
    last SIMD packet reaches past the image by a whole band (10 x 4, 5 x 8) crashed the
    process with a division by 0 in the padding lanes."""
    # Lanes numbered in the kernel, as a pass numbers them (an array read from memory
    # would give the padding lanes 0).
    x, y = (np.asarray(c) for c in lane_pixels(dr.arange(UInt32, w * h), w, h))
    assert x.max() < w and y.max() < h
    assert np.array_equal(np.sort(y * w + x), np.arange(w * h))
    back = np.asarray(pixel_lanes(UInt32(x), UInt32(y), w, h))
    assert np.array_equal(back, np.arange(w * h))
    if w % TILE == 0 and h >= TILE:
        for first in range(0, TILE * w, TILE * TILE):
            xs, ys = x[first:first + TILE * TILE], y[first:first + TILE * TILE]
            assert np.ptp(xs) == TILE - 1 and np.ptp(ys) == TILE - 1
