"""What a scene calls for, decided once before any kernel is traced.

The integrators trace only the code paths named here: a scene without mirrors has no
reflection loop, one without lights no shadow rays. Values never enter this analysis
except to ask whether a weight is zero, so scenes that differ in values only share
kernels.
"""

from __future__ import annotations

from dataclasses import dataclass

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
            ("area lights", self.emitters), ("background", self.background)) if on]
        if self.point_lights:
            out.append(f"point lights x{self.point_lights}")
        return out

    def describe(self) -> str:
        return ", ".join(self.names()) or "nothing"


def primitives(scene: Scene) -> list[tuple[Object, Surface]]:
    """Every primitive that is rendered, with the surface it shows.

    CSG children without a surface take their node's (scene format, "Objects").
    """
    out: list[tuple[Object, Surface]] = []

    def visit(obj: Object, inherited: Surface) -> None:
        surface = obj.surface or inherited
        if isinstance(obj, CSG):
            visit(obj.left_obj, surface)
            visit(obj.right_obj, surface)
        else:
            out.append((obj, surface))

    for root in scene.roots:
        visit(root, DEFAULT_SURFACE)
    return out


def analyse(scene: Scene) -> Effects:
    prims = primitives(scene)
    surfaces = [s for _, s in prims]
    counts: dict[str, int] = {}
    for obj, _ in prims:
        kind = type(obj).__name__.lower()
        counts[kind] = counts.get(kind, 0) + 1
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
    )
