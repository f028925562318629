"""The XML scene reader against ``shared/spec/scene-format.md``: elements, defaults, errors."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rtref.scene import (
    CSG,
    BumpMap,
    Cylinder,
    Location,
    Plane,
    SceneError,
    SceneWarning,
    Sphere,
    Surface,
    load,
    loads,
)

# Any SceneWarning a test does not ask for is a failure: the reader must not cry wolf.
pytestmark = pytest.mark.filterwarnings("error::rtref.scene.xml_reader.SceneWarning")


def wrap(body: str, camera: str = "<camera/>") -> str:
    """A valid scene around ``body``, which starts at line 4, column 1."""
    return f'<scene>\n{camera}\n<light int="1"/>\n{body}\n</scene>'


def bad(xml: str, *needles: str, at: tuple[int, int] | None = None, **kw) -> str:
    """Assert ``xml`` is refused with a located message containing ``needles``."""
    with pytest.raises(SceneError) as info:
        loads(xml, **kw)
    msg = str(info.value)
    assert re.match(r"<string>:\d+:\d+: ", msg), msg
    if at is not None:
        assert msg.startswith(f"<string>:{at[0]}:{at[1]}: "), msg
        assert info.value.location == Location("<string>", *at)
    for needle in needles:
        assert needle in msg, msg
    assert "expected" in msg, msg
    return msg


@pytest.fixture
def images():
    """The image module the reader calls (imported lazily, as the reader does)."""
    return importlib.import_module("rtref.io.images")


def png(path: Path, rows=((255, 0, 0), (0, 0, 255))) -> Path:
    """A 1-pixel-wide PNG whose rows (top first) have the given 8-bit colours."""
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.array(rows, dtype=np.uint8)[:, None, :]).save(path)
    return path


# ---- Elements and defaults ---------------------------------------------------------------


def test_minimal_scene_defaults():
    with pytest.warns(SceneWarning, match="renders black"):
        s = loads("<scene><camera/></scene>")
    assert s.objects == [] and s.lights == [] and s.source is None
    assert s.camera.fov == 45.0
    assert s.camera.transform.position == (0, 0, 0) and s.camera.transform.rotate == (0, 0, 0)
    assert s.background.color == (0, 0, 0) and s.background.ior == 1.0
    assert all(getattr(s.render, f) is None for f in
               ("width", "height", "spp", "integrator", "max_depth", "aa", "plots", "rays",
                "photons", "k", "radius", "seed"))
    assert s.base_dir == Path.cwd()


def test_every_element_and_attribute(tmp_path, images):
    png(tmp_path / "tex.png")
    png(tmp_path / "maps" / "bump.png", rows=((128, 128, 128),))
    xml = """<?xml version="1.0"?>
<scene>
  <!-- a comment is fine -->
  <sphere radius="2" name="ball">
    <surface reflection="0.1" refractionamount="0.2" refraction="1.33"
             specularamount="0.3" specularexp="7">
      <color r="1" g="0.5" b="0"/>
      <texture file="tex.png" scalex="2" scaley="3" offsetx="0.5" offsety="-1"/>
      <bumpmap file="maps/bump.png" height="0.25" scalex="4" scaley="5"
               offsetx="1" offsety="2"/>
      <emission r="2" g="3" b="4.5"/>
    </surface>
    <position x="1" y="-2" z="3e-1"/>
    <rotate x="0.5" y="0.25" z="3"/>
  </sphere>
  <plane name="floor"><position z="-1"/></plane>
  <cylinder radius="0.5" height="2" name="can"/>
  <light int="1337" name="key"><color r="2" g="0" b="0.5"/><position x="0" y="-1" z="0"/>
  </light>
  <background refraction="1.1"><color r="0.5" g="0.5" b="0"/></background>
  <camera fov="60"><rotation x="0" y="0.1" z="0.2"/><position x="-3" y="0" z="0.0"/></camera>
  <render width="64" height="48" spp="16" integrator="sppm" max_depth="5" aa="adaptive"
          plots="3" rays="2" photons="100000" k="50" radius="0.1" seed="7"/>
</scene>"""
    s = loads(xml, base_dir=tmp_path)
    ball, floor, can = s.objects
    assert isinstance(ball, Sphere) and ball.radius == 2 and ball.name == "ball"
    assert ball.transform.position == (1, -2, 0.3) and ball.transform.rotate == (0.5, 0.25, 3)
    f = ball.surface
    assert (f.kr, f.kt, f.ior, f.ks, f.exponent) == (
        0.1, 0.2, 1.33, 0.3, 7)
    assert f.color == (1, 0.5, 0) and f.emission == (2, 3, 4.5)
    assert f.texture.file == tmp_path / "tex.png"
    assert f.texture.scale == (2, 3) and f.texture.offset == (0.5, -1)
    assert isinstance(f.bumpmap, BumpMap) and f.bumpmap.height == 0.25
    assert f.bumpmap.scale == (4, 5) and f.bumpmap.offset == (1, 2)
    # Pixels are stored exactly as the image module returns them (row 0 = top).
    np.testing.assert_array_equal(f.texture.pixels, images.read_image(tmp_path / "tex.png"))
    assert f.texture.pixels.shape == (2, 1, 3) and f.texture.pixels[0, 0, 0] > 0.9
    assert f.bumpmap.pixels.dtype == np.float32 and f.bumpmap.pixels.shape == (1, 1, 3)
    assert isinstance(floor, Plane) and floor.transform.position == (0, 0, -1)
    assert floor.surface is None
    assert isinstance(can, Cylinder) and (can.radius, can.height) == (0.5, 2)
    (light,) = s.lights
    assert (light.intensity, light.color, light.position, light.name) == (
        1337, (2, 0, 0.5), (0, -1, 0), "key")
    assert s.background.color == (0.5, 0.5, 0) and s.background.ior == 1.1
    assert s.camera.fov == 60 and s.camera.transform.rotate == (0, 0.1, 0.2)
    assert s.camera.transform.position == (-3, 0, 0)
    r = s.render
    assert (r.width, r.height, r.spp, r.integrator, r.max_depth, r.aa) == (
        64, 48, 16, "sppm", 5, "adaptive")
    assert (r.plots, r.rays, r.photons, r.k, r.radius, r.seed) == (3, 2, 100000, 50, 0.1, 7)
    # Every description object carries the place it was written.
    assert ball.location == Location("<string>", 4, 3) and f.location.line == 5
    assert f.texture.location.line == 8 and f.bumpmap.location.line == 9
    assert light.location.line == 18 and s.camera.location.line == 21
    assert s.background.location.line == 20 and r.location.line == 22


def test_element_defaults():
    s = loads(wrap('<sphere><surface><color/></surface></sphere><cylinder/>'
                   '<sphere><surface/><position y="2"/></sphere>'))
    a, cyl, b = s.objects
    assert a.radius == 1.0 and (cyl.radius, cyl.height) == (1.0, 1.0)
    assert a.surface == Surface(location=a.surface.location)
    assert a.surface.color == (0.8, 0.8, 0.8) and a.surface.ior == 1.5
    assert a.surface.exponent == 20 and a.surface.emission is None
    assert a.surface.texture is None and a.surface.bumpmap is None
    assert b.transform.position == (0, 2, 0)
    light = s.lights[0]
    assert light.color == (1, 1, 1) and light.position == (0, 0, 0) and light.name is None


def test_partial_colours_take_the_context_default():
    s = loads('<scene><camera/><light int="1"><color r="0"/></light>'
              '<background><color g="0.5"/></background>'
              '<sphere><surface><color b="0.1"/><emission r="1"/></surface></sphere></scene>')
    assert s.lights[0].color == (0, 1, 1) and s.background.color == (0, 0.5, 0)
    assert s.objects[0].surface.color == (0.8, 0.8, 0.1)
    assert s.objects[0].surface.emission == (1, 0, 0)
    s = loads(wrap('<light int="0"><color r="5" g="0" b="0"/></light>'))
    assert s.lights[1].color == (5, 0, 0)  # a light's colour is not limited to [0, 1]


def test_rotation_synonym_and_whitespace():
    s = loads(wrap('<sphere radius =" 2 " >\n <rotation x="0.5" y="0.3" z="0.1" />\n</sphere>'))
    assert s.objects[0].transform.rotate == (0.5, 0.3, 0.1) and s.objects[0].radius == 2


# ---- Weights and warnings -----------------------------------------------------------------


def test_weights_over_one_are_rescaled_with_a_warning():
    xml = wrap('<sphere><surface specularamount="0.6" reflection="0.6" '
               'refractionamount="0.8"/></sphere>')
    with pytest.warns(SceneWarning, match=r"<string>:4:9: .*= 2 > 1"):
        f = loads(xml).objects[0].surface
    assert (f.ks, f.kr, f.kt) == pytest.approx((.3, .3, .4))
    assert f.kd == pytest.approx(0.0, abs=1e-12)
    f = loads(wrap('<sphere><surface specularamount="0.5" reflection="0.5"/></sphere>'))
    assert f.objects[0].surface.kr == 0.5  # exactly 1: no warning, no change


@pytest.mark.parametrize("xml", [
    "<scene><camera/></scene>",
    '<scene><camera/><light int="0"/></scene>',
    '<scene><camera/><light int="2"><color r="0" g="0" b="0"/></light></scene>',
    "<scene><camera/><sphere><surface><emission/></surface></sphere></scene>",
])
def test_dark_scene_warns(xml):
    with pytest.warns(SceneWarning, match="<string>:1:1: .*renders black"):
        loads(xml)


@pytest.mark.parametrize("xml", [
    '<scene><camera/><light int="1"/></scene>',
    '<scene><camera/><sphere><surface><emission g="1"/></surface></sphere></scene>',
    '<scene><camera/><background><color r="0.1" g="0" b="0"/></background></scene>',
])
def test_lit_scene_does_not_warn(xml):
    loads(xml)  # the module's filter turns any SceneWarning into a failure


# ---- Bad input ------------------------------------------------------------------------------

# (body, element, attribute, the value as found, part of what is expected)
BAD_VALUES = [
    ('<sphere radius="0"/>', "sphere", "radius", "0", "> 0"),
    ('<sphere radius="-1"/>', "sphere", "radius", "-1", "> 0"),
    ('<sphere radius="abc"/>', "sphere", "radius", "abc", "finite number"),
    ('<sphere radius="nan"/>', "sphere", "radius", "nan", "finite"),
    ('<sphere radius="inf"/>', "sphere", "radius", "inf", "finite"),
    ('<sphere radius="1e999"/>', "sphere", "radius", "1e999", "finite"),
    ('<sphere radius=""/>', "sphere", "radius", "", "finite"),
    ('<sphere radius="1_0"/>', "sphere", "radius", "1_0", "finite"),
    ('<cylinder height="0"/>', "cylinder", "height", "0", "> 0"),
    ('<cylinder radius="-2"/>', "cylinder", "radius", "-2", "> 0"),
    ('<plane><surface reflection="1.5"/></plane>', "surface", "reflection", "1.5", "[0, 1]"),
    ('<plane><surface specularamount="-0.1"/></plane>', "surface", "specularamount", "-0.1",
     "[0, 1]"),
    ('<plane><surface refractionamount="2"/></plane>', "surface", "refractionamount", "2",
     "[0, 1]"),
    ('<plane><surface specularexp="-1"/></plane>', "surface", "specularexp", "-1", ">= 0"),
    ('<plane><surface refraction="0"/></plane>', "surface", "refraction", "0", "> 0"),
    ('<plane><surface><color r="2"/></surface></plane>', "color", "r", "2", "[0, 1]"),
    ('<plane><surface><color g="-0.5"/></surface></plane>', "color", "g", "-0.5", "[0, 1]"),
    ('<plane><surface><emission b="-0.1"/></surface></plane>', "emission", "b", "-0.1",
     ">= 0"),
    ('<plane><surface><emission r="inf"/></surface></plane>', "emission", "r", "inf",
     "finite"),
    ('<plane><surface><texture file="t.png" scalex="x"/></surface></plane>', "texture",
     "scalex", "x", "finite"),
    ('<plane><surface><bumpmap file="b.png" height="nan"/></surface></plane>', "bumpmap",
     "height", "nan", "finite"),
    ('<plane><position x="1" y="oops"/></plane>', "position", "y", "oops", "finite"),
    ('<plane><rotate z="nan"/></plane>', "rotate", "z", "nan", "finite"),
    ('<light int="-1"/>', "light", "int", "-1", ">= 0"),
    ('<light int="1"><color r="-1"/></light>', "color", "r", "-1", ">= 0"),
    ('<background refraction="0"/>', "background", "refraction", "0", "> 0"),
    ('<background><color g="-1"/></background>', "color", "g", "-1", ">= 0"),
    ('<render width="0"/>', "render", "width", "0", "an integer >= 1"),
    ('<render height="1.5"/>', "render", "height", "1.5", "an integer >= 1"),
    ('<render spp="x"/>', "render", "spp", "x", "an integer >= 1"),
    ('<render integrator="raycast"/>', "render", "integrator", "raycast",
     "one of 'auto', 'whitted', 'path', 'photon', 'sppm'"),
    ('<render aa="fancy"/>', "render", "aa", "fancy",
     "one of 'none', 'super', 'stochastic', 'adaptive'"),
    ('<render max_depth="0"/>', "render", "max_depth", "0", "an integer >= 1"),
    ('<render seed="-1"/>', "render", "seed", "-1", "an integer >= 0"),
    ('<render radius="0"/>', "render", "radius", "0", "> 0"),
    ('<render photons="0"/>', "render", "photons", "0", ">= 1"),
    ('<render k="0"/>', "render", "k", "0", ">= 1"),
    ('<render plots="-3"/>', "render", "plots", "-3", ">= 1"),
    ('<render rays="0"/>', "render", "rays", "0", ">= 1"),
]


@pytest.mark.parametrize(("body", "tag", "attr", "found", "expected"), BAD_VALUES)
def test_bad_values(body, tag, attr, found, expected):
    bad(wrap(body), f"<{tag}> attribute '{attr}': found '{found}', expected", expected,
        at=(4, body.index(f"<{tag}") + 1))


@pytest.mark.parametrize(("camera", "found"), [
    ('<camera fov="0"/>', "'0'"), ('<camera fov="180"/>', "'180'"),
    ('<camera fov="-5"/>', "'-5'"), ('<camera fov="x"/>', "'x'")])
def test_bad_fov(camera, found):
    bad(wrap("", camera=camera), "<camera> attribute 'fov'", found, "(0, 180)", at=(2, 1))


@pytest.mark.parametrize(("body", "needles", "at"), [
    ('<sphere radus="1"/>', ["<sphere> attribute 'radus'", "unknown", "'radius', 'name'"],
     (4, 1)),
    ('<plane><surface><texture file="t.png" height="1"/></surface></plane>',
     ["<texture> attribute 'height'", "'file', 'scalex'"], (4, 17)),
    ('<spere radius="1"/>', ["<scene>", "<spere>", "<sphere>", "<camera>"], (4, 1)),
    ('<sphere><colour r="1"/></sphere>', ["<sphere>", "<colour>", "<surface>", "<rotation>"],
     (4, 9)),
    ('<sphere><surface><position/></surface></sphere>', ["<surface>", "<position>",
                                                         "<texture>"], (4, 18)),
    ('<light int="1"><rotate/></light>', ["<light>", "<rotate>", "<position>"], (4, 16)),
    ('<render><position/></render>', ["<render>", "<position>", "none"], (4, 9)),
    ('<light/>', ["<light> attribute 'int'", "missing"], (4, 1)),
    ('<plane><surface><texture/></surface></plane>', ["<texture> attribute 'file'",
                                                      "missing"], (4, 17)),
    ('<plane><surface><bumpmap height="1"/></surface></plane>',
     ["<bumpmap> attribute 'file'", "missing"], (4, 17)),
    ('<union right="b"/>', ["<union> attribute 'left'", "missing"], (4, 1)),
    ('<difference left="a"/>', ["<difference> attribute 'right'", "missing"], (4, 1)),
    ('<sphere name=""/>', ["<sphere> attribute 'name'", "non-empty"], (4, 1)),
    ('<sphere>1.0</sphere>', ["<sphere>", "text '1.0'"], (4, 9)),
    ('<background/><background/>', ["<background>", "at <string>:4:1", "at most one"],
     (4, 14)),
    ('<render/><render/>', ["<render>", "at most one"], (4, 10)),
    ('<plane><surface/><surface/></plane>', ["<surface>", "at most one"], (4, 18)),
    ('<plane><position/><position/></plane>', ["<position>", "at most one"], (4, 19)),
    ('<plane><rotate/><rotation/></plane>',
     ["<rotation> after <rotate>", "one <rotate> or <rotation>"], (4, 17)),
    ('<plane><surface><color/><color/></surface></plane>', ["<color>", "at most one"],
     (4, 25)),
    ('<plane><surface><emission/><emission/></surface></plane>', ["<emission>"], (4, 28)),
    ('<camera/>', ["<camera>", "at <string>:2:1", "at most one"], (4, 1)),
])
def test_bad_structure(body, needles, at):
    bad(wrap(body), *needles, at=at)


def test_scene_level_errors():
    bad("<scene><light int='1'/></scene>", "<scene>", "no <camera>", "exactly one", at=(1, 1))
    bad("<scen><camera/></scen>", "<scen>", "<scene>", at=(1, 1))
    bad('<scene version="1"><camera/></scene>', "<scene> attribute 'version'",
        "no attributes", at=(1, 1))
    bad(wrap("") + "<scene/>", "malformed XML", "junk after document element")


@pytest.mark.parametrize(("xml", "at", "needles"), [
    ("<scene>\n  <camera>\n</scene>", (3, 3), ["mismatched tag", "</camera> to close "
                                                "<camera> at <string>:2:3"]),
    ("<scene><camera/>", (1, 17), ["no element found", "</scene>"]),
    ('<scene>\n<sphere radius="1>\n</scene>', (3, 1), ["not well-formed"]),
    ('<scene>\n <a b="1" b="2"/></scene>', (2, 11), ["duplicate attribute"]),
    ("", (1, 1), ["no element found", "well-formed XML"]),
    ("<scene><camera/>&ent;</scene>", (1, 17), ["undefined entity"]),
])
def test_malformed_xml_is_located(xml, at, needles):
    bad(xml, "malformed XML", *needles, at=at)


def test_doctype_and_entities_are_refused():
    laughs = ('<?xml version="1.0"?>\n<!DOCTYPE scene [\n <!ENTITY a "aaaaaaaaaa">\n'
              + "".join(f' <!ENTITY {c} "{("&" + p + ";") * 10}">\n'
                        for p, c in zip("abcdefgh", "bcdefghi", strict=True))
              + ']>\n<scene><camera/><sphere name="&i;"/></scene>')
    # expat reports a DOCTYPE where its name ends, so only the line is pinned down.
    assert bad(laughs, "DOCTYPE").startswith("<string>:2:")
    bad("<!DOCTYPE scene><scene><camera/></scene>", "DOCTYPE", "not expanded")
    bad('<!DOCTYPE scene SYSTEM "http://example.com/x.dtd"><scene/>', "DOCTYPE")


def test_errors_name_the_file(tmp_path):
    path = tmp_path / "s.xml"
    path.write_text('<scene>\n<camera fov="200"/>\n</scene>')
    with pytest.raises(SceneError, match=re.escape(f"{path}:2:1: <camera> attribute 'fov'")):
        load(path)
    with pytest.raises(SceneError, match="cannot read the scene file"):
        load(tmp_path / "missing.xml")
    assert issubclass(SceneError, ValueError)


def test_load_from_file_sets_source_and_encoding(tmp_path):
    path = tmp_path / "latin.xml"
    path.write_bytes('<?xml version="1.0" encoding="ISO-8859-1"?>\n<scene><camera/>'
                     '<light int="1" name="lys-æø"/></scene>'.encode("latin-1"))
    s = load(path)
    assert s.source == path and s.base_dir == tmp_path and s.name == "latin"
    assert s.lights[0].name == "lys-æø" and s.lights[0].location.file == str(path)


# ---- CSG names ------------------------------------------------------------------------------


def test_csg_names_resolve_in_any_order_and_nest():
    s = loads(wrap('<union left="inner" right="c" name="outer"><surface/></union>\n'
                   '<difference left="a" right="b" name="inner"/>\n'
                   '<sphere name="a"/><sphere name="b"/><plane name="c"/>'))
    outer, inner, a, b, c = s.objects
    assert isinstance(outer, CSG) and outer.op == "union"
    assert outer.left_obj is inner and outer.right_obj is c
    assert inner.op == "difference" and inner.left_obj is a and inner.right_obj is b
    assert s.roots == [outer]


def test_csg_child_may_be_shared():
    s = loads(wrap('<sphere name="a"/><sphere name="b"/><sphere name="free"/>'
                   '<union left="a" right="b"/><intersection left="a" right="a"/>'))
    a, b, free, u, i = s.objects
    assert u.left_obj is a and i.left_obj is a and i.right_obj is a
    assert s.roots == [free, u, i]


def test_long_csg_chains_do_not_exhaust_the_stack():
    n = 3000
    chain = "".join(f'<union left="u{i + 1}" right="s" name="u{i}"/>' for i in range(n))
    s = loads(wrap(chain + f'<sphere name="s"/><sphere name="u{n}"/>'))
    assert len(s.roots) == 1 and s.roots[0].name == "u0"
    with pytest.raises(SceneError, match="cycle: u0 -> u1 -> "):
        loads(wrap(chain + f'<sphere name="s"/><union name="u{n}" left="u0" right="s"/>'))


@pytest.mark.parametrize(("body", "needles", "at"), [
    ('<sphere name="a"/>\n<union left="a" right="nope"/>',
     ["<union> attribute 'right'", "found 'nope'", "named objects: 'a'"], (5, 1)),
    ('<sphere name="a"/>\n<plane name="a"/>',
     ["<plane> attribute 'name'", "found 'a'", "<sphere> at <string>:4:1"], (5, 1)),
    ('<light int="1" name="a"/>\n<sphere name="a"/>', ["<sphere> attribute 'name'"], (5, 1)),
    ('<light int="1" name="l"/><sphere name="s"/>\n<union left="l" right="s"/>',
     ["<union> attribute 'left'", "found 'l' (that is a light)"], (5, 1)),
    ('<union left="u" right="u" name="u"/>', ["<union> attribute 'left'", "cycle: u -> u"],
     (4, 1)),
    ('<sphere name="s"/>\n<union left="s" right="i" name="u"/>\n'
     '<intersection left="u" right="s" name="i"/>',
     ["<intersection> attribute 'left'", "found 'u'", "cycle: u -> i -> u"], (6, 1)),
])
def test_bad_csg_names(body, needles, at):
    bad(wrap(body), *needles, at=at)


# ---- Image files ----------------------------------------------------------------------------


def tex_scene(file: str, tag: str = "texture") -> str:
    return wrap(f'<sphere><surface>\n<{tag} file="{file}"/></surface></sphere>')


def test_texture_paths_resolve_against_the_scene_folder(tmp_path, images, monkeypatch):
    png(tmp_path / "scenes" / "sub" / "t.png")
    (tmp_path / "scenes" / "s.xml").write_text(tex_scene("sub/../sub/t.png"))
    s = load(tmp_path / "scenes" / "s.xml")
    assert s.objects[0].surface.texture.file == tmp_path / "scenes" / "sub" / "t.png"
    monkeypatch.chdir(tmp_path / "scenes")  # loads() without base_dir: the current folder
    assert loads(tex_scene("sub/t.png")).objects[0].surface.texture.pixels.shape == (2, 1, 3)


@pytest.mark.parametrize("tag", ["texture", "bumpmap"])
def test_paths_leaving_the_folder_are_refused_unless_allowed(tmp_path, images, tag):
    outside = png(tmp_path / "outside.png")
    base = tmp_path / "scene"
    base.mkdir()
    for file in ("../outside.png", str(outside), "a/../../outside.png"):
        bad(tex_scene(file, tag), f"<{tag}> attribute 'file'", f"found '{file}'",
            "allow_outside_paths", at=(5, 1), base_dir=base)
        s = loads(tex_scene(file, tag), base_dir=base, allow_outside_paths=True)
        assert getattr(s.objects[0].surface, tag).pixels.shape == (2, 1, 3)


@pytest.mark.parametrize("tag", ["texture", "bumpmap"])
def test_missing_or_broken_images_are_refused(tmp_path, images, tag):
    (tmp_path / "junk.png").write_text("this is not a PNG")
    (tmp_path / "folder.png").mkdir()
    bad(tex_scene("gone.png", tag), f"<{tag}> attribute 'file'", "found 'gone.png'",
        "no such file", at=(5, 1), base_dir=tmp_path)
    bad(tex_scene("junk.png", tag), f"<{tag}> attribute 'file'", "found 'junk.png'",
        "readable image", at=(5, 1), base_dir=tmp_path)
    bad(tex_scene("folder.png", tag), "found 'folder.png' (a folder", at=(5, 1),
        base_dir=tmp_path)


def test_schlick_model_and_roughness():
    from rtref.scene import loads as _loads

    light = '<light int="1"/>'
    s = _loads(f'<scene><camera/>{light}<sphere><surface model="schlick" roughness="0.2">'
               '<color r="0.9" g="0.5" b="0.2"/></surface></sphere></scene>')
    surf = s.objects[0].surface
    assert (surf.model, surf.roughness) == ("schlick", 0.2)
    default = _loads(f"<scene><camera/>{light}<sphere><surface/></sphere></scene>")
    default = default.objects[0].surface
    assert (default.model, default.roughness) == ("mixture", 0.5)
    for bad in ('model="cook"', 'model="schlick" roughness="0"', 'roughness="1.5"'):
        with pytest.raises(SceneError, match="surface"):
            _loads(f"<scene><camera/>{light}<sphere><surface {bad}/></sphere></scene>")
