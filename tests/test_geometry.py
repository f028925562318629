"""Ray-solid intersections against analytic values, hard cases included."""

import math

import numpy as np
import pytest

from helpers import at, scene_of
from rtref.core.backend import Array3f, Bool, Float, dr
from rtref.device.scene import build
from rtref.geometry.ray import Ray
from rtref.scene.description import Cylinder, Plane, Sphere


def geometry(*objects):
    return build(scene_of(*objects), 8, 8).geometry


def hit(objects, o, d, tmax=math.inf):
    g = geometry(*objects) if isinstance(objects, tuple) else geometry(objects)
    d = np.asarray(d, float) / np.linalg.norm(d)
    ray = Ray(Array3f(*map(float, o)), Array3f(*map(float, d)), Float(tmax))
    h = g.intersect(ray, Bool(True), need_uv=True)
    return (bool(h.valid[0]), float(h.t[0]), np.array([h.n[i][0] for i in range(3)]),
            (float(h.uv.x[0]), float(h.uv.y[0])))


def interval(obj, o, d):
    g = geometry(obj).groups[0]
    iv = g.interval(0, Ray(Array3f(*o), Array3f(*d), Float(math.inf)))
    return float(iv.t_in[0]), float(iv.t_out[0])


def test_sphere_head_on():
    valid, t, n, uv = hit(Sphere(radius=1, transform=at(5, 0, 0)), (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(4, abs=1e-6)
    assert n == pytest.approx([-1, 0, 0], abs=1e-6)
    # The point faces -x: phi = pi, on the equator.
    assert uv == pytest.approx((0.5, 0.5), abs=1e-6)


def test_sphere_interval_is_sorted_and_exact():
    t0, t1 = interval(Sphere(radius=2, transform=at(10, 0, 0)), (0, 0, 0), (1, 0, 0))
    assert (t0, t1) == pytest.approx((8, 12), abs=1e-5)


def test_sphere_tangent_and_grazing():
    s = Sphere(radius=1, transform=at(5, 0, 0))
    valid, t, _, _ = hit(s, (0, 1, 0), (1, 0, 0))
    assert valid and t == pytest.approx(5, abs=1e-3)
    y = 1 - 1e-4
    valid, t, n, _ = hit(s, (0, y, 0), (1, 0, 0))
    assert valid and t == pytest.approx(5 - math.sqrt(1 - y * y), abs=1e-4)
    assert hit(s, (0, 1 + 1e-4, 0), (1, 0, 0))[0] is False


def test_ray_starting_on_the_surface_finds_the_far_side():
    valid, t, n, _ = hit(Sphere(radius=1, transform=at(5, 0, 0)), (4, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(2, abs=1e-6)
    assert n == pytest.approx([1, 0, 0], abs=1e-6)


def test_ray_from_inside_sphere():
    valid, t, n, _ = hit(Sphere(radius=3, transform=at(1, 2, 3)), (1, 2, 3), (0, 0, 1))
    assert valid and t == pytest.approx(3, abs=1e-6)
    assert n == pytest.approx([0, 0, 1], abs=1e-6)
    assert interval(Sphere(radius=3, transform=at(1, 2, 3)), (1, 2, 3), (0, 0, 1)) == \
        pytest.approx((-3, 3), abs=1e-6)


@pytest.mark.parametrize("offset", [0.0, 0.5, 0.9])
def test_distant_unit_sphere(offset):
    """10^4 units away the textbook discriminant b^2 - 4ac loses every digit of r^2."""
    D = 1e4
    valid, t, n, _ = hit(Sphere(radius=1, transform=at(D, 0, 0)), (0, offset, 0), (1, 0, 0))
    exact = D - math.sqrt(1 - offset * offset)
    # float32 spacing at 10^4 is 1e-3: the answer is correct to a few ulps.
    assert valid and t == pytest.approx(exact, abs=3e-3)
    assert n[0] == pytest.approx(-math.sqrt(1 - offset * offset), abs=1e-2)


def test_plane_hit_uv_and_parallel_rays():
    floor = Plane(transform=at(0, 0, -1))
    valid, t, n, uv = hit(floor, (0, 0, 0), (1, 0, -1))
    assert valid and t == pytest.approx(math.sqrt(2), abs=1e-6)
    assert n == pytest.approx([0, 0, 1]) and uv == pytest.approx((1, 0), abs=1e-6)
    assert hit(floor, (0, 0, 0), (1, 0, 0))[0] is False  # parallel, above
    assert hit(floor, (0, 0, -2), (1, 0, 0))[0] is False  # parallel, inside the half-space
    assert interval(floor, (0, 0, -2), (1, 0, 0)) == (-math.inf, math.inf)
    assert interval(floor, (0, 0, 0), (1, 0, 0)) == (math.inf, -math.inf)


def test_plane_half_space_interval_from_below():
    t0, t1 = interval(Plane(), (0, 0, -1), (0, 0, 1))
    assert t0 == -math.inf and t1 == pytest.approx(1)


def test_rotated_plane_as_a_wall():
    wall = Plane(transform=at(9, 0, 0, rotate=(0, -0.25, 0)))  # normal -x
    valid, t, n, _ = hit(wall, (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(9, abs=1e-5)
    assert n == pytest.approx([-1, 0, 0], abs=1e-6)


def test_cylinder_side_and_caps():
    c = Cylinder(radius=1, height=2, transform=at(5, 0, 0))
    valid, t, n, uv = hit(c, (0, 0, 0.5), (1, 0, 0))
    assert valid and t == pytest.approx(4, abs=1e-6)
    assert n == pytest.approx([-1, 0, 0], abs=1e-6)
    assert uv == pytest.approx((0.5, 0.75), abs=1e-6)
    valid, t, n, uv = hit(c, (5.5, 0, 5), (0, 0, -1))
    assert valid and t == pytest.approx(4, abs=1e-6)
    assert n == pytest.approx([0, 0, 1], abs=1e-6)
    assert uv == pytest.approx((0.75, 0.5), abs=1e-6)
    valid, t, n, _ = hit(c, (5.5, 0, -5), (0, 0, 1))
    assert valid and t == pytest.approx(4, abs=1e-6) and n == pytest.approx([0, 0, -1])
    # Parallel to the axis, outside the radius: a miss; above the cap, sideways: a miss.
    assert hit(c, (5, 1.5, 5), (0, 0, -1))[0] is False
    assert hit(c, (0, 0, 1.5), (1, 0, 0))[0] is False


def test_rotated_cylinder_lies_along_y():
    # Rx(0.25 turn) maps +z to -y: the axis lies along y, the top cap faces -y.
    c = Cylinder(radius=0.5, height=4, transform=at(0, 0, 0, rotate=(0.25, 0, 0)))
    valid, t, n, _ = hit(c, (0, -10, 0), (0, 1, 0))
    assert valid and t == pytest.approx(8, abs=1e-5)
    assert n == pytest.approx([0, -1, 0], abs=1e-5)


def test_closest_of_several_and_shadow_query():
    objs = (Sphere(radius=1, transform=at(10, 0, 0)), Sphere(radius=1, transform=at(5, 0, 0)),
            Plane(transform=at(0, 0, -3)))
    valid, t, _, _ = hit(objs, (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(4, abs=1e-6)
    g = geometry(*objs)
    ray = Ray(Array3f(0, 0, 0), Array3f(1, 0, 0), Float(3.9))
    assert not bool(g.occluded(ray, Bool(True))[0])
    ray.tmax = Float(4.1)
    assert bool(g.occluded(ray, Bool(True))[0])


def test_many_primitives_take_the_loop_and_agree():
    """Above the unroll limit the scan is a symbolic loop; it must find the same hits."""
    spheres = tuple(Sphere(radius=0.4, transform=at(3 + i, 0.0, 0)) for i in range(20))
    valid, t, _, _ = hit(spheres, (0, 0, 0), (1, 0, 0))
    assert valid and t == pytest.approx(2.6, abs=1e-6)
    valid, t, _, _ = hit(spheres, (30, 0, 0), (-1, 0, 0))
    assert valid and t == pytest.approx(30 - 22.4, abs=1e-5)


def test_sphere_uv_poles_and_longitude():
    s = Sphere(radius=1)
    _, _, _, uv = hit(s, (0, 0, 5), (0, 0, -1))
    assert uv[1] == pytest.approx(0, abs=1e-3)  # +z pole: v = 0
    _, _, _, uv = hit(s, (0, 5, 0), (0, -1, 0))
    assert uv == pytest.approx((0.25, 0.5), abs=1e-6)  # +y: phi = pi/2
    _, _, _, uv = hit(s, (0, -5, 0), (0, 1, 0))
    assert uv == pytest.approx((0.75, 0.5), abs=1e-6)  # -y: phi = 3 pi/2 (in [0, 2 pi))


def test_offset_origin_scales_with_magnitude():
    from rtref.geometry.ray import offset_origin

    for mag in (1.0, 1e4):
        p = Array3f(mag, 0, 0)
        o = offset_origin(p, Array3f(1, 0, 0), Array3f(1, 0, 0))
        moved = float(o.x[0]) - mag
        assert moved > 0 and moved == pytest.approx(2**-18 * (1 + mag), rel=1e-2)
    assert float(dr.abs(offset_origin(Array3f(0, 0, 0), Array3f(0, 0, 1),
                                      Array3f(0, 0, -1)).z)[0]) > 0
