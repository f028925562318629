"""What a scene calls for, decided once before any kernel is traced.

The integrators trace only the code paths named here: a scene without mirrors has no
reflection loop, one without lights no shadow rays. Values never enter this analysis
except to ask whether a weight is zero, so scenes that differ in values only share
kernels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtref.scene.description import CSG, Object, Scene, Surface

DEFAULT_SURFACE = Surface()


@dataclass(frozen=True)
class Effects:
    shapes: tuple[tuple[str, int], ...]  # (kind, count) of the primitives rendered
    diffuse: bool
    phong: bool
    mirror: bool
    dielectric: bool
    textures: bool
    bumpmaps: bool
    csg: bool
    point_lights: int
    emitters: bool
    background: bool  # a non-black environment
    schlick: bool = False  # a diffuse lobe is Schlick's BRDF

    @property
    def specular(self) -> bool:
        """Whether any delta lobe asks the Whitted integrator to follow rays."""
        return self.mirror or self.dielectric

    def names(self) -> list[str]:
        out = [f"{kind} x{n}" for kind, n in self.shapes]
        out += [name for name, on in (
            ("diffuse", self.diffuse), ("phong highlight", self.phong),
            ("mirror", self.mirror), ("dielectric", self.dielectric),
            ("textures", self.textures), ("bump maps", self.bumpmaps), ("csg", self.csg),
            ("area lights", self.emitters), ("background", self.background),
            ("schlick brdf", self.schlick)) if on]
        if self.point_lights:
            out.append(f"point lights x{self.point_lights}")
        return out

    def describe(self) -> str:
        return ", ".join(self.names()) or "nothing"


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


# A CSG expression over the leaves of one tree: ("leaf", i) or (op, left, right).
Expr = tuple


@dataclass
class CSGTree:
    """One CSG root: its leaves (primitives) and the expression that combines them."""

    leaves: list[Placed]
    expr: Expr
    depth: int


def placed(scene: Scene) -> tuple[list[Placed], list[CSGTree]]:
    """The primitives rendered on their own, and the CSG trees with their leaves.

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
    return free, trees


def primitives(scene: Scene) -> list[Placed]:
    """Every primitive rendered, free or a CSG leaf."""
    free, trees = placed(scene)
    return free + [leaf for tree in trees for leaf in tree.leaves]


def analyse(scene: Scene) -> Effects:
    prims = primitives(scene)
    surfaces = [p.surface for p in prims]
    counts: dict[str, int] = {}
    for p in prims:
        counts[p.kind] = counts.get(p.kind, 0) + 1
    bg = scene.background.color
    return Effects(
        shapes=tuple(sorted(counts.items())),
        diffuse=any(s.diffuse_amount > 0 for s in surfaces),
        phong=any(s.specular_amount > 0 for s in surfaces),
        mirror=any(s.reflection > 0 for s in surfaces),
        dielectric=any(s.refraction_amount > 0 for s in surfaces),
        textures=any(s.texture is not None for s in surfaces),
        bumpmaps=any(s.bumpmap is not None for s in surfaces),
        csg=any(isinstance(o, CSG) for o in scene.roots),
        point_lights=len(scene.lights),
        emitters=any(s.emission is not None and max(s.emission) > 0 for s in surfaces),
        background=max(bg) > 0,
        schlick=any(s.model == "schlick" and s.diffuse_amount > 0 for s in surfaces),
    )
