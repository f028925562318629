"""The Mitsuba reader's shapes beyond spheres and meshes, instancing, textures and bump
maps (:mod:`rtref.scene.mitsuba_shapes`, :mod:`rtref.scene.mitsuba_bsdfs`).

The agreement tests render each ``scenes/mitsuba/<plugin>-*.xml`` with rtref's path
tracer from what the reader made of it and with Mitsuba's ``path`` from the file itself,
and compare them pixel by pixel (:func:`rtref.validation.stats.compare`, rtref: the
film's variance; Mitsuba: the spread of 16 seeds). Each fails when its mapping
is wrong: a texture's v not flipped, an instance's matrix dropped, a bump scale halved
(errors injected in the reader while writing them). The other tests compare the
geometry with numpy's own product of the transforms, the polygons' areas with the
circle's, and check that every refusal lands in the one located error.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate
from rtref.scene import SceneError, SceneWarning
from rtref.scene.description import Mesh, Sphere
from rtref.scene.mitsuba_shapes import (
    DISK_RINGS,
    DISK_SEGMENTS,
    TUBE_SEGMENTS,
    disk_local,
    disk_polar,
    outline_error,
    tube_local,
)
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
ALPHA = 1e-3



def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return rtref.load(path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["instance-groups", "cylinder-tube", "disk-light",
                                  "bitmap-textures", "bumpmap-sphere", "bumpmap-rectangle",
                                  "disk-textured"])
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    path = SCENES / f"{name}.xml"
    scene = load_quiet(path)
    test = render_estimate(scene, seed=1, integrator="path", spp=256)
    ref = mitsuba_file_estimate(path, 32)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (name, c.p_value, c.metrics)


def _T(x=0.0, y=0.0, z=0.0):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def _S(x, y=None, z=None):
    return np.diag([x, x if y is None else y, x if z is None else z, 1.0])


def _R(axis, degrees):
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m = np.eye(4)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def _corners(M):
    return CUBE @ M[:3, :3].T + M[:3, 3]


def _same_points(found, expected, atol):
    """Every found point is one of the expected ones and every expected one is found."""
    d = np.linalg.norm(found[:, None, :] - expected[None, :, :], axis=2)
    return d.min(axis=1).max() < atol and d.min(axis=0).max() < atol


def test_instances_place_the_groups_shapes_by_the_product_of_matrices():
    # The file's transforms rebuilt with numpy (Mitsuba composes later elements on the
    # left); dropping the instance's matrix, or applying it on the wrong side, fails.
    scene = load_quiet(SCENES / "instance-groups.xml")
    meshes = [o for o in scene.objects if isinstance(o, Mesh)][1:]  # after the floor
    spheres = [o for o in scene.objects if isinstance(o, Sphere)]
    first = _T(-1.1, -1, 0.2) @ _R("y", 30)
    second = _T(0.2, -1, 1) @ _R("y", -70) @ _S(0.8)
    shear = np.array([[0.5, 0.15, 0, 0], [0, 0.3, 0, 0], [0.1, 0, 0.25, 0], [0, 0, 0, 1]])
    third = _T(0.9, -0.7, -0.5) @ _R("y", 20) @ shear
    small_cube = _T(0.55, 0.2) @ _S(0.2)
    assert len(meshes) == 3 and len(spheres) == 2
    for mesh, M in zip(meshes, [first @ small_cube, second @ small_cube, third],
                       strict=True):
        assert mesh.transform.position == (0, 0, 0) and mesh.scale == 1.0
        assert _same_points(mesh.vertices, _corners(M), 1e-6), M
    # A sheared cube's normals are the inverse transpose's images of the faces' normals.
    n_want = np.linalg.inv(third[:3, :3]).T @ np.array([0.0, 0.0, 1.0])
    n_want /= np.linalg.norm(n_want)
    assert np.min(np.linalg.norm(meshes[2].normals - n_want, axis=1)) < 1e-6
    for sphere, M, r in zip(spheres, [first, second], [0.3, 0.24], strict=True):
        np.testing.assert_allclose(sphere.transform.position, (M @ [0, 0.3, 0, 1])[:3],
                                   atol=1e-6)
        assert sphere.radius == pytest.approx(r, rel=1e-6)


SENSOR = """<sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
    <integer name="height" value="6"/></film></sensor><emitter type="constant"/>"""


def test_a_sphere_stretched_or_mirrored_by_its_instance_is_refused():
    xml = """<scene version="3.0.0">
        <shape type="shapegroup" id="g"><shape type="sphere"/></shape>
        <shape type="instance"><ref id="g"/><transform name="to_world">
            <scale x="1" y="2" z="1"/></transform></shape>
        <shape type="shapegroup" id="h"><shape type="cube"/></shape>
        <shape type="instance"><ref id="h"/><transform name="to_world">
            <scale x="-1" y="1" z="1"/></transform></shape>""" + SENSOR + "</scene>"
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, source_name="i.xml")
    msg = str(e.value)
    assert "(2)" in msg and "i.xml:2:" in msg and "non-uniformly" in msg, msg
    assert "i.xml:5:" in msg and "mirrors" in msg, msg


def _area(P, F):
    return 0.5 * np.linalg.norm(np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]]),
                                axis=1).sum()


def test_disk_and_tube_have_the_circles_area_and_lie_near_it():
    # The polygons' radii are chosen for the exact area (an emitter's power); with the
    # circle's own radius the fan would be 2.5e-5 and the tube 6.3e-6 too small, which
    # the rel=1e-9 comparisons catch.
    P, F = disk_local()
    assert _area(P, F) == pytest.approx(math.pi, rel=1e-9) and len(F) == DISK_SEGMENTS
    Pt, Ft, Nt, UVt = tube_local()
    assert _area(Pt, Ft) == pytest.approx(2 * math.pi, rel=1e-9)
    assert len(Ft) == 2 * TUBE_SEGMENTS
    r = np.linalg.norm(P[1:, :2], axis=1)
    assert outline_error(float(r.max()), DISK_SEGMENTS) < 1.3e-5
    # Outward fronts (counter-clockwise seen from +z, from outside), Mitsuba's UVs.
    n = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    assert np.all(n[:, 2] > 0)
    nt = np.cross(Pt[Ft[:, 1]] - Pt[Ft[:, 0]], Pt[Ft[:, 2]] - Pt[Ft[:, 0]])
    centre = (Pt[Ft[:, 0]] + Pt[Ft[:, 1]] + Pt[Ft[:, 2]]) / 3
    assert np.all(np.sum(nt[:, :2] * centre[:, :2], axis=1) > 0)
    phi = np.arctan2(Pt[:, 1], Pt[:, 0]) % (2 * math.pi)
    u = np.where(UVt[:, 0] == 1.0, 2 * math.pi, phi) / (2 * math.pi)
    np.testing.assert_allclose(UVt, np.column_stack([u, Pt[:, 2]]), atol=1e-12)
    np.testing.assert_allclose(Nt[:, :2], Pt[:, :2] / np.linalg.norm(Pt[:, :2], axis=1,
                                                                      keepdims=True))


def test_a_textured_disks_grid_interpolates_mitsubas_polar_uv():
    """The polar grid of a textured disk (disk_polar): the fan's area, fronts toward +z,
    and at 4e5 random points the interpolated uv against Mitsuba's ``(r, phi / 2 pi)``:
    u within 1 - cos(pi / n), v within 1 / (4 n R r) outside the innermost of the R
    rings and 1 / 2n inside it (the largest errors seen are within 1e-4 of these).
    Fails for the centre's vertices at a segment's first angle (v off by 1 / n there)
    or rings at other radii than their u. (disk-textured.xml against Mitsuba fails for
    u and v swapped.)"""
    P, F, UV = disk_polar()
    assert _area(P, F) == pytest.approx(math.pi, rel=1e-9)
    n = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    assert np.all(n[:, 2] > 0)
    rng = np.random.default_rng(3)
    k = rng.integers(0, len(F), 400_000)
    a, b = rng.random(len(k)), rng.random(len(k))
    flip = a + b > 1
    a[flip], b[flip] = 1 - a[flip], 1 - b[flip]
    w = np.stack([1 - a - b, a, b], axis=1)
    p = np.einsum("ij,ijk->ik", w, P[F][k][:, :, :2])
    uv = np.einsum("ij,ijk->ik", w, UV[F][k])
    r = np.hypot(p[:, 0], p[:, 1])
    v = (np.arctan2(p[:, 1], p[:, 0]) / (2 * math.pi)) % 1.0
    dv = np.abs(uv[:, 1] - v)
    dv = np.minimum(dv, 1 - dv)
    inner = r < 1 / DISK_RINGS
    assert np.abs(uv[:, 0] - r).max() <= 1 - math.cos(math.pi / DISK_SEGMENTS) + 1e-9
    assert np.all(dv[~inner] * r[~inner] <= (1 + 1e-6) / (4 * DISK_SEGMENTS * DISK_RINGS))
    assert dv[inner].max() < 0.5 / DISK_SEGMENTS


def test_placed_disks_and_tubes_keep_the_area_of_mitsubas_shapes():
    scene = load_quiet(SCENES / "cylinder-tube.xml")
    tube = scene.objects[1]
    length = np.linalg.norm(np.subtract((-0.2, 0, 0.5), (-0.6, -1, 0)))
    assert _area(tube.vertices, tube.faces) == pytest.approx(2 * math.pi * 0.45 * length,
                                                             rel=1e-6)
    scene = load_quiet(SCENES / "disk-light.xml")
    light, tilted = scene.objects[1], scene.objects[2]
    assert _area(light.vertices, light.faces) == pytest.approx(math.pi * 0.25, rel=1e-6)
    assert _area(tilted.vertices, tilted.faces) == pytest.approx(math.pi * 0.28, rel=1e-6)
    assert light.surface.emission == (6.0, 5.5, 5.0)
    # The light faces down (+z rotated 90 degrees about x is -y): Mitsuba's front.
    n = np.cross(*(light.vertices[light.faces[0, 1:]] - light.vertices[light.faces[0, 0]]))
    assert n[1] < 0 and abs(n[0]) < 1e-9 * abs(n[1])


def test_a_bitmap_becomes_an_image_map_with_mitsubas_texels_and_v_flipped():
    # to_uv identity (the sphere) is rtref's scale (1, -1), offset (0, 1); the
    # rectangle's to_uv = T(0.25, 0.1) S(2, 1.5) is scale (2, -1.5), offset (0.25, 0.9).
    # Texels: rtref's own PNG reader (sRGB decoded) for the sphere, the 8-bit values
    # over 255 for the raw one.
    from PIL import Image

    from rtref.io.images import read_image

    scene = load_quiet(SCENES / "bitmap-textures.xml")
    sphere, rect = scene.objects[1].surface.texture, scene.objects[2].surface.texture
    assert (sphere.scale, sphere.offset) == ((1.0, -1.0), (0.0, 1.0))
    assert rect.scale == pytest.approx((2.0, -1.5)) and rect.offset == pytest.approx(
        (0.25, 0.9))
    png = SCENES / "bitmap-ramp.png"
    np.testing.assert_allclose(sphere.pixels, read_image(png), rtol=1e-6, atol=1e-7)
    raw = np.asarray(Image.open(png).convert("RGB"), np.float32) / 255
    np.testing.assert_array_equal(rect.pixels, raw)
    assert sphere.file == Path("bitmap-ramp.png")


def test_a_bumpmap_height_is_mitsubas_scale_and_its_shadowing_term_warns():
    surface = load_quiet(SCENES / "bumpmap-sphere.xml").objects[1].surface
    assert surface.bumpmap.height == pytest.approx(0.12)
    assert surface.bumpmap.scale == (4.0, -2.0) and surface.bumpmap.offset == (0.0, 1.0)
    assert surface.color == pytest.approx((0.8, 0.5, 0.3)) and surface.texture is None
    text = (SCENES / "bumpmap-sphere.xml").read_text().replace(
        '<boolean name="use_shadowing_function" value="false"/>', "")
    with pytest.warns(SceneWarning, match="use_shadowing_function"):
        rtref.loads(text, base_dir=SCENES)


@pytest.mark.slow
def test_delta_lobes_under_bump_and_normal_maps_agree_with_mitsuba(tmp_path):
    """Mitsuba's bumpmap and normalmap drop sampled directions on different sides of the
    unmapped and the mapped normal, delta ones included, and so does rtref
    (rtref.materials.shading.Shading.visible). Path against Mitsuba on the same file:
    a smooth plastic under bumpmap-rectangle.xml's heights, and a dielectric rectangle
    under normalmap-sphere.xml's normals seen from its back, where the refracted rays
    leave the glass near grazing. With delta samples exempt from the mask (as rtref had
    them) both fail: p = 1e-92 and p = 0 (relative MSE 0.2 % and 7 %)."""
    import shutil

    from helpers import mitsuba_file_estimate
    from rtref.validation.rejection import render_estimate
    from rtref.validation.stats import compare
    from test_mitsuba_reader import ALPHA

    for png in ("bumpmap-noise.png", "normalmap-waves.png"):
        shutil.copy(SCENES / png, tmp_path / png)
    bump = (SCENES / "bumpmap-rectangle.xml").read_text()
    inner = ('<bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" '
             'value="0.8, 0.5, 0.3"/></bsdf></bsdf>')
    normal = (SCENES / "normalmap-sphere.xml").read_text()
    rough = ('<bsdf type="twosided"><bsdf type="roughconductor"><float name="alpha" '
             'value="0.3"/>\n                <string name="distribution" value="ggx"/>'
             '</bsdf></bsdf>')
    assert inner in bump and rough in normal and 'angle="-35"' in normal
    files = {"plastic": bump.replace(inner, '<bsdf type="plastic"/>'),
             "glass": normal.replace(rough, '<bsdf type="dielectric"/>').replace(
                 'angle="-35"', 'angle="145"')}
    for name, text in files.items():
        path = tmp_path / f"{name}.xml"
        path.write_text(text)
        test = render_estimate(rtref.load(path), seed=1, integrator="path", spp=256)
        c = compare(test, mitsuba_file_estimate(path, 32), alpha=ALPHA)
        assert c.verdict == "same", (name, c.p_value, c.metrics)


def test_plugins_without_an_equivalent_are_listed_in_one_error():
    xml = """<scene version="3.0.0">
        <shape type="sphere"><bsdf type="principled"/></shape>
        <shape type="sphere"><bsdf type="hair"/></shape>
        <shape type="sphere"><bsdf type="polarizer"><texture type="bitmap"
            name="theta"><string name="filename" value="bitmap-ramp.png"/></texture>
            </bsdf></shape>
        <shape type="sphere"><bsdf type="diffuse"><texture type="mesh_attribute"
            name="reflectance"/></bsdf></shape>
    </scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="p.xml")
    msg = str(e.value)
    for line, tag in [(2, "principled"), (3, "hair"), (4, "polarizer"),
                      (7, "mesh_attribute")]:
        assert f'p.xml:{line}:' in msg and f'type="{tag}">: not supported' in msg, tag
    assert "(4)" in msg


def test_values_without_an_equivalent_are_listed_in_one_error():
    tex = '<texture type="bitmap" name="reflectance"><string name="filename" ' \
          'value="bitmap-ramp.png"/>'
    bump = tex.replace(' name="reflectance"', "") + "</texture>"
    xml = f"""<scene version="3.0.0">
        <shape type="sphere"><bsdf type="diffuse">{tex}
            <string name="wrap_mode" value="mirror"/></texture></bsdf></shape>
        <shape type="sphere"><bsdf type="diffuse">{tex}
            <string name="wrap_mode" value="clamp"/></texture></bsdf></shape>
        <shape type="sphere"><bsdf type="diffuse">{tex}<transform name="to_uv">
            <rotate z="1" angle="30"/></transform></texture></bsdf></shape>
        <shape type="disk"><bsdf type="bumpmap">{bump}<bsdf type="diffuse"/></bsdf></shape>
        <shape type="sphere"><bsdf type="blendbsdf"><float name="weight" value="0.5"/>
            <bsdf type="diffuse">{tex}</texture></bsdf><bsdf type="diffuse"/></bsdf></shape>
        <shape type="sphere"><bsdf type="twosided"><bsdf type="bumpmap">
            <texture type="bitmap"><string name="filename" value="bumpmap-noise.png"/>
            </texture><bsdf type="diffuse"/></bsdf></bsdf></shape>
        <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="8"/>
            <integer name="height" value="6"/></film><float name="principal_point_offset_x"
            value="0.1"/></sensor><emitter type="constant"/>
    </scene>"""
    with pytest.raises(SceneError) as e:
        rtref.loads(xml, base_dir=SCENES, source_name="q.xml")
    msg = str(e.value)
    for line, what in [(2, "'wrap_mode' mirror"), (4, "'wrap_mode' clamp"),
                       (6, "rotates, shears"), (8, "bump or normal map on a disk"),
                       (9, "textured diffuse lobe mixed"), (11, "bumpmap inside another"),
                       (14, "principal_point_offset_x")]:
        assert f"q.xml:{line}:" in msg and what in msg, (line, what, msg)
    assert "(7)" in msg, msg
