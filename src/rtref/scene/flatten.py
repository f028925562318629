"""The scene's primitives as rendered: placed through the CSG nodes above them, with the
scene's bounds, computed once per scene.

A description nests primitives in CSG nodes whose surfaces and transforms the children
inherit. Everything that turns a scene into something else (the effects analysis, the
device build, the Mitsuba converter, the analytic references) needs the same flat view:
each primitive with its surface and world transform, the CSG trees over those leaves,
and a sphere around the finite part of the scene. :func:`flatten` is its one home.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from rtref.scene.description import CSG, Mesh, Object, Scene
from rtref.scene.errors import SceneError
from rtref.scene.surface import Surface

__all__ = ["CSGTree", "Expr", "Flat", "Placed", "bounds", "flatten"]

DEFAULT_SURFACE = Surface()


@dataclass
class Placed:
    """A primitive as rendered: its surface (inherited through CSG nodes) and its
    transform composed with those of the CSG nodes above it (world = R p + position)."""

    obj: Object
    surface: Surface
    rotation: np.ndarray  # 3x3, to world
    position: np.ndarray  # 3

    @property
    def kind(self) -> str:
        return type(self.obj).__name__.lower()

    @cached_property
    def world_vertices(self) -> np.ndarray:
        """A mesh's vertices in the world, ``R (scale * v) + position``, (V, 3) float64
        (computed once); a TypeError for other primitives."""
        if not isinstance(self.obj, Mesh):
            raise TypeError(f"a {self.kind} has no vertices")
        return (self.obj.scale * self.obj.vertices) @ self.rotation.T + self.position

    @cached_property
    def mesh_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """A mesh's world-space axis-aligned box ``(lo, hi)`` over its vertices (all of
        them, used by a face or not)."""
        v = self.world_vertices
        return v.min(axis=0), v.max(axis=0)


# A CSG expression over the leaves of one tree: ("leaf", i) or (op, left, right).
Expr = tuple


@dataclass
class CSGTree:
    """One CSG root: its leaves (primitives) and the expression that combines them."""

    leaves: list[Placed]
    expr: Expr
    depth: int


@dataclass
class Flat:
    """A scene flattened: the primitives rendered on their own (``free``, in scene
    order), the CSG trees with their leaves (in scene order), and :func:`bounds`."""

    free: list[Placed]
    trees: list[CSGTree]
    bounds: tuple[np.ndarray, float] = field(repr=False)

    @property
    def primitives(self) -> list[Placed]:
        """Every primitive rendered, free or a CSG leaf."""
        return self.free + [leaf for tree in self.trees for leaf in tree.leaves]


def flatten(scene: Scene) -> Flat:
    """The primitives rendered on their own, the CSG trees with their leaves, and the
    bounds of ``scene``.

    CSG children without a surface take their node's (scene format, "Objects"); a child's
    transform is local to its node. An object referenced by two nodes becomes two leaves.
    """
    free: list[Placed] = []
    trees: list[CSGTree] = []

    def place(obj: Object, inherited: Surface, R: np.ndarray, t: np.ndarray):
        surface = obj.surface or inherited
        R2 = R @ obj.transform.rotation_matrix()
        t2 = R @ np.asarray(obj.transform.position, float) + t
        return surface, R2, t2

    def visit(obj: Object, inherited: Surface, R, t, leaves: list[Placed]) -> tuple[Expr, int]:
        surface, R2, t2 = place(obj, inherited, R, t)
        if isinstance(obj, CSG):
            for child in (obj.left_obj, obj.right_obj):
                if isinstance(child, Mesh):
                    raise SceneError(f"<{obj.op}>: found a <mesh> operand ({child.file}), "
                                     "expected a solid: a mesh is a surface and cannot be "
                                     "a CSG operand", obj.location)
            left, dl = visit(obj.left_obj, surface, R2, t2, leaves)
            right, dr_ = visit(obj.right_obj, surface, R2, t2, leaves)
            return (obj.op, left, right), 1 + max(dl, dr_)
        leaves.append(Placed(obj, surface, R2, t2))
        return ("leaf", len(leaves) - 1), 0

    identity, origin = np.eye(3), np.zeros(3)
    for root in scene.roots:
        if isinstance(root, CSG):
            leaves: list[Placed] = []
            expr, depth = visit(root, DEFAULT_SURFACE, identity, origin, leaves)
            trees.append(CSGTree(leaves, expr, depth))
        else:
            free.append(Placed(root, *place(root, DEFAULT_SURFACE, identity, origin)))
    prims = free + [leaf for tree in trees for leaf in tree.leaves]
    return Flat(free, trees, bounds(scene, prims))


def bounds(scene: Scene, primitives: list[Placed]) -> tuple[np.ndarray, float]:
    """``(centre, radius)``: a sphere around the camera, the point and spot lights and the
    finite ``primitives`` of ``scene`` (a plane is infinite and contributes its position only;
    a cylinder, the sphere through its rims; a mesh, the corners of the box around its
    world vertices). The radius is at least 1e-3.

    The centre is the middle of the points' bounding box; used for environment photons
    and for the converter's clipping planes and plane sizes.
    """
    pts, rad = [np.asarray(scene.camera.transform.position, float)], [0.0]
    for p in primitives:
        if isinstance(p.obj, Mesh):
            lo, hi = p.mesh_bounds
            corners = np.array([[(lo, hi)[k >> i & 1][i] for i in range(3)]
                                for k in range(8)])
            pts += list(corners)
            rad += [0.0] * 8
            continue
        pts.append(np.asarray(p.position, float))
        size = getattr(p.obj, "radius", 0.0)
        rad.append(float(np.hypot(size, getattr(p.obj, "height", 0.0) / 2)))
    # A directional light is infinitely far: its position means nothing.
    placed = [light for light in scene.lights if light.kind != "directional"]
    pts += [np.asarray(light.position, float) for light in placed]
    rad += [0.0] * len(placed)
    pts, rad = np.array(pts), np.array(rad)
    centre = (pts.min(0) + pts.max(0)) / 2
    radius = float(np.max(np.linalg.norm(pts - centre, axis=1) + rad))
    return centre, max(radius, 1e-3)
