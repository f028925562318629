"""Mitsuba 3's ``envmap`` emitter: rtref's environment map (rtref.device.environment).

- ``eval`` against Mitsuba's own envmap ``eval`` on random directions, rotated and not:
  equal to float rounding (the lookup repeats Mitsuba's arithmetic). Fails if the
  lat-long mapping is mirrored or turned (``atan2(x, z)``, ``acos(-y)``), the rows are
  taken as texel-centred, the half-texel shift or the halo is lost, the rotation is
  applied the wrong way round or the scale is dropped.
- The sampler: the density at random directions against the cell probabilities worked
  out here from the texels (mean corner luminance times solid angle, normalised); the
  density integrating to 1 over the sphere; ``sample``'s density and weight equal to
  ``pdf`` and ``eval / pdf`` at the directions it returns; and a chi-square test of
  the samples' histogram on a grid of equal solid angle against the probabilities of
  the cells it overlaps (exact: a cell is a rectangle in ``(u, cos theta)``).
- Renders of ``scenes/mitsuba/envmap-sky.xml``: rtref's path tracer against Mitsuba's
  render of the file (next-event estimation and MIS with the map's density), and
  photon mapping and SPPM against rtref's path tracer within their bias.
- The reader: the file's scale and rotation; a scaling ``to_world`` and negative texels
  are refused, and so is a background colour beside a map.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import rtref
from helpers import mitsuba_file_estimate
from rtref.core.backend import Array2f, Array3f, Float
from rtref.device.environment import EnvironmentMap
from rtref.io.images import read_image
from rtref.materials.texture import LUMINANCE
from rtref.scene import SceneError
from rtref.validation.rejection import render_estimate
from rtref.validation.stats import compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
SKY = SCENES / "envmap-sky.exr"
ALPHA = 1e-3


def _mitsuba_envmap(scale: float, axis, angle: float):
    from rtref.convert.to_dict import mitsuba_module

    mi = mitsuba_module()  # a variant set

    return mi.load_dict({"type": "envmap", "filename": str(SKY), "scale": scale,
                         "to_world": mi.ScalarTransform4f().rotate(axis, angle)})


def _to_world(em) -> np.ndarray:
    import mitsuba as mi

    return np.asarray(mi.traverse(em)["to_world"].matrix, np.float64).reshape(4, 4)[:3, :3]


def _directions(n: int, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _arr3(d: np.ndarray) -> Array3f:
    return Array3f(*(Float(np.ascontiguousarray(d[:, k], np.float32)) for k in range(3)))


@pytest.mark.parametrize("axis, angle", [((0, 1, 0), 0.0), ((0.3, 1, 0.2), 123.0)])
def test_eval_is_mitsubas(axis, angle):
    import drjit as dr
    import mitsuba as mi

    em = _mitsuba_envmap(0.8, axis, angle)
    env = EnvironmentMap(read_image(SKY), 0.8, _to_world(em))
    d = _directions(20_000, 1).astype(np.float32)
    ours = np.asarray(env.eval(_arr3(d)), np.float64)
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(*(-d[:, k] for k in range(3)))
    theirs = np.asarray(em.eval(si), np.float64)
    # Equal but for float rounding: 2 ulp of the larger texel values around.
    np.testing.assert_allclose(ours, theirs, rtol=2.5e-7, atol=0)


def _sky_env(importance: bool = True) -> EnvironmentMap:
    c, s = math.cos(math.radians(40)), math.sin(math.radians(40))
    return EnvironmentMap(read_image(SKY), 0.8, [[c, 0, s], [0, 1, 0], [-s, 0, c]],
                          importance)


def _cell_probabilities(px: np.ndarray) -> np.ndarray:
    """Per cell (row j between texel rows j and j + 1, column i between texel columns i
    and i + 1, the last wrapping): mean corner luminance x solid angle, normalised."""
    H, W = px.shape[:2]
    lum = px.astype(np.float64) @ np.asarray(LUMINANCE)
    p = np.zeros((H - 1, W))
    for j in range(H - 1):
        t0, t1 = math.pi * j / (H - 1), math.pi * (j + 1) / (H - 1)
        omega = 2 * math.pi / W * (math.cos(t0) - math.cos(t1))
        for i in range(W):
            k = (i + 1) % W
            p[j, i] = (lum[j, i] + lum[j, k] + lum[j + 1, i] + lum[j + 1, k]) / 4 * omega
    return p / p.sum()


def _local(env, d_world: np.ndarray) -> np.ndarray:
    R = np.asarray([[float(np.asarray(env.rotation[r][c])[0]) for c in range(3)]
                    for r in range(3)])
    return d_world @ R  # R^T d per row


def test_pdf_is_the_cells_luminance_over_solid_angle():
    env = _sky_env()
    px = read_image(SKY)
    H, W = px.shape[:2]
    P = _cell_probabilities(px)
    d = _directions(50_000, 2)
    v = _local(env, d)
    u = (np.arctan2(v[:, 0], -v[:, 2]) / (2 * math.pi)) % 1.0
    theta = np.arccos(np.clip(v[:, 1], -1, 1))
    i = np.floor(u * W - 0.5).astype(int) % W
    j = np.minimum(np.floor(theta / math.pi * (H - 1)).astype(int), H - 2)
    t0, t1 = math.pi * j / (H - 1), math.pi * (j + 1) / (H - 1)
    expected = P[j, i] / (2 * math.pi / W * (np.cos(t0) - np.cos(t1)))
    ours = np.asarray(env.pdf(_arr3(d)), np.float64)
    # Away from cell boundaries, where float32 may pick the neighbour.
    inner = (np.abs(u * W - 0.5 - np.round(u * W - 0.5)) > 1e-4) & \
        (np.abs(theta / math.pi * (H - 1) - np.round(theta / math.pi * (H - 1))) > 1e-4)
    assert inner.mean() > 0.99
    # The device holds the marginal and conditional cumulative distributions in float32:
    # each of the two probabilities, a difference of two of them, is off by up to one
    # ulp of 1 (2^-23) at most, and so the density relatively by 2^-23 over each.
    row = P.sum(1)
    bound = 2.0**-23 * (1 / row[j] + row[j] / P[j, i]) + 1e-6
    err = np.abs(ours - expected) / expected
    assert np.all(err[inner] <= bound[inner]), (err[inner] / bound[inner]).max()


def test_pdf_integrates_to_one():
    env = _sky_env()
    # Midpoints of a fine grid in (phi, cos theta): equal solid angle 4 pi / n each.
    nu, nc = 1024, 512
    phi = 2 * math.pi * (np.arange(nu) + 0.5) / nu
    cos_t = 1 - 2 * (np.arange(nc) + 0.5) / nc
    P, C = np.meshgrid(phi, cos_t, indexing="ij")
    S = np.sqrt(1 - C * C)
    v = np.stack([np.sin(P) * S, C, -np.cos(P) * S], -1).reshape(-1, 3)
    R = _local(env, np.eye(3))  # the rotation itself
    d = v @ R.T  # world = R v
    total = np.asarray(env.pdf(_arr3(d)), np.float64).sum() * 4 * math.pi / (nu * nc)
    assert total == pytest.approx(1.0, abs=2e-3)


def test_sample_agrees_with_pdf_and_eval():
    env = _sky_env()
    rng = np.random.default_rng(3)
    n = 50_000
    u = Array2f(Float(rng.random(n, np.float32)), Float(rng.random(n, np.float32)))
    d, weight, pdf, Le = env.sample(u)
    d_np = np.asarray(d, np.float64).T
    np.testing.assert_allclose(np.linalg.norm(d_np, axis=1), 1.0, atol=1e-6)
    pdf = np.asarray(pdf, np.float64)
    again = np.asarray(env.pdf(d), np.float64)
    same = np.isclose(again, pdf, rtol=1e-5)
    assert same.mean() > 0.999  # the others on a cell boundary, in float32
    np.testing.assert_allclose(np.asarray(Le), np.asarray(env.eval(d)), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(weight) * pdf, np.asarray(Le), rtol=1e-5)


def _bin_probabilities(px: np.ndarray, nu: int, nc: int) -> np.ndarray:
    """Probability of each (u, cos theta) bin of a nu x nc grid in the map's frame: the
    cells' probabilities times the fraction of each cell's (u, cos theta) rectangle that
    the bin covers (the density is constant over a cell in solid angle)."""
    H, W = px.shape[:2]
    P = _cell_probabilities(px)
    out = np.zeros((nu, nc))
    ub = np.linspace(0, 1, nu + 1)
    cb = np.linspace(1, -1, nc + 1)  # decreasing, as theta grows
    for j in range(H - 1):
        c0, c1 = math.cos(math.pi * j / (H - 1)), math.cos(math.pi * (j + 1) / (H - 1))
        oc = np.clip(np.minimum(c0, cb[:-1]) - np.maximum(c1, cb[1:]), 0, None) / (c0 - c1)
        for i in range(W):
            a = (i + 0.5) / W
            ou = np.zeros(nu)
            for shift in (0.0, -1.0):  # the last cell wraps past u = 1
                lo, hi = a + shift, a + shift + 1.0 / W
                ou += np.clip(np.minimum(hi, ub[1:]) - np.maximum(lo, ub[:-1]), 0, None)
            out += P[j, i] * np.outer(ou * W, oc)
    return out


def test_sampler_chi_square():
    from scipy.stats import chisquare

    env = _sky_env()
    px = read_image(SKY)
    nu, nc, n = 40, 20, 400_000
    rng = np.random.default_rng(4)
    u = Array2f(Float(rng.random(n, np.float32)), Float(rng.random(n, np.float32)))
    d, _, _, _ = env.sample(u)
    v = _local(env, np.asarray(d, np.float64).T)
    uu = (np.arctan2(v[:, 0], -v[:, 2]) / (2 * math.pi)) % 1.0
    iu = np.minimum((uu * nu).astype(int), nu - 1)
    ic = np.minimum(((1 - np.clip(v[:, 1], -1, 1)) / 2 * nc).astype(int), nc - 1)
    observed = np.zeros((nu, nc))
    np.add.at(observed, (iu, ic), 1)
    expected = _bin_probabilities(px, nu, nc) * n
    assert expected.sum() == pytest.approx(n, rel=1e-9)
    big = expected > 5  # bins with fewer expected are pooled into one
    obs, exp = observed[big], expected[big]
    if not big.all():
        obs = np.append(obs, observed[~big].sum())
        exp = np.append(exp, expected[~big].sum())
    assert big.sum() > 300
    _, p = chisquare(obs, exp)
    assert p > 1e-3, p


def test_a_constant_map_is_sampled_uniformly_over_the_sphere():
    """A constant map of 5 rows (cells 45 degrees tall): the density is 1 / 4 pi, and
    ``cos theta`` and ``phi`` of the samples are uniform (Kolmogorov-Smirnov): the
    direction within a cell is uniform in solid angle. Fails if a cell is filled
    uniformly in theta."""
    from scipy.stats import kstest

    env = EnvironmentMap(np.full((5, 8, 3), 0.7, np.float32), 1.0, np.eye(3))
    rng = np.random.default_rng(6)
    n = 50_000
    u = Array2f(Float(rng.random(n, np.float32)), Float(rng.random(n, np.float32)))
    d, weight, pdf, _ = env.sample(u)
    np.testing.assert_allclose(np.asarray(pdf), 1 / (4 * math.pi), rtol=1e-5)
    np.testing.assert_allclose(np.asarray(weight), 0.7 * 4 * math.pi, rtol=1e-5)
    v = np.asarray(d, np.float64).T
    assert kstest(v[:, 1], "uniform", args=(-1, 2)).pvalue > 1e-3
    phi = (np.arctan2(v[:, 0], -v[:, 2]) / (2 * math.pi)) % 1.0
    assert kstest(phi, "uniform").pvalue > 1e-3


def test_importance_sampling_favours_the_sun():
    """The sun (about 1e-3 of the sphere) gets most of the samples: without it, the
    sampler would be uniform."""
    env = _sky_env()
    rng = np.random.default_rng(5)
    n = 20_000
    u = Array2f(Float(rng.random(n, np.float32)), Float(rng.random(n, np.float32)))
    d, _, _, Le = env.sample(u)
    bright = np.asarray(Le, np.float64).max(0) > 50
    assert bright.mean() > 0.5, bright.mean()


# ---- Renders ----

def _load(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rtref.load(SCENES / name)


def test_path_tracer_agrees_with_mitsuba_on_the_file():
    path = SCENES / "envmap-sky.xml"
    test = render_estimate(_load(path.name), seed=1, integrator="path", spp=256)
    c = compare(test, mitsuba_file_estimate(path, 16, 16), alpha=ALPHA)
    assert c.verdict == "same", (c.p_value, c.metrics)


def test_emitted_photons_carry_the_maps_irradiance():
    """The photons crossing a small horizontal disc at the centre of the scene's bounding
    sphere, going down, carry ``pi r^2 E`` with ``E = int_{up} L(w) (w . y) dw`` the
    map's irradiance there (a quadrature of ``eval`` on a fine grid). Fails if photons
    travel along ``w`` instead of ``-w``, carry ``Le / pdf`` without ``pi R^2`` or with
    another density, or start on a disc that misses the centre."""
    from rtref.core.rng import lane_streams
    from rtref.device.scene import build
    from rtref.photon.emission import emit, light_powers

    dev = build(_load("envmap-sky.xml"), 8, 6)
    lights = light_powers(dev)
    assert [k for k, _, _ in lights] == ["env"]
    n = 1_000_000
    o, d, power, _ = emit(dev, lights, [n], lane_streams(n, 7), n)
    o, d, power = (np.asarray(x, np.float64).T for x in (o, d, power))
    centre, R = np.asarray(dev.bounds[0], np.float64), float(dev.bounds[1])
    r = 0.3 * R
    down = d[:, 1] < 0
    t = (centre[1] - o[down, 1]) / d[down, 1]
    p = o[down] + t[:, None] * d[down]
    inside = np.linalg.norm((p - centre)[:, [0, 2]], axis=1) < r
    measured = power[down][inside].sum(0) / (math.pi * r * r)
    # Its standard error, from the spread of the crossing photons' powers.
    sigma = np.sqrt(n * np.var(_crossing(power, down, inside), axis=0)) / (math.pi * r * r)
    env = dev.emitters.envmap
    nu, nc = 1024, 256
    phi = 2 * math.pi * (np.arange(nu) + 0.5) / nu
    cos_t = (np.arange(nc) + 0.5) / nc  # upper hemisphere, uniform in cos theta
    P, C = np.meshgrid(phi, cos_t, indexing="ij")
    S = np.sqrt(1 - C * C)
    w = np.stack([np.cos(P) * S, C, np.sin(P) * S], -1).reshape(-1, 3)  # world, +y up
    L = np.asarray(env.eval(_arr3(w)), np.float64).T
    E = (L * w[:, 1:2]).sum(0) * 2 * math.pi / (nu * nc)
    assert np.all(np.abs(measured - E) < 4 * sigma + 2e-3 * E), (measured, E, sigma)
    assert np.all(sigma < 0.02 * E)


def _crossing(power, down, inside) -> np.ndarray:
    """Each photon's power where it crosses the disc, else 0."""
    out = np.zeros_like(power)
    idx = np.flatnonzero(down)[inside]
    out[idx] = power[idx]
    return out


# Photon mapping and SPPM (4 seeds each) against rtref's path tracer at 1024 spp on the
# file: the whole image's mean per channel. Measured when the map was added, one seed of
# either differs from the reference by 2.5 % (standard deviation, photon; sppm 1.3 %),
# and the light that reaches the image through photons is 7-16 % of it (the rest is
# next-event estimation), what a photon pass without the map's photons would lose. The
# bound is about 2.5 times the measured spread of the mean of 4 seeds.
PHOTON_RUNS = {"photon": dict(spp=4, photons=200_000), "sppm": dict(spp=8, photons=50_000)}
PHOTON_BOUND = 0.03


@pytest.mark.parametrize("integrator", ["photon", "sppm"])
def test_photon_passes_agree_with_the_path_tracer(integrator):
    from rtref.rendering.render import render_result

    scene = _load("envmap-sky.xml")
    ref = np.asarray(render_result(scene, integrator="path", spp=1024, seed=9).film.image)
    img = np.mean([np.asarray(render_result(scene, integrator=integrator, seed=s,
                                            **PHOTON_RUNS[integrator]).film.image)
                   for s in range(4)], 0)
    rel = img.mean((0, 1)) / ref.mean((0, 1)) - 1
    assert np.all(np.abs(rel) < PHOTON_BOUND), rel


# ---- The reader ----

def test_reader_maps_scale_rotation_and_texels():
    m = _load("envmap-sky.xml").background.envmap
    assert m.scale == pytest.approx(0.8)
    c, s = math.cos(math.radians(40)), math.sin(math.radians(40))
    np.testing.assert_allclose(m.rotation, [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-6)
    np.testing.assert_array_equal(m.pixels, read_image(SKY))


def _write(tmp_path: Path, emitters: str) -> Path:
    text = (SCENES / "envmap-sky.xml").read_text()
    start = text.index("<emitter")
    end = text.index("</emitter>") + len("</emitter>")
    (tmp_path / SKY.name).write_bytes(SKY.read_bytes())
    out = tmp_path / "scene.xml"
    out.write_text(text[:start] + emitters + text[end:])
    return out


@pytest.mark.parametrize("emitters, message", [
    ('<emitter type="envmap"><string name="filename" value="envmap-sky.exr"/>'
     '<transform name="to_world"><scale value="2"/></transform></emitter>',
     "scales or shears"),
    ('<emitter type="envmap"><string name="filename" value="negative.exr"/></emitter>',
     "texels below 0"),
])
def test_reader_refuses(tmp_path, emitters, message):
    from rtref.io.images import write_exr

    px = read_image(SKY)
    px[3, 5] = (-1.0, 0.5, 0.5)
    write_exr(tmp_path / "negative.exr", px)
    with pytest.raises(SceneError, match=message):
        rtref.load(_write(tmp_path, emitters))


def test_a_colour_beside_a_map_is_refused():
    from rtref.rendering.render import render_result

    scene = _load("envmap-sky.xml")
    scene.background.color = (0.1, 0.1, 0.1)
    with pytest.raises(SceneError, match="a background colour .* and an environment map"):
        render_result(scene, spp=1, width=4, height=3)


# ---- Kernels ----

@pytest.mark.parametrize("integrator", ["path", "photon"])
def test_a_map_of_other_values_runs_the_same_kernels(integrator):
    """Texels, scale and rotation are data: a second scene whose map differs in all three
    (the same resolution) runs only kernels the first compiled. Fails if any of them
    reaches a kernel as a literal."""
    import copy

    from rtref.rendering.render import render_result
    from test_kernel_reuse import recorded_kernels

    a = _load("envmap-sky.xml")
    b = copy.deepcopy(a)
    m = b.background.envmap
    m.pixels = np.ascontiguousarray(m.pixels[:, ::-1] * 1.7)
    m.scale = 1.3
    c, s = math.cos(0.4), math.sin(0.4)
    m.rotation = ((1, 0, 0), (0, c, -s), (0, s, c))
    options = dict(width=16, height=12, spp=2, integrator=integrator, photons=2000)
    with recorded_kernels() as first:
        render_result(a, **options)
    with recorded_kernels() as second:
        render_result(b, **options)
    assert second <= first, len(second - first)
