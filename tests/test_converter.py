"""The Mitsuba converter (``rtref.convert``): every scene loads, the structure is right,
and where the conversion is exact Mitsuba's ``path`` renders rtref's image within noise.

Statistical agreement (``test_renders_agree``). rtref's path tracer renders ``SPP``
samples per pixel (seed 11); Mitsuba renders ``REPLICAS`` independent images of
``SPP / REPLICAS`` samples (seeds 0 .. REPLICAS - 1) of the converted scene, whose mean is
its estimate and whose spread over ``REPLICAS`` its variance; rtref's variance is its
film's (the sample variance of a pixel's rays over their number). For every 8 x 8 block
and channel and for the whole image's mean per channel, the difference of the two means
over its standard error (variances of independent pixels add) is referred to the normal
distribution, with Bonferroni's correction over all those comparisons, so that a true
agreement fails with probability at most :data:`FALSE_POSITIVE_RATE` per scene. The
block sums have hundreds of degrees of freedom (64 pixels, each with ``SPP - 1`` and
``REPLICAS - 1``), so the normal reference is adequate. Where neither image varies (a
block of sky) they must agree within float32 rounding (:data:`ABS_FLOOR`,
:data:`REL_FLOOR`). Seeds are fixed, so the outcome is deterministic.

``SPP`` is a square (20^2): rtref's stochastic antialiasing puts ray j in cell j mod g^2
of a g x g grid, g = isqrt(spp), so with spp = 512 (g = 22) 28 cells get two rays and
the pixel estimate is weighted toward them; where a pixel is not uniform that is a bias
(measured: report scenes 3 and 4 and the photon caustic fail at sphere edges against a
black background with spp = 512, and pass with 576 and 400).
"""

from __future__ import annotations

import copy
import functools
import math
import time
import warnings
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pytest

import rtref
from rtref.convert import ConversionWarning, convert, convert_file, to_mitsuba
from rtref.convert.approximations import phong_alpha
from rtref.convert.materials import surface_bsdf
from rtref.convert.notes import Notes
from rtref.rendering.render import render_result
from rtref.scene.description import Background, Camera, Light, Plane, Scene, Sphere, Transform
from rtref.scene.surface import Surface

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")
import manifold3d  # noqa: E402, F401  (CSG meshes; tests/conftest.py says how to install)

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "scenes").glob("*.xml"))
CONVERT_SECONDS = 10.0  # the converter's budget for any shipped scene


# ---- Every shipped scene converts and loads ----


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_scene_converts_and_loads(path, tmp_path):
    """``load_dict`` of ``to_mitsuba`` and ``load_file`` of the written XML (with its
    PLY and EXR files beside it) give scenes with the same shapes and emitters; the
    conversion takes under 10 s."""
    scene = rtref.load(path)
    t0 = time.perf_counter()
    conversion = convert(scene, width=32, height=24, spp=4)
    seconds = time.perf_counter() - t0
    assert seconds < CONVERT_SECONDS, f"{path.name}: conversion took {seconds:.1f} s"
    from_dict = mi.load_dict(conversion.to_dict())
    out = tmp_path / f"{path.stem}.xml"
    written = conversion.write_xml(out)
    assert all(p.parent == tmp_path and p.exists() for p in written)
    from_file = mi.load_file(str(out))

    def summary(s):
        # Mitsuba's XML loader merges meshes that share a BSDF: compare triangle counts.
        faces = sum(x.face_count() for x in s.shapes() if isinstance(x, mi.Mesh))
        analytic = sorted(x.class_name() for x in s.shapes() if not isinstance(x, mi.Mesh))
        return faces, analytic, sorted(x.class_name() for x in s.emitters())

    assert summary(from_dict) == summary(from_file)
    assert len(from_dict.shapes()) > 0
    text = out.read_text()
    for message in conversion.warnings:
        assert message.replace("--", "- -") in text


# ---- Structure ----


def test_camera_frame_puts_plus_y_on_the_left():
    """A tilted camera; an emitting sphere at its +y shows in the left half of
    Mitsuba's image, one at its +z in the top half (the scene format's frame)."""
    cam = Camera(fov=60, transform=Transform(position=(0.5, -0.2, 0.3),
                                             rotate=(0.05, 0.03, 0.1)))
    R = cam.transform.rotation_matrix()
    w, h = 32, 24
    for offset, where in (((0.0, 1.5, 0.0), "left"), ((0.0, 0.0, 1.0), "top")):
        centre = np.array(cam.transform.position) + R @ (np.array([5.0, 0, 0]) + offset)
        scene = Scene(objects=[Sphere(radius=0.5, transform=Transform(tuple(centre)),
                                      surface=Surface(color=(0, 0, 0), emission=(1, 1, 1)))],
                      camera=cam)
        img = np.asarray(mi.render(mi.load_dict(to_mitsuba(scene, width=w, height=h, spp=4,
                                                           max_depth=1)), seed=0))
        rows, cols = np.nonzero(img.sum(axis=-1) > 0.5)
        row, col = rows.mean(), cols.mean()
        if where == "left":
            assert col < w / 2 - 4 and abs(row - h / 2) < 2, (row, col)
        else:
            assert row < h / 2 - 4 and abs(col - w / 2) < 2, (row, col)


def test_default_scene_plugins():
    """Emitter, shape and BSDF types of the default scene, and the values they carry."""
    scene = rtref.load(ROOT / "scenes" / "default.xml")
    tree = convert(scene).tree
    sensor = tree["sensor"]
    assert (sensor["type"], sensor["fov_axis"], sensor["film"]["rfilter"]["type"],
            sensor["sampler"]["type"]) == ("perspective", "x", "box", "independent")
    assert (sensor["film"]["width"], sensor["film"]["height"]) == (256, 192)
    assert tree["integrator"] == {"type": "path", "max_depth": 8, "rr_depth": 5,
                                  "hide_emitters": False}
    key = tree["light_key"]
    assert key["type"] == "point"
    assert key["intensity"].value == pytest.approx((30.0, 28.5, 25.5))
    assert tree["environment"]["type"] == "constant"
    assert tree["environment"]["radiance"].value == pytest.approx((0.35, 0.45, 0.6))
    matte = tree["sphere_matte"]
    assert matte["type"] == "sphere"
    assert matte["bsdf"]["type"] == "twosided"
    assert matte["bsdf"]["bsdf"]["type"] == "diffuse"
    glass = tree["sphere_glass"]["bsdf"]
    assert (glass["type"], glass["weight"]) == ("blendbsdf", pytest.approx(0.95))
    assert glass["bsdf_1"] == {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}
    mirror = tree["sphere_mirror"]["bsdf"]["bsdf"]
    assert mirror["weight"] == pytest.approx(0.85)
    assert mirror["bsdf_1"] == {"type": "conductor", "material": "none"}
    assert [tree[k]["type"] for k in ("cylinder_pillar", "cylinder_pillar_top",
                                      "cylinder_pillar_bottom")] == ["cylinder", "disk", "disk"]
    assert tree["plane_floor"]["type"] == "mesh"
    ms = mi.load_dict(convert(scene).to_dict())
    assert sorted(e.class_name() for e in ms.emitters()) == [
        "ConstantBackgroundEmitter", "PointLight", "PointLight"]


def _lobe_weights(bsdf: dict, w: float = 1.0, out: dict | None = None) -> dict:
    """Multiply out nested blendbsdf weights: {lobe type: total weight}."""
    out = {} if out is None else out
    if bsdf["type"] == "blendbsdf":
        _lobe_weights(bsdf["bsdf_0"], w * (1 - bsdf["weight"]), out)
        _lobe_weights(bsdf["bsdf_1"], w * bsdf["weight"], out)
    elif bsdf["type"] in ("twosided", "bumpmap"):
        _lobe_weights(bsdf["bsdf"], w, out)
    else:
        out[bsdf["type"]] = out.get(bsdf["type"], 0.0) + w
    return out


def test_mixture_weights_multiply_out():
    s = Surface(color=(0.5, 0.4, 0.3), ks=0.2, kr=0.1,
                kt=0.3)
    from rtref.convert.textures import Images

    tree = surface_bsdf(s, 1.0, Notes(), "here", Images())
    assert _lobe_weights(tree) == pytest.approx(
        {"diffuse": 0.4, "roughconductor": 0.2, "conductor": 0.1, "dielectric": 0.3})
    assert tree["bsdf_1"]["type"] == "dielectric"  # not inside twosided
    assert tree["bsdf_0"]["type"] == "twosided"


def test_mitsuba_blendbsdf_child_order():
    """Mitsuba's blendbsdf gives weight w to its *second* child (the converter's
    ``bsdf_1``), in a dictionary and in XML alike."""
    black = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0, 0, 0]}}
    white = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [1, 1, 1]}}
    b = mi.load_dict({"type": "blendbsdf", "weight": 1.0, "bsdf_0": black, "bsdf_1": white})
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    value = b.eval(mi.BSDFContext(), si, mi.Vector3f(0, 0, 1))
    assert float(value[0][0]) == pytest.approx(1 / math.pi, rel=1e-5)


def _delta_weights(bsdf: dict, n: int = 20000) -> np.ndarray:
    """Mean sample weight (RGB) of a BSDF's delta-reflection samples at normal
    incidence, and their share of all samples."""
    import drjit as dr

    b = mi.load_dict(bsdf)
    rng = np.random.default_rng(5)
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    u = [mi.Float(rng.random(n).astype(np.float32)) for _ in range(3)]
    bs, w = b.sample(mi.BSDFContext(), si, u[0], mi.Point2f(u[1], u[2]))
    delta = (np.asarray(bs.sampled_type) & int(mi.BSDFFlags.DeltaReflection)) > 0
    return np.asarray(w)[:, delta].mean(axis=1), delta.mean()


def test_mitsuba_blendbsdf_biases_delta_samples_and_rtref_blend_does_not():
    """rtref.convert.mitsuba_plugins: Mitsuba 3.9.1's blendbsdf weights a glass
    reflection sample mixed with 30% orange diffuse by (0.7 F + 0.3 C/pi) /
    (0.7 F + 0.3/pi) instead of 1 (F = 0.04 at normal incidence); rtref_blend keeps 1.
    If this starts failing for blendbsdf, Mitsuba fixed it and the converter's warning
    can go."""
    from rtref.convert.mitsuba_plugins import register

    register()
    C = np.array([0.9, 0.6, 0.3])
    children = {"bsdf_0": {"type": "diffuse", "reflectance": {"type": "rgb",
                                                             "value": C.tolist()}},
                "bsdf_1": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}}
    F, w = 0.04, 0.7
    biased, share = _delta_weights({"type": "blendbsdf", "weight": w, **children})
    assert biased == pytest.approx((w * F + (1 - w) * C / np.pi) / (w * F + (1 - w) / np.pi),
                                   rel=1e-4)
    exact, share_exact = _delta_weights({"type": "rtref_blend", "weight": w, **children})
    assert exact == pytest.approx(np.ones(3), rel=1e-6)
    assert share == pytest.approx(w * F, rel=0.05) and share_exact == pytest.approx(share)


def test_plugin_scene_loads_from_xml(tmp_path):
    """With plugins=True the XML names rtref_phong and rtref_blend, says to register
    them, and loads once they are registered."""
    from rtref.convert.mitsuba_plugins import register

    conversion = convert(rtref.load(ROOT / "scenes" / "default.xml"), plugins=True)
    assert conversion.plugins == ["rtref_blend", "rtref_phong"]
    out = tmp_path / "default.xml"
    conversion.write_xml(out)
    text = out.read_text()
    assert 'type="rtref_phong"' in text and "mitsuba_plugins.register()" in text
    register()
    assert len(mi.load_file(str(out)).shapes()) == len(mi.load_dict(
        conversion.to_dict()).shapes())


def _hemisphere_grid(n: int = 300):
    u = (np.arange(n) + 0.5) / n
    cz, phi = np.meshgrid(u, 2 * np.pi * u, indexing="ij")
    sz = np.sqrt(1 - cz**2)
    wo = np.stack([sz * np.cos(phi), sz * np.sin(phi), cz], -1).reshape(-1, 3)
    return wo, 2 * np.pi / n**2


def _lobe(alpha: float, theta_i: float, wo: np.ndarray) -> np.ndarray:
    b = mi.load_dict({"type": "roughconductor", "material": "none",
                      "distribution": "beckmann", "alpha": alpha})
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(math.sin(theta_i), 0.0, math.cos(theta_i))
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    d = mi.Vector3f(*(mi.Float(np.ascontiguousarray(c, np.float32)) for c in wo.T))
    return np.asarray(b.eval(mi.BSDFContext(), si, d)[0], dtype=np.float64)


@pytest.mark.parametrize("n", [10, 20, 40, 100])
def test_phong_substitute_error_is_as_documented(n):
    """rtref.convert.approximations: the Beckmann stand-in for the normalised Phong lobe is
    within 1% (L1 of f cos over the hemisphere) at normal incidence, and at 60 degrees
    reflects about 1/cos(60) = 2 times the Phong lobe's energy."""
    wo, dw = _hemisphere_grid()

    def phong(theta_i):
        r = np.array([-math.sin(theta_i), 0.0, math.cos(theta_i)])
        return (n + 2) / (2 * np.pi) * np.clip(wo @ r, 0, None) ** n * wo[:, 2]

    l1 = np.abs(phong(0.0) - _lobe(phong_alpha(n), 0.0, wo)).sum() * dw
    assert l1 < 0.01
    ratio = _lobe(phong_alpha(n), math.radians(60), wo).sum() / phong(math.radians(60)).sum()
    assert 1.9 < ratio < 2.05


def test_difference_parts_keep_their_surfaces_and_face_out():
    """Report scene 7: the red sphere's part faces out of it, the blue cutter's part
    faces into the blue sphere (out of the result), each with its own colour."""
    scene = rtref.load(ROOT / "scenes" / "7-csg-difference.xml")
    tree = convert(scene).tree
    parts = {k: v for k, v in tree.items() if k.startswith("csg_")}
    assert len(parts) == 2
    for leaf in scene.objects[:2]:
        part = next(v for k, v in parts.items() if k.endswith(f"_{leaf.name}"))
        centre = np.array([4.0, 0.0, 0.0]) + Transform(rotate=(0.03, 0, 0.02)).rotation_matrix() \
            @ np.array(leaf.transform.position)
        data = part["data"]
        outward = np.einsum("ij,ij->i", data.normals, data.positions - centre)
        sign = 1.0 if leaf.name == "A" else -1.0
        assert np.all(sign * outward > 0), leaf.name
        lobes = part["bsdf"]["bsdf"]["bsdf_0"]
        assert lobes["reflectance"].value == pytest.approx(leaf.surface.color)
        # Vertices lie on the analytic sphere (new ones on the intersection, within tol).
        assert np.abs(np.linalg.norm(data.positions - centre, axis=1) - 1.0).max() < 1e-3


# ---- CSG meshes: projected areas against the analytic solids ----


def _only(scene: Scene, root_name: str | None) -> Scene:
    """The scene with only its CSG root (``root_name``, or the only CSG root)."""
    from rtref.scene.description import CSG

    keep = [o for o in scene.roots if isinstance(o, CSG) and (root_name is None or
                                                              o.name == root_name)]
    s = copy.copy(scene)
    s.objects = [o for o in scene.objects if o not in scene.roots or o in keep]
    s.lights, s.background = [], Background()
    return s


def _ortho_hits(scene: Scene, mscene, direction, n: int = 400):
    """Hit masks of a square grid of n x n parallel rays from ``direction``, for rtref's
    analytic solid and Mitsuba's converted meshes, and the grid's cell area."""
    from rtref.core.backend import Array3f, Bool, Float
    from rtref.device import scene as device
    from rtref.geometry.ray import INF, Ray

    bbox = mscene.bbox()
    lo, hi = np.array(bbox.min, float), np.array(bbox.max, float)
    c, rho = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2 * 1.01
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    a = np.cross(d, [0.3, 0.5, 0.8])
    a /= np.linalg.norm(a)
    b = np.cross(d, a)
    g = ((np.arange(n) + 0.5) / n * 2 - 1) * rho
    ga, gb = np.meshgrid(g, g, indexing="ij")
    o = c - 3 * rho * d + ga.reshape(-1, 1) * a + gb.reshape(-1, 1) * b
    o32 = [Float(np.ascontiguousarray(o[:, k], np.float32)) for k in range(3)]
    dv = [Float(np.full(len(o), d[k], np.float32)) for k in range(3)]
    geometry = device.build(scene, 8, 8).geometry
    ours = np.asarray(geometry.intersect(Ray(Array3f(*o32), Array3f(*dv), Float(INF)),
                                         Bool(True)).valid)
    ray = mi.Ray3f(mi.Point3f(*(mi.Float(np.asarray(x)) for x in o32)),
                   mi.Vector3f(*(mi.Float(np.asarray(x)) for x in dv)))
    theirs = np.asarray(mscene.ray_intersect(ray).is_valid())
    return ours, theirs, (2 * rho / n) ** 2


@pytest.mark.parametrize(("name", "root"), [("csg-glass-lens", "lens"),
                                            ("csg-hemisphere", None), ("csg-die", "die")])
def test_csg_projected_area_matches_the_analytic_solid(name, root):
    """The converted lens, hemisphere and die cover the same projected
    area as rtref's analytic CSG within 0.5%, from five directions (measured: at most
    0.2%, the lens)."""
    scene = _only(rtref.load(ROOT / "scenes" / f"{name}.xml"), root)
    mscene = mi.load_dict(convert(scene, width=8, height=8, spp=1).to_dict())
    for direction in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1), (-0.3, 0.8, -0.5)):
        ours, theirs, cell = _ortho_hits(scene, mscene, direction)
        area, mesh_area = ours.sum() * cell, theirs.sum() * cell
        assert ours.sum() > 1000
        assert abs(mesh_area / area - 1) < 0.005, (direction, area, mesh_area)
        # Where they differ: only along the silhouette (a thin band).
        assert np.count_nonzero(ours != theirs) < 0.01 * ours.sum()


# ---- Warnings ----


def test_approximations_are_reported():
    """Phong, Schlick, CSG with curved parts, a whitted scene, textured caps: each is
    reported; exact scenes report nothing."""
    def warnings_of(name, **kw):
        return " | ".join(convert(rtref.load(ROOT / "scenes" / f"{name}.xml"), **kw).warnings)

    assert "Phong" in warnings_of("3-highlight")
    assert "whitted" in warnings_of("4-diffuse")
    assert warnings_of("4-diffuse", integrator="path") == ""
    assert "Schlick" in warnings_of("schlick")
    assert "triangle meshes" in warnings_of("csg-hemisphere")
    assert "caps" in warnings_of("texture-floor")
    assert "unbounded" in warnings_of("11-cornell-area")
    assert "mixes delta lobes" in warnings_of("2-mirror")
    for exact in ("bench-path", "glass-under-area-light", "furnace", "csg-box"):
        assert convert(rtref.load(ROOT / "scenes" / f"{exact}.xml"),
                       integrator="path").exact, exact
    for exact in ("3-highlight", "2-mirror", "default", "9-bumpmap"):  # with rtref_*
        assert convert(rtref.load(ROOT / "scenes" / f"{exact}.xml"), integrator="path",
                       plugins=True).exact, exact


def test_to_mitsuba_issues_conversion_warnings(tmp_path):
    scene = rtref.load(ROOT / "scenes" / "3-highlight.xml")
    with pytest.warns(ConversionWarning, match="Phong"):
        to_mitsuba(scene, width=8, height=8, integrator="path")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        to_mitsuba(rtref.load(ROOT / "scenes" / "furnace.xml"), width=8, height=8)


def test_convert_file_prints_warnings_and_writes_beside(tmp_path, capsys):
    out = tmp_path / "die.xml"
    conversion = convert_file(ROOT / "scenes" / "texture-die.xml", out)
    err = capsys.readouterr().err
    assert "rtref: warning:" in err and "Phong" in err
    assert not conversion.exact
    assert sorted(p.suffix for p in tmp_path.iterdir() if p != out) == \
        [".exr"] + [".ply"] * 13
    assert "not exact" in out.read_text()


# ---- Renders agree where the conversion is exact ----

W, H = 64, 48
SPP = 400  # 20^2: rtref's stratified grid fills evenly (see the module docstring)
REPLICAS = 25
MAX_DEPTH = 6
BLOCK = 8
FALSE_POSITIVE_RATE = 1e-3  # per scene
ABS_FLOOR = 1e-6
REL_FLOOR = 1e-5


def _diffuse_area_env() -> Scene:
    """Diffuse spheres on a floor, an emitting sphere, a uniform environment."""
    def ball(r, x, y, z, color, emission=None):
        return Sphere(radius=r, transform=Transform((x, y, z)),
                      surface=Surface(color=color, emission=emission))

    return Scene(
        objects=[Plane(transform=Transform((0, 0, -1)), surface=Surface(color=(0.6,) * 3)),
                 ball(0.8, 5.0, 0.9, -0.2, (0.8, 0.3, 0.2)),
                 ball(0.6, 5.5, -1.0, -0.4, (0.85, 0.85, 0.85)),
                 ball(0.4, 4.5, -0.3, 1.6, (0, 0, 0), emission=(8.0, 8.0, 7.0))],
        background=Background(color=(0.2, 0.25, 0.3)),
        camera=Camera(fov=50, transform=Transform((-0.5, 0, 1), (0, 0.06, 0))))


def _textured() -> Scene:
    """``scenes/texture-floor.xml`` without its Phong highlight (a textured, offset floor
    and a textured cylinder with caps), plus a diffuse bump-mapped sphere and a point
    light: textures on every shape kind and a bump map, all exact."""
    scene = rtref.load(ROOT / "scenes" / "texture-floor.xml")
    can = scene.objects[1]
    can.surface.ks = 0.0
    bumpy = rtref.load(ROOT / "scenes" / "9-bumpmap.xml").objects[0]
    bumpy.surface.ks = 0.0
    bumpy.radius = 0.7
    bumpy.transform = Transform((4.2, -1.4, -0.3), (0.1, 0.05, 0.0))
    scene.objects.append(bumpy)
    return scene


def _texture_offset() -> Scene:
    """A chequered sphere whose texture is scaled by (2, 1) and offset by (0.125, 0.0625)
    of the image: not whole squares of the 8 x 8 checker, so a lost offset shows (a
    shift by whole squares, as in ``texture-floor``, looks the same)."""
    from dataclasses import replace

    checker = rtref.load(ROOT / "scenes" / "texture-floor.xml").objects[0].surface.texture
    texture = replace(checker, scale=(2.0, 1.0), offset=(0.125, 0.0625))
    return Scene(
        objects=[Sphere(radius=1.0, transform=Transform((4.0, 0.0, 0.0), (0.3, 0.2, 0.1)),
                        surface=Surface(texture=texture))],
        lights=[Light(intensity=20.0, position=(0.0, 1.0, 2.0))],
        background=Background(color=(0.1, 0.1, 0.1)),
        camera=Camera(fov=40))


# Custom scenes (plugins off: every built-in mapping they use is exact) and every shipped
# scene, converted with plugins (Phong and delta/smooth mixtures exact,
# rtref.convert.mitsuba_plugins). Textured caps' 7.5e-5 r overhang counts as exact here.
CUSTOM = {"diffuse-area-env": _diffuse_area_env, "textured": _textured,
          "texture-offset": _texture_offset}
# The shipped scenes whose conversion stays approximate even with the plugins, and the
# word their warning contains: their geometry is checked by the CSG projected-area test
# and Schlick's stand-in by its own warning, not by rendering (the renders differ by
# design). ``test_approximate_scenes_are_the_listed_ones`` keeps this list true.
APPROXIMATE = {
    "11-cornell-area": "unbounded", "11-cornell-point": "unbounded",
    "5-csg-union": "triangle meshes", "6-csg-intersection": "triangle meshes",
    "7-csg-difference": "triangle meshes", "csg-die": "triangle meshes",
    "csg-glass-lens": "triangle meshes", "csg-hemisphere": "triangle meshes",
    "texture-die": "triangle meshes", "schlick": "Schlick",
}
ALL_CASES = [*CUSTOM, *(p.stem for p in SCENES)]
CASES = [name for name in ALL_CASES if name not in APPROXIMATE]


def _scene(name: str) -> Scene:
    return CUSTOM[name]() if name in CUSTOM else rtref.load(ROOT / "scenes" / f"{name}.xml")


def _convert_case(name: str, spp: int, width: int = W, height: int = H):
    """The conversion every render test uses: path tracing, stochastic antialiasing,
    plugins for the shipped scenes."""
    return convert(_scene(name), integrator="path", width=width, height=height,
                   aa="stochastic", spp=spp, max_depth=MAX_DEPTH, plugins=name not in CUSTOM)


def _inexact(conversion) -> list[str]:
    return [w for w in conversion.warnings if "caps" not in w]


def test_approximate_scenes_are_the_listed_ones():
    """Exactly the scenes in APPROXIMATE convert approximately (with the plugins), each
    for the listed reason; a scene that becomes exact must move into the render test."""
    for name in ALL_CASES:
        inexact = _inexact(_convert_case(name, spp=1, width=8, height=8))
        if name in APPROXIMATE:
            assert any(APPROXIMATE[name] in w for w in inexact), (name, inexact)
        else:
            assert inexact == [], (name, inexact)


@functools.cache
def _renders(name: str):
    scene = _scene(name)
    conversion = _convert_case(name, SPP // REPLICAS)
    assert _inexact(conversion) == [], (name, conversion.warnings)
    film = render_result(scene, integrator="path", spp=SPP, width=W, height=H, seed=11,
                         max_depth=MAX_DEPTH, aa="stochastic").film
    a, var_a = (np.asarray(x, dtype=np.float64) for x in (film.image, film.variance))
    ms = mi.load_dict(conversion.to_dict())
    reps = np.stack([np.asarray(mi.render(ms, spp=SPP // REPLICAS, seed=s), np.float64)
                     for s in range(REPLICAS)])
    return conversion, (a, var_a, reps.mean(0), reps.var(0, ddof=1) / REPLICAS)


def _block_sum(x: np.ndarray) -> np.ndarray:
    h, w, c = x.shape
    return x.reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, c).sum(axis=(1, 3))


@pytest.mark.statistical
@pytest.mark.parametrize("name", CASES)
def test_renders_agree(name):
    """Block and image means of rtref's and Mitsuba's renders agree (module docstring:
    normal z-test, Bonferroni over (W/8)(H/8)3 + 3 comparisons, FPR 1e-3)."""
    conversion, renders = _renders(name)
    a, var_a, b, var_b = renders
    diffs, ses, floors = [], [], []
    for f, n in ((_block_sum, BLOCK * BLOCK), (lambda x: x.sum(axis=(0, 1)), W * H)):
        diffs.append(np.ravel(f(a - b) / n))
        ses.append(np.ravel(np.sqrt(f(var_a + var_b)) / n))
        floors.append(np.ravel(ABS_FLOOR + REL_FLOOR * f(np.maximum(a, b)) / n))
    diff, se, floor = (np.concatenate(x) for x in (diffs, ses, floors))
    z = NormalDist().inv_cdf(1 - FALSE_POSITIVE_RATE / (2 * diff.size))
    tol = z * se + floor
    worst = int(np.argmax(np.abs(diff) / tol))
    assert np.all(np.abs(diff) <= tol), (
        f"{np.count_nonzero(np.abs(diff) > tol)} of {diff.size} means differ; worst "
        f"{worst}: rtref - Mitsuba = {diff[worst]:.3e}, tolerance {tol[worst]:.3e} "
        f"({z:.2f} standard errors)")


# ---- The written XML renders as the dictionary ----

FILE_W, FILE_H = 32, 24
DIVERGED_SHARE = 0.05


@pytest.mark.parametrize("name", ALL_CASES)
def test_written_file_renders_as_the_dict(name, tmp_path):
    """``mitsuba.load_file`` of the written XML (PLY meshes, EXR images, 4x4 transforms,
    the rtref_* plugins) renders the image ``load_dict`` of the dictionary renders, at
    the same seed and 1 sample per pixel: the dictionary is what ``test_renders_agree``
    checks against rtref, so the file is checked through it, feature by feature.

    The XML reader and ``ScalarTransform4f`` round transforms differently in the last
    float32 bit, so a rare path takes another branch and its pixel differs by more than
    rounding: at most 1.0% of the pixels of any case (measured; ``textured``), so
    more than ``DIVERGED_SHARE`` (5%) is a difference in the scene. A texture offset
    lost by a 9-value ``to_uv`` matrix changes 27% of ``texture-offset``'s pixels."""
    from rtref.convert.mitsuba_plugins import register

    conversion = _convert_case(name, spp=1, width=FILE_W, height=FILE_H)
    if conversion.plugins:
        register()
    out = tmp_path / f"{name}.xml"
    conversion.write_xml(out)
    from_file = np.asarray(mi.render(mi.load_file(str(out)), seed=3), np.float64)
    from_dict = np.asarray(mi.render(mi.load_dict(conversion.to_dict()), seed=3), np.float64)
    scale = np.maximum(np.abs(from_file), np.abs(from_dict)).max(axis=-1)
    differs = np.abs(from_file - from_dict).max(axis=-1) > 1e-4 * scale + 1e-6
    assert from_dict.max() > 0
    assert differs.mean() <= DIVERGED_SHARE, (
        f"{np.count_nonzero(differs)} of {differs.size} pixels differ; first at "
        f"{np.argwhere(differs)[0].tolist()}")
