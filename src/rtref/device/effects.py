"""What a scene calls for, decided once before any kernel is traced.

The integrators trace only the code paths named here: a scene without mirrors has no
reflection loop, one without lights no shadow rays. Values never enter this analysis
except to ask whether a weight is zero, so scenes that differ in values only share
kernels.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtref.scene.description import CSG, Mesh, Scene
from rtref.scene.errors import SceneError
from rtref.scene.flatten import Flat, flatten


@dataclass(frozen=True)
class Effects:
    # (kind, count) of the primitives rendered; for "mesh", the count of triangles
    shapes: tuple[tuple[str, int], ...]
    diffuse: bool
    phong: bool
    mirror: bool
    dielectric: bool
    textures: bool
    bumpmaps: bool
    csg: bool
    point_lights: int  # delta lights: point, spot and directional
    emitters: bool
    background: bool  # a non-black environment: a colour or a map
    schlick: bool = False  # a diffuse lobe is Schlick's BRDF
    # Mitsuba's lobes (rtref.materials.mitsuba_lobes)
    conductor: bool = False  # a mirror lobe has a conductor's Fresnel reflectance
    plastic: bool = False  # smooth plastic: a delta and a smooth part
    thin: bool = False  # a thin dielectric sheet
    rough: bool = False  # a rough conductor (microfacets; smooth, glossy)
    rough_dielectric: bool = False  # a rough dielectric (smooth, glossy; transmits)
    rough_plastic: bool = False  # a rough plastic (smooth: a glossy coat, a diffuse base)
    one_sided: bool = False  # opaque lobes black from the back (Mitsuba's, outside twosided)

    @property
    def specular(self) -> bool:
        """Whether any delta lobe asks the Whitted integrator to follow rays."""
        return self.mirror or self.dielectric or self.plastic or self.thin

    def names(self) -> list[str]:
        out = [f"{'mesh triangles' if kind == 'mesh' else kind} x{n}"
               for kind, n in self.shapes]
        out += [name for name, on in (
            ("diffuse", self.diffuse), ("phong highlight", self.phong),
            ("mirror", self.mirror), ("dielectric", self.dielectric),
            ("textures", self.textures), ("bump maps", self.bumpmaps), ("csg", self.csg),
            ("area lights", self.emitters), ("background", self.background),
            ("schlick brdf", self.schlick), ("conductor", self.conductor),
            ("plastic", self.plastic), ("thin dielectric", self.thin),
            ("rough conductor", self.rough), ("rough dielectric", self.rough_dielectric),
            ("rough plastic", self.rough_plastic), ("one-sided", self.one_sided)) if on]
        if self.point_lights:
            out.append(f"delta lights (point, spot, directional) x{self.point_lights}")
        return out

    def describe(self) -> str:
        return ", ".join(self.names()) or "nothing"


def analyse(scene: Scene, flat: Flat | None = None) -> Effects:
    """What ``scene`` calls for; ``flat``: the scene flattened (:func:`flatten`), where
    the caller has it already."""
    prims = (flat or flatten(scene)).primitives
    surfaces = [p.surface for p in prims]
    counts: dict[str, int] = {}
    for p in prims:
        if isinstance(p.obj, Mesh) and p.obj.uvs is None:
            for m in (p.surface.texture, p.surface.bumpmap):
                if m is not None:
                    raise SceneError(f"a texture or bump map ({m.file}) on a mesh without "
                                     f"UVs ({p.obj.file}): expected a mesh file with "
                                     "per-vertex UVs", p.obj.location)
        if p.surface.kt > 0 and p.surface.kh > 0:
            raise SceneError(f"a surface with a dielectric (k_t {p.surface.kt:g}) and a thin "
                             f"dielectric (k_h {p.surface.kh:g}): expected one of the two "
                             "(rays pass through along one of them)", p.surface.location)
        s = p.surface
        if s.kq > 0 and (s.ks > 0 or s.kg > 0 or s.kc > 0 or (s.model == "schlick"
                                                              and s.kd > 0)):
            # Their samplers reach below the surface, where rtref's mixture counts no
            # density for them; the rough dielectric's transmission has value there.
            raise SceneError(f"a rough dielectric (k_q {s.kq:g}) mixed with a Phong lobe, "
                             "Schlick's BRDF, a rough conductor or a rough plastic: expected "
                             "it alone or with diffuse, plastic, mirror or conductor lobes",
                             s.location)
        n = p.obj.triangle_count if isinstance(p.obj, Mesh) else 1
        counts[p.kind] = counts.get(p.kind, 0) + n
    return Effects(
        shapes=tuple(sorted(counts.items())),
        diffuse=any(s.kd > 0 for s in surfaces),
        phong=any(s.ks > 0 for s in surfaces),
        mirror=any(s.kr > 0 for s in surfaces),
        dielectric=any(s.kt > 0 for s in surfaces),
        textures=any(s.texture is not None for s in surfaces),
        bumpmaps=any(s.bumpmap is not None for s in surfaces),
        csg=any(isinstance(o, CSG) for o in scene.roots),
        point_lights=len(scene.lights),
        emitters=any(s.emission is not None and max(s.emission) > 0 for s in surfaces),
        background=scene.background.emits,
        schlick=any(s.model == "schlick" and s.kd > 0 for s in surfaces),
        conductor=any(s.conductor is not None and s.kr > 0 for s in surfaces),
        plastic=any(s.plastic is not None and s.kp > 0 for s in surfaces),
        thin=any(s.kh > 0 for s in surfaces),
        rough=any(s.rough is not None and s.kg > 0 for s in surfaces),
        rough_dielectric=any(s.rough_dielectric is not None and s.kq > 0 for s in surfaces),
        rough_plastic=any(s.rough_plastic is not None and s.kc > 0 for s in surfaces),
        one_sided=any(s.one_sided and s.kd + s.ks + s.kr + s.kp + s.kg + s.kc > 0
                      for s in surfaces),
    )
