"""The Whitted integrator against closed forms (the scene format's radiometry)."""

import math

import numpy as np
import pytest

from helpers import at, scene_of, surface
from helpers import render_np as _render
from rtref.core.backend import Float
from rtref.materials.surface import fresnel_dielectric
from rtref.scene.description import Camera, Plane, Sphere, Transform


def render_np(scene, **options):
    """These are Whitted's tests: never let ``auto`` pick another integrator."""
    return _render(scene, integrator="whitted", **options)


# Odd resolutions put a pixel centre exactly on the camera's axis.
W = H = 33
CENTRE = (H // 2, W // 2)


def test_lambertian_sphere_lit_head_on():
    """Centre pixel: L = C/pi * I / r^2, with r the distance from the light to the surface."""
    C, I, d, R = (0.7, 0.5, 0.2), 10.0, 6.0, 1.5
    s = scene_of(Sphere(radius=R, transform=at(d, 0, 0), surface=surface(color=C)),
                 lights=[(I, (0, 0, 0))])
    img = render_np(s, width=W, height=H, aa="none")
    r = d - R
    assert img[CENTRE] == pytest.approx(np.array(C) / math.pi * I / r**2, rel=1e-5)


def test_phong_highlight_head_on():
    """wo = wi = n: alpha = 0, so L = (kd C/pi + ks (n+2)/(2 pi)) I / r^2."""
    C, I, ks, n = (0.5, 0.5, 0.5), 4.0, 0.3, 40.0
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0),
                        surface=surface(color=C, ks=ks, exponent=n)),
                 lights=[(I, (0, 0, 0))])
    img = render_np(s, width=W, height=H, aa="none")
    expect = ((1 - ks) * np.array(C) / math.pi + ks * (n + 2) / (2 * math.pi)) * I / 4
    # cos^n multiplies float32's rounding of cos(alpha) (a few ulps below 1) by n.
    assert img[CENTRE] == pytest.approx(expect, rel=n * 2**-21)


def test_tilted_plane_irradiance_falls_as_cos_over_r_squared():
    """A floor seen from above, light beside the camera: every pixel is C/pi I cos / r^2."""
    C, I, hgt = (0.6, 0.6, 0.6), 5.0, 2.0
    cam = Camera(fov=60, transform=Transform(position=(0, 0, hgt), rotate=(0, 0.25, 0)))
    light = (0.5, 0.3, hgt)
    s = scene_of(Plane(surface=surface(color=C)), lights=[(I, light)], camera=cam)
    img = render_np(s, width=W, height=H, aa="none")
    # Pixel (i, j) centre maps back to a floor point; compare a few.
    scale = 2 * math.tan(math.radians(30)) / W
    for i, j in [(0, 0), (5, 20), (16, 16), (32, 3)]:
        local = np.array([1.0, (W / 2 - (j + 0.5)) * scale, (H / 2 - (i + 0.5)) * scale])
        # Ry(0.25 turn) maps local +x to -z: the camera looks straight down.
        d = np.array([local[2], local[1], -local[0]])
        p = np.array([0, 0, hgt]) + d * (hgt / -d[2])
        v = np.array(light) - p
        r2 = v @ v
        E = I * (v[2] / math.sqrt(r2)) / r2
        assert img[i, j] == pytest.approx(np.array(C) / math.pi * E, rel=1e-4)


def test_inside_a_diffuse_sphere_radiance_is_uniform():
    """pbrt's furnace: inside a sphere of radius 1, Kd = 0.5, a light I = pi at the centre:
    L = 0.5/pi * pi / 1 = 0.5 everywhere (the opaque lobes are two-sided)."""
    s = scene_of(Sphere(radius=1, surface=surface(color=(0.5, 0.5, 0.5))),
                 lights=[(math.pi, (0, 0, 0))])
    img = render_np(s, width=W, height=H, aa="none")
    assert img == pytest.approx(0.5, rel=1e-4)


def test_shadow_ray_blocks_light():
    """The floor point below the camera is lit, until a small sphere sits on the segment
    between it and the light (off the camera ray)."""
    cam = Camera(transform=Transform(position=(5, 0, 10), rotate=(0, 0.25, 0)))
    floor = Plane(transform=at(0, 0, -1))
    light = [(10.0, (8, 0, 5))]
    lit = render_np(scene_of(floor, lights=light, camera=cam), width=W, height=H, aa="none")
    blocker = Sphere(radius=0.3, transform=at(6.5, 0, 2))
    shadowed = render_np(scene_of(floor, blocker, lights=light, camera=cam),
                         width=W, height=H, aa="none")
    v = np.array([3.0, 0, 6])
    E = 10.0 * (6 / np.linalg.norm(v)) / (v @ v)
    assert lit[CENTRE] == pytest.approx(0.8 / math.pi * E, rel=1e-5)
    assert shadowed[CENTRE] == pytest.approx(0.0)
    assert shadowed[0, 0] == pytest.approx(lit[0, 0])


def test_mirror_sphere_in_a_white_world_is_white():
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=surface(kr=1.0)),
                 background=(1, 1, 1))
    img = render_np(s, width=W, height=H, aa="none")
    assert img == pytest.approx(1.0, abs=1e-6)


def test_glass_sphere_in_a_white_world_conserves_energy():
    """kt = 1: Fresnel splits every ray in two, so what reaches the camera is 1 minus what
    the importance cutoff and max_depth drop. The (eta_i/eta_t)^2 radiance factors cancel
    in and out of the glass."""
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0),
                        surface=surface(kt=1.0, ior=1.5)),
                 background=(1, 1, 1))
    img = render_np(s, width=W, height=H, aa="none", max_depth=32)
    assert img.max() <= 1 + 1e-4
    assert img.min() >= 0.98


def test_max_depth_counts_segments_like_mitsuba():
    s = scene_of(Sphere(radius=1, transform=at(3, 0, 0), surface=surface(kr=1.0)),
                 background=(1, 1, 1))
    # 1 segment: the camera ray hits the mirror; the reflected ray is a second segment.
    img1 = render_np(s, width=W, height=H, aa="none", max_depth=1)
    img2 = render_np(s, width=W, height=H, aa="none", max_depth=2)
    assert img1[CENTRE] == pytest.approx([0, 0, 0]) and img1[0, 0] == pytest.approx([1, 1, 1])
    assert img2[CENTRE] == pytest.approx([1, 1, 1])


@pytest.mark.parametrize("eta", [1.5, 1.33, 2.4])
def test_fresnel_reflectance_plus_transmittance_is_one(eta):
    cos_i = np.linspace(-1, 1, 41)
    cos_i = cos_i[cos_i != 0]
    F, cos_t, eta_it = fresnel_dielectric(Float(cos_i), Float(eta))
    F, cos_t, eta_it = (np.asarray(x, dtype=np.float64) for x in (F, cos_t, eta_it))
    ci, ct = np.abs(cos_i), np.abs(cos_t)
    ok = ct > 0
    # Transmittance from the Fresnel transmission amplitudes (Born & Wolf 1.5.3):
    # T = (n_t cos_t)/(n_i cos_i) (t_s^2 + t_p^2)/2, an independent formula.
    n = eta_it[ok]
    ts = 2 * ci[ok] / (ci[ok] + n * ct[ok])
    tp = 2 * ci[ok] / (n * ci[ok] + ct[ok])
    T = n * ct[ok] / ci[ok] * (ts**2 + tp**2) / 2
    assert F[ok] + T == pytest.approx(1.0, abs=1e-5)
    # Normal incidence: ((eta - 1)/(eta + 1))^2 from either side.
    F0 = ((eta - 1) / (eta + 1)) ** 2
    assert F[np.argmax(cos_i)] == pytest.approx(F0, rel=1e-5)
    assert F[np.argmin(cos_i)] == pytest.approx(F0, rel=1e-5)


def test_total_internal_reflection_past_the_critical_angle():
    eta = 1.5
    crit = math.sqrt(1 - 1 / eta**2)  # cos of the critical angle, from inside
    inside = -np.array([crit - 0.05, crit - 0.2, 0.1, 0.01])
    F, cos_t, _ = fresnel_dielectric(Float(inside), Float(eta))
    assert np.asarray(F) == pytest.approx(1.0)
    assert np.asarray(cos_t) == pytest.approx(0.0)
    F, _, _ = fresnel_dielectric(Float([-(crit + 0.05)]), Float(eta))
    assert float(F[0]) < 1


def test_fresnel_matches_mitsuba():
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    for eta in (1.5, 1 / 1.5, 2.0):
        for c in (-0.9, -0.3, 0.2, 0.7, 1.0):
            F, cos_t, eta_it = fresnel_dielectric(Float(c), Float(eta))
            Fm, ctm, eitm, _ = mi.fresnel(c, eta)
            assert float(F[0]) == pytest.approx(float(Fm), abs=1e-6)
            assert float(cos_t[0]) == pytest.approx(float(ctm), abs=1e-6)
            assert float(eta_it[0]) == pytest.approx(float(eitm), rel=1e-6)


def test_background_seen_only_at_the_end_of_specular_chains():
    """A diffuse floor under a bright sky is lit by the point light alone (Whitted)."""
    cam = Camera(transform=Transform(position=(0, 0, 1), rotate=(0, 0.25, 0)))
    s = scene_of(Plane(surface=surface(color=(0.5, 0.5, 0.5))), background=(1, 1, 1),
                 camera=cam)
    img = render_np(s, width=W, height=H, aa="none")
    assert img == pytest.approx(0.0)


def test_no_nan_or_inf_in_hard_views():
    # Camera on a surface, grazing planes, a light on a surface, a zero-exponent lobe.
    cam = Camera(fov=170, transform=Transform(position=(0, 0, 0)))
    s = scene_of(Plane(surface=surface(ks=0.5, exponent=0)),
                 Sphere(radius=1, transform=at(0, 0, 0), surface=surface(kt=0.5)),
                 Sphere(radius=1, transform=at(2, 0, 0), surface=surface(kr=0.5)),
                 lights=[(1.0, (1, 0, 0)), (1.0, (0, 0, 0))], background=(0.2, 0.2, 0.2),
                 camera=cam)
    for aa in ("none", "stochastic", "adaptive"):
        img = render_np(s, width=40, height=30, aa=aa, spp=4)
        assert np.isfinite(img).all(), aa


def test_symbolic_and_evaluated_loops_agree():
    """The recursion must not depend on how Dr.Jit runs the loop (a local-memory stack
    once lost writes in symbolic mode when lanes diverged)."""
    from rtref.core.backend import dr
    from rtref.scene.description import CSG

    glass = surface(kt=0.9, kr=0.05, ior=1.5)
    lens = CSG(op="intersection", left_obj=Sphere(radius=2, transform=at(4.5, 0, 0)),
               right_obj=Sphere(radius=2, transform=at(1.5, 0, 0)), surface=glass)
    s = scene_of(lens, Sphere(radius=0.5, transform=at(6, 1, 0), surface=glass),
                 background=(1, 0.5, 0.25))
    a = render_np(s, width=W, height=H, aa="none")
    dr.set_flag(dr.JitFlag.SymbolicLoops, False)
    try:
        b = render_np(s, width=W, height=H, aa="none")
    finally:
        dr.set_flag(dr.JitFlag.SymbolicLoops, True)
    assert a == pytest.approx(b, abs=1e-6)
