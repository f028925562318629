"""What a hit looks like: the textured colour and the bump-mapped shading normal.

Both integrators call :meth:`Shading.apply` right after gathering a hit's material.
Textures and bump maps belong to materials (one per surface); a scene has few of them,
so each is looked up in a branch under the mask of the lanes whose hit uses it (only
those lanes fetch texels, and only SIMD packets with such a lane run the branch). The
shading normal starts as the hit's (the geometric normal, or a smooth mesh's normal
interpolated from its vertices), keeps the orientation of the geometric one (out of the
solid), and the integrators turn it toward the viewer where a lobe is two-sided.
"""

from __future__ import annotations

from rtref.core.backend import Array3f, Bool, UInt32, dr
from rtref.materials.bump import light_mask, normal_map_normal, shading_normal
from rtref.materials.surface import Material
from rtref.materials.texture import ImageTexture


class Shading:
    """The textures ``[(material, texture)]`` and bump maps ``[(material, texture,
    height)]`` of a scene; ``smooth_bumps``: the bump-mapped materials that have a smooth
    lobe (a bumped mirror has none: nothing reads the photon maps there). A normal map
    is a bump map of height None (:func:`normal_map_normal`)."""

    def __init__(self, textures: list[tuple[int, ImageTexture]],
                 bumps: list[tuple[int, ImageTexture, object]],
                 smooth_bumps: tuple[int, ...] | None = None):
        self.textures = textures
        self.bumps = bumps
        self.normal_maps = tuple(m for m, _, h in bumps if h is None)
        self.smooth_bumps = tuple(m for m, _, _ in bumps) if smooth_bumps is None else \
            tuple(smooth_bumps)

    @property
    def need_uv(self) -> bool:
        return bool(self.textures or self.bumps)

    @property
    def need_dp(self) -> bool:
        return bool(self.bumps)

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

            def look_up(color, ns, mat=mat, here=here):
                if mat in textures:
                    color = textures[mat].lookup(hit.uv, here)
                if mat in bumps:
                    tex, height = bumps[mat]
                    if height is None:
                        ns = normal_map_normal(tex, hit.uv, hit.ns, hit.dp_du, wo, here)
                    else:
                        ns = shading_normal(tex, height, hit.uv, hit.ns, hit.dp_du,
                                            hit.dp_dv, wo, here)
                return color, ns

            m.color, ns = dr.if_stmt((m.color, ns), here, look_up, lambda *s: s,
                                     label="rtref.textures")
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
