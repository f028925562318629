"""Pass 2 of the Mitsuba reader, shapes: spheres, meshes, disks, open cylinders and
instances of shape groups, each as rtref objects in world space.

An ``instance`` is flattened: each shape of its ``shapegroup`` is placed by
``instance.to_world @ shape.to_world`` (Mitsuba applies the instance's matrix to the
group's world-space geometry, normals by its inverse transpose), so a mesh's
non-uniform or sheared placement is exact (rtref's meshes are in world space) and a
sphere's is exact where the product is a uniformly scaled rotation.

``disk`` and ``cylinder`` (Mitsuba's is an open tube; rtref's cylinder is a closed solid)
become triangle meshes, approximate: a fan of :data:`DISK_SEGMENTS` triangles and a tube
of :data:`TUBE_SEGMENTS` quads with smooth normals, both with the exact area (the
polygon's radius is chosen so, as an emitter's power depends on it); the outline lies
within :func:`outline_error` of the circle (1.3e-5 r for both).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rtref.scene.description import Object, Sphere, Transform
from rtref.scene.meshes import mesh_from_arrays
from rtref.scene.mitsuba_values import (
    arr,
    matrix,
    rotation_turns,
    similarity,
    transform_mesh,
    vec,
)
from rtref.scene.surface import NormalMap

__all__ = ["DISK_SEGMENTS", "TUBE_SEGMENTS", "ShapeMapping", "disk_local", "disk_polar",
           "outline_error", "tube_local"]

DISK_SEGMENTS = 512
DISK_RINGS = 16  # of a textured disk's polar grid (disk_polar)
TUBE_SEGMENTS = 512


def _disk_radius(n: int) -> float:
    """The circumradius of the n-gon whose area is pi (unit circle)."""
    a = 2.0 * math.pi / n
    return math.sqrt(a / math.sin(a))


def _tube_radius(n: int) -> float:
    """The circumradius of the n-gon whose perimeter is 2 pi (unit circle)."""
    a = math.pi / n
    return a / math.sin(a)


def outline_error(rr: float, n: int) -> float:
    """Largest distance between an n-gon of circumradius ``rr`` and the unit circle."""
    return max(rr - 1.0, 1.0 - rr * math.cos(math.pi / n))


def disk_local(n: int = DISK_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's unit disk (z = 0, front +z) as a fan: positions, faces."""
    phi = 2.0 * math.pi * np.arange(n) / n
    rr = _disk_radius(n)
    P = np.vstack([[0.0, 0.0, 0.0],
                   np.column_stack([rr * np.cos(phi), rr * np.sin(phi), np.zeros(n)])])
    j = np.arange(n)
    return P, np.column_stack([np.zeros(n, np.int64), 1 + j, 1 + (j + 1) % n])


def disk_polar(n: int = DISK_SEGMENTS, rings: int = DISK_RINGS) -> tuple[np.ndarray, ...]:
    """Mitsuba's unit disk as a polar grid of ``rings`` rings of ``n`` segments, the fan's
    outline: positions, faces and Mitsuba's UVs ``(r, phi / 2 pi)`` at the vertices (the
    seam doubled so that ``v`` runs to 1; the centre once per segment, at the segment's
    mid angle). Linear between vertices, ``u`` is within ``1 - cos(pi / n)`` of ``r``,
    and ``v`` of ``phi / 2 pi`` within ``1 / (4 n rings r)`` outside the innermost ring,
    ``1 / 2n`` inside it (the largest errors on 4e5 random points;
    tests/test_mitsuba_reader_plugins.py)."""
    rr = _disk_radius(n)
    phi = 2.0 * math.pi * np.arange(n + 1) / n
    r = rr * np.arange(1, rings + 1) / rings
    ring = np.stack([np.column_stack([ri * np.cos(phi), ri * np.sin(phi), np.zeros(n + 1)])
                     for ri in r])  # (rings, n + 1, 3)
    uv = np.stack([np.column_stack([np.full(n + 1, ri), np.arange(n + 1) / n]) for ri in r])
    P = np.vstack([np.zeros((n, 3)), ring.reshape(-1, 3)])
    UV = np.vstack([np.column_stack([np.zeros(n), (np.arange(n) + 0.5) / n]),
                    uv.reshape(-1, 2)])
    j = np.arange(n)

    def at(i, k):  # vertex of ring i (0-based), segment corner k
        return n + i * (n + 1) + k

    faces = [np.column_stack([j, at(0, j), at(0, j + 1)])]
    for i in range(rings - 1):
        a0, a1, b0, b1 = at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)
        faces += [np.column_stack([a0, b0, b1]), np.column_stack([a0, b1, a1])]
    return P, np.vstack(faces).astype(np.int64), UV


def tube_local(n: int = TUBE_SEGMENTS) -> tuple[np.ndarray, ...]:
    """Mitsuba's cylinder (radius 1, z in [0, 1], open, front outward): positions,
    faces, normals and its UVs ``(phi / 2 pi, z)``; the seam is doubled so that
    ``u`` runs to 1."""
    phi = 2.0 * math.pi * np.arange(n + 1) / n
    rr = _tube_radius(n)
    c, s = np.cos(phi), np.sin(phi)
    P = np.vstack([np.column_stack([rr * c, rr * s, np.full(n + 1, z)]) for z in (0.0, 1.0)])
    N = np.vstack([np.column_stack([c, s, np.zeros(n + 1)])] * 2)
    UV = np.vstack([np.column_stack([phi / (2.0 * math.pi), np.full(n + 1, z)])
                    for z in (0.0, 1.0)])
    b = np.arange(n)
    t = b + n + 1
    F = np.vstack([np.column_stack([b, b + 1, t + 1]), np.column_stack([b, t + 1, t])])
    return P, F, N, UV


class _Children:
    """A traversal callback that collects an object's child objects."""

    def __init__(self, mi):
        self.found: list = []
        mi_cls = mi.TraversalCallback

        class Callback(mi_cls):
            def __init__(cb):
                mi_cls.__init__(cb)

            def put(cb, name, value, flags, cpptype=None):
                if isinstance(value, mi.Object):
                    self.found.append(value)

        self.callback = Callback()


def children(mi, obj) -> list:
    c = _Children(mi)
    obj.traverse(c.callback)
    return c.found


class ShapeMapping:
    """The shape half of :class:`rtref.scene.mitsuba_objects.SceneMapper`."""

    def objects(self) -> list[Object]:
        self.groups = {self.nodes.index(o): o for o in children(self.mi, self.ms)
                       if o.class_name().startswith("ShapeGroup")}
        return [o for sh in self.ms.shapes() for o in self.placed(sh, np.eye(4))]

    def placed(self, sh, M: np.ndarray) -> list[Object]:
        if sh.class_name() != "Instance":
            o = self.shape(sh, M)
            return [] if o is None else [o]
        i = self.nodes.index(sh)
        M = M @ matrix(self.mi.traverse(sh)["to_world"])
        groups = [self.groups.get(j) for j in self.nodes.kids(i, "Shape")]
        if len(groups) != 1 or groups[0] is None:
            self.problem(i, "an instance needs exactly one shapegroup")
            return []
        return [o for child in children(self.mi, groups[0]) if isinstance(child, self.mi.Shape)
                for o in self.placed(child, M)]

    def shape(self, sh, M: np.ndarray) -> Object | None:
        """Shape ``sh`` placed in the world by ``M`` (an enclosing instance's matrix)."""
        i = self.nodes.index(sh)
        props = self.nodes.props[i] if i is not None else {}
        loc = self.loc(i)
        kind = sh.class_name()
        if props.get("flip_normals", False):
            self.problem(i, "'flip_normals' true is not supported")
        surface, _ = self.surface(sh.bsdf())
        emitter = sh.emitter()
        if emitter is not None:
            surface.emission = self.color(emitter, "radiance", 1e30)
        W = M @ matrix(self.mi.traverse(sh)["to_world"]) if kind in (
            "Sphere", "Disk", "Cylinder") else M
        if kind == "Sphere":
            placed = similarity(W[:3, :3])
            if placed is None:
                self.problem(i, "'to_world' scales a sphere non-uniformly or mirrors it; "
                                "rtref's sphere is round and placed by a rotation")
                return None
            R, r = placed
            return Sphere(radius=r, surface=surface, location=loc,
                          transform=Transform(position=vec(W[:3, 3]), rotate=rotation_turns(R)))
        mirrored = np.linalg.det(W[:3, :3]) < 0 or (
            "to_world" in props and np.linalg.det(props["to_world"][:3, :3]) < 0)
        if mirrored:
            self.problem(i, "'to_world' mirrors the shape (negative determinant): "
                            "Mitsuba's normals then disagree with its winding")
            return None
        if kind == "Disk":
            if surface.bumpmap is not None:  # dp/du of the facets, not the disk's
                self.problem(i, "a bump or normal map on a disk: rtref's facets have other "
                                "tangents than Mitsuba's polar disk")
                return None
            gap = outline_error(_disk_radius(DISK_SEGMENTS), DISK_SEGMENTS)
            N = None
            if _textured(surface):
                P, F, UV = disk_polar()
                self.note(i, f"a textured disk becomes a polar grid of {len(F)} triangles "
                             f"of the same area, its rim within {gap:.1e} of the radius, "
                             "Mitsuba's uv (r, phi / 2 pi) at the vertices and within "
                             f"{1.0 - math.cos(math.pi / DISK_SEGMENTS):.1e} in u between "
                             f"them, in v within {0.25 / DISK_SEGMENTS / DISK_RINGS:.1e} / r "
                             "(r the distance from the centre over the radius; "
                             f"{0.5 / DISK_SEGMENTS:.1e} inside r < 1/{DISK_RINGS})")
            else:
                (P, F), UV = disk_local(), None
                self.note(i, f"a disk becomes a fan of {DISK_SEGMENTS} triangles of the same "
                             f"area, its rim within {gap:.1e} of the radius")
        elif kind == "Cylinder":
            if isinstance(surface.bumpmap, NormalMap):  # facets' dp/du, not the tube's
                self.problem(i, "a normal map on a cylinder: rtref's tube of facets has "
                                "other tangents than Mitsuba's cylinder")
                return None
            P, F, N, UV = tube_local()
            gap = outline_error(_tube_radius(TUBE_SEGMENTS), TUBE_SEGMENTS)
            self.note(i, f"an open cylinder becomes a tube of {2 * TUBE_SEGMENTS} "
                         "triangles with smooth normals and the same area, within "
                         f"{gap:.1e} of the radius")
        else:
            P = arr(sh.vertex_positions_buffer()).reshape(-1, 3)
            F = np.array(sh.faces_buffer(), dtype=np.int64).reshape(-1, 3)
            N = (arr(sh.vertex_normals_buffer()).reshape(-1, 3) if sh.has_vertex_normals()
                 else None)
            UV = (arr(sh.vertex_texcoords_buffer()).reshape(-1, 2)
                  if sh.has_vertex_texcoords() else None)
        if not np.array_equal(W, np.eye(4)):
            P, N = transform_mesh(W, P, N)
        if UV is None and (surface.texture is not None or surface.bumpmap is not None):
            self.problem(i, "a texture or bump map on a mesh without UVs")
            return None
        name = str(props.get("filename", f"<{kind}>"))
        obj = mesh_from_arrays(P, F, N, UV, smooth=N is not None, file=Path(name),
                               surface=surface, location=loc)
        return obj


def _textured(surface) -> bool:
    """Whether anything of ``surface`` is looked up by uv."""
    return surface.texture is not None or surface.mix is not None or bool(surface.param_maps)
