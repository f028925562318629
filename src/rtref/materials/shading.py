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

A textured mixture weight ``w`` (rtref.scene.textured: Mitsuba's textured ``blendbsdf``
weight or ``mask`` opacity) sets every lobe weight to ``k0 + w (k1 - k0)`` and the
diffuse colour to the mixed ``k_d C`` over ``k_d`` (:func:`textured_mix`); a textured
lobe parameter (a microfacet ``alpha``) is the texture's grey value. Both are looked up
in the material's branch. Where the scene has one-sided surfaces (Mitsuba's BSDFs
outside a ``twosided``), their opaque lobes' weights become zero where ``wo`` lies
behind the shading normal, so that sampling, next-event estimation and the photon maps
see only what the surface transmits there (a mask's null lobe), as Mitsuba's lobes
return zero for ``cos theta_i <= 0``.
"""

from __future__ import annotations

from rtref.core.backend import Array3f, Bool, Color3f, Float, UInt32, dr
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
    (:func:`textured_bases`; the others' texture is ``C``). ``mixes``: the materials of
    a textured weight, ``{material: textured_mix(...)}``; ``params``: their textured lobe
    parameters, ``{material: [(grey texture, row fields)]}`` (:func:`param_fields`)."""

    def __init__(self, textures: list[tuple[int, ImageTexture]],
                 bumps: list[tuple[int, ImageTexture, object]],
                 smooth_bumps: tuple[int, ...] | None = None,
                 bases: dict[int, tuple] | None = None,
                 mixes: dict[int, tuple] | None = None,
                 params: dict[int, list[tuple[ImageTexture, tuple]]] | None = None,
                 anisotropic: bool = False):
        self.textures = textures
        self.anisotropic = anisotropic  # a lobe needs the shading tangent (frame_s)
        self.bases = dict(bases or {})
        self.mixes = dict(mixes or {})
        self.params = dict(params or {})
        self.bumps = bumps
        self.normal_maps = tuple(m for m, _, h in bumps if h is None)
        self.smooth_bumps = tuple(m for m, _, _ in bumps) if smooth_bumps is None else \
            tuple(smooth_bumps)

    @property
    def need_uv(self) -> bool:
        return bool(self.textures or self.bumps or self.mixes or self.params)

    @property
    def need_dp(self) -> bool:
        return bool(self.bumps) or self.anisotropic

    def apply(self, hit, m: Material, wo: Array3f, active: Bool) -> tuple[Material, Array3f]:
        """The material with its texture's colour, textured weights and parameters, and
        one-sided lobes seen from the back turned off (module docstring); and the shading
        normal.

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
        for mat in sorted(textures.keys() | bumps.keys() | self.mixes.keys()
                          | self.params.keys()):
            here = active & (hit.material == UInt32(mat))
            base = self.bases.get(mat)
            mix = self.mixes.get(mat)
            # The fields the branch sets beside the colour. A plastic's constant, a
            # mixture's weights, a textured parameter are state only where a texture
            # sets them: the kernels of other scenes stay as they were.
            fields = ([base[0]] if base is not None else []) + (
                [f for f in mix[1] if getattr(m, f) is not None] if mix else []) + [
                f for _, fs in self.params.get(mat, ()) for f in fs
                if getattr(m, f) is not None]

            def look_up(color, ns, *values, mat=mat, here=here, base=base, mix=mix,
                        fields=fields):
                values = dict(zip(fields, values, strict=True))
                if mat in textures:
                    d = textures[mat].lookup(hit.uv, here)
                    if base is None:
                        color = d
                    else:
                        _, a, b, c = base
                        values[base[0]] = d * c / (1.0 - dr.fma(a, d, b))
                if mix is not None:
                    color = _mixed(mix, hit.uv, here, values, color)
                for tex, fs in self.params.get(mat, ()):
                    g = tex.grey(hit.uv, here)
                    for f in fs:
                        if f in values:
                            values[f] = g
                if mat in bumps:
                    tex, height = bumps[mat]
                    if height is None:
                        ns = normal_map_normal(tex, hit.uv, hit.ns, hit.dp_du, wo, here)
                    else:
                        ns = shading_normal(tex, height, hit.uv, hit.ns, hit.dp_du,
                                            hit.dp_dv, wo, here)
                return (color, ns, *(values[f] for f in fields))

            state = (m.color, ns, *(getattr(m, f) for f in fields))
            out = dr.if_stmt(state, here, look_up, lambda *s: s, label="rtref.textures")
            m.color, ns = out[0], out[1]
            for f, v in zip(fields, out[2:], strict=True):
                setattr(m, f, v)
        if self.anisotropic:
            m.frame_s = self.tangent(hit, ns)
        if m.front is not None:
            # Mitsuba's one-sided BSDFs: the opaque lobes need wo in front of the shading
            # normal (cos theta_i > 0 in its shading frame); what is left is the
            # surface's transmission (a mask's null lobe), or nothing.
            back = (m.front > 0) & (dr.dot(ns, wo) <= 0)
            for f in OPAQUE:
                if getattr(m, f) is not None:
                    setattr(m, f, dr.select(back, 0.0, getattr(m, f)))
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


    def tangent(self, hit, ns: Array3f) -> Array3f:
        """The shading frame's tangent ``s`` at ``hit`` for the shading normal ``ns``
        (an anisotropic lobe's ``alpha_u`` axis), as Mitsuba 3.9.1 builds it: without a
        map :func:`shading_tangent`; under a map :func:`mapped_tangent`, from the hit's
        own frame ``(s0, t0, n0)`` (``n0 = hit.ns``, before the map)."""
        s = shading_tangent(ns, hit.dp_du)
        if not self.bumps:
            return s
        s0 = shading_tangent(hit.ns, hit.dp_du)
        for normal_map in (False, True):  # each form once, whatever the maps' count
            mine = Bool(False)
            for mat, _, height in self.bumps:
                if (height is None) == normal_map:
                    mine |= hit.material == UInt32(mat)
            if any((h is None) == normal_map for _, _, h in self.bumps):
                s = dr.select(mine, mapped_tangent(hit.ns, s0, hit.dp_du, ns, normal_map), s)
        return s


def mapped_tangent(n0: Array3f, s0: Array3f, dp_du: Array3f, ns: Array3f,
                   normal_map: bool) -> Array3f:
    """Mitsuba 3.9.1's tangent under a ``normalmap`` or a ``bumpmap`` whose shading normal
    is ``ns``. ``(s0, t0 = n0 x s0, n0)`` is the hit's frame before the map.

    - ``normalmap`` (``NormalMap::frame``): ``s0`` made normal to ``ns``.
    - ``bumpmap`` (``BumpMap::frame``): the world vector ``dp_du``'s coordinates read as
      coordinates in the frame ``(s0, t0, n0)``, made normal to ``ns`` there, and taken
      back to world space. Mitsuba's code mixes the two spaces (``fnmadd(result.n,
      dot(result.n, si.dp_du), si.dp_du)`` with ``result.n`` local); its comment asks
      for dp/du made normal to the bumped normal, which :func:`shading_tangent` of
      ``ns`` would be. Only an anisotropic lobe sees the tangent, and anisotropic lobes
      come only from Mitsuba's files, so rtref renders what those files mean in Mitsuba
      3.9.1: with dp/du made normal to ``ns`` an anisotropic aluminium sphere under a
      bump map differed from Mitsuba's render by 17 % relative MSE (p = 0), and with
      this tangent it agrees (``tests/test_bsdf_anisotropic.py``).
    """
    t0 = dr.cross(n0, s0)
    if normal_map:
        return shading_tangent(ns, s0)
    nl = Array3f(dr.dot(ns, s0), dr.dot(ns, t0), dr.dot(ns, n0))
    sl = shading_tangent(nl, dp_du)
    return dr.fma(s0, sl.x, dr.fma(t0, sl.y, n0 * sl.z))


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


# The lobe weights of the surface mixture (rtref.materials.surface.Material), and those
# of its opaque lobes.
WEIGHTS = ("kd", "ks", "kr", "kt", "kp", "kh", "kg", "kq", "kc")
OPAQUE = ("kd", "ks", "kr", "kp", "kg", "kc")
# The row a textured lobe parameter sets (rtref.scene.textured.ParamMap).
PARAM_FIELDS = {("rough", "alpha"): "g_alpha", ("rough", "alpha_v"): "g_alpha_v",
                ("rough_dielectric", "alpha"): "q_alpha",
                ("rough_dielectric", "alpha_v"): "q_alpha_v"}


def param_fields(surface, p) -> tuple[str, ...]:
    """The rows a textured parameter ``p`` (rtref.scene.textured.ParamMap) of ``surface``
    sets: its own, and ``alpha_v``'s too where the lobe is isotropic (a scene with an
    anisotropic lobe has that row for every surface, equal to ``alpha`` elsewhere)."""
    lobe = getattr(surface, p.lobe)
    if p.name == "alpha" and lobe is not None and lobe.alpha_v is None:
        return PARAM_FIELDS[p.lobe, "alpha"], PARAM_FIELDS[p.lobe, "alpha_v"]
    return (PARAM_FIELDS[p.lobe, p.name],)


def textured_mix(mix, texture: ImageTexture, colour_textured: bool) -> tuple:
    """The device form of a :class:`rtref.scene.textured.TexturedMix`: ``(texture,
    {weight: (k0, k1)}, (c0, c1) or None)``, the weights of either end that are not
    zero, and the diffuse lobe's ``k_d C`` at each end unless a texture sets C;
    values opaque (they reach the kernel as values, not literals)."""
    weights = {}
    for name in WEIGHTS:
        k0, k1 = getattr(mix.at0, name), getattr(mix.at1, name)
        if k0 != 0.0 or k1 != 0.0:
            weights[name] = (dr.opaque(Float, k0), dr.opaque(Float, k1))
    colours = None
    if "kd" in weights and not colour_textured:
        colours = tuple(dr.opaque(Color3f, tuple(s.kd * c for c in s.color))
                        for s in (mix.at0, mix.at1))
    return texture, weights, colours


def _mixed(mix: tuple, uv, here: Bool, values: dict, color: Color3f) -> Color3f:
    """Set the weights of a :func:`textured_mix` in ``values`` at ``uv`` (Mitsuba's
    weight: the grey value clipped to [0, 1]); the colour ``C = k_d C / k_d`` of the
    mixed diffuse lobes where they have weight (else ``color``)."""
    texture, weights, colours = mix
    w = dr.clip(texture.grey(uv, here), 0.0, 1.0)
    for name, (k0, k1) in weights.items():
        if name in values:
            values[name] = dr.fma(w, k1 - k0, k0)
    if colours is None or "kd" not in values:
        return color
    c0, c1 = colours
    kd = values["kd"]
    return dr.select(kd > 0, dr.fma(w, c1 - c0, c0) / dr.maximum(kd, 1e-30), color)
