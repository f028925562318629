"""rtref's free primitives as Mitsuba 3 shapes.

- **Sphere**: ``sphere`` with ``to_world = T(position) R S(radius)``. Mitsuba's sphere
  has rtref's UVs (``u = phi / 2 pi`` from +x toward +y, ``v = theta / pi`` from +z), so
  keeping the rotation keeps textures and bump maps where rtref puts them. Exact.
- **Cylinder**: Mitsuba's ``cylinder`` is open, with local z in [0, 1] and rtref's side
  UVs (``v`` = its local z), so ``to_world = T R T(0, 0, -h/2) S(r, r, h)``; exact. The
  caps are ``disk`` shapes (exact) unless the surface has a texture or a bump map: a
  disk's UVs are polar and no affine ``to_uv`` turns them into rtref's cap UVs
  (``u = x / 2r + 1/2``), so such a cap is a fan of :data:`CAP_SEGMENTS` triangles with
  per-vertex UVs, circumscribed about the circle so that no gap opens into the
  cylinder; it overhangs the side by at most ``r (1 / cos(pi / n) - 1)`` (7.5e-5 r), which
  is reported.
- **Plane**: rtref's plane is infinite; it becomes a flat triangle mesh over a square
  of half-size L (:func:`plane_size`) centred on the point of the plane nearest the
  camera, graded from a central square of half-size ~h (the camera's height above the
  plane) through rings of triangles that double in size out to L (:func:`plane_mesh`,
  32 triangles per doubling), with per-vertex normals and UVs
  ``(u, v) = (x, y)`` of the plane's frame, so textures tile exactly as rtref's. Why not
  a ``rectangle`` of half-size L: Mitsuba computes a rectangle's hit point from its local
  coordinates in [-1, 1] (float32), so it lies up to ``6e-8 L`` off the plane's true
  point; with L ~ 1e5 that is ~1e-2 scene units *everywhere*, enough to drop points
  near a corner under the adjacent plane (measured: a 16% brighter row at the wall-floor
  edge of report scene 1). A mesh vertex's position and uv are exact and Mitsuba's
  barycentric interpolation inside a small triangle near the camera is as precise as
  rtref's own float32 arithmetic at that distance.
- **Mesh**: a ``mesh`` of the same triangles in the same order, vertices placed in the
  world in float64 (``R (scale * v) + position``) and stored as float32, as rtref's
  device scene stores them; normals ``R n`` where the mesh is smooth and the file has
  them, else ``face_normals`` (flat, as rtref); the file's UVs. In XML it is a binary
  PLY beside the scene (Mitsuba's ``ply``), in a dictionary a ``mitsuba.Mesh``. Exact.
- **Emission**: an ``area`` emitter of radiance = the emission on each Mitsuba shape
  (both emit from the side the outward normal points to). Exact.

How L is chosen. Seen from the camera at height ``h`` above the plane, the infinite
plane reaches the horizon while the square's edge, at least L away, lies ``atan(h / L)``
below it. L is chosen so that this gap is at most :data:`HORIZON_PIXELS` of a pixel
(``h / L <= HORIZON_PIXELS * fov / width``), and at least :data:`EXTENT_FACTOR` times
the scene's extent. Light that the finite square lets pass around its edge reaches a
point at distance d from the edge in a solid angle of order ``(h / L)`` of the horizon,
below 1e-5 of the environment's irradiance for every shipped scene.
"""

from __future__ import annotations

import math

import numpy as np

from rtref.convert.notes import Notes
from rtref.convert.plugins import MeshData, Transform4, rgb
from rtref.scene.description import Cylinder, Mesh, Plane, Sphere
from rtref.scene.flatten import Placed

__all__ = ["CAP_SEGMENTS", "area_emitter", "mesh_data", "plane_mesh", "plane_size",
           "primitive_shapes"]

CAP_SEGMENTS = 256
HORIZON_PIXELS = 1e-3  # largest gap between the horizon and the square's edge, in pixels
EXTENT_FACTOR = 1e3  # the square's half-size is at least this many scene extents
RING_POINTS_PER_SIDE = 4  # plane_mesh: vertices per side of each square


def _matrix(R: np.ndarray, t: np.ndarray, local: np.ndarray | None = None) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = R, t
    return m @ local if local is not None else m


def area_emitter(emission) -> dict:
    return {"type": "area", "radiance": rgb(emission)}


def plane_size(camera_height: float, fov_deg: float, width: int, extent: float) -> float:
    """Half-size L of the square standing in for an infinite plane (module docstring)."""
    pixel = math.radians(fov_deg) / width
    return max(EXTENT_FACTOR * extent, abs(camera_height) / (HORIZON_PIXELS * pixel), 1.0)


def _square(n_side: int) -> np.ndarray:
    """``4 n_side`` points around the square of half-size 1, counter-clockwise from
    (1, -1), ``n_side`` evenly spaced on each side."""
    f = 2.0 * np.arange(n_side) / n_side - 1.0
    one = np.ones(n_side)
    return np.concatenate([np.stack([one, f], 1), np.stack([-f, one], 1),
                           np.stack([-one, -f], 1), np.stack([f, -one], 1)])


def plane_mesh(centre_xy, L: float, inner: float) -> tuple[np.ndarray, np.ndarray]:
    """A square of half-size ``L`` in the plane z = 0 about ``centre_xy``: a fan in the
    central square of half-size ``inner``, then rings of triangles between squares that
    double in size out to L (:data:`RING_POINTS_PER_SIDE` points per side of each
    square). Returns (vertices (V, 3), faces), normal +z.

    Many narrow triangles per ring rather than a few wide ones: Mitsuba's BVH over
    the large far triangles of several planes around a room was 2x slower with 16
    triangles per ring than with 32 (measured on scenes/cornell-diffuse.xml)."""
    unit = _square(RING_POINTS_PER_SIDE)
    n = len(unit)
    sizes = [inner]
    while sizes[-1] < L:
        sizes.append(min(2.0 * sizes[-1], L))
    verts = np.concatenate([np.zeros((1, 2))] + [s * unit for s in sizes])
    verts = verts + np.asarray(centre_xy)
    j = np.arange(n)
    k = (j + 1) % n
    faces = [np.stack([np.zeros(n, int), 1 + j, 1 + k], 1)]
    for ring in range(len(sizes) - 1):
        a, b = 1 + n * ring, 1 + n * (ring + 1)
        faces += [np.stack([a + j, b + j, b + k], 1), np.stack([a + j, b + k, a + k], 1)]
    return np.column_stack([verts, np.zeros(len(verts))]), np.concatenate(faces)


def _cap_mesh(name: str, r: float, h: float, top: bool, R, t) -> MeshData:
    """A circumscribed ``CAP_SEGMENTS``-gon at z = +-h/2 with rtref's cap UVs."""
    n = CAP_SEGMENTS
    phi = 2.0 * math.pi * np.arange(n) / n
    rr = r / math.cos(math.pi / n)
    z = h / 2 if top else -h / 2
    local = np.column_stack([np.r_[0.0, rr * np.cos(phi)], np.r_[0.0, rr * np.sin(phi)],
                             np.full(n + 1, z)])
    j = np.arange(n)
    k = (j + 1) % n
    faces = np.stack([np.zeros(n, int), 1 + j, 1 + k] if top else
                     [np.zeros(n, int), 1 + k, 1 + j], 1)
    uv = local[:, :2] / (2.0 * r) + 0.5
    normal = np.tile(R @ (0.0, 0.0, 1.0 if top else -1.0), (n + 1, 1))
    return MeshData(name, local @ R.T + t, normal, uv, faces)


def mesh_data(p: Placed, name: str) -> MeshData:
    """A free mesh's world-space triangles for Mitsuba (module docstring)."""
    obj = p.obj
    assert isinstance(obj, Mesh)
    normals = None if obj.normals is None else obj.normals @ p.rotation.T
    return MeshData(name, p.world_vertices, normals, obj.uvs, obj.faces)


def primitive_shapes(p: Placed, key: str, bsdf: dict, notes: Notes, where: str,
                     plane: dict | None = None) -> dict[str, dict]:
    """The Mitsuba shape(s) of a free primitive, keyed by ``key`` (and suffixes).

    ``plane`` (for planes): ``{"centre": world point nearest the camera, "L": half-size,
    "inner": the central square's half-size}``.
    """
    obj, R, t = p.obj, p.rotation, p.position
    emission = p.surface.emission
    emits = emission is not None and max(emission) > 0.0
    shapes: dict[str, dict] = {}
    if isinstance(obj, Sphere):
        shapes[key] = {"type": "sphere",
                       "to_world": Transform4(_matrix(R, t, np.diag([obj.radius] * 3 + [1])))}
    elif isinstance(obj, Cylinder):
        r, h = obj.radius, obj.height
        side = np.diag([r, r, h, 1.0])
        side[2, 3] = -h / 2
        shapes[key] = {"type": "cylinder", "to_world": Transform4(_matrix(R, t, side))}
        if p.surface.texture is not None or p.surface.bumpmap is not None:
            notes.warn(f"{where}: textured cylinder caps as {CAP_SEGMENTS}-gon meshes "
                       f"(Mitsuba's disk has polar UVs); they overhang the side by at most "
                       f"{1 / math.cos(math.pi / CAP_SEGMENTS) - 1:.1e} of the radius")
            for top in (True, False):
                cap = _cap_mesh(f"{key}_{'top' if top else 'bottom'}", r, h, top, R, t)
                shapes[f"{key}_{'top' if top else 'bottom'}"] = {"type": "mesh", "data": cap}
        else:
            for top in (True, False):
                local = np.diag([r, r, 1.0, 1.0]) if top else np.diag([r, -r, -1.0, 1.0])
                local[2, 3] = h / 2 if top else -h / 2
                shapes[f"{key}_{'top' if top else 'bottom'}"] = {
                    "type": "disk", "to_world": Transform4(_matrix(R, t, local))}
    elif isinstance(obj, Mesh):
        shapes[key] = {"type": "mesh", "data": mesh_data(p, key)}
    elif isinstance(obj, Plane):
        assert plane is not None
        L = plane["L"]
        centre_local = R.T @ (plane["centre"] - t)
        verts, faces = plane_mesh(centre_local[:2], L, plane["inner"])
        normal = np.tile(R @ (0.0, 0.0, 1.0), (len(verts), 1))
        shapes[key] = {"type": "mesh",
                       "data": MeshData(key, verts @ R.T + t, normal, verts[:, :2], faces)}
    else:  # pragma: no cover - flatten() yields primitives only
        raise TypeError(f"not a primitive: {type(obj).__name__}")
    for shape in shapes.values():
        shape["bsdf"] = bsdf
        if emits:
            shape["emitter"] = area_emitter(emission)
    return shapes
