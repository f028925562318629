"""An rtref scene description as an equivalent Mitsuba 3 scene (the neutral tree).

Exact where Mitsuba has the same thing, approximate and saying so where it does not
(:class:`~rtref.convert.notes.Notes`). The mapping, element by element (Mitsuba 3.9):

=====================  ==================================================  =============
rtref                  Mitsuba                                             exact?
=====================  ==================================================  =============
camera                 ``perspective``, ``fov_axis = "x"`` (a Mitsuba      yes
                       file's axis and angle), ``to_world``
                       ``[R e_y, R e_z, R e_x | position]``
film crop (Mitsuba     ``hdrfilm`` ``crop_*``, film and window scaled to    yes where the
reader's FilmCrop)     the image's size (:func:`_crop`)                    scale is whole
image, pixel filter    ``hdrfilm`` (rgb, float32), ``box`` rfilter         yes
``aa = stochastic``    ``independent`` sampler, ``sample_count = spp``     yes (same mean)
``aa`` none/super/     the same (Mitsuba integrates over the pixel)        no: reported
adaptive
path, ``max_depth``    ``path``, same ``max_depth`` (same convention),     yes
                       ``rr_depth = 5``
whitted/photon/sppm    ``path`` (the reference they approximate)           no: reported
point light            ``point``, ``intensity = int * color``              yes
spot, directional      ``spot``, ``directional`` (``convert.lights``)      yes
background colour      ``constant`` emitter (none if black)                yes
environment map        ``envmap`` (``convert.lights``), texels as an EXR   yes
background refraction  every dielectric's ``ext_ior``                      yes
emission               ``area`` emitter on the shape(s)                    yes
sphere, cylinder       ``sphere``; ``cylinder`` + two ``disk`` caps        yes; textured
                       (:mod:`rtref.convert.shapes`)                       caps: reported
plane                  graded flat mesh over a square of half-size L       yes (its edge
                       (:mod:`rtref.convert.shapes`)                       < 1e-3 pixel)
mesh                   ``ply`` (XML) / ``mitsuba.Mesh`` (dict), world      yes
                       vertices (:mod:`rtref.convert.shapes`)
CSG                    meshes, :mod:`rtref.convert.csg_mesh`               no: reported
surfaces               :mod:`rtref.convert.materials`                      Phong, Schlick,
                                                                           delta + smooth
                                                                           mixtures not:
                                                                           reported
``plugins=True``       ``rtref_phong``, ``rtref_blend`` (Python BSDFs,     Phong and the
                       :mod:`rtref.convert.mitsuba_plugins`)               mixtures exact
=====================  ==================================================  =============

Camera frame. rtref's camera looks along its local +x, +z up, +y to the image's left;
Mitsuba's ``perspective`` looks along local +z, +y up, +x to the left (``look_at``
builds the columns (left, up, forward)); so the sensor's ``to_world`` has columns
``R e_y``, ``R e_z``, ``R e_x`` and the position. ``near_clip`` is set tiny (rtref has no
near plane) and ``far_clip`` beyond the largest stand-in for an infinite plane.

Whitted. Mitsuba 3 has no Whitted integrator. rtref's Whitted image is the part of the
light transport that point lights deliver to diffuse and glossy surfaces directly and
through chains of perfect mirrors and dielectrics, plus the background at the end of
such chains. Its nearest Mitsuba equivalent is ``direct`` (emitter samples only) for a
scene without mirrors, dielectrics, area lights and environment, where the two are the
same; in general nothing in Mitsuba follows only specular chains. The converter writes
``path``, the full light transport that Whitted's, photon mapping's and SPPM's images
approximate, and says so.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from rtref.convert import shapes as shape_mod
from rtref.convert.csg_mesh import DEFAULT_TOLERANCE, csg_parts
from rtref.convert.lights import envmap_emitter, light_emitter
from rtref.convert.materials import surface_bsdf
from rtref.convert.notes import Notes
from rtref.convert.plugins import MeshData, Transform4, rgb
from rtref.convert.textures import Images
from rtref.device.effects import analyse
from rtref.scene.description import CSG, Plane, Scene
from rtref.scene.flatten import Flat, flatten

__all__ = ["RR_DEPTH", "Conversion", "camera_to_world", "convert"]

RR_DEPTH = 5  # Mitsuba's default rr_depth; rtref's path tracer uses the same


@dataclass
class Conversion:
    """A converted scene: the neutral plugin tree and what is not exact about it."""

    tree: dict
    warnings: list[str] = field(default_factory=list)
    integrator: str = "path"  # the rtref integrator the scene asked for
    plugins: list[str] = field(default_factory=list)  # rtref_* BSDFs the tree uses

    @property
    def exact(self) -> bool:
        """Whether Mitsuba renders the same image as rtref, up to noise."""
        return not self.warnings

    def to_dict(self) -> dict:
        """The scene for ``mitsuba.load_dict`` (needs Mitsuba; a variant must be set, or
        ``llvm_ad_rgb`` / ``scalar_rgb`` is chosen)."""
        from rtref.convert.to_dict import materialize

        if self.plugins:
            from rtref.convert.mitsuba_plugins import register

            register()
        return materialize(self.tree)

    def write_xml(self, path) -> list:
        """Write the scene as Mitsuba XML with its PLY and EXR files next to it; returns
        the paths written."""
        from rtref.convert.xml_writer import write_xml

        return write_xml(self.tree, path, self.warnings, self.plugins)


def camera_to_world(R: np.ndarray, position) -> np.ndarray:
    """The sensor's 4x4 ``to_world`` (module docstring)."""
    m = np.eye(4)
    m[:3, 0] = R @ (0.0, 1.0, 0.0)  # left
    m[:3, 1] = R @ (0.0, 0.0, 1.0)  # up
    m[:3, 2] = R @ (1.0, 0.0, 0.0)  # forward
    m[:3, 3] = position
    return m


def _key(kind: str, name: str | None, index: int, used: set[str]) -> str:
    base = re.sub(r"[^A-Za-z0-9_]", "_", f"{kind}_{name}" if name else f"{kind}_{index}")
    key, k = base, 1
    while key in used:
        key, k = f"{base}_{k}", k + 1
    used.add(key)
    return key


def _where(obj) -> str:
    name = f" {obj.name!r}" if obj.name else ""
    return f"{obj.location}: {type(obj).__name__.lower()}{name}"


def _surface_where(surface, obj) -> str:
    """Where a surface was written (its own element, or the object that has the default
    surface): one warning per surface, however many shapes share it."""
    if surface.location.line:
        return f"{surface.location}: surface"
    return f"{_where(obj)} (default surface)"


def _crop(c, width: int, height: int, notes: Notes) -> dict:
    """``hdrfilm`` properties of a FilmCrop rendered at ``width x height``: film and
    window scaled by ``k = width / c.width`` (FilmCrop's meaning at another size). Exact
    where ``k`` makes every size and offset whole; otherwise they are rounded and the
    window moves by up to half a pixel, which is reported."""
    k = Fraction(width, c.width)
    values = [c.full_width * k, c.full_height * k, c.x * k, c.y * k]
    exact = Fraction(height, c.height) == k and all(v.denominator == 1 for v in values)
    if not exact:
        notes.warn(f"film crop of {c.width} x {c.height} at ({c.x}, {c.y}) of "
                   f"{c.full_width} x {c.full_height} at {width} x {height}: not a whole "
                   "scale of the film; sizes and offsets rounded to whole pixels (the "
                   "window moves by up to half a pixel)")
    W, H, x, y = (max(int(round(v)), 1) for v in values)
    return {"width": max(W, width + x), "height": max(H, height + y), "crop_offset_x": x,
            "crop_offset_y": y, "crop_width": width, "crop_height": height}


def _integrator(scene: Scene, flat: Flat, opts, notes: Notes) -> tuple[dict, str]:
    from rtref.rendering.render import choose_integrator

    name = opts.integrator
    chosen = ""
    if name == "auto":
        name = choose_integrator("auto", analyse(scene, flat))
        chosen = " (chosen by integrator auto)"
    if name != "path":
        notes.warn(f"integrator {name}{chosen}: Mitsuba 3 has no {name} integrator; "
                   f"converted to path, the full light transport it approximates (see "
                   f"rtref.convert.mitsuba); convert with integrator path for an exact "
                   f"comparison")
    return {"type": "path", "max_depth": int(opts.max_depth), "rr_depth": RR_DEPTH,
            "hide_emitters": False}, name


def _sampler_note(opts, notes: Notes) -> None:
    if opts.aa == "none":
        notes.warn("aa none: rtref traces every camera ray through the pixel centre; "
                   "Mitsuba averages over the pixel (box filter), so edges differ")
    elif opts.aa in ("super", "adaptive"):
        notes.warn(f"aa {opts.aa}: rtref's {opts.aa} sampling has no Mitsuba sampler; "
                   f"the independent sampler estimates the pixel average instead")


def convert(scene: Scene, *, csg_tolerance: float = DEFAULT_TOLERANCE,
            plane_half_size: float | None = None, plugins: bool = False,
            **options) -> Conversion:
    """Convert ``scene`` (module docstring).

    ``options`` are rtref's render options (``width``, ``height``, ``spp``,
    ``integrator``, ``max_depth``, ``seed``, ``aa``, ...), overriding the scene's
    ``<render>`` as for :func:`rtref.render`. ``csg_tolerance``: silhouette error of CSG
    meshes in diameters of each primitive; ``plane_half_size``: L for every plane
    instead of :func:`rtref.convert.shapes.plane_size`; ``plugins``: use the Python
    BSDFs of :mod:`rtref.convert.mitsuba_plugins` (exact Phong, exact mixtures of delta
    and smooth lobes), which Mitsuba knows only after
    :func:`rtref.convert.mitsuba_plugins.register`.
    """
    from rtref.rendering.options import resolve_options

    opts = resolve_options(scene, **options)
    notes = Notes()
    images = Images()
    cam = scene.camera
    R_cam = cam.transform.rotation_matrix()
    cam_pos = np.asarray(cam.transform.position, float)
    flat = flatten(scene)
    centre, extent = flat.bounds
    bg = scene.background
    free, trees = flat.free, flat.trees

    # ---- Sizes of the stand-ins for infinite planes ----
    def plane_info(p) -> dict:
        n = p.rotation[:, 2]
        h = float(n @ (cam_pos - p.position))
        L = plane_half_size or shape_mod.plane_size(
            h, cam.horizontal_fov(opts.width, opts.height), opts.width, extent)
        return {"centre": cam_pos - h * n, "L": L, "inner": max(abs(h), 1e-3 * extent, 1e-3)}

    infos = {id(p): plane_info(p) for p in free if isinstance(p.obj, Plane)}
    far = max([extent] + [i["L"] for i in infos.values()])
    L_csg = plane_half_size or 100.0 * extent  # half-spaces inside CSG trees

    integrator, asked = _integrator(scene, flat, opts, notes)
    _sampler_note(opts, notes)
    tree: dict = {
        "type": "scene",
        "integrator": integrator,
        "sensor": {
            # A Mitsuba file's axis and angle, so that any film shape gets rtref's fov
            "type": "perspective",
            **({"fov": float(cam.fov), "fov_axis": "x"} if cam.axis_fov is None
               or cam.crop is not None else {"fov": float(cam.axis_fov),
                                             "fov_axis": cam.fov_axis}),
            "near_clip": 1e-5 * extent, "far_clip": 10.0 * (far + extent),
            "to_world": Transform4(camera_to_world(R_cam, cam_pos)),
            "film": {"type": "hdrfilm", "width": int(opts.width), "height": int(opts.height),
                     "pixel_format": "rgb", "component_format": "float32",
                     "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": int(opts.spp),
                        "seed": int(opts.seed)},
        },
    }
    if cam.crop is not None:
        tree["sensor"]["film"].update(_crop(cam.crop, int(opts.width), int(opts.height),
                                            notes))
    if max(bg.color) > 0.0:
        tree["environment"] = {"type": "constant", "radiance": rgb(bg.color)}
    if bg.envmap is not None:
        tree["environment"] = envmap_emitter(bg.envmap)
    used: set[str] = set(tree)
    for i, light in enumerate(scene.lights):
        tree[_key("light", light.name, i, used)] = light_emitter(light)

    # ---- Free primitives ----
    for i, p in enumerate(free):
        where = _where(p.obj)
        bsdf = surface_bsdf(p.surface, bg.ior, notes, _surface_where(p.surface, p.obj),
                            images, plugins=plugins)
        key = _key(p.kind, p.obj.name, i, used)
        tree.update(shape_mod.primitive_shapes(p, key, bsdf, notes, where, infos.get(id(p))))

    # ---- CSG trees as meshes ----
    roots = [o for o in scene.roots if isinstance(o, CSG)]
    for t, (root, csg) in enumerate(zip(roots, trees, strict=True)):
        where = _where(root)
        parts = csg_parts(csg, csg_tolerance, centre, L_csg)
        n_tri = sum(len(part.faces) for part in parts)
        if any(not isinstance(leaf.obj, Plane) for leaf in csg.leaves):
            notes.warn(f"{where}: CSG as triangle meshes ({n_tri} triangles; curved "
                       f"surfaces within {csg_tolerance:g} of each primitive's diameter, "
                       f"shaded with analytic normals and UVs)")
        if any(part.reaches_clip_box for part in parts):
            notes.warn(f"{where}: the CSG result is unbounded (a half-space remains); "
                       f"clipped to a box of half-size {L_csg:.4g} around the scene, whose "
                       f"far faces show unless the scene encloses them")
        root_key = _key("csg", root.name, t, used)
        for j, part in enumerate(parts):
            leaf = part.leaf
            key = _key(root_key, leaf.obj.name, j, used)
            bsdf = surface_bsdf(leaf.surface, bg.ior, notes,
                                _surface_where(leaf.surface, leaf.obj), images,
                                plugins=plugins)
            shape = {"type": "mesh", "data": MeshData(key, part.positions, part.normals,
                                                      part.uvs, part.faces), "bsdf": bsdf}
            e = leaf.surface.emission
            if e is not None and max(e) > 0.0:
                shape["emitter"] = shape_mod.area_emitter(e)
            tree[key] = shape
    return Conversion(tree, list(notes.items), asked, _plugins_used(tree))


def _plugins_used(tree) -> list[str]:
    """The rtref_* plugin types that ``tree`` uses (sorted)."""
    found: set[str] = set()

    def walk(d):
        if isinstance(d, dict):
            if str(d.get("type", "")).startswith("rtref_"):
                found.add(d["type"])
            for v in d.values():
                walk(v)

    walk(tree)
    return sorted(found)
