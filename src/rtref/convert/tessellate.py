"""Closed triangle meshes of rtref's primitives, and their analytic normals and UVs.

For CSG (:mod:`rtref.convert.csg_mesh`) every leaf becomes a watertight, outward-wound
mesh in world space; after the boolean, each output triangle is shaded with the normal
and the UV of the *analytic* primitive at its corners (:func:`corner_attributes`), so a
mesh differs from the solid only in where its surface lies, not in how it is shaded.

Resolution. A chord of angle ``theta`` on a circle of radius r lies at most
``r (1 - cos(theta/2)) ~ r theta^2 / 8`` inside it; a latitude-longitude quad of a sphere
(angle theta both ways) at most ``r theta^2 / 4``. For a silhouette error of at most
``tol`` times the primitive's diameter ``2 r``: ``theta = sqrt(8 tol)`` on a sphere,
``4 sqrt(tol)`` around a cylinder (:func:`segments`). Vertices lie on the exact surface.

UV seams. Spheres and cylinder sides have a meridian of vertices at ``phi = 0`` (rtref's
and Mitsuba's ``u = 0 = 1``) and no triangle crosses it; a booleaned triangle is part of
an input triangle, so it does not either. A corner on the seam of a triangle on the
``phi -> 2 pi`` side gets ``u = 1`` (not 0), which is exact, not a wrap: the texture
scale need not be an integer. A sphere's pole corner takes the mean ``u`` of its
triangle's other corners (``u`` is undefined there).

Half-spaces (planes in CSG) are boxes of half-size L whose top face is the plane; the
other five faces are artificial and lie at distance L (chosen by the caller).
"""

from __future__ import annotations

import math

import numpy as np

from rtref.scene.description import Cylinder, Plane, Sphere
from rtref.scene.flatten import Placed

__all__ = ["corner_attributes", "leaf_mesh", "segments"]

TWO_PI = 2.0 * math.pi


def segments(kind: str, tol: float) -> int:
    """Segments around a full turn for a silhouette error of ``tol`` diameters (module
    docstring), rounded up to a multiple of 4 (at least 16)."""
    theta = math.sqrt(8.0 * tol) if kind == "sphere" else 4.0 * math.sqrt(tol)
    n = max(16, math.ceil(TWO_PI / theta))
    return 4 * math.ceil(n / 4)


# ---- Local meshes: (vertices (V, 3) float64, faces (F, 3), counter-clockwise outward) ----


def sphere_local(r: float, n_phi: int) -> tuple[np.ndarray, np.ndarray]:
    """Latitude-longitude sphere: ``n_phi`` segments around, ``n_phi / 2`` pole to pole."""
    n_theta = n_phi // 2
    theta = np.pi * np.arange(1, n_theta) / n_theta
    phi = TWO_PI * np.arange(n_phi) / n_phi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi), ct), -1)
    verts = np.concatenate([[[0, 0, r]], r * ring.reshape(-1, 3), [[0, 0, -r]]])
    south = len(verts) - 1

    def v(i, j):  # ring i (0 = nearest the north pole), segment j
        return 1 + i * n_phi + (j % n_phi)

    j = np.arange(n_phi)
    faces = [np.stack([np.zeros(n_phi, int), v(0, j), v(0, j + 1)], 1)]
    for i in range(n_theta - 2):
        a, b, c, d = v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)
        faces += [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    last = n_theta - 2
    faces.append(np.stack([v(last, j), np.full(n_phi, south), v(last, j + 1)], 1))
    return verts, np.concatenate(faces)


def cylinder_local(r: float, h: float, n_phi: int, radius_scale: float = 1.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Capped cylinder about z, ``z`` in [-h/2, h/2]; caps are fans about their centres.
    ``radius_scale`` puts the rim's vertices at ``r * radius_scale``."""
    phi = TWO_PI * np.arange(n_phi) / n_phi
    rr = r * radius_scale
    rim = np.stack([rr * np.cos(phi), rr * np.sin(phi)], 1)
    bottom = np.column_stack([rim, np.full(n_phi, -h / 2)])
    top = np.column_stack([rim, np.full(n_phi, h / 2)])
    verts = np.concatenate([bottom, top, [[0, 0, -h / 2], [0, 0, h / 2]]])
    j = np.arange(n_phi)
    k = (j + 1) % n_phi
    cb, ct = 2 * n_phi, 2 * n_phi + 1
    faces = np.concatenate([
        np.stack([j, k, n_phi + k], 1), np.stack([j, n_phi + k, n_phi + j], 1),  # side
        np.stack([np.full(n_phi, ct), n_phi + j, n_phi + k], 1),  # top, +z
        np.stack([np.full(n_phi, cb), k, j], 1),  # bottom, -z
    ])
    return verts, faces


def halfspace_local(centre_xy, L: float) -> tuple[np.ndarray, np.ndarray]:
    """The box ``|x - cx|, |y - cy| <= L``, ``-2 L <= z <= 0``: the half-space z <= 0
    clipped at distance L (its top face is the plane)."""
    cx, cy = centre_xy
    lo, hi = np.array([cx - L, cy - L, -2 * L]), np.array([cx + L, cy + L, 0.0])
    corners = np.array([[(lo, hi)[(i >> a) & 1][a] for a in range(3)] for i in range(8)])
    # Each face: corner indices (bits x, y, z), counter-clockwise seen from outside.
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2),
             (1, 3, 7, 5)]
    faces = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return corners, np.array(faces)


def leaf_mesh(leaf: Placed, tol: float, halfspace_centre: np.ndarray, L: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """A leaf's closed mesh in world space (float64 vertices, faces)."""
    obj = leaf.obj
    if isinstance(obj, Sphere):
        verts, faces = sphere_local(obj.radius, segments("sphere", tol))
    elif isinstance(obj, Cylinder):
        verts, faces = cylinder_local(obj.radius, obj.height, segments("cylinder", tol))
    elif isinstance(obj, Plane):
        local_centre = leaf.rotation.T @ (halfspace_centre - leaf.position)
        verts, faces = halfspace_local(local_centre[:2], L)
    else:  # pragma: no cover - flatten() yields primitives only
        raise TypeError(f"not a primitive: {type(obj).__name__}")
    return verts @ leaf.rotation.T + leaf.position, faces


# ---- Analytic attributes of the triangles that come from one leaf ----


def _fix_seam(u: np.ndarray) -> np.ndarray:
    """Per triangle (rows), lift corners on the u = 0 seam to 1 where the triangle lies
    on the phi -> 2 pi side (module docstring)."""
    wrap = (u.max(axis=1) - u.min(axis=1)) > 0.5
    return np.where(wrap[:, None] & (u < 0.5), u + 1.0, u)


def _phi_u(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    u = np.arctan2(y, x) / TWO_PI
    return np.where(u < 0, u + 1.0, u)


def corner_attributes(leaf: Placed, corners: np.ndarray, face_n: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Normals and UVs at triangle corners of the part of ``leaf`` they come from.

    ``corners`` (F, 3, 3) world positions; ``face_n`` (F, 3) unit face normals, pointing
    out of the CSG result. Returns normals (F, 3, 3), world, turned to the side of
    ``face_n`` (into a subtracted primitive, as the scene format's difference asks), and
    UVs (F, 3, 2) of the scene format.
    """
    R, t = leaf.rotation, leaf.position
    local = (corners - t) @ R  # R^T (p - t), row vectors
    fn_local = face_n @ R
    obj = leaf.obj
    if isinstance(obj, Sphere):
        n_local = local / np.linalg.norm(local, axis=-1, keepdims=True)
        x, y, z = n_local[..., 0], n_local[..., 1], n_local[..., 2]
        u = _fix_seam(_phi_u(x, y))
        v = np.arccos(np.clip(z, -1.0, 1.0)) / math.pi
        pole = np.hypot(x, y) < 1e-9
        if pole.any():
            others = np.where(pole, np.nan, u)
            mean = np.nanmean(others, axis=1, keepdims=True)
            u = np.where(pole, np.broadcast_to(mean, u.shape), u)
        uv = np.stack([u, v], -1)
    elif isinstance(obj, Cylinder):
        r, h = obj.radius, obj.height
        cap = np.abs(fn_local[:, 2]) > 0.5
        rho = np.hypot(local[..., 0], local[..., 1])
        side_n = np.stack([local[..., 0] / np.maximum(rho, 1e-300),
                           local[..., 1] / np.maximum(rho, 1e-300), np.zeros_like(rho)], -1)
        top = local[..., 2].mean(axis=1) > 0
        cap_n = np.zeros_like(local)
        cap_n[..., 2] = np.where(top, 1.0, -1.0)[:, None]
        n_local = np.where(cap[:, None, None], cap_n, side_n)
        side_uv = np.stack([_fix_seam(_phi_u(local[..., 0], local[..., 1])),
                            local[..., 2] / h + 0.5], -1)
        cap_uv = np.stack([local[..., 0] / (2 * r) + 0.5, local[..., 1] / (2 * r) + 0.5], -1)
        uv = np.where(cap[:, None, None], cap_uv, side_uv)
    elif isinstance(obj, Plane):
        # On the plane: its normal; the clipping box's other faces keep their own.
        scale = max(1.0, float(np.abs(local).max()))
        on_plane = np.all(np.abs(local[..., 2]) <= 1e-9 * scale, axis=1)
        plane_n = np.broadcast_to(np.array([0.0, 0.0, 1.0]), local.shape)
        n_local = np.where(on_plane[:, None, None], plane_n,
                           np.broadcast_to(fn_local[:, None, :], local.shape))
        uv = local[..., :2].copy()
    else:  # pragma: no cover
        raise TypeError(f"not a primitive: {type(obj).__name__}")
    n = n_local @ R.T
    # Turn each triangle's normals to the side its winding faces (out of the result).
    flip = np.einsum("fij,fj->f", n, face_n) < 0
    n = np.where(flip[:, None, None], -n, n)
    return n, uv
