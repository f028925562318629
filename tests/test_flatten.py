"""The scene flattened (rtref.scene.flatten): placement through CSG nodes, and the one
bounding sphere that the device scene and the converter share."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import rtref
from rtref.scene.flatten import flatten

SCENE = """<scene>
  <camera fov="45"/>
  <light int="30"><position x="-1" y="1" z="2"/></light>
  <sphere radius="1" name="A"><position x="0" y="0.5" z="0"/></sphere>
  <cylinder radius="0.5" height="2" name="B">
    <surface><color r="0.9" g="0.1" b="0.1"/></surface>
  </cylinder>
  <union left="A" right="B">
    <surface><color r="0.1" g="0.2" b="0.9"/></surface>
    <position x="5" y="0" z="0"/>
    <rotate x="0" y="0" z="0.25"/>
  </union>
  <sphere radius="0.25"><position x="0" y="0" z="-3"/></sphere>
</scene>"""


@pytest.fixture(scope="module")
def scene():
    return rtref.loads(SCENE)


def test_csg_leaves_inherit_the_node_surface_and_transform(scene):
    flat = flatten(scene)
    assert [p.kind for p in flat.free] == ["sphere"]
    (tree,) = flat.trees
    assert tree.expr == ("union", ("leaf", 0), ("leaf", 1)) and tree.depth == 1
    a, b = tree.leaves
    assert a.surface.color == (0.1, 0.2, 0.9)  # none of its own: the node's
    assert b.surface.color == (0.9, 0.1, 0.1)  # its own
    # A quarter turn about z: the sphere's +y offset becomes -x, then the node's +5 x.
    np.testing.assert_allclose(a.position, [4.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(a.rotation @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    assert flat.primitives == flat.free + tree.leaves


def test_bounds_hold_every_finite_primitive_the_lights_and_the_camera(scene):
    flat = flatten(scene)
    centre, radius = flat.bounds
    cam = np.asarray(scene.camera.transform.position, float)
    points = [(cam, 0.0)] + [(np.asarray(light.position, float), 0.0)
                             for light in scene.lights]
    for p in flat.primitives:
        reach = math.hypot(p.obj.radius, getattr(p.obj, "height", 0.0) / 2)
        points.append((p.position, reach))
    for x, reach in points:
        assert np.linalg.norm(x - centre) + reach <= radius * (1 + 1e-12)
    assert any(np.isclose(np.linalg.norm(x - centre) + reach, radius) for x, reach in points)


def test_device_scene_and_converter_share_the_bounds(scene):
    from rtref.convert import convert
    from rtref.device.scene import build

    centre, radius = flatten(scene).bounds
    dev_centre, dev_radius = build(scene, 8, 6).bounds
    np.testing.assert_array_equal(dev_centre, centre)
    assert dev_radius == radius
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sensor = convert(scene, width=8, height=6).tree["sensor"]
    assert sensor["near_clip"] == pytest.approx(1e-5 * radius)
