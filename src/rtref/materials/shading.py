"""What a hit looks like: the textured colour and the bump-mapped shading normal.

Both integrators call :meth:`Shading.apply` right after gathering a hit's material.
Textures and bump maps belong to materials (one per surface); a scene has few of them,
so each is looked up in a branch under the mask of the lanes whose hit uses it (only
those lanes fetch texels, and only SIMD packets with such a lane run the branch). The
shading normal starts as the hit's (the geometric normal, or a smooth mesh's normal
interpolated from its vertices), keeps the orientation of the geometric one (out of the
solid), and the integrators turn it toward the viewer where a lobe is two-sided.

A plastic's texture is its base colour ``d`` (Mitsuba's ``diffuse_reflectance``): the
lobe's constant (``p_diffuse`` ``D``, a rough plastic's ``c_diffuse`` ``K``) becomes
``d c / (1 - (a d + b))`` at the hit (rtref.materials.mitsuba_lobes.diffuse_terms),
Mitsuba's per-hit ``nonlinear`` and internal scattering term; ``C`` stays as it is.
Everything after shading (both lobes' values, sampling, the photon maps' material)
reads that row.
"""

from __future__ import annotations

from rtref.core.backend import Array3f, Bool, Float, UInt32, dr
from rtref.geometry.sampling import coordinate_system
from rtref.materials.bump import light_mask, normal_map_normal, shading_normal
from rtref.materials.mitsuba_lobes import plastic_terms
from rtref.materials.rough_plastic import rough_plastic_terms
from rtref.materials.surface import Material
from rtref.materials.texture import ImageTexture


class Shading:
    """The textures ``[(material, texture)]`` and bump maps ``[(material, texture,
    height)]`` of a scene; ``smooth_bumps``: the bump-mapped materials that have a smooth
    lobe (a bumped mirror has none: nothing reads the photon maps there). A normal map
    is a bump map of height None (:func:`normal_map_normal`). ``bases``: the textured
    materials whose texture is a plastic's base, ``{material: (field, a, b, c)}``
    (:func:`textured_bases`; the others' texture is ``C``)."""

    def __init__(self, textures: list[tuple[int, ImageTexture]],
                 bumps: list[tuple[int, ImageTexture, object]],
                 smooth_bumps: tuple[int, ...] | None = None,
                 bases: dict[int, tuple] | None = None, anisotropic: bool = False):
        self.textures = textures
        self.anisotropic = anisotropic  # a lobe needs the shading tangent (frame_s)
        self.bases = dict(bases or {})
        self.bumps = bumps
        self.normal_maps = tuple(m for m, _, h in bumps if h is None)
        self.smooth_bumps = tuple(m for m, _, _ in bumps) if smooth_bumps is None else \
            tuple(smooth_bumps)

    @property
    def need_uv(self) -> bool:
        return bool(self.textures or self.bumps)

    @property
    def need_dp(self) -> bool:
        return bool(self.bumps) or self.anisotropic

    def apply(self, hit, m: Material, wo: Array3f, active: Bool) -> tuple[Material, Array3f]:
        """The material with its texture's colour, and the shading normal.

        ``wo`` points toward the viewer (Mitsuba's ``si.wi``): a bumped normal that
        would face the other way is mirrored about the geometric one, as Mitsuba's
        ``bumpmap`` does (``rtref.materials.bump``).
        """
        # One branch per textured material, taken by the SIMD packets that have a lane
        # on it: a packet of background or other materials skips the lookups (masked
        # lookups cost every lane of a packet as much as taken ones). One branch for a
        # material's texture and bump map together: two cost 10-20% more.
        ns = hit.ns  # the geometric normal, or a mesh's interpolated one
        textures, bumps = dict(self.textures), {mat: (t, h) for mat, t, h in self.bumps}
        for mat in sorted(textures.keys() | bumps.keys()):
            here = active & (hit.material == UInt32(mat))
            base = self.bases.get(mat)

            def look_up(color, ns, *k, mat=mat, here=here, base=base):
                if mat in textures:
                    d = textures[mat].lookup(hit.uv, here)
                    if base is None:
                        color = d
                    else:
                        _, a, b, c = base
                        k = (d * c / (1.0 - dr.fma(a, d, b)),)
                if mat in bumps:
                    tex, height = bumps[mat]
                    if height is None:
                        ns = normal_map_normal(tex, hit.uv, hit.ns, hit.dp_du, wo, here)
                    else:
                        ns = shading_normal(tex, height, hit.uv, hit.ns, hit.dp_du,
                                            hit.dp_dv, wo, here)
                return (color, ns, *k)

            # A plastic's constant is state only where its texture sets it: the kernels
            # of other scenes stay as they were.
            state = (m.color, ns) + ((getattr(m, base[0]),) if base is not None else ())
            out = dr.if_stmt(state, here, look_up, lambda *s: s, label="rtref.textures")
            m.color, ns = out[0], out[1]
            if base is not None:
                setattr(m, base[0], out[2])
        if self.anisotropic:
            m.frame_s = shading_tangent(ns, hit.dp_du)
        return m, ns

    def visible(self, hit, ns: Array3f, wi: Array3f) -> Bool:
        """Whether light from ``wi`` may reach the viewer through a bumped normal:
        ``wi`` must lie on the same side of the geometric and the shading normal
        (Mitsuba's ``bumpmap`` masks the rest)."""
        if not self.bumps:
            return Bool(True)
        if not self.normal_maps:
            return light_mask(hit.n, ns, wi)
        # Mitsuba's normalmap masks against the hit's shading normal (si.sh_frame.n)
        mapped = Bool(False)
        for mat in self.normal_maps:
            mapped |= hit.material == UInt32(mat)
        return light_mask(dr.select(mapped, hit.ns, hit.n), ns, wi)


def shading_tangent(ns: Array3f, dp_du: Array3f) -> Array3f:
    """Mitsuba's ``sh_frame.s`` (``SurfaceInteraction::initialize_sh_frame``):
    ``dp/du`` made normal to the shading normal, ``normalize(dp_du - ns (ns.dp_du))``.
    Where that is undefined (``dp/du`` zero at a sphere's poles, or along ``ns``) any
    tangent: a set of measure zero."""
    s = dr.fma(ns, -dr.dot(ns, dp_du), dp_du)
    n2 = dr.squared_norm(s)
    return dr.select(n2 > 1e-30, s * dr.rsqrt(n2), coordinate_system(ns)[0])


def textured_bases(surfaces) -> dict[int, tuple]:
    """``{material: (field, a, b, c)}`` for the surfaces (rtref.scene.description, material
    index = surface index) whose texture is a plastic's or a rough plastic's base: the
    row field it sets and :func:`rtref.materials.mitsuba_lobes.diffuse_terms`, the terms
    opaque (they reach the kernel as values, not literals)."""
    out = {}
    for k, s in enumerate(surfaces):
        if s.texture is None:
            continue
        if s.kp > 0 and s.plastic is not None and s.plastic.textured:
            name, terms = "p_diffuse", plastic_terms(s.plastic)
        elif s.kc > 0 and s.rough_plastic is not None and s.rough_plastic.textured:
            name, terms = "c_diffuse", rough_plastic_terms(s.rough_plastic)
        else:
            continue
        out[k] = (name, *(dr.opaque(Float, t) for t in terms))
    return out
