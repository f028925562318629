"""The device scene: the scene description turned into Dr.Jit arrays.

Built once per render from :mod:`rtref.scene.description` and read by every integrator.
One block of arrays per primitive kind, one for materials, one for point lights, plus
the camera and the background. The values are AD-capable arrays: :func:`rtref.traverse`
exposes them as differentiable parameters (:mod:`rtref.ad.params`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rtref.core.backend import (
    NUMPY_FLOAT,
    Array3f,
    Color3f,
    Float,
    Matrix3f,
    UInt32,
    dr,
    from_numpy,
)
from rtref.device.camera import Camera
from rtref.device.effects import Effects, analyse
from rtref.device.emitters import Emitters
from rtref.device.environment import EnvironmentMap, device_envmap
from rtref.device.lights import PointLights
from rtref.geometry.csg import CSGSolid
from rtref.geometry.quadrics import GROUPS
from rtref.geometry.sampling import area, triangle_areas
from rtref.geometry.scene_geometry import SceneGeometry
from rtref.geometry.triangles import TriangleGroup
from rtref.materials import microfacet, mitsuba_lobes, rough_dielectric, rough_plastic
from rtref.materials.shading import Shading, param_fields, textured_bases, textured_mix
from rtref.materials.surface import Material, Materials
from rtref.materials.texture import ImageTexture
from rtref.scene.description import Scene
from rtref.scene.errors import SceneError
from rtref.scene.flatten import Flat, Placed, flatten
from rtref.scene.surface import NormalMap, Surface


def _floats(values) -> Float:
    # Opaque, because a size-1 array would otherwise be a literal baked into the
    # kernel (one sphere, one light).
    x = from_numpy(Float, np.asarray(values, dtype=NUMPY_FLOAT))
    dr.make_opaque(x)
    return x


def _array3(tp, rows) -> Array3f:
    a = np.asarray(rows, dtype=NUMPY_FLOAT).reshape(-1, 3)
    return tp(*(_floats(a[:, c]) for c in range(3)))


def _matrices(rows: list[np.ndarray]) -> Matrix3f:
    a = np.asarray(rows, dtype=NUMPY_FLOAT).reshape(-1, 3, 3)
    return Matrix3f([[_floats(a[:, r, c]) for c in range(3)] for r in range(3)])


def _material(surfaces: list[Surface], outside_ior: float) -> Material:
    f = _floats
    c_rows, c_table = rough_plastic.rows(surfaces)
    return Material(
        color=_array3(Color3f, [s.color for s in surfaces]),
        kd=f([s.kd for s in surfaces]),
        ks=f([s.ks for s in surfaces]),
        exponent=f([s.exponent for s in surfaces]),
        kr=f([s.kr for s in surfaces]),
        kt=f([s.kt for s in surfaces]),
        eta=f([s.ior / outside_ior for s in surfaces]),
        emission=_array3(Color3f, [s.emission or (0, 0, 0) for s in surfaces]),
        schlick=f([1.0 if s.model == "schlick" else 0.0 for s in surfaces]),
        roughness=f([s.roughness for s in surfaces]),
        front=f([1.0 if s.one_sided else 0.0 for s in surfaces]),
        **{name: _array3(Color3f, v) if isinstance(v[0], tuple) else f(v)
           for name, v in (mitsuba_lobes.rows(surfaces) | microfacet.rows(surfaces)
                           | rough_dielectric.rows(surfaces) | c_rows).items()},
        c_table=c_table,
    )


@dataclass
class DeviceScene:
    effects: Effects
    geometry: SceneGeometry
    materials: Materials
    lights: PointLights
    camera: Camera
    background: Color3f
    outside_ior: float
    shading: Shading
    emitters: Emitters
    bounds: tuple  # (centre, radius) of a sphere around the finite objects, lights, camera
    light_intensities: list  # host copies of I * color per point light
    # Per material row: the primitive, and the index of its CSG tree (None: free); what
    # rtref.ad.params needs to name a row's parameters.
    rows: list = field(default_factory=list)
    # The environment map (rtref.device.environment), None for a uniform background.
    envmap: EnvironmentMap | None = None


def texture_of(image_map) -> ImageTexture:
    """The device texture of a ``<texture>`` or ``<bumpmap>``."""
    try:
        return ImageTexture.from_map(image_map)
    except ValueError as e:
        raise SceneError(f"image {image_map.file}: {e}", image_map.location) from None


def _shading(surfaces: list[Surface]) -> Shading:
    """Device textures of the surfaces that have them (material index = surface index)."""
    textures, bumps = [], []
    for k, surface in enumerate(surfaces):
        for image_map in (surface.texture, surface.bumpmap):
            if image_map is None:
                continue
            tex = texture_of(image_map)
            if image_map is surface.texture:
                textures.append((k, tex))
            elif isinstance(image_map, NormalMap):  # a normal map: no height
                bumps.append((k, tex, None))
            else:
                bumps.append((k, tex, dr.opaque(Float, image_map.height)))
    bases = textured_bases(surfaces)
    # Whether a weight is zero, as the scene's effects ask (rtref.device.effects).
    smooth = tuple(k for k, _, _ in bumps
                   if surfaces[k].kd + surfaces[k].ks + surfaces[k].kp + surfaces[k].kg
                   + surfaces[k].kq + surfaces[k].kc > 0)
    mixes = {k: textured_mix(s.mix, texture_of(s.mix.weight), s.texture is not None
                             and k not in bases)
             for k, s in enumerate(surfaces) if s.mix is not None}
    params = {k: [(texture_of(p.map), param_fields(s, p)) for p in s.param_maps]
              for k, s in enumerate(surfaces) if s.param_maps}
    return Shading(textures, bumps, smooth, bases, mixes, params,
                   anisotropic=microfacet.anisotropic(surfaces))


def _by_kind(flat: Flat) -> list[tuple[str, list[Placed], int]]:
    """The primitives per shape kind, in the order of ``GROUPS``: the free ones, then
    the CSG leaves; with the count of free ones."""
    out = []
    for kind in GROUPS:
        leaves = [leaf for tree in flat.trees for leaf in tree.leaves if leaf.kind == kind]
        free = [p for p in flat.free if p.kind == kind]
        if free or leaves:
            out.append((kind, free + leaves, len(free)))
    return out


def _mesh_sets(flat: Flat) -> list[tuple[bool, list[Placed]]]:
    """The meshes (always free: CSG refuses them) in at most two triangle groups: those
    with vertex normals (interpolated for shading) and those shaded flat."""
    meshes = [p for p in flat.free if p.kind == "mesh"]
    sets = ((True, [p for p in meshes if p.obj.normals is not None]),
            (False, [p for p in meshes if p.obj.normals is None]))
    return [(smooth, ms) for smooth, ms in sets if ms]


def material_rows(flat: Flat) -> list[tuple[Placed, int | None]]:
    """The device scene's material rows in order: per primitive (a mesh is one), its
    placement and the index of its CSG tree (None: free). What :func:`build` lays out,
    without building."""
    tree_of = {id(leaf): t for t, tree in enumerate(flat.trees) for leaf in tree.leaves}
    rows = [(p, tree_of.get(id(p))) for _, mine, _ in _by_kind(flat) for p in mine]
    return rows + [(p, None) for _, meshes in _mesh_sets(flat) for p in meshes]


def _triangles(meshes: list[Placed], first_row: int, smooth: bool) -> TriangleGroup:
    """One triangle group of ``meshes`` in world space, mesh ``m``'s faces of material row
    ``first_row + m``; with, per mesh, its faces' range and the cumulative distribution of
    their areas (for sampling the mesh by area, :func:`rtref.geometry.sampling.sample_area`)."""
    vertices, faces, normals, uvs, material, cdf, ranges = [], [], [], [], [], [], []
    offset = n_faces = 0
    any_uv = any(p.obj.uvs is not None for p in meshes)
    for m, p in enumerate(meshes):
        v, f = p.world_vertices, p.obj.faces
        n = p.obj.normals @ p.rotation.T if smooth else None
        uv = p.obj.uvs
        if any_uv and uv is None:
            # Its own vertex per face corner, of the default UVs (0,0), (1,0), (1,1) that
            # a group without UVs has: dp/du is then Mitsuba's (p1 - p0) there too.
            v, n = v[f].reshape(-1, 3), None if n is None else n[f].reshape(-1, 3)
            uv = np.tile([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], (len(f), 1))
            f = np.arange(len(v), dtype=f.dtype).reshape(-1, 3)
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
        material.append(np.full(len(f), first_row + m, np.uint32))
        if smooth:
            normals.append(n / np.linalg.norm(n, axis=1, keepdims=True))
        uvs.append(uv)
        a = triangle_areas(v, f)
        cdf.append(np.cumsum(a) / a.sum())
        ranges.append((n_faces, len(f)))
        n_faces += len(f)
    g = TriangleGroup.from_numpy(np.concatenate(vertices), np.concatenate(faces),
                                 np.concatenate(material),
                                 np.concatenate(normals) if smooth else None,
                                 np.concatenate(uvs) if any_uv else None)
    g.mesh_faces = ranges
    g.area_cdf = _floats(np.concatenate(cdf))
    return g


def _geometry(flat: Flat) -> tuple[SceneGeometry, list[Surface], list, list, dict]:
    """Shape groups (per kind the free primitives first, then CSG leaves; the meshes'
    triangles last), CSG solids, surfaces, the free primitives (a mesh is one) as
    ``(placed, group position, index, material row)``, and per material row ``(placed,
    CSG tree index or None)``; and where each primitive lies, ``id(placed) -> (group
    position, index)``."""
    groups, n_free, surfaces = [], [], []
    rows = material_rows(flat)
    where: dict[int, tuple[int, int]] = {}  # id(Placed) -> (group position, index)
    for kind, mine, free in _by_kind(flat):
        cls = GROUPS[kind]
        for i, p in enumerate(mine):
            where[id(p)] = (len(groups), i)
        first = len(surfaces)
        surfaces += [p.surface for p in mine]
        extra = {}
        if kind in ("sphere", "cylinder"):
            extra["radius"] = _floats([p.obj.radius for p in mine])
        if kind == "cylinder":
            extra["height"] = _floats([p.obj.height for p in mine])
        groups.append(cls(
            rotation=_matrices([p.rotation for p in mine]),
            position=_array3(Array3f, [p.position for p in mine]),
            material=dr.arange(UInt32, first, first + len(mine)),
            count=len(mine), **extra))
        n_free.append(free)
    for smooth, meshes in _mesh_sets(flat):
        for i, p in enumerate(meshes):  # a mesh's index: its place in the group's meshes
            where[id(p)] = (len(groups), i)
        groups.append(_triangles(meshes, len(surfaces), smooth))
        surfaces += [p.surface for p in meshes]
        n_free.append(groups[-1].count)
    solids = [CSGSolid(t.expr, [where[id(leaf)] for leaf in t.leaves], t.depth)
              for t in flat.trees]
    row_of = {id(p): r for r, (p, _) in enumerate(rows)}
    free_prims = [(p, *where[id(p)], row_of[id(p)]) for p in flat.free]
    return SceneGeometry(groups, n_free, solids), surfaces, free_prims, rows, where


def _emitters(free_prims, n_materials: int, environment: bool, rows=(),
              where=None) -> Emitters:
    """Emitting free spheres, cylinders and meshes are sampled by area; planes and CSG
    parts are found by BSDF sampling only (rtref.device.emitters). Emitting CSG spheres and
    cylinders (from ``rows``, located in their groups by ``where``) and the count of
    emitting planes are recorded for the photon tracer (the planes as their description
    objects, for its refusal)."""
    def emits(p):
        return p.surface.emission is not None and max(p.surface.emission) > 0

    area_emitters = [(p, k, i, mat) for p, k, i, mat in free_prims
                     if emits(p) and area(p.obj) is not None]
    csg_area = []
    for mat, (p, tree) in enumerate(rows):
        if tree is not None and emits(p) and area(p.obj) is not None:
            csg_area.append((*where[id(p)], mat, area(p.obj), tuple(p.surface.emission)))
    planes = [p.obj for p, _ in rows if emits(p) and area(p.obj) is None]
    strategies = len(area_emitters) + (1 if environment else 0)
    pdf = np.zeros(max(n_materials, 1))
    centre, radius = np.zeros((max(n_materials, 1), 3)), np.zeros(max(n_materials, 1))
    for p, _, _, mat in area_emitters:
        pdf[mat] = 1.0 / (strategies * area(p.obj))
        if p.kind == "sphere":
            centre[mat], radius[mat] = p.position, p.obj.radius
    return Emitters([(k, i, mat) for _, k, i, mat in area_emitters], environment,
                    _floats(pdf), [area(p.obj) for p, *_ in area_emitters],
                    [tuple(p.surface.emission) for p, *_ in area_emitters],
                    _array3(Array3f, centre), _floats(radius),
                    any(p.kind == "sphere" for p, *_ in area_emitters), csg_area, planes)


def build(scene: Scene, width: int, height: int, params=None) -> DeviceScene:
    """The device scene of ``scene`` at ``width`` x ``height``; ``params`` (a
    :class:`rtref.ad.params.SceneParameters`) replaces the values it holds."""
    flat = flatten(scene)
    effects = analyse(scene, flat)
    geometry, surfaces, free_prims, rows, where = _geometry(flat)
    outside = scene.background.ior
    materials = Materials(_material(surfaces or [Surface()], outside))
    lights = PointLights.build(scene.lights)
    camera = Camera.from_description(scene.camera, width, height)
    envmap = device_envmap(scene.background)
    emitters = _emitters(free_prims, len(surfaces), effects.background, rows, where)
    emitters.envmap = envmap
    dev = DeviceScene(effects, geometry, materials, lights, camera,
                      Color3f(*scene.background.color), outside, _shading(surfaces),
                      emitters, flat.bounds, [tuple(light.intensity * c for c in light.color)
                                         for light in scene.lights], rows, envmap)
    if params is not None:
        params.apply(dev)
    return dev
