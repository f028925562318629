"""Mitsuba 3's spot light with a projected ``texture`` (src/emitters/spot.cpp), read by
rtref's Mitsuba reader, evaluated in next-event estimation and photon emission, and
written back by the converter.

- Values against Mitsuba's own emitter: ``sample_direction`` and ``eval_direction`` of the
  textured spot of ``scenes/mitsuba/spot-texture.xml`` at points inside and outside its
  beam, against ``I spot_emission / r^2`` (rtref.device.lights).
- Photon emission against Mitsuba's ``eval_direction``: each photon's power is the
  light's value in its direction over the cone's density, and the photons' total power
  is the light's, a quadrature of Mitsuba's values over the cone.
- Renders of the file: rtref's path tracer against Mitsuba's path tracer, Whitted against
  Mitsuba's direct light, photon mapping and SPPM against rtref's path tracer within
  their measured bias.
- The converter's emitter evaluates as the file's; a second scene of the same structure
  (other texels, frame, cutoff) runs the kernels the first compiled.

What would make them fail: u or v flipped, u and v swapped, the texture ignored, read in
another frame than the spot's (the axis' arbitrary completion), 8-bit texels not decoded
from sRGB, ``tan(cutoff)`` missing from the projection, photons not carrying the colour
of their direction, the converter losing the texture or the frame's roll.
"""

from __future__ import annotations

import io
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate
from rtref.scene import Light, SceneError
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
FILE = SCENES / "spot-texture.xml"
ALPHA = 1e-3


def _points(n: int, seed: int) -> np.ndarray:
    """Points below the textured spot: most in its beam, some beyond the cutoff."""
    rng = np.random.default_rng(seed)
    x, z = rng.uniform(-1.8, 1.8, n), rng.uniform(-1.8, 1.8, n)
    return np.stack([x, rng.uniform(-1.0, 0.5, n), z], 1)


def _mitsuba_spot(path=FILE):
    import mitsuba as mi

    rtref.load(path)  # (sets Mitsuba's variant)
    ms = mi.load_file(str(path))
    return next(e for e in ms.emitters()
                if "texture.data" in mi.traverse(e).keys())


def _mitsuba_values(em, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's ``sample_direction`` value and ``eval_direction`` at points ``p``."""
    import mitsuba as mi

    it = mi.Interaction3f()
    it.p = mi.Point3f(*(p[:, c].astype(np.float32) for c in range(3)))
    ds, value = em.sample_direction(it, mi.Point2f(0.5, 0.5), True)
    ev = em.eval_direction(it, ds, True)
    return np.asarray(value, np.float64).T, np.asarray(ev, np.float64).T  # (N, 3)


def _rtref_values(light: Light, p: np.ndarray) -> np.ndarray:
    from rtref.core.backend import Array3f, dr
    from rtref.device.lights import PointLights, spot_emission

    row = PointLights.build([light]).row(0)
    q = Array3f(*(p[:, c].astype(np.float32) for c in range(3)))
    to = row.position - q
    r2 = dr.squared_norm(to)
    value = row.intensity * spot_emission(row, dr.normalize(to)) / r2
    return np.asarray(value, np.float64).reshape(3, -1).T


def test_emission_is_mitsubas_sample_and_eval_direction():
    light = rtref.load(FILE).lights[0]
    assert light.texture is not None and light.texture.pixels.shape == (4, 6, 3)
    p = _points(4000, 1)
    mine = _rtref_values(light, p)
    sampled, evaluated = _mitsuba_values(_mitsuba_spot(), p)
    lit = sampled.max(1) > 0
    assert 0.3 < lit.mean() < 0.9  # both inside and outside the beam
    # The texture's colour varies across the beam (a constant would pass a lost texture).
    ratio = sampled[lit] / sampled[lit].max(1, keepdims=True)
    assert np.ptp(ratio, axis=0).min() > 0.3
    np.testing.assert_allclose(evaluated, sampled, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(mine, sampled, rtol=2e-4, atol=1e-6 * sampled.max())


def test_photons_carry_the_colour_of_their_direction():
    """Each photon of the textured spot carries ``Omega_cone I s T / N`` (Mitsuba's
    ``sample_ray`` weight over N) for its direction, valued by Mitsuba's
    ``eval_direction`` one unit along it; their total is the light's power, a quadrature
    of Mitsuba's values over the cone, within 4 standard errors."""
    from rtref.core.rng import lane_streams
    from rtref.device.scene import build
    from rtref.photon.emission import emit, light_powers

    scene = rtref.load(FILE)
    dev = build(scene, 8, 6)
    lights = [x for x in light_powers(dev) if x[:2] == ("spot", 0)]
    n = 200_000
    o, d, power, _ = emit(dev, lights, [n], lane_streams(n, 3), n)
    o, d, power = (np.asarray(x, np.float64).T for x in (o, d, power))
    em = _mitsuba_spot()
    cutoff = scene.lights[0].cutoff_angle
    omega = 2 * math.pi * (1 - math.cos(math.radians(cutoff)))
    value, _ = _mitsuba_values(em, o + d)  # r = 1
    # Near the cutoff the falloff's slope (18 per unit of cos theta here) turns the
    # float32 rounding of o + d, renormalised, into absolute errors of some 1e-6 of the
    # peak.
    np.testing.assert_allclose(power * n, value * omega, rtol=2e-4,
                               atol=1e-5 * value.max() * omega)
    # The light's power: a midpoint quadrature in (cos theta, phi) over the cone.
    R = np.asarray(scene.lights[0].rotation)
    nc, nphi = 400, 400
    cos_t = 1 - (np.arange(nc) + 0.5) / nc * (1 - math.cos(math.radians(cutoff)))
    phi = 2 * math.pi * (np.arange(nphi) + 0.5) / nphi
    C, P = np.meshgrid(cos_t, phi, indexing="ij")
    S = np.sqrt(1 - C * C)
    local = np.stack([S * np.cos(P), S * np.sin(P), C], -1).reshape(-1, 3)
    v, _ = _mitsuba_values(em, o[:1] + local @ R.T)
    total = v.sum(0) * omega / (nc * nphi)
    sigma = np.sqrt(n * power.var(0))
    assert np.all(np.abs(power.sum(0) - total) < 4 * sigma), (power.sum(0), total, sigma)


def test_a_spot_texture_without_its_frame_is_refused():
    light = rtref.load(FILE).lights[0]
    light.rotation = None
    from rtref.device.lights import check_light

    with pytest.raises(SceneError, match="third column is the unit direction"):
        check_light(light)
    light = rtref.load(FILE).lights[0]
    light.kind = "point"
    with pytest.raises(SceneError, match="only a spot light projects one"):
        check_light(light)


def test_what_a_spot_texture_cannot_be_is_refused(tmp_path):
    xml = """<scene version="3.0.0"><sensor type="perspective"><film type="hdrfilm">
    <integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
    <shape type="sphere"/>
    <emitter type="spot"><float name="cutoff_angle" value="100"/>
        <texture type="bitmap" name="texture"><string name="filename" value="t.png"/>
        </texture></emitter>
    <emitter type="spot"><texture type="bitmap" name="texture">
        <string name="filename" value="t.png"/><string name="wrap_mode" value="clamp"/>
        </texture></emitter>
    </scene>"""
    shutil.copy(SCENES / "spot-texture.png", tmp_path / "t.png")
    (tmp_path / "s.xml").write_text(xml)
    with pytest.raises(SceneError) as e:
        rtref.load(tmp_path / "s.xml")
    msg = str(e.value)
    for line, what in [(4, "expected below 90"), (7, "rtref's textures are repeat")]:
        assert f"s.xml:{line}:" in msg and what in msg, (line, what, msg)


# ---- Renders ----

@pytest.mark.slow
def test_path_agrees_with_mitsuba_on_the_file():
    test = render_estimate(rtref.load(FILE), seed=1, integrator="path", spp=128)
    c = compare(test, mitsuba_file_estimate(FILE, 16, 16), alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)


@pytest.mark.slow
def test_whitted_agrees_with_mitsubas_direct_light():
    import mitsuba as mi

    from rtref.validation.stats import Estimate

    test = render_estimate(rtref.load(FILE), seed=1, integrator="whitted", spp=32,
                           aa="stochastic")
    ms = mi.load_file(str(FILE))
    integrator = mi.load_dict({"type": "path", "max_depth": 2})
    imgs = np.stack([np.asarray(mi.render(ms, spp=8, seed=s, integrator=integrator),
                                np.float64) for s in range(16)])
    ref = Estimate(imgs.mean(0), imgs.var(0, ddof=1) / 16, 16)
    c = compare(test, ref, alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)


# Photon mapping (2 seeds of 200k photons) and SPPM (1 seed of 16 passes of 40k) against
# rtref's path tracer at 1024 spp, relative to the image's mean, measured over 3 groups of
# seeds: the whole image's mean per channel differed by 0.16 % at most (sppm 0.12 %), the
# 10 x 10 pixel blocks by 2.0 % (sppm 0.54 %). The bounds are about 2.5 times those.
PHOTON_RUNS = {"photon": (dict(spp=4, photons=200_000), 2, 0.004, 0.05),
               "sppm": (dict(spp=16, photons=40_000), 1, 0.003, 0.015)}


def _blocks(img: np.ndarray, b: int = 10) -> np.ndarray:
    H, W, _ = img.shape
    return img.reshape(H // b, b, W // b, b, 3).mean((1, 3))


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["photon", "sppm"])
def test_photon_passes_agree_with_the_path_tracer_within_their_bias(integrator):
    from rtref.rendering.render import render_result

    scene = rtref.load(FILE)
    ref = np.asarray(render_result(scene, integrator="path", spp=1024, seed=9).film.image)
    kw, seeds, whole, block = PHOTON_RUNS[integrator]
    img = np.mean([np.asarray(render_result(scene, integrator=integrator, seed=s,
                                            **kw).film.image) for s in range(seeds)], 0)
    rel = img.mean((0, 1)) / ref.mean((0, 1)) - 1
    assert np.all(np.abs(rel) < whole), rel
    worst = np.abs(_blocks(img) - _blocks(ref)).max() / ref.mean()
    assert worst < block, worst


# ---- Converter and kernels ----

@pytest.mark.parametrize("via", ["dict", "xml"])
def test_converted_spot_evaluates_as_the_files(via, tmp_path):
    import mitsuba as mi

    from rtref.convert import convert_file

    scene = rtref.load(FILE)
    if via == "dict":
        ms = mi.load_dict(rtref.to_mitsuba(scene, width=8, height=6, spp=4))
    else:
        convert_file(FILE, tmp_path / "out.xml", stderr=io.StringIO())
        ms = mi.load_file(str(tmp_path / "out.xml"))
    textured = [e for e in ms.emitters()
                if "texture.data" in mi.traverse(e).keys()]
    assert len(textured) == 1
    p = _points(2000, 2)
    expected, _ = _mitsuba_values(_mitsuba_spot(), p)
    got, _ = _mitsuba_values(textured[0], p)
    # to_world is rounded to float32 from another matrix (the frame in float64): near the
    # cutoff the falloff's slope makes that some 1e-6 of the peak.
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5 * expected.max())


def test_spot_texture_values_reach_kernels_as_data():
    """A second scene with other texels (same size), another roll of the frame about the
    axis, another cutoff and intensity runs the kernels the first compiled (path,
    photon mapping)."""
    from rtref.rendering.render import render_result
    from test_kernel_reuse import recorded_kernels

    def scene(k: float):
        s = rtref.load(FILE)
        light = s.lights[0]
        light.texture.pixels = np.ascontiguousarray(light.texture.pixels[::-1] * (0.5 * k))
        R = np.asarray(light.rotation)
        c, sn = math.cos(0.3 * k), math.sin(0.3 * k)
        R = R @ np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
        light.rotation = tuple(map(tuple, R))
        light.cutoff_angle *= 1 + 0.1 * k
        light.intensity *= k
        return s

    import gc

    from rtref.core.backend import dr

    seen = []
    # Loaded before recording: reading a Mitsuba file instantiates Mitsuba's own objects,
    # whose kernels (and those of earlier tests' objects freed meanwhile) are not the
    # render's.
    scenes = [scene(k) for k in (1.0, 2.0)]
    for s in scenes:
        # Work left pending by earlier tests (Mitsuba's objects among it) would otherwise
        # run inside the block and count as this scene's.
        gc.collect()
        dr.eval()
        dr.sync_thread()
        with recorded_kernels() as hashes:
            for integrator, kw in (("path", {}), ("photon", dict(photons=20_000))):
                render_result(s, integrator=integrator, width=16, height=12, spp=2, **kw)
        seen.append(hashes)
    assert seen[1] <= seen[0], seen[1] - seen[0]
