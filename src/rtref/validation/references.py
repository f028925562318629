"""Scenes whose rendered image is known in closed form, and that image.

Every case is an rtref XML scene (read with :func:`rtref.loads`) and, per integrator,
the pixel means it must converge to, computed here in NumPy by an independent ray
caster (its own camera, rotations and ray-sphere/plane tests, from
``shared/spec/scene-format.md``, not rtref's code). The cases, from CIE 171:2006's
analytic test cases and the classics:

``point-over-plane``
    A point light of intensity ``I`` at height ``h`` over a Lambertian plane of albedo
    ``rho``: ``E = I cos(theta) / d^2``, ``L = rho / pi * E`` (CIE 171:2006, 5.1). One
    surface and no interreflection, so every integrator computes exactly this.
``sphere-point-centre``
    A point light at the centre of a closed diffuse sphere: ``L = rho I / (pi R^2 (1 -
    rho))`` everywhere; pbrt-v4's furnace (``rho = 0.5``, ``I = pi``, ``R = 1``: L = 1).
``sphere-point-offcentre``
    The integrating sphere's property: any Lambertian first-bounce light on the inside
    of a sphere gives uniform irradiance ``rho Phi / (4 pi R^2)`` everywhere, so with
    the light anywhere inside, ``L(x) = rho / pi (I cos(theta) / d^2 + rho I / (R^2 (1 -
    rho)))`` per channel (``Phi = 4 pi I``; the series ``sum rho^k``).
``emitting-shell``
    The integrating sphere with emitting walls (a CSG shell, whose inner face points
    into the cavity): ``L = Le / (1 - rho)`` everywhere.
``furnace-<material>``
    The white furnace: a sphere in a uniform environment of radiance 1; with a lossless
    surface every pixel is 1. Lossless here: diffuse with C = 1, the mirror, the smooth
    dielectric, and their mixtures with weights summing to 1. Not lossless, and so left
    out: the normalised Phong lobe (lossless at normal incidence only: its lobe is cut
    by the horizon) and Schlick's BRDF (a single-scattering microfacet model). Whitted's
    integrator drops every branch whose weight is at most ``IMPORTANCE_CUTOFF`` (README:
    0.001): on the glass sphere every hit of a ray meets the same angle, so its branches
    weigh ``F`` (outer reflection), ``(1 - F) / eta^2 F^k`` (inside, after ``k`` inner
    reflections; radiance is compressed into the glass) and ``(1 - F)^2 F^k`` (out), and
    its value is the sum of the branches above the cutoff (up to 2e-3 below 1).
``mirror-image``
    Test 10's mirror caustic with a black ball: the floor's radiance is ``rho / pi``
    times the irradiance from the light and from its image in the mirror, each where
    visible. The floor sees neither itself nor its own image (the image of the floor
    is the floor's own plane), so there is no other light.

Where an integrator computes only part of the light transport, its closed form is that
part: Whitted's integrator (and the path tracer's ``subset="whitted"``) lights diffuse
surfaces by point lights only, so inside a sphere it renders the direct term alone; no
integrator but the photon mappers finds a point light through a mirror (``L S D E``).

Pixel means are averages over the pixel (rtref's stochastic antialiasing and a box
filter), computed with an ``S x S`` midpoint grid per pixel; the reference's own
uncertainty is the difference between the ``S`` and ``S/2`` grids (the quadrature error
of the coarser one, an overestimate of the finer one's) plus float32 rounding, 1e-5 of
the value. That uncertainty, and a case's documented allowance, bound the reference's
error; they are not noise (:func:`reference_estimate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CASES", "ClosedForm", "camera_rays", "pixel_average", "reference_estimate"]

W, H = 32, 24
FLOAT_REL = 1e-5  # float32 rounding of rtref's sums, relative


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """``Rz(z) Ry(y) Rx(x)``, angles in fractions of a turn (scene-format.md)."""
    def axis(a: float, i: int, j: int) -> np.ndarray:
        c, s = math.cos(2 * math.pi * a), math.sin(2 * math.pi * a)
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m
    return axis(rz, 0, 1) @ axis(ry, 2, 0) @ axis(rx, 1, 2)


def camera_rays(fov: float, pos, rot, width: int, height: int, S: int):
    """Origins and unit directions of an ``S x S`` midpoint grid in every pixel.

    The pinhole of scene-format.md: looking along local +x, +y to the left, +z up, the
    image plane at distance 1 with width ``2 tan(fov / 2)``, pixel (0, 0) top-left.
    Returns ``(o, d)`` with ``d`` of shape ``(H, W, S*S, 3)``.
    """
    w = 2 * math.tan(math.radians(fov) / 2)
    h = w * height / width
    sub = (np.arange(S) + 0.5) / S
    u = (np.arange(width)[:, None] + sub[None, :]).ravel() / width  # (W*S,)
    v = (np.arange(height)[:, None] + sub[None, :]).ravel() / height
    U, V = np.meshgrid(u, v)  # (H*S, W*S)
    local = np.stack([np.ones_like(U), (0.5 - U) * w, (0.5 - V) * h], axis=-1)
    d = local @ rotation(*rot).T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    d = d.reshape(height, S, width, S, 3).transpose(0, 2, 1, 3, 4).reshape(height, width,
                                                                           S * S, 3)
    return np.asarray(pos, float), d


def pixel_average(radiance, fov, pos, rot, width=W, height=H, S=16):
    """Mean of ``radiance(o, d) -> (..., 3)`` over each pixel, and its uncertainty
    (module docstring)."""
    fine = radiance(*camera_rays(fov, pos, rot, width, height, S)).mean(axis=2)
    if S == 1:  # the pixel centres themselves (a deterministic render's rays)
        return fine, FLOAT_REL * np.abs(fine)
    coarse = radiance(*camera_rays(fov, pos, rot, width, height, S // 2)).mean(axis=2)
    return fine, np.abs(fine - coarse) + FLOAT_REL * np.abs(fine)


def reference_estimate(exact: np.ndarray, unc: np.ndarray, allowance: float = 0.0):
    """A closed form as an :class:`~rtref.validation.stats.Estimate` for ``compare``.

    ``n = inf`` and no noise: the quadrature and rounding uncertainty ``unc`` and a
    documented approximation of ``allowance`` (relative) are bounds on the same error
    in every pixel, not independent per pixel, so they enter as the estimate's
    ``bound``, ``unc + allowance |exact|`` (plus float32 rounding), which a difference
    may use up before the noise test starts; as a variance they would average away in
    the tile tests (by ``sqrt(pixels)``).
    """
    from rtref.validation.stats import Estimate, rounding_bound

    exact = np.asarray(exact, dtype=np.float64)
    bound = np.asarray(unc) + allowance * np.abs(exact) + rounding_bound(exact, 0)
    return Estimate(exact, np.zeros_like(exact), math.inf, bound=bound)


def hit_sphere(o, d, c, R, inside: bool) -> np.ndarray:
    """Distance along unit ``d`` to the sphere (exit distance if ``inside``); inf on a
    miss."""
    oc = o - np.asarray(c, float)
    b = np.sum(d * oc, axis=-1)
    disc = b * b - (np.sum(oc * oc, axis=-1) - R * R)
    root = np.sqrt(np.maximum(disc, 0.0))
    t = -b + root if inside else -b - root
    return np.where((disc > 0) & (t > 0), t, np.inf)


def blocked(p, q, c, R) -> np.ndarray:
    """Whether the segment p -> q passes through the sphere (c, R)."""
    seg = q - p
    L = np.linalg.norm(seg, axis=-1)
    t = hit_sphere(p, seg / L[..., None], c, R, inside=False)
    return t < L


@dataclass
class ClosedForm:
    """A scene and the image each integrator must converge to.

    ``exact(integrator, width, height)`` returns ``(mean, uncertainty)`` arrays
    ``(H, W, 3)``; ``integrators`` maps an integrator label (``path``, ``whitted``,
    ``path-whitted`` for the path tracer's Whitted subset, ``photon``, ``sppm``) to the
    render options it adds.
    """

    name: str
    title: str
    formula: str
    xml: str
    exact: object
    integrators: dict[str, dict]
    options: dict = field(default_factory=dict)
    allowance: dict[str, float] = field(default_factory=dict)  # integrator -> relative
    allowance_why: str = ""


INTEGRATOR_OPTIONS = {
    "whitted": {"integrator": "whitted"},
    "path": {"integrator": "path"},
    "path-whitted": {"integrator": "path", "subset": "whitted"},
    "photon": {"integrator": "photon"},
    "sppm": {"integrator": "sppm"},
}


def _xml(camera: str, body: str, background: str = "") -> str:
    return f'<?xml version="1.0"?>\n<scene>\n{camera}\n{background}\n{body}\n</scene>\n'


def _cam(fov, pos, rot) -> str:
    return (f'<camera fov="{fov}"><position x="{pos[0]}" y="{pos[1]}" z="{pos[2]}"/>'
            f'<rotate x="{rot[0]}" y="{rot[1]}" z="{rot[2]}"/></camera>')


def _color(tag: str, c) -> str:
    return f'<{tag} r="{c[0]}" g="{c[1]}" b="{c[2]}"/>'


# ---- A point light over a diffuse plane ----
def point_over_plane() -> ClosedForm:
    rho, I, lp = np.array([0.8, 0.5, 0.3]), 5.0, np.array([2.0, 0.5, 1.5])
    cam = (60, (0.0, 0.0, 2.0), (0.0, 0.1, 0.0))

    def L(o, d):
        t = -o[2] / d[..., 2]  # the plane z = 0 (every ray of this camera hits it)
        p = o + t[..., None] * d
        r = lp - p
        dist = np.linalg.norm(r, axis=-1)
        E = I * (r[..., 2] / dist) / dist**2
        return rho / math.pi * E[..., None]

    xml = _xml(_cam(*cam), f'<light int="{I}"><position x="{lp[0]}" y="{lp[1]}" '
               f'z="{lp[2]}"/></light>\n<plane>{_surface(rho)}</plane>')
    return ClosedForm("point-over-plane", "point light over a diffuse plane",
                      "L = rho/pi * I cos(theta) / d^2", xml,
                      lambda name, w, h, S=16: pixel_average(L, *cam, w, h, S),
                      {k: {} for k in ("whitted", "path", "path-whitted", "photon", "sppm")})


def _surface(rho, extra: str = "", emission=None) -> str:
    em = _color("emission", emission) if emission is not None else ""
    return f"<surface {extra}>{_color('color', rho)}{em}</surface>"


# ---- Point lights inside a closed diffuse sphere ----
def sphere_point(name: str, rho, I: float, lp, R: float = 1.0) -> ClosedForm:
    rho, lp = np.asarray(rho, float), np.asarray(lp, float)
    cam = (80, (-0.3, 0.1, 0.0), (0.0, 0.03, 0.05))

    def L(o, d, direct_only):
        p = o + hit_sphere(o, d, (0, 0, 0), R, inside=True)[..., None] * d
        r = lp - p
        dist = np.linalg.norm(r, axis=-1)
        cos = np.sum(r * (-p / R), axis=-1) / dist  # inward normal
        E = (I * cos / dist**2)[..., None] + (0.0 if direct_only else rho * I / (
            R * R * (1 - rho)))
        return rho / math.pi * E

    def exact(integ, w, h, S=16):
        direct = integ in ("whitted", "path-whitted")
        return pixel_average(lambda o, d: L(o, d, direct), *cam, w, h, S)

    xml = _xml(_cam(*cam), f'<light int="{I}"><position x="{lp[0]}" y="{lp[1]}" '
               f'z="{lp[2]}"/></light>\n<sphere radius="{R}">{_surface(rho)}</sphere>')
    centre = not lp.any()
    return ClosedForm(
        name, "point light at the centre of a diffuse sphere" if centre else
        "point light off-centre in a diffuse sphere (integrating sphere)",
        "L = rho I / (pi R^2 (1 - rho))" if centre else
        "L = rho/pi (I cos(theta)/d^2 + rho I / (R^2 (1 - rho)))", xml, exact,
        {k: {} for k in ("whitted", "path-whitted", "path", "photon", "sppm")},
        {"max_depth": 64})


# ---- The emitting integrating sphere ----
def emitting_shell() -> ClosedForm:
    rho, Le = np.array([0.6, 0.5, 0.3]), np.array([0.5, 0.4, 0.7])
    cam = (80, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def exact(integ, w, h):
        # Whitted's integrator sees emitting surfaces but lights no diffuse one by them.
        v = Le if integ in ("whitted", "path-whitted") else Le / (1 - rho)
        m = np.broadcast_to(v, (h, w, 3)).copy()
        return m, FLOAT_REL * m

    body = (f'<sphere radius="1.2" name="outer"/><sphere radius="1" name="inner"/>\n'
            f'<difference left="outer" right="inner">{_surface(rho, emission=Le)}'
            f'</difference>')
    return ClosedForm("emitting-shell", "integrating sphere with emitting walls",
                      "L = Le / (1 - rho)", _xml(_cam(*cam), body), exact,
                      {k: {} for k in ("whitted", "path", "photon", "sppm")},
                      {"max_depth": 64})


# ---- The white furnace, one lossless material at a time ----
FURNACE_MATERIALS = {
    "diffuse": ('', (1, 1, 1)),
    "mirror": ('reflection="1"', (1, 1, 1)),
    "glass": ('refractionamount="1" refraction="1.5"', (1, 1, 1)),
    "diffuse-mirror": ('reflection="0.5"', (1, 1, 1)),
    "diffuse-glass": ('refractionamount="0.4" refraction="1.33"', (1, 1, 1)),
}


IMPORTANCE_CUTOFF = 1e-3  # Whitted's recursion drops a branch at this weight (README)


def fresnel(cos_i: np.ndarray, eta: float) -> np.ndarray:
    """Unpolarised Fresnel reflectance of a smooth dielectric of relative index ``eta``
    seen from outside at ``cos_i`` (the mean of the s and p reflectances)."""
    cos_t = np.sqrt(np.maximum(1.0 - (1.0 - cos_i * cos_i) / (eta * eta), 0.0))
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 0.5 * (rs * rs + rp * rp)


def whitted_glass_furnace(o, d, c, R: float, eta: float, max_depth: int) -> np.ndarray:
    """Whitted's value in a white furnace around a glass sphere: the branches above
    :data:`IMPORTANCE_CUTOFF` (module docstring); depth counts segments, the camera ray
    being segment 1, the exit after ``k`` inner reflections segment ``3 + k``."""
    t = hit_sphere(o, d, c, R, inside=False)
    hit = np.isfinite(t)
    n = (o + np.where(hit, t, 0.0)[..., None] * d - np.asarray(c, float)) / R
    F = fresnel(np.clip(-np.sum(d * n, axis=-1), 0.0, 1.0), eta)
    L = np.where(F > IMPORTANCE_CUTOFF, F, 0.0)
    inside = (1.0 - F) / (eta * eta)  # the ray inside after k inner reflections
    alive = inside > IMPORTANCE_CUTOFF
    for _ in range(max_depth - 2):  # k = 0 .. max_depth - 3
        out = inside * (1.0 - F) * eta * eta
        L += np.where(alive & (out > IMPORTANCE_CUTOFF), out, 0.0)
        inside = inside * F
        alive &= inside > IMPORTANCE_CUTOFF
    return np.where(hit, L, 1.0)[..., None] * np.ones(3)


def furnace(material: str) -> ClosedForm:
    attrs, rho = FURNACE_MATERIALS[material]
    cam = (45, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    depth = 64

    def exact(integ, w, h):
        if integ == "whitted" and material == "glass":
            # The sphere of `body` below, of FURNACE_MATERIALS["glass"]'s index 1.5.
            return pixel_average(lambda o, d: whitted_glass_furnace(o, d, (3, 0, 0), 1.0,
                                                                    1.5, depth), *cam, w, h)
        m = np.ones((h, w, 3))
        return m, FLOAT_REL * m

    body = f'<sphere radius="1">{_surface(rho, attrs)}<position x="3" y="0" z="0"/></sphere>'
    integrators = ["path", "photon", "sppm"]
    if material in ("mirror", "glass"):
        # Whitted's integrator sees the environment at the end of specular chains only.
        integrators += ["whitted", "path-whitted"]
    formula = "L = 1" if material != "glass" else (
        "L = 1 (Whitted: the branches above its importance cutoff, F + sum (1 - F)^2 F^k)")
    return ClosedForm(f"furnace-{material}", f"white furnace, {material} sphere",
                      formula, _xml(_cam(*cam), body, _bg((1, 1, 1))), exact,
                      {k: {} for k in integrators}, {"max_depth": depth})


def _bg(c) -> str:
    return f"<background>{_color('color', c)}</background>"


# ---- The mirror-image light (test 10 with a black ball) ----
def mirror_image() -> ClosedForm:
    I, lp = 20.0, np.array([5.0, 0.0, 3.0])
    ball, Rb = np.array([5.0, 0.0, -0.2]), 0.6
    y_m, z_f, rho = -1.6, -1.0, np.array([0.7, 0.7, 0.7])
    image = lp * np.array([1, -1, 1]) + np.array([0, 2 * y_m, 0])
    cam = (30, (2.5, 0.2, 1.5), (0.0, 0.125, 0.0))

    def L(o, d, caustic: bool):
        t_f = np.where(d[..., 2] < 0, (z_f - o[2]) / d[..., 2], np.inf)
        t_b = hit_sphere(o, d, ball, Rb, inside=False)
        p = o + np.minimum(t_f, 1e30)[..., None] * d
        E = np.zeros(p.shape[:-1])
        for src in [lp] + ([image] if caustic else []):
            r = src - p
            dist = np.linalg.norm(r, axis=-1)
            e = I * (r[..., 2] / dist) / dist**2
            if src is lp:
                vis = ~blocked(p, np.broadcast_to(lp, p.shape), ball, Rb)
            else:  # unfold: p -> m on the mirror -> the real light
                s = (y_m - p[..., 1]) / (src[1] - p[..., 1])
                m = p + s[..., None] * r
                vis = (p[..., 1] > y_m) & ~blocked(p, m, ball, Rb) & ~blocked(
                    m, np.broadcast_to(lp, p.shape), ball, Rb)
            E += np.where(vis, e, 0.0)
        on_floor = (t_f < t_b) & np.isfinite(t_f) & (p[..., 1] > y_m)
        return np.where(on_floor[..., None], rho / math.pi * E[..., None], 0.0)

    def exact(integ, w, h):
        return pixel_average(lambda o, d: L(o, d, integ in ("photon", "sppm")), *cam, w, h)

    body = (f'<light int="{I}"><position x="{lp[0]}" y="{lp[1]}" z="{lp[2]}"/></light>\n'
            f'<sphere radius="{Rb}">{_surface((0, 0, 0))}<position x="{ball[0]}" '
            f'y="{ball[1]}" z="{ball[2]}"/></sphere>\n'
            f'<plane><surface reflection="1"/><position x="0" y="{y_m}" z="0"/>'
            f'<rotate x="-0.25" y="0" z="0"/></plane>\n'
            f'<plane>{_surface(rho)}<position x="0" y="0" z="{z_f}"/></plane>')
    return ClosedForm("mirror-image", "caustic: the light's mirror image (black ball)",
                      "L = rho/pi (I cos/d^2 V + I cos'/d'^2 V') (V': via the mirror)",
                      _xml(_cam(*cam), body), exact,
                      {k: {} for k in ("path", "whitted", "photon", "sppm")},
                      {"max_depth": 8})


def all_cases() -> list[ClosedForm]:
    """Every closed-form case, in report order."""
    return [point_over_plane(),
            sphere_point("sphere-point-centre", (0.5, 0.5, 0.5), math.pi, (0, 0, 0)),
            sphere_point("sphere-point-offcentre", (0.7, 0.5, 0.3), 2.0, (0.4, 0.2, -0.3)),
            emitting_shell(),
            *(furnace(m) for m in FURNACE_MATERIALS),
            mirror_image()]


CASES = {c.name: c for c in all_cases()}
