"""References with every light path (rtref.validation.caustic_refs, sphere_path): the
sphere-light substitution, the chooser, and agreement with a caustic's closed form.

Statistical checks compare with ``rtref.validation.stats.compare`` at alpha = 1e-3 (the
stated false-positive rate of each such test), fixed seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rtref  # noqa: F401  (first: it picks a working libLLVM)
from rtref.validation import caustic_refs as cr
from rtref.validation.references import CASES, camera_rays, pixel_average
from rtref.validation.stats import Estimate, compare

ALPHA = 1e-3


@pytest.fixture(scope="module")
def mi():
    import mitsuba

    if mitsuba.variant() is None:
        mitsuba.set_variant("llvm_ad_rgb")
    return mitsuba


def _scene_dict(xml: str, w: int, h: int, spp: int, max_depth: int = 8) -> dict:
    return cr._converted(rtref.loads(xml), w, h, spp, max_depth)


def _sphere_path(mi, tree: dict, radius, max_depth: int = 8):
    from rtref.validation.sphere_path import SpherePath, sphere_emitters, substitute_point_lights

    sub, keys = substitute_point_lights(tree, radius)
    ms = mi.load_dict(sub)
    props = mi.Properties()
    props["max_depth"] = max_depth
    integ = SpherePath(props)
    integ.hidden = sphere_emitters(ms, keys)
    return ms, integ


# ---- The substitution conserves the light's intensity ----
# Camera at height 2 looking straight down at a Lambertian plane z = 0; the light above
# and behind the camera, out of the frame. A uniformly radiant sphere wholly above a
# surface point's horizon irradiates it exactly as a point of intensity pi a^2 Le at
# its centre: E = I cos(theta) / d^2 for any radius.
RHO, INTENSITY, LIGHT = np.array([0.6, 0.5, 0.4]), np.array([7.0, 5.0, 3.0]), (0.4, 0.3, 3.2)
PLANE_XML = f"""<?xml version="1.0"?><scene>
<camera fov="60"><position x="0" y="0" z="2"/><rotate x="0" y="0.25" z="0"/></camera>
<light int="7"><color r="1" g="{5 / 7}" b="{3 / 7}"/>
<position x="{LIGHT[0]}" y="{LIGHT[1]}" z="{LIGHT[2]}"/></light>
<plane><surface><color r="{RHO[0]}" g="{RHO[1]}" b="{RHO[2]}"/></surface></plane></scene>"""


def _plane_exact(w, h):
    lp = np.asarray(LIGHT)

    def L(o, d):
        p = o + (-o[2] / d[..., 2])[..., None] * d
        r = lp - p
        dist = np.linalg.norm(r, axis=-1)
        return RHO / math.pi * (INTENSITY * (r[..., 2] / dist**3)[..., None])

    return pixel_average(L, 60, (0.0, 0.0, 2.0), (0.0, 0.25, 0.0), w, h)


def test_sphere_light_irradiance_equals_point_light(mi):
    w, h = 24, 18
    exact, unc = _plane_exact(w, h)
    ms, integ = _sphere_path(mi, _scene_dict(PLANE_XML, w, h, 64), 0.4)
    reps = [np.asarray(mi.render(ms, integrator=integ, spp=64, seed=s)) for s in range(4)]
    est = Estimate.from_renders(reps)
    c = compare(est, Estimate(exact, unc**2, math.inf), alpha=ALPHA, metrics=False)
    assert c.verdict == "same", (c.p_value, est.mean.sum() / exact.sum() - 1)
    # Resolution: the image sum is known to far better than 1 %.
    assert np.sqrt(est.var.sum()) / est.mean.sum() < 2e-3


# ---- Spheres seen through delta vertices only are hidden, as a point light is ----
MIRROR_BALL_XML = """<?xml version="1.0"?><scene>
<camera fov="40"><position x="0" y="0" z="0"/></camera>
<light int="50"><position x="0" y="1" z="1.5"/></light>
<sphere radius="1"><surface reflection="1"/><position x="4" y="0" z="0"/></sphere>
</scene>"""


def test_sphere_seen_in_mirror_is_hidden(mi):
    w, h = 24, 18
    tree = _scene_dict(MIRROR_BALL_XML, w, h, 16)
    ms, integ = _sphere_path(mi, tree, 0.1)
    img = np.asarray(mi.render(ms, integrator=integ, spp=64, seed=0))
    shown = np.asarray(mi.render(ms, spp=64, seed=0))  # Mitsuba path: the highlight
    assert shown.max() > 1.0  # the light's image is in the frame
    assert img.max() == 0.0  # L S E only: a point light has no such image


# ---- The chooser ----
@pytest.mark.parametrize("name,sees,kind", [
    ("4-diffuse", False, "path"),                # point light, no specular surface
    ("glass-under-area-light", True, "path"),    # specular, but no point light
    ("2-mirror", True, "spheres"),               # point light, a mirror in view
    ("10-photon-caustic", True, "spheres"),
    ("closed:mirror-image", False, "ptracer"),   # point light, mirror out of view
])
def test_choose_reference(mi, name, sees, kind):
    from rtref.validation.scenes import SCENES

    if name.startswith("closed:"):
        scene = rtref.loads(CASES[name[7:]].xml)
    else:
        scene = rtref.load(SCENES / f"{name}.xml")
    ms = mi.load_dict(cr._converted(scene, 32, 24, 1, 8))
    assert bool(cr.camera_sees_specular(ms, 32, 24).any()) == sees
    assert cr.choose_reference(scene, sees)[0] == kind


def test_light_classes_need_a_smooth_vertex():
    # A point light in front of a mirror and nothing diffuse: no class to miss.
    from rtref.device.effects import analyse

    kind, why = cr.choose_reference(rtref.loads(MIRROR_BALL_XML), True)
    assert kind == "path", why
    assert cr._lacks(cr.light_classes(analyse(rtref.loads(CASES["mirror-image"].xml)),
                                      False), 1) == "L S D E from a point light"


# ---- A caustic with a closed form: the light's mirror image (references.py) ----
def _mirror_image(w, h):
    case = CASES["mirror-image"]
    exact, unc = case.exact("photon", w, h)  # with the mirror image
    missing, _ = case.exact("path", w, h)  # without it (a path tracer's)
    return case, Estimate(exact, unc**2, math.inf), Estimate(missing, unc**2, math.inf)


def test_ptracer_has_the_mirror_image(mi):
    w, h = 32, 24
    case, exact, without = _mirror_image(w, h)
    ref = cr.ptracer_reference(rtref.loads(case.xml), w, h, 256, 4, 8)
    assert compare(ref, exact, alpha=ALPHA, metrics=False).verdict == "same"
    # Mitsuba path lacks the caustic, and this budget resolves it.
    path = Estimate.from_renders(cr._render(mi.load_dict(
        cr._converted(rtref.loads(case.xml), w, h, 256, 8)), 256, 4))
    assert compare(path, exact, alpha=ALPHA, metrics=False).verdict == "different"
    assert compare(path, without, alpha=ALPHA, metrics=False).verdict == "same"


@pytest.mark.slow
def test_sphere_limit_has_the_mirror_image(mi):
    w, h = 32, 24
    case, exact, without = _mirror_image(w, h)
    rs = cr.sphere_renders(rtref.loads(case.xml), w, h, 1024, 8, 8)
    ref, info = cr.sphere_limit(rs, ALPHA)
    assert compare(ref, exact, alpha=ALPHA, metrics=False).verdict == "same", info
    assert compare(ref, without, alpha=ALPHA, metrics=False).verdict == "different"


TWO_BALLS_XML = """<?xml version="1.0"?><scene>
<camera fov="40"><position x="0" y="0" z="0"/></camera>
<light int="50"><position x="0" y="1" z="1.5"/></light>
<sphere radius="0.7"><surface reflection="0.5"/><position x="4" y="0.75" z="0"/></sphere>
<sphere radius="0.7"><position x="4.5" y="-0.75" z="0.2"/></sphere>
</scene>"""


def test_camera_sees_specular_matches_an_independent_caster(mi):
    # A half-mirror ball and a diffuse one: the pixels some of whose rays (4 x 4 grid)
    # hit the mirror ball first, by the closed-form module's own ray caster.
    from rtref.validation.references import hit_sphere

    w, h = 24, 18
    ms = mi.load_dict(_scene_dict(TWO_BALLS_XML, w, h, 1))
    o, d = camera_rays(40, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), w, h, 4)
    t_m = hit_sphere(o, d, (4.0, 0.75, 0.0), 0.7, inside=False)
    t_d = hit_sphere(o, d, (4.5, -0.75, 0.2), 0.7, inside=False)
    hits = (np.isfinite(t_m) & (t_m < t_d)).any(axis=2)
    got = cr.camera_sees_specular(ms, w, h)
    assert hits.any() and np.isfinite(t_d).any()
    assert (got == hits).mean() > 0.98  # a ray grazing an edge may differ


# ---- The matrix on a caustic scene ----
@pytest.mark.slow
def test_matrix_photon_on_a_caustic_scene_is_judged(tmp_path):
    import io
    from dataclasses import replace

    from rtref.validation.context import QUICK, Context
    from rtref.validation.sections.matrix import cross_renderer

    tiny = replace(QUICK, name="tiny", width=16, height=12, spp=16, ref_spp=64,
                   ref_replicas=4, caustic_replicas=4, biased_replicas=2, photons=5000)
    name = "10-photon-caustic"
    ctx = Context(tiny, tmp_path, io.StringIO(), {"matrix": [name],
                                                  "matrix_integrators": ["photon"]})
    res = cross_renderer(ctx)
    (v,) = res.verdicts
    assert v.status in ("pass", "biased", "fail"), v.status
    assert v.measured["reference"] == "spheres"
    # The caustic's pixels are judged as two groups, alike and by the caustic's share,
    # each with its power, and the verdict says what a 5 % region error does to it.
    assert {"region", "caustic"} <= set(v.measured["power_80"])
    assert v.measured["injected_region_gain"]["status"] in ("pass", "biased", "fail")
    assert "spheres" in ctx.cache[("matrix-ref-kind", name)]
    _, ref, _ = ctx.cache[("matrix-ref", name)]
    _, path, _, _, _ = ctx.cache[("matrix-ref-info", name)]
    # The chosen reference has the caustic that Mitsuba path lacks (+50 %: test 10).
    assert ref.mean.sum() > 1.3 * path.mean.sum()


def test_sphere_path_mis_weights_stay_finite():
    """The reference integrator's power heuristic (rtref's ``mis_power``, on Mitsuba's
    arrays) of densities whose squares overflow float32 is a weight (its own formula
    dropped such samples from both strategies: 0 for both)."""
    import mitsuba as mi

    if mi.variant() is None:
        mi.set_variant("llvm_ad_rgb")
    from rtref.validation import sphere_path

    a = mi.Float([1e20, 1e20, 1.0, 0.0, 3.0])
    b = mi.Float([1e20, 1.0, 1e20, 5.0, 4.0])
    w = sphere_path.mis_power(a, b)
    assert np.allclose(np.asarray(w), [0.5, 1.0, 0.0, 0.0, 9 / 25], rtol=1e-6)
