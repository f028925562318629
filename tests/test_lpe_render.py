"""Light path expressions in the integrators: disjoint classes sum to the full image
(same seed: exactly, up to float rounding), ``LDE`` is the direct-light render, pruning
never changes an image, and ``LS+DE`` of the caustic scene is the mirror image's term."""

from __future__ import annotations

import math
from functools import reduce
from pathlib import Path

import numpy as np
import pytest
from tests.helpers import glass_ball_furnace, render_np

import rtref
from rtref.lpe import compile_lpe, intersect_empty

SCENES = Path(__file__).resolve().parent.parent / "scenes"
# A partition of L[DS]*E (checked below with the DFAs).
PARTITION = ["LE", "L[DS]*SE", "LDE", "LS+DE", "LS*D[DS]*DE"]


def test_partition_is_a_partition():
    dfas = [compile_lpe(e).forward for e in PARTITION]
    for i, a in enumerate(dfas):
        for b in dfas[i + 1:]:
            assert intersect_empty(a, b)
    whole = compile_lpe("L[DS]*E").forward
    import itertools
    for n in range(8):
        for w in itertools.product("DS", repeat=n):
            word = "L" + "".join(w) + "E"
            assert sum(d.matches(word) for d in dfas) == 1 == whole.matches(word)


def _decomposes(scene, expressions, rtol=2e-6, **opts):
    full = render_np(scene, **opts)
    parts = [render_np(scene, paths=e, **opts) for e in expressions]
    total = reduce(np.add, parts)
    # Float rounding: one ulp-scale error per term summed.
    tol = rtol * len(parts) * max(float(full.max()), 1e-6)
    assert np.abs(total - full).max() <= tol, (np.abs(total - full).max(), tol)
    return full, parts


def test_path_decomposition_cornell_area():
    """Against the plain render (one sample per lane and pass: spp <= 8, where the plain
    render's random streams and the expressions' coincide), and, with several samples
    per pass, against ``L.*E``."""
    scene = rtref.load(SCENES / "11-cornell-area.xml")
    full, parts = _decomposes(scene, PARTITION, integrator="path", width=40, height=30,
                              spp=4, seed=3)
    assert all(p.max() > 0 for p in parts[1:])  # every class (but LE) sees light here
    opts = dict(integrator="path", width=40, height=30, spp=24, seed=3)
    everything = render_np(scene, paths="L.*E", **opts)
    total = reduce(np.add, [render_np(scene, paths=e, **opts) for e in PARTITION])
    assert np.abs(total - everything).max() <= 1e-5 * everything.max()


def test_whitted_decomposition():
    scene = rtref.load(SCENES / "2-mirror.xml")
    _decomposes(scene, ["LE", "LS+E", "L[DG]E", "L[DG]S+E"], integrator="whitted",
                width=40, height=30, spp=1, aa="none")


def test_glossy_split_exact_at_point_lights():
    """D and G are separate types: at a point light the smooth value splits exactly."""
    scene = rtref.load(SCENES / "3-highlight.xml")
    opts = dict(integrator="path", width=40, height=30, spp=2, seed=1, max_depth=2)
    d = render_np(scene, paths="LDE", **opts)
    g = render_np(scene, paths="LGE", **opts)
    both = render_np(scene, paths="L[DG]E", **opts)
    assert d.max() > 0 and g.max() > 0
    np.testing.assert_allclose(d + g, both, rtol=0, atol=2e-6 * both.max())


def test_lde_is_the_direct_light_render():
    """On an all-diffuse scene ``LE | LDE`` is what max_depth=2 renders (same seed)."""
    scene = rtref.load(SCENES / "cornell-diffuse.xml")
    opts = dict(integrator="path", width=40, height=30, spp=4, seed=5)
    direct = render_np(scene, max_depth=2, **opts)
    le = render_np(scene, paths="LE", **opts)
    lde = render_np(scene, paths="LDE", **opts)
    assert np.abs(le + lde - direct).max() <= 2e-6 * direct.max()
    # One expression for both: the same terms as max_depth=2, bit for bit.
    assert np.array_equal(render_np(scene, paths="LE|LDE", **opts), direct)


@pytest.mark.parametrize("integrator, scene_name, expr", [
    ("path", "11-cornell-area.xml", "LDE"),
    ("path", "11-cornell-area.xml", "LS+DE"),
    ("path", "11-cornell-area.xml", "LD(D|S)+E"),
    ("whitted", "2-mirror.xml", "LDE"),
    ("whitted", "2-mirror.xml", "LDS+E"),
])
def test_pruning_never_changes_an_image(integrator, scene_name, expr):
    scene = rtref.load(SCENES / scene_name)
    # spp 16: two samples per lane and pass, so a path cut short must not shift the
    # random numbers of the next sample (rtref.lpe.filter.end_sample).
    opts = dict(integrator=integrator, width=32, height=24, spp=16, seed=2, paths=expr)
    a = render_np(scene, **opts)
    b = render_np(scene, prune=False, **opts)
    assert np.array_equal(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["photon", "sppm"])
def test_photon_decomposition_and_pruning(integrator):
    scene = rtref.load(SCENES / "10-photon-caustic.xml")
    opts = dict(integrator=integrator, width=32, height=24, spp=2, seed=1, photons=20000)
    _, parts = _decomposes(scene, PARTITION, **opts)
    if integrator == "photon":  # several samples per pass: the pruned render is the same
        opts["spp"] = 16
        parts[PARTITION.index("LS+DE")] = render_np(scene, paths="LS+DE", **opts)
    assert parts[PARTITION.index("LS+DE")].max() > 0
    a = render_np(scene, paths="LS+DE", prune=False, **opts)
    assert np.array_equal(a, parts[PARTITION.index("LS+DE")])


@pytest.mark.parametrize("integrator, final_gather", [("photon", 0), ("photon", 4),
                                                        ("sppm", 0)])
def test_pruning_keeps_caustics_through_glossy_glass(integrator, final_gather):
    """A white diffuse sphere inside a ball of near-smooth rough glass (glossy alone), lit
    by a white environment and seen through the glass: ``LG+DG+E`` reaches the eye
    through photons that came through the glass, which the caustic map holds. Pruning
    must still trace and read it: with the caustic photon states of ``L S+`` alone,
    photon mapping's pruned image was black (measured, with and without final
    gathering). SPPM, which reads caustic and indirect photons alike, guards its own
    pruning here."""
    scene = glass_ball_furnace()
    opts = dict(integrator=integrator, width=16, height=12, spp=4, seed=3, photons=20000,
                max_depth=8, paths="LG+DG+E", final_gather=final_gather)
    a = render_np(scene, **opts)
    assert a.max() > 0
    assert np.array_equal(a, render_np(scene, prune=False, **opts))


@pytest.mark.parametrize("integrator", ["photon", "sppm"])
def test_point_light_caustic_on_a_glossy_floor(integrator):
    """The caustic scene with its floor a rough conductor (glossy alone): the mirror's
    caustic on it, ``LS+GE``, is found only by the photons stored on the floor, so the
    eye paths must read them there instead of sampling on (which they do where no delta
    light meets a delta lobe, rtref.photon.trace.glossy_through). Sampling on here, the
    class was black (measured)."""
    from rtref.scene.mitsuba_materials import RoughConductor

    scene = rtref.load(SCENES / "10-photon-caustic.xml")
    floor = next(o for o in scene.objects if o.name == "floor").surface
    floor.kg = 1.0  # k_d = 1 - the others: 0
    floor.rough = RoughConductor(0.3, "ggx", (0.2, 0.4, 1.4), (3.9, 2.4, 1.8))
    assert floor.kd == 0.0
    img = render_np(scene, integrator=integrator, paths="LS+GE", width=16, height=12,
                    spp=2, photons=20000, seed=1)
    assert img.max() > 0


def test_pruning_keeps_gather_rays_through_mirrors():
    """Final gathering on the Cornell box, ``--paths LDSDE``: the light reaches the eye's
    vertex by a gather ray through the mirror sphere, so the global map must be read.
    When the filter's join check ignored the gather ray's delta bounces, the pruned
    image was black (measured) and the unpruned one was not."""
    scene = rtref.load(SCENES / "11-cornell-area.xml")
    opts = dict(integrator="photon", width=16, height=12, spp=4, seed=2, photons=10000,
                final_gather=4, paths="LDSDE")
    a = render_np(scene, **opts)
    assert a.max() > 0
    assert np.array_equal(a, render_np(scene, prune=False, **opts))


def test_path_cannot_compute_point_light_caustic():
    scene = rtref.load(SCENES / "10-photon-caustic.xml")
    with pytest.raises(rtref.SceneError, match="cannot sample a point light.*photon"):
        render_np(scene, integrator="path", paths="LS+DE", width=8, height=6, spp=1)
    with pytest.raises(rtref.SceneError, match="at column 3"):
        render_np(scene, integrator="path", paths="LD)E", width=8, height=6, spp=1)


# ---- The caustic scene's mirror-image term ----

LIGHT = np.array([5.0, 0.0, 3.0])
INTENSITY, RHO = 20.0, 0.7
MIRROR_Y, FLOOR_Z = -1.6, -1.0
BALL, BALL_R = np.array([5.0, 0.0, -0.2]), 0.6


def _hits_ball(a, b):
    """Whether the segment a -> b (arrays of points, N x 3) meets the ball."""
    d = b - a
    f = a - BALL
    A = (d * d).sum(-1)
    B = 2 * (f * d).sum(-1)
    C = (f * f).sum(-1) - BALL_R**2
    disc = B * B - 4 * A * C
    s = np.sqrt(np.maximum(disc, 0))
    t0, t1 = (-B - s) / (2 * A), (-B + s) / (2 * A)
    return (disc > 0) & (((t0 > 0) & (t0 < 1)) | ((t1 > 0) & (t1 < 1)))


def mirror_term(x):
    """``rho/pi I cos(theta) / d^2`` from the light's mirror image, where the reflected
    path x -> mirror -> light is unblocked (0 elsewhere)."""
    image = LIGHT * np.array([1, 1, 1]) + np.array([0, 2 * (MIRROR_Y - LIGHT[1]), 0])
    v = image - x
    d2 = (v * v).sum(-1)
    cos = v[:, 2] / np.sqrt(d2)
    t = (MIRROR_Y - x[:, 1]) / v[:, 1]  # where x -> image crosses the mirror plane
    m = x + t[:, None] * v
    ok = (cos > 0) & (t > 0) & (t < 1)
    ok &= ~_hits_ball(x, m) & ~_hits_ball(m, np.broadcast_to(LIGHT, m.shape))
    return np.where(ok, RHO / math.pi * INTENSITY * cos / d2, 0.0), ok


def caustic_points(scene, W: int, H: int, radius: float):
    """Floor points ``x`` (H, W, 3) seen through the pixel centres (rtref.device.camera's
    convention), the mirror image term there (``want``, 0 outside it), and pixels whose
    points are at least ``2 radius`` apart (disjoint photon discs, independent
    estimates), away from the term's edges and the ball's shadow (``chosen``)."""
    # Camera rays through the pixel centres (rtref.device.camera's convention), onto the floor.
    cam = scene.camera
    R = cam.transform.rotation_matrix()
    o = np.asarray(cam.transform.position, float)
    scale = 2 * math.tan(math.radians(cam.fov) / 2) / W
    ys, xs = np.mgrid[0:H, 0:W]
    d = np.stack([np.ones_like(xs, float), (0.5 * W - (xs + 0.5)) * scale,
                  (0.5 * H - (ys + 0.5)) * scale], -1) @ R.T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    t = (FLOOR_Z - o[2]) / d[..., 2]
    x = o + t[..., None] * d
    front = (t > 0) & (x[..., 1] > MIRROR_Y + 0.05)
    seen = front & ~_hits_ball(np.broadcast_to(o, x.shape).reshape(-1, 3),
                               x.reshape(-1, 3)).reshape(H, W)
    want, ok = mirror_term(x.reshape(-1, 3))
    want, ok = want.reshape(H, W), ok.reshape(H, W)
    # Away from the term's edges: every point within 1.5 r has the term too.
    ring = [np.array([math.cos(a), math.sin(a), 0.0]) * 1.5 * radius
            for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    inner = ok.copy()
    for off in ring:
        inner &= mirror_term((x + off).reshape(-1, 3))[1].reshape(H, W)
        inner &= (x + off)[..., 1] > MIRROR_Y
    cand = np.argwhere(seen & inner)
    chosen = []
    for iy, ix in cand:
        if all(np.linalg.norm(x[iy, ix] - x[jy, jx]) >= 2 * radius for jy, jx in chosen):
            chosen.append((iy, ix))
    assert len(chosen) >= 10
    return x, want, chosen


@pytest.mark.slow
@pytest.mark.statistical
def test_caustic_is_the_mirror_image_term():
    """``LS+DE`` (photon mapping) equals the analytic term on the floor, averaged over
    pixels whose floor points are at least 2 r_max apart (disjoint photon discs, so the
    estimates are independent), away from the term's edges.

    Tolerance: each estimate has relative standard deviation 1/sqrt(k) (k photons,
    Poisson), so the mean over n points has 1/sqrt(k n); the k-nearest estimator
    ``k / (pi r_k^2)`` is biased up by k/(k-1) (Jensen 2001), and the disc's blur of a
    smooth term is second order (< 0.5% here: d >= 3, r <= 0.25). 4 sigma plus those:
    false-positive rate about 6e-5.
    """
    scene = rtref.load(SCENES / "10-photon-caustic.xml")
    W, H, k, radius = 48, 36, 100, 0.25
    img = render_np(scene, integrator="photon", paths="LS+DE", width=W, height=H, spp=1,
                    aa="none", photons=400_000, k=k, radius=radius, seed=11)
    x, want, chosen = caustic_points(scene, W, H, radius)
    got = np.array([img[iy, ix].mean() for iy, ix in chosen])
    ref = np.array([want[iy, ix] for iy, ix in chosen])
    ratio = got.mean() / ref.mean()
    sigma = 1 / math.sqrt(k * len(chosen))
    bias = 1 / (k - 1) + 0.005
    print(f"LS+DE / analytic = {ratio:.4f} over {len(chosen)} points, sigma {sigma:.4f}")
    assert abs(ratio - 1) <= 4 * sigma + bias, (ratio, sigma, len(chosen))


def test_glossy_and_diffuse_classes_schlick_scene():
    """Schlick spheres (G) on a Lambert floor (D) under a sky: classes by the last
    vertex's type sum to the full image exactly (no surface mixes D and G, so the type
    of a sampled direction is never drawn)."""
    scene = rtref.load(SCENES / "schlick.xml")
    _decomposes(scene, ["LE", "L[DGS]*DE", "L[DGS]*GE", "L[DGS]*SE"], integrator="path",
                width=40, height=30, spp=4, seed=2)


@pytest.mark.slow
@pytest.mark.statistical
def test_mixed_lobes_classes_are_unbiased():
    """Surfaces with both a Lambert and a Phong lobe: the type of a sampled direction is
    drawn (rtref.lpe.filter), so classes sum to the full image in expectation only. A
    z-test on the image mean (classes rendered with another seed, independent):
    |z| <= 4, false-positive rate 6e-5."""
    from tests.helpers import at, scene_of, surface

    from rtref.rendering.render import render_result
    from rtref.scene.description import Camera, Plane, Sphere, Transform

    floor = Plane(surface=surface(color=(0.7, 0.7, 0.7), ks=0.4,
                                  exponent=10))
    ball = Sphere(radius=0.5, transform=at(3, 0, -0.5),
                  surface=surface(color=(0.6, 0.3, 0.2), ks=0.5,
                                  exponent=30))
    cam = Camera(fov=50, transform=Transform(position=(0, 0, 0.5), rotate=(0, 0.05, 0)))
    s = scene_of(floor, ball, background=(0.5, 0.6, 0.8), camera=cam)
    o = dict(integrator="path", width=32, height=24, spp=256, max_depth=4)
    r = render_result(s, seed=3, **o)
    full, var = np.asarray(r.film.image), np.asarray(r.film.variance)
    total, total_var = 0.0, 0.0
    for e in ["LE", "L[DGS]*DE", "L[DGS]*GE"]:
        rr = render_result(s, paths=e, seed=7, **o)
        total = total + np.asarray(rr.film.image)
        total_var = total_var + np.asarray(rr.film.variance)
    z = (total.mean() - full.mean()) * full.size / math.sqrt(var.sum() + total_var.sum())
    assert abs(z) <= 4, z


def test_cli_paths(tmp_path, capsys):
    from rtref.cli import main

    scene = str(SCENES / "10-photon-caustic.xml")
    out = tmp_path / "o.exr"
    small = ["--width", "16", "--height", "12", "--spp", "1", "--quiet", "-o", str(out)]
    assert main(["render", scene, "--integrator", "path", "--paths", "LS+DE", *small]) == 2
    err = capsys.readouterr().err
    assert "cannot sample a point light" in err and "--integrator photon" in err
    assert not out.exists()
    assert main(["render", scene, "--paths", "L(SD", *small]) == 2
    assert "at column 5: '(' at column 2 is not closed" in capsys.readouterr().err
    assert main(["render", scene, "--integrator", "auto", "--paths", "LS+DE",
                 "--photons", "5000", *small]) == 0
    err = capsys.readouterr().err
    assert "auto chose photon" in err and out.exists()
