"""Independent float64 NumPy references for the hard cases (no Dr.Jit, no rtref kernels).

* :func:`lambert` -- direct light from point lights on diffuse spheres, planes and capped
  cylinders (free primitives, any transform), with shadows: ``L = C/pi * sum_lights
  I cos(theta) / r^2`` over the lights a segment reaches; the opaque lobe is two-sided
  (scene format, "surface"), so ``cos(theta)`` is taken on the viewer's side.
* :func:`fresnel` -- the exact unpolarised Fresnel reflectance (Born & Wolf; Mitsuba's
  ``fresnel()``), written from the equations, for the dielectric cases.

Camera rays follow the scene format: local direction ``(1, (W/2 - x) s, (H/2 - y) s)``
through pixel centres, ``s = 2 tan(fov/2) / W``.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.scene.flatten import flatten


def camera_rays(scene, W: int, H: int) -> tuple[np.ndarray, np.ndarray]:
    """Origins (3,) and unit directions (H, W, 3) of the pixel-centre camera rays."""
    cam = scene.camera
    s = 2.0 * math.tan(math.radians(cam.fov) / 2.0) / W
    y, x = np.mgrid[0:H, 0:W] + 0.5
    d = np.stack([np.ones_like(x), (W / 2 - x) * s, (H / 2 - y) * s], -1)
    d = d @ cam.transform.rotation_matrix().T
    return np.asarray(cam.transform.position, float), d / np.linalg.norm(d, axis=-1)[..., None]


def _sphere(o, d, r):
    """Entry/exit distances of rays (local frame, centre at 0) with a sphere."""
    a = np.sum(d * d, -1)
    b = np.sum(o * d, -1) / a
    l = o - b[..., None] * d
    disc = (r * r - np.sum(l * l, -1)) / a
    h = np.sqrt(np.maximum(disc, 0))
    return np.where(disc >= 0, -b - h, np.inf), np.where(disc >= 0, -b + h, -np.inf)


def _plane(o, d):
    """The half-space z <= 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[..., 2] / d[..., 2]
    down, up, inside = d[..., 2] < 0, d[..., 2] > 0, o[..., 2] <= 0
    t_in = np.where(down, t, np.where(up | inside, -np.inf, np.inf))
    t_out = np.where(up, t, np.where(down | inside, np.inf, -np.inf))
    return t_in, t_out


def _cylinder(o, d, r, h):
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        s0, s1 = _sphere(o[..., :2], d[..., :2], r)
        z0, z1 = (-h / 2 - o[..., 2]) / d[..., 2], (h / 2 - o[..., 2]) / d[..., 2]
    inside_xy = o[..., 0] ** 2 + o[..., 1] ** 2 <= r * r
    s0 = np.where(a == 0, np.where(inside_xy, -np.inf, np.inf), s0)
    s1 = np.where(a == 0, np.where(inside_xy, np.inf, -np.inf), s1)
    flat = d[..., 2] == 0
    in_slab = np.abs(o[..., 2]) <= h / 2
    zin = np.where(flat, np.where(in_slab, -np.inf, np.inf), np.minimum(z0, z1))
    zout = np.where(flat, np.where(in_slab, np.inf, -np.inf), np.maximum(z0, z1))
    return np.maximum(s0, zin), np.minimum(s1, zout)


def _interval(p, o, d):
    """(t_in, t_out) of world rays with placed primitive ``p``."""
    R = p.rotation
    ol, dl = (o - p.position) @ R, d @ R  # R^T v, row-wise
    if p.kind == "sphere":
        return _sphere(ol, dl, p.obj.radius)
    if p.kind == "plane":
        return _plane(ol, dl)
    return _cylinder(ol, dl, p.obj.radius, p.obj.height)


def _normal(p, x):
    """Outward normal at world points ``x`` on placed primitive ``p``."""
    R = p.rotation
    xl = (x - p.position) @ R
    if p.kind == "sphere":
        n = xl
    elif p.kind == "plane":
        n = np.broadcast_to([0.0, 0.0, 1.0], xl.shape)
    else:
        h = p.obj.height / 2
        side = np.abs(np.abs(xl[..., 2]) - h) > 1e-9 * max(h, 1.0)
        n = np.where(side[..., None], xl * [1, 1, 0], [0, 0, 1] * np.sign(xl))
    n = n @ R.T
    return n / np.linalg.norm(n, axis=-1)[..., None]


def _onto(p, x):
    """``x`` moved exactly onto a sphere's or plane's surface: a light lying on the
    surface then has ``cos(theta) = 0`` exactly instead of the rounding of ``x`` divided
    by a distance that may be as small (a light on the floor, at a pixel's hit point)."""
    if p.kind == "sphere":
        v = x - p.position
        return p.position + v * (p.obj.radius / np.linalg.norm(v, axis=-1))[..., None]
    if p.kind == "plane":
        n = p.rotation[:, 2]
        return x - np.outer((x - p.position) @ n, n)
    return x


def first_hit(prims, o, d, tmax=np.inf):
    """Closest crossing in (0, tmax) of any primitive: (t, index), index -1 for none."""
    best = np.full(d.shape[:-1], np.inf)
    index = np.full(d.shape[:-1], -1)
    for k, p in enumerate(prims):
        t_in, t_out = _interval(p, o, d)
        t = np.where(t_in > 0, t_in, t_out)
        ok = (t_in <= t_out) & (t > 0) & (t < tmax) & (t < best) & np.isfinite(t)
        best, index = np.where(ok, t, best), np.where(ok, k, index)
    return best, index


def lambert(scene, W: int, H: int, shadow_offset: float = 1e-9) -> np.ndarray:
    """The Whitted image (H, W, 3) of a scene of diffuse free primitives lit by point
    lights (see the module docstring). ``shadow_offset``: the relative length of the
    shadow segment left out at each end, so that it does not find its own surface."""
    flat = flatten(scene)
    free, trees = flat.free, flat.trees
    if trees:
        raise ValueError("lambert: CSG is not modelled")
    o, d = camera_rays(scene, W, H)
    t, idx = first_hit(free, o, d)
    img = np.where((idx < 0)[..., None], np.asarray(scene.background.color), 0.0)
    hit = idx >= 0
    x = o + d * np.where(hit, t, 0)[..., None]
    for k, p in enumerate(free):
        m = hit & (idx == k)
        if not m.any():
            continue
        xs, ds = _onto(p, x[m]), d[m]
        n = _normal(p, xs)
        n = np.where((np.sum(n * ds, -1) > 0)[..., None], -n, n)  # toward the viewer
        L = np.zeros_like(xs)
        for light in scene.lights:
            v = np.asarray(light.position, float) - xs
            r = np.linalg.norm(v, axis=-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                wi = v / r[..., None]
                cos = np.sum(n * wi, -1)
            # A segment from just off the surface to just short of the light.
            step = shadow_offset * (1 + np.abs(xs).max(-1))
            start = xs + wi * step[..., None]
            ts, _ = first_hit(free, start, wi, (r - step) * (1 - shadow_offset))
            lit = (cos > 0) & ~np.isfinite(ts) & (r > 0)
            e = np.where(lit, np.where(lit, cos, 0) / np.where(lit, r * r, 1), 0.0)
            L += e[..., None] * light.intensity * np.asarray(light.color)
        img[m] = L * np.asarray(p.surface.color) / np.pi
    return img


def fresnel(cos_i: np.ndarray, eta: float) -> np.ndarray:
    """Unpolarised reflectance at incidence cosine ``cos_i`` >= 0 onto a medium of
    relative index ``eta`` (transmitted over incident); 1 past the critical angle."""
    sin_t2 = (1 - cos_i**2) / eta**2
    cos_t = np.sqrt(np.maximum(1 - sin_t2, 0))
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return np.where(sin_t2 >= 1, 1.0, 0.5 * (rs**2 + rp**2))
