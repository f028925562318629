"""Mitsuba 3's ``spot`` and ``directional`` emitters read by rtref, rendered by every
integrator, and written back by the converter.

- The reader's lights against values worked out here from each file's own numbers (the
  lookat's axis, the rotations' image of +z, Mitsuba's defaults).
- rtref's ``path`` against Mitsuba's ``path`` on ``scenes/mitsuba/spot-light.xml`` and
  ``directional-light.xml`` (:func:`rtref.validation.stats.compare`, as
  tests/test_mitsuba_reader.py does), and rtref's Whitted and its path tracer's ``LDE``
  against Mitsuba's direct light (``path`` with ``max_depth`` 2: the scenes are diffuse).
- Photon mapping and SPPM against rtref's path tracer on the same files, within bounds
  set from their measured bias (below).
- The converter's emitters against the file's, parameter by parameter, after
  ``mitsuba.load_dict``.

What would make them fail: the axis or direction reversed or taken from the wrong
column of ``to_world``, a wrong falloff, cutoff or default beam width, the cosine
missing, the irradiance or intensity scaled, photons not emitted from either light or
with a wrong power or disc.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate
from rtref.scene import SceneError
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import Estimate, compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
FILES = ["spot-light", "directional-light"]
REPLICAS = 16
ALPHA = 1e-3


def mitsuba_estimate(path: Path, spp: int, max_depth: int | None = None) -> Estimate:
    """Mitsuba's render of the original file: REPLICAS seeds of ``spp`` samples each
    (with ``max_depth``: its ``path`` integrator at that depth instead of the file's)."""
    import mitsuba as mi

    if max_depth is None:
        return mitsuba_file_estimate(path, spp, REPLICAS)
    ms = mi.load_file(str(path))
    integrator = mi.load_dict({"type": "path", "max_depth": max_depth})
    imgs = np.stack([np.asarray(mi.render(ms, spp=spp, seed=s, integrator=integrator),
                                np.float64) for s in range(REPLICAS)])
    return Estimate(imgs.mean(0), imgs.var(0, ddof=1) / REPLICAS, REPLICAS)


def unit(v) -> np.ndarray:
    return np.asarray(v, float) / np.linalg.norm(v)


def rot(axis: str, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])}[axis]


# ---- The reader ----

def test_spot_lights_are_the_files():
    a, b = rtref.load(SCENES / "spot-light.xml").lights
    assert (a.kind, b.kind) == ("spot", "spot")
    np.testing.assert_allclose(a.position, (1.2, 2, 1.5), atol=1e-6)
    np.testing.assert_allclose(a.direction, unit(np.subtract((-0.2, -1, 0), (1.2, 2, 1.5))),
                               atol=1e-6)
    assert (a.cutoff_angle, a.beam_width) == (35.0, 22.0)
    assert a.intensity * np.array(a.color) == pytest.approx([12, 10, 8], rel=1e-6)
    # Mitsuba's defaults; the uniform scale before the lookat moves nothing
    assert (b.cutoff_angle, b.beam) == (20.0, 15.0)
    np.testing.assert_allclose(b.position, (-1.2, 1.5, 0.5), atol=1e-6)
    np.testing.assert_allclose(b.direction, unit(np.subtract((-1, -1, -0.8), (-1.2, 1.5, 0.5))),
                               atol=1e-6)


def test_directional_lights_are_the_files():
    a, b = rtref.load(SCENES / "directional-light.xml").lights
    assert (a.kind, b.kind) == ("directional", "directional")
    np.testing.assert_allclose(a.direction, unit((-0.6, -1, -0.5)), atol=1e-6)
    assert a.intensity * np.array(a.color) == pytest.approx([2, 1.8, 1.5], rel=1e-6)
    # <rotate x 120/> then <rotate y 40/>: to_world = Ry Rx, the light travels along +z's image
    np.testing.assert_allclose(b.direction, rot("y", 40) @ rot("x", 120) @ (0, 0, 1),
                               atol=1e-6)


HEAD = """<scene version="3.0.0"><sensor type="perspective"><film type="hdrfilm">
    <integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
    <shape type="sphere"/>"""


def test_what_has_no_equivalent_is_refused_together():
    xml = HEAD + """
    <emitter type="spot"><float name="cutoff_angle" value="95"/>
        <texture type="bitmap" name="texture">
        <string name="filename" value="ramp.png"/></texture></emitter>
    <emitter type="spot"><transform name="to_world"><scale x="1" y="2" z="1"/></transform>
    </emitter>
    <emitter type="directional"><transform name="to_world"><scale value="2"/></transform>
    </emitter>
    </scene>"""
    import shutil
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        shutil.copy(SCENES / "bitmap-ramp.png", Path(d) / "ramp.png")
        (Path(d) / "s.xml").write_text(xml)
        with pytest.raises(SceneError) as e:
            rtref.load(Path(d) / "s.xml")
    msg = str(e.value)
    for line, what in [(4, "expected below 90"), (7, "scales unevenly"),
                       (9, "expected a rotation (length 1)")]:
        assert f"s.xml:{line}:" in msg and what in msg, (line, what, msg)


# ---- Rendering: rtref against Mitsuba ----

@pytest.mark.slow
@pytest.mark.parametrize("name", FILES)
def test_path_agrees_with_mitsuba_on_the_same_file(name):
    path = SCENES / f"{name}.xml"
    test = render_estimate(rtref.load(path), seed=1, integrator="path", spp=256)
    c = compare(test, mitsuba_estimate(path, 32), alpha=ALPHA)
    assert c.verdict == "same", (name, c.p_value, c.metrics)


@pytest.mark.slow
@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("integrator, kw", [("whitted", dict(spp=64, aa="stochastic")),
                                            ("path", dict(spp=256, paths="LDE"))])
def test_direct_light_agrees_with_mitsubas(name, integrator, kw):
    """Whitted's image, and the path tracer's light path expression ``LDE`` (the delta
    lights as ``L``), are Mitsuba's direct light on these diffuse scenes."""
    path = SCENES / f"{name}.xml"
    test = render_estimate(rtref.load(path), seed=1, integrator=integrator, **kw)
    c = compare(test, mitsuba_estimate(path, 16, max_depth=2), alpha=ALPHA)
    assert c.verdict == "same", (name, c.p_value, c.metrics)


# Photon mapping (4 seeds of 500k photons, k and radius the defaults) and SPPM (2 seeds of
# 32 passes of 50k photons) against rtref's path tracer at 4096 spp, relative to the
# image's mean, measured over 3 groups of seeds when these lights were added: the whole image's
# mean per channel differed by -0.30 % at most (photon, directional; sppm -0.14 %), the
# 10 x 10 pixel blocks by 1.7 % at most (sppm 0.7 %). The bounds are about 2.5 times
# those. Emission from one light dropped moves the whole image by 11-15 %, a
# directional disc of 0.95 R (+11 % of its photons' density) by 1.6 %.
PHOTON_RUNS = {"photon": (dict(spp=4, photons=500_000), 4, 0.008, 0.04),
               "sppm": (dict(spp=32, photons=50_000), 2, 0.004, 0.02)}


def _blocks(img: np.ndarray, b: int = 10) -> np.ndarray:
    H, W, _ = img.shape
    return img.reshape(H // b, b, W // b, b, 3).mean((1, 3))


@pytest.mark.slow
@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("integrator", ["photon", "sppm"])
def test_photon_passes_agree_with_the_path_tracer_within_their_bias(name, integrator):
    from rtref.rendering.render import render_result

    scene = rtref.load(SCENES / f"{name}.xml")
    ref = np.asarray(render_result(scene, integrator="path", spp=4096, seed=9).film.image)
    kw, seeds, whole, block = PHOTON_RUNS[integrator]
    img = np.mean([np.asarray(render_result(scene, integrator=integrator, seed=s,
                                            **kw).film.image) for s in range(seeds)], 0)
    rel = img.mean((0, 1)) / ref.mean((0, 1)) - 1
    assert np.all(np.abs(rel) < whole), rel
    worst = np.abs(_blocks(img) - _blocks(ref)).max() / ref.mean()
    assert worst < block, worst


# ---- The converter ----

@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("via", ["dict", "xml"])
def test_converted_emitters_are_the_files(name, via, tmp_path):
    """``rtref.to_mitsuba`` of the file's scene, or the XML ``rtref convert`` writes:
    each emitter's parameters as the original file's (to_world's +z and translation,
    angles, intensity or irradiance)."""
    import mitsuba as mi

    from rtref.convert import convert_file

    path = SCENES / f"{name}.xml"
    scene = rtref.load(path)  # (sets Mitsuba's variant)
    original = mi.load_file(str(path)).emitters()
    if via == "dict":
        converted = mi.load_dict(rtref.to_mitsuba(scene, width=8, height=6, spp=4))
    else:
        convert_file(path, tmp_path / "out.xml", stderr=io.StringIO())
        converted = mi.load_file(str(tmp_path / "out.xml"))
    converted = converted.emitters()
    assert len(converted) == len(original) == 2

    def describe(e):
        p = mi.traverse(e)
        M = np.array(p["to_world"].matrix, float).reshape(4, 4)
        out = {"class": e.class_name(), "z": unit(M[:3, 2])}
        for k in ("intensity.value", "irradiance.value", "cutoff_angle", "beam_width"):
            if k in p.keys():
                out[k] = np.array(p[k], float).ravel()
        if e.class_name() == "SpotLight":
            out["position"] = M[:3, 3]
        return out

    key = lambda d: tuple(np.round(d["z"], 4))  # noqa: E731  (the order may differ)
    for a, b in zip(sorted(map(describe, original), key=key),
                    sorted(map(describe, converted), key=key), strict=True):
        assert a.keys() == b.keys() and a["class"] == b["class"]
        for k in a:
            if k != "class":
                np.testing.assert_allclose(b[k], a[k], rtol=1e-6, atol=1e-6, err_msg=k)


# ---- Kernels ----

def test_spot_and_directional_values_reach_kernels_as_data():
    """Two scenes with the same lights' kinds but other positions, axes, angles and
    powers run the kernels the first compiled (path and photon mapping)."""
    from rtref.rendering.render import render_result
    from test_kernel_reuse import recorded_kernels

    def scene(k: float):
        s = rtref.load(SCENES / "spot-light.xml")
        s.lights += rtref.load(SCENES / "directional-light.xml").lights[:1]
        for light in s.lights:
            light.intensity *= k
            light.direction = tuple(np.add(light.direction, (0.05 * k, 0, 0)))
            light.position = tuple(np.add(light.position, (0, 0.1 * k, 0)))
            light.cutoff_angle *= 1 + 0.1 * k
        return s

    seen = []
    # Loaded before recording: reading a Mitsuba file instantiates Mitsuba's own objects,
    # whose kernels are not the render's.
    for s in [scene(k) for k in (1.0, 2.0)]:
        with recorded_kernels() as hashes:
            for integrator, kw in (("path", {}), ("photon", dict(photons=20_000))):
                render_result(s, integrator=integrator, width=16, height=12, spp=2, **kw)
        seen.append(hashes)
    assert seen[1] <= seen[0], seen[1] - seen[0]
