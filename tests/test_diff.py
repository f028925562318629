"""Differentiable rendering (rtref.traverse, rtref.ad.render_op, integrators.prb).

Gradients are checked three ways: forward against reverse mode (the same estimator, so
they agree to float rounding), against central finite differences with common random
numbers (same seed: the estimator is then a smooth function of the value, as long as no
Russian roulette decision flips, hence max_depth < RR_DEPTH = 5), and against Mitsuba's
``prb`` on the converted scene (statistically, by a z test).
"""

from pathlib import Path

import numpy as np
import pytest

import rtref
from rtref.ad.params import ParameterError
from rtref.core.backend import Color3f, Float, TensorXf, dr

SCENES = Path(__file__).parent.parent / "scenes"
SMALL = dict(width=24, height=18, seed=3)


def _load(name):
    return rtref.load(SCENES / name)


def _set(params, key, value):
    p = params[key]
    if isinstance(p, TensorXf):
        params[key] = TensorXf(np.asarray(value, dtype=np.float32))
    elif dr.width(p) == 1 and not isinstance(p, Color3f):
        params[key] = Float(float(np.ravel(value)[0]))
    else:
        params[key] = Color3f(*map(float, np.ravel(value)))
    params.update()


def _mean(scene, **kw):
    return float(np.asarray(rtref.render(scene, **kw), dtype=np.float64).mean())


def _reverse(scene, key, **kw):
    params = rtref.traverse(scene)
    dr.enable_grad(params[key])
    img = rtref.render(scene, **kw)
    dr.backward(dr.mean(dr.ravel(img)))
    g = np.asarray(dr.grad(params[key]), dtype=np.float64).ravel().copy()
    dr.disable_grad(params[key])
    return g


def _forward(scene, key, tangent, **kw):
    params = rtref.traverse(scene)
    dr.enable_grad(params[key])
    img = rtref.render(scene, **kw)
    dr.set_grad(params[key], tangent)
    dr.forward_to(img)
    g = np.asarray(dr.grad(img), dtype=np.float64)
    dr.disable_grad(params[key])
    return g


def _central(scene, key, direction, h, **kw):
    params = rtref.traverse(scene)
    base = np.asarray(dr.detach(params[key]), dtype=np.float64)
    out = []
    for s in (h, -h):
        _set(params, key, base + s * np.asarray(direction).reshape(base.shape))
        out.append(_mean(scene, **kw))
    _set(params, key, base)
    return (out[0] - out[1]) / (2 * h)


# ---- Parameters ----

def test_traverse_names_the_cornell_box_parameters():
    params = rtref.traverse(_load("cornell-diffuse.xml"))
    assert "left.surface.color" in params and "lamp.surface.emission" in params
    assert "left ball.surface.color" in params
    assert params is rtref.traverse(params._scene)
    np.testing.assert_allclose(np.ravel(params["left.surface.color"]), (0.75, 0.15, 0.12),
                               rtol=1e-6)


def test_geometry_and_unknown_keys_are_refused_with_why():
    params = rtref.traverse(_load("cornell-diffuse.xml"))
    with pytest.raises(ParameterError, match="geometry is not differentiable"):
        params["left ball.radius"]
    with pytest.raises(ParameterError, match="the scene has: lamp.surface.color"):
        params["nothing.surface.color"]
    with pytest.raises(ParameterError, match="expected finite values >= 0"):
        params.update({"left.surface.color": Color3f(-1.0, 0.0, 0.0)})
    params.update({"left.surface.color": Color3f(0.75, 0.15, 0.12)})


def test_update_renders_the_new_value_like_a_reloaded_scene():
    text = (SCENES / "cornell-diffuse.xml").read_text()
    scene = rtref.loads(text)
    params = rtref.traverse(scene)
    params["left.surface.color"] = Color3f(0.2, 0.5, 0.9)
    params.update()
    changed = rtref.loads(text.replace('r="0.75" g="0.15" b="0.12"', 'r="0.2" g="0.5" b="0.9"'))
    kw = dict(integrator="path", spp=2, **SMALL)
    np.testing.assert_array_equal(np.asarray(rtref.render(scene, **kw)),
                                  np.asarray(rtref.render(changed, **kw)))


def test_the_primal_of_a_differentiable_render_is_the_plain_render():
    scene = _load("cornell-diffuse.xml")
    kw = dict(integrator="path", spp=3, max_depth=6, **SMALL)
    plain = np.asarray(rtref.render(scene, **kw))
    params = rtref.traverse(scene)
    dr.enable_grad(params["left.surface.color"])
    np.testing.assert_array_equal(np.asarray(rtref.render(scene, **kw)), plain)
    dr.disable_grad(params["left.surface.color"])


# ---- Gradients: forward, reverse, finite differences ----

@pytest.mark.parametrize("name,key,integrator,extra", [
    ("cornell-diffuse.xml", "left.surface.color", "path", {"max_depth": 4, "spp": 4}),
    ("cornell-diffuse.xml", "lamp.surface.emission", "path", {"max_depth": 4, "spp": 4}),
    ("1-transmission.xml", "wall.surface.color", "path", {"max_depth": 4, "spp": 2}),
    ("2-mirror.xml", "mirror.surface.color", "whitted", {"spp": 2}),
    ("1-transmission.xml", "lens.surface.refractionamount", "whitted", {"spp": 1}),
    ("8-texture.xml", "light_0.intensity", "whitted", {"spp": 1}),
    ("8-texture.xml", "sphere_0.surface.specularexp", "whitted", {"spp": 1}),
])
def test_reverse_equals_forward_and_central_differences(name, key, integrator, extra):
    scene = _load(name)
    kw = dict(integrator=integrator, **SMALL, **extra)
    params = rtref.traverse(scene)
    n = dr.width(params[key]) if not isinstance(params[key], Color3f) else 3
    rev = _reverse(scene, key, **kw)
    for i in range(n):
        e = np.eye(n)[i]
        fwd = _forward(scene, key, Color3f(*map(float, e)) if n == 3 else Float(1.0), **kw).mean()
        # Same estimator, same samples: equal up to float32 summation order.
        assert fwd == pytest.approx(rev[i], rel=1e-4, abs=1e-9)
    # Central differences: O(h^2) truncation plus float32 rounding of the image mean
    # (~1e-7 relative, divided by 2h); 2e-3 relative covers both with room, and is far
    # below the error of a wrong gradient (a missing or doubled term).
    h = 0.5 if key.endswith("specularexp") else 0.01
    fd = _central(scene, key, np.eye(n)[0], h, **kw)
    assert rev[0] == pytest.approx(fd, rel=2e-3, abs=1e-8)


@pytest.mark.parametrize("name,key,integrator,extra", [
    ("cornell-diffuse.xml", "left.surface.color", "path", {"max_depth": 3, "spp": 2}),
    ("2-mirror.xml", "mirror.surface.color", "whitted", {"spp": 2}),
])
def test_reverse_mode_weighs_each_pixel_by_its_own_adjoint(name, key, integrator, extra):
    """A loss that weighs the pixels unevenly (a ramp across the image and down it):
    reverse mode against forward mode's per-pixel tangents under the same weights.
    Fails if the adjoint image reaches the wrong samples (another pixel's weight), which
    a loss that weighs every pixel alike, like the mean, cannot see."""
    scene = _load(name)
    kw = dict(integrator=integrator, **SMALL, **extra)
    H, W = SMALL["height"], SMALL["width"]
    weight = (np.add.outer(np.arange(H) * 7.0, np.arange(W) * 1.0) % 5.0)[:, :, None] + 0.1
    weight = np.repeat(weight, 3, axis=2) * np.array([1.0, 0.5, 2.0])
    params = rtref.traverse(scene)
    dr.enable_grad(params[key])
    img = rtref.render(scene, **kw)
    dr.backward(dr.sum(dr.ravel(img) * Float(weight.astype(np.float32).ravel())))
    rev = np.asarray(dr.grad(params[key]), dtype=np.float64).ravel().copy()
    dr.disable_grad(params[key])
    for i in range(3):
        fwd = _forward(scene, key, Color3f(*map(float, np.eye(3)[i])), **kw)
        assert np.abs(fwd).sum() > 0  # the parameter reaches the image
        assert rev[i] == pytest.approx(float((weight * fwd).sum()), rel=1e-4, abs=1e-9)


def test_texture_gradient_along_the_texture_itself():
    scene = _load("8-texture.xml")
    kw = dict(integrator="path", spp=2, max_depth=3, **SMALL)
    key = "sphere_0.surface.texture.data"
    tex = np.asarray(rtref.traverse(scene)[key], dtype=np.float64)
    fwd = _forward(scene, key, TensorXf(tex.astype(np.float32)), **kw).mean()
    fd = _central(scene, key, tex, 0.01, **kw)
    assert fwd == pytest.approx(fd, rel=2e-3)
    rev = _reverse(scene, key, **kw).reshape(tex.shape)
    assert float((rev * tex).sum()) == pytest.approx(fwd, rel=1e-4)


def test_what_cannot_be_differentiated_is_refused():
    scene = _load("1-transmission.xml")
    params = rtref.traverse(scene)
    dr.enable_grad(params["lens.surface.refraction"])
    with pytest.raises(ParameterError, match="index of refraction"):
        rtref.render(scene, integrator="whitted", **SMALL)
    dr.disable_grad(params["lens.surface.refraction"])
    scene = _load("cornell-diffuse.xml")
    params = rtref.traverse(scene)
    dr.enable_grad(params["left.surface.color"])
    with pytest.raises(rtref.SceneError, match="not differentiable"):
        rtref.render(scene, integrator="photon", photons=1000, **SMALL)
    dr.disable_grad(params["left.surface.color"])


# ---- Against Mitsuba's prb ----

@pytest.mark.statistical
def test_colour_gradient_agrees_with_mitsuba_prb():
    """d mean(image) / d (left wall colour) of the Cornell box, rtref's path replay
    against Mitsuba's ``prb`` on the converted scene: per channel a z test of the two
    means over independent seeds, |z| < 4 (false-positive rate 6e-5 per channel, so
    2e-4 for the test)."""
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    scene = _load("cornell-diffuse.xml")
    kw = dict(integrator="path", spp=16, width=32, height=24, max_depth=8)
    ours = np.array([_reverse(scene, "left.surface.color", seed=s, **kw) for s in range(6)])
    d = rtref.to_mitsuba(scene)
    d["integrator"] = {"type": "prb", "max_depth": 8}
    d["sensor"]["film"]["width"], d["sensor"]["film"]["height"] = 32, 24
    ms = mi.load_dict(d)
    p = mi.traverse(ms)
    key = "plane_left.bsdf.brdf_0.reflectance.value"
    dr.enable_grad(p[key])
    p.update()
    theirs = []
    for seed in range(6):
        img = mi.render(ms, p, spp=16, seed=100 + seed)
        dr.backward(dr.mean(dr.ravel(img)))
        theirs.append(np.asarray(dr.grad(p[key]), dtype=np.float64).ravel().copy())
        dr.set_grad(p[key], 0)
    theirs = np.array(theirs)
    se = np.sqrt(ours.var(0, ddof=1) / len(ours) + theirs.var(0, ddof=1) / len(theirs))
    z = (ours.mean(0) - theirs.mean(0)) / se
    assert np.all(np.abs(z) < 4), (ours.mean(0), theirs.mean(0), z)


def test_changing_parameters_reuses_the_kernels():
    from test_kernel_reuse import _kernel_hashes

    scene = _load("8-texture.xml")
    params = rtref.traverse(scene)
    first = _kernel_hashes(scene, integrator="whitted", seed=0)
    params["light_0.intensity"] = Float(7.5)
    params["background.color"] = Color3f(0.1, 0.2, 0.3)
    params["sphere_0.surface.specularexp"] = Float(3.0)
    params.update()
    assert _kernel_hashes(scene, integrator="whitted", seed=0) == first
