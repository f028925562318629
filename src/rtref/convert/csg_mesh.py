"""CSG trees as triangle meshes, from mesh booleans with ``manifold3d``.

Mitsuba 3 has no CSG, so each rtref CSG tree becomes triangle meshes: every leaf is
tessellated in world space (:mod:`rtref.convert.tessellate`), the tree's union,
intersection and difference are computed by Manifold (exact, robust mesh booleans,
https://github.com/elalish/manifold), and the result is split by the leaf each
triangle comes from (Manifold keeps every input mesh's ``originalID`` on its output
triangles). Each part keeps its primitive's surface, as the scene format asks, and is
shaded with its primitive's analytic normals and UVs; the part of a difference's right
operand is wound, and its normals turned, to face out of the result (into the cutter).

Errors against the analytic solid:

- Curved surfaces: vertices lie on the exact surface and facets inside it, by at most
  ``tol`` (default :data:`DEFAULT_TOLERANCE`) times the primitive's diameter, so the
  silhouette shrinks by at most that much. Projected areas against rtref's analytic
  CSG, from five directions (``tests/test_converter.py``): the glass lens -0.12% to
  -0.20% (its rim is the intersection of two spheres of twice its width), the
  hemisphere -0.03%, report scenes 6 and 7 -0.06% to -0.10% and -0.02% to -0.04%, the
  die 0 (its silhouette is the cube's). Edges where two primitives meet are polylines through the
  exact intersection curve's points, with the same bound.
- Shading: normals and UVs are the analytic ones at the vertices, interpolated across a
  facet; a texture or bump map is therefore sampled at a point up to ``tol`` diameters
  off, and Mitsuba's bump mapping on a mesh uses per-facet ``dp/du``, ``dp/dv``.
- Planes (half-spaces): flat, so their faces are exact, but a half-space is clipped to a
  box of half-size L around the scene; an *unbounded* result (a plane in a union, a
  half-space minus something) keeps the clipping box's far faces at distance L, which
  the caller reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtref.convert.tessellate import corner_attributes, leaf_mesh
from rtref.scene.description import Plane
from rtref.scene.flatten import CSGTree, Placed

__all__ = ["DEFAULT_TOLERANCE", "MeshPart", "csg_parts"]

# Silhouette error of a tessellated primitive, in units of its diameter.
DEFAULT_TOLERANCE = 2.5e-4


@dataclass
class MeshPart:
    """The triangles of one CSG result that come from one leaf."""

    leaf: Placed
    positions: np.ndarray  # (V, 3) float64, world
    normals: np.ndarray  # (V, 3)
    uvs: np.ndarray  # (V, 2)
    faces: np.ndarray  # (F, 3)
    reaches_clip_box: bool  # has faces of a half-space's clipping box (unbounded result)


def _import_manifold():
    try:
        import manifold3d
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ImportError("converting CSG to Mitsuba needs the manifold3d package "
                          "(pip install manifold3d)") from error
    return manifold3d


def _evaluate(expr, solids):
    if expr[0] == "leaf":
        return solids[expr[1]]
    a, b = _evaluate(expr[1], solids), _evaluate(expr[2], solids)
    if expr[0] == "union":
        return a + b
    if expr[0] == "intersection":
        return a ^ b
    return a - b


def _compact(corners: np.ndarray, normals: np.ndarray, uvs: np.ndarray):
    """Per-corner attributes (F, 3, k) -> shared vertices where all attributes agree."""
    attrs = np.concatenate([corners, normals, uvs], axis=-1).reshape(-1, 8)
    unique, inverse = np.unique(attrs, axis=0, return_inverse=True)
    return (unique[:, :3], unique[:, 3:6], unique[:, 6:8],
            inverse.reshape(-1, 3).astype(np.uint32))


def csg_parts(tree: CSGTree, tol: float, halfspace_centre: np.ndarray, L: float
              ) -> list[MeshPart]:
    """The meshes of one CSG tree, one per leaf that shows on its surface.

    ``tol``: silhouette error of curved primitives in diameters; ``halfspace_centre``
    (world) and ``L``: centre and half-size of the boxes that stand in for half-spaces.
    """
    m3d = _import_manifold()
    solids, ids = [], {}
    for i, leaf in enumerate(tree.leaves):
        verts, faces = leaf_mesh(leaf, tol, halfspace_centre, L)
        mesh = m3d.Mesh64(vert_properties=np.ascontiguousarray(verts, np.float64),
                          tri_verts=np.ascontiguousarray(faces, np.uint32))
        solid = m3d.Manifold(mesh).as_original()
        if solid.status() != m3d.Error.NoError:  # pragma: no cover - our meshes are closed
            raise RuntimeError(f"manifold3d rejected the mesh of CSG leaf {i}: "
                               f"{solid.status()}")
        ids[solid.original_id()] = i
        solids.append(solid)
    out = _evaluate(tree.expr, solids).to_mesh64()
    tri = np.asarray(out.tri_verts, dtype=np.int64)
    pos = np.asarray(out.vert_properties, dtype=np.float64)[:, :3]
    # run_index counts entries of the flattened triangle list (three per triangle).
    run_index = np.asarray(out.run_index, dtype=np.int64) // 3
    run_ids = np.asarray(out.run_original_id, dtype=np.int64)
    leaf_of = np.full(len(tri), -1)
    for k, oid in enumerate(run_ids):
        leaf_of[run_index[k]:run_index[k + 1]] = ids.get(int(oid), -1)
    parts = []
    for i, leaf in enumerate(tree.leaves):
        sel = tri[leaf_of == i]
        if len(sel) == 0:
            continue
        corners = pos[sel]
        cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        area2 = np.linalg.norm(cross, axis=1)
        keep = area2 > 0
        corners, cross, area2 = corners[keep], cross[keep], area2[keep]
        face_n = cross / area2[:, None]
        normals, uvs = corner_attributes(leaf, corners, face_n)
        clipped = False
        if isinstance(leaf.obj, Plane):
            local_z = (corners - leaf.position) @ leaf.rotation[:, 2]
            clipped = bool(np.any(np.abs(local_z) > 1e-9 * max(1.0, L)))
        p, n, uv, faces = _compact(corners, normals, uvs)
        parts.append(MeshPart(leaf, p, n, uv, faces, clipped))
    return parts
