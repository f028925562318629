"""Read a scene file (``shared/spec/scene-format.md``) into a :class:`Scene` description.

Two passes. ``xml_tree.parse`` runs expat and checks that each element is allowed where
it stands; ``_Builder`` here converts attributes, resolves names once the whole file
is known (:mod:`rtref.scene.names`), and loads the images the surfaces use.

Every failure is a :class:`SceneError` whose message reads
``FILE:LINE:COL: <element> attribute 'attr': found '...', expected ...``.
"""

from __future__ import annotations

import importlib
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from rtref.scene import schema
from rtref.scene.description import (
    CSG,
    Background,
    Camera,
    Cylinder,
    Light,
    Mesh,
    Object,
    Plane,
    RenderSettings,
    Scene,
    Sphere,
    Transform,
    Vec3,
)
from rtref.scene.errors import SceneError, show
from rtref.scene.location import Location
from rtref.scene.meshes import read_mesh
from rtref.scene.names import resolve_names
from rtref.scene.surface import BumpMap, ImageMap, Surface
from rtref.scene.xml_tree import Node, parse


class SceneWarning(UserWarning):
    """A scene that loads but probably does not do what its author meant."""


def load(path: str | os.PathLike[str], *, allow_outside_paths: bool = False) -> Scene:
    """Read the scene file at ``path``.

    Parameters
    ----------
    path
        The XML scene file. Texture and bump map paths resolve against its folder.
    allow_outside_paths
        Accept image paths that are absolute or leave the scene's folder through ``..``
        (refused by default, so that a scene from elsewhere cannot read arbitrary files).

    Returns
    -------
    Scene
        With ``source`` set to ``path`` and ``base_dir`` to its folder.

    Raises
    ------
    SceneError
        For anything the format does not allow, with file, line and column.
    """
    path = Path(path)
    try:
        data = path.read_bytes()  # bytes, so that expat honours the encoding declaration
    except OSError as e:
        raise SceneError(f"{path}: cannot read the scene file ({e.strerror or e})") from None
    root = parse(data, str(path))
    builder = _Builder(path.absolute().parent, allow_outside_paths)
    return builder.scene(root, source=path)


def loads(text: str | bytes, base_dir: str | os.PathLike[str] | None = None, *,
          source_name: str = "<string>", allow_outside_paths: bool = False) -> Scene:
    """Read a scene from the XML in ``text``.

    Parameters
    ----------
    text
        The XML document.
    base_dir
        The folder that image paths resolve against; the current directory if None.
    source_name
        What error messages call the document in place of a file name.
    allow_outside_paths
        As for :func:`load`.

    Returns
    -------
    Scene
        With ``source`` None and ``base_dir`` the (absolute) folder used.
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    root = parse(text, source_name)
    return _Builder(base.absolute(), allow_outside_paths).scene(root, source=None)


# ---- Tree to description ----------------------------------------------------------------


class _Builder:
    """Turns a checked tree into description objects, element by element."""

    def __init__(self, base_dir: Path, allow_outside_paths: bool):
        self.base_dir = base_dir
        self.allow_outside_paths = allow_outside_paths

    # ---- Attributes ----

    def attrs(self, node: Node) -> dict[str, Any]:
        """Every attribute of ``node`` converted, defaults filled in; errors for the rest."""
        spec = node.spec.attrs
        for key, raw in node.attrs.items():
            if key not in spec:
                allowed = ("one of " + ", ".join(f"'{k}'" for k in spec) if spec
                           else f"no attributes on <{node.tag}>")
                raise SceneError(f"<{node.tag}> attribute '{key}': found '{show(raw)}' for "
                                 f"an unknown attribute, expected {allowed}", node.loc)
        out: dict[str, Any] = {}
        for key, attr in spec.items():
            raw = node.attrs.get(key)
            if raw is None:
                if attr.required:
                    raise SceneError(f"<{node.tag}> attribute '{key}': found nothing (the "
                                     f"attribute is missing), expected {attr.expected}",
                                     node.loc)
                out[key] = attr.default
                continue
            value = attr.convert(raw)
            if value is None:
                raise SceneError(f"<{node.tag}> attribute '{key}': found '{show(raw)}', "
                                 f"expected {attr.expected}", node.loc)
            out[key] = value
        return out

    def vec(self, node: Node | None, spec: schema.Element) -> Vec3:
        """A three-attribute child (position, rotate, a colour), or its defaults if absent."""
        if node is None:
            values = [a.default for a in spec.attrs.values()]
        else:
            values = list(self.attrs(node).values())
        return (values[0], values[1], values[2])

    def transform(self, node: Node) -> Transform:
        return Transform(position=self.vec(node.child(schema.POSITION), schema.POSITION),
                         rotate=self.vec(node.child(schema.ROTATE), schema.ROTATE))

    # ---- Scene ----

    def scene(self, root: Node, source: Path | None) -> Scene:
        self.attrs(root)  # <scene> takes none; this rejects any that are there
        scene = Scene(source=source, base_dir=self.base_dir,
                      background=Background(location=root.loc),
                      render=RenderSettings(location=root.loc))
        camera: Camera | None = None
        for child in root.children:
            if child.spec is schema.LIGHT:
                scene.lights.append(self.light(child))
            elif child.spec is schema.BACKGROUND:
                scene.background = self.background(child)
            elif child.spec is schema.RENDER:
                scene.render = RenderSettings(**self.attrs(child), location=child.loc)
            elif child.spec is schema.CAMERA:
                camera = Camera(fov=self.attrs(child)["fov"], transform=self.transform(child),
                                location=child.loc)
            else:
                scene.objects.append(self.object(child))
        if camera is None:
            raise SceneError("<scene>: found no <camera>, expected exactly one", root.loc)
        scene.camera = camera
        resolve_names(scene)
        _warn_if_dark(scene, root.loc)
        return scene

    def light(self, node: Node) -> Light:
        a = self.attrs(node)
        return Light(intensity=a["int"],
                     color=self.vec(node.child(schema.LIGHT_COLOR), schema.LIGHT_COLOR),
                     position=self.vec(node.child(schema.POSITION), schema.POSITION),
                     name=a["name"], location=node.loc)

    def background(self, node: Node) -> Background:
        color = self.vec(node.child(schema.BACKGROUND_COLOR), schema.BACKGROUND_COLOR)
        return Background(color=color, ior=self.attrs(node)["refraction"], location=node.loc)

    # ---- Objects ----

    def object(self, node: Node) -> Object:
        a = self.attrs(node)
        surface_node = node.child(schema.SURFACE)
        common: dict[str, Any] = {
            "name": a["name"],
            "transform": self.transform(node),
            "surface": self.surface(surface_node) if surface_node is not None else None,
            "location": node.loc,
        }
        if node.spec is schema.SPHERE:
            return Sphere(radius=a["radius"], **common)
        if node.spec is schema.PLANE:
            return Plane(**common)
        if node.spec is schema.CYLINDER:
            return Cylinder(radius=a["radius"], height=a["height"], **common)
        if node.spec is schema.MESH:
            return self.mesh(node, a, common)
        return CSG(op=node.spec.name, left=a["left"], right=a["right"], **common)

    def surface(self, node: Node) -> Surface:
        a = self.attrs(node)
        ks, kr, kt = a["specularamount"], a["reflection"], a["refractionamount"]
        total = ks + kr + kt
        if total > 1.0:
            # The mixture must conserve energy (k_d >= 0); scaling keeps the author's ratios.
            warnings.warn(f"{node.loc}: <surface> specularamount + reflection + "
                          f"refractionamount = {total:g} > 1; scaled to sum to 1",
                          SceneWarning, stacklevel=2)
            ks, kr, kt = ks / total, kr / total, kt / total
        emission_node = node.child(schema.EMISSION)
        texture_node = node.child(schema.TEXTURE)
        bump_node = node.child(schema.BUMPMAP)
        return Surface(
            color=self.vec(node.child(schema.SURFACE_COLOR), schema.SURFACE_COLOR),
            kr=kr,
            kt=kt,
            ior=a["refraction"],
            ks=ks,
            exponent=a["specularexp"],
            model=a["model"],
            roughness=a["roughness"],
            texture=self.image_map(texture_node) if texture_node is not None else None,
            bumpmap=self.image_map(bump_node) if bump_node is not None else None,
            emission=(self.vec(emission_node, schema.EMISSION)
                      if emission_node is not None else None),
            location=node.loc,
        )

    def mesh(self, node: Node, a: dict[str, Any], common: dict[str, Any]) -> Mesh:
        """A ``<mesh>``, its file read now so that errors carry the element's place."""
        path = self.image_path(node, a["file"])
        data = read_mesh(path, smooth=a["smooth"], where=node.loc, shown=show(a["file"]))
        surface = common["surface"]
        if data.uvs is None and surface is not None:
            for m in (surface.texture, surface.bumpmap):
                if m is not None:
                    kind = "bumpmap" if isinstance(m, BumpMap) else "texture"
                    raise SceneError(f"<{kind}> on <mesh> '{show(a['file'])}': found a mesh "
                                     f"file without per-vertex UVs ({path}), expected UVs "
                                     f"(PLY u v, s t or texture_u texture_v; OBJ vt) for "
                                     f"the {kind} to follow", m.location)
        return Mesh(file=path, scale=a["scale"], smooth=a["smooth"], vertices=data.vertices,
                    faces=data.faces, normals=data.normals, uvs=data.uvs, **common)

    # ---- Images ----

    def image_map(self, node: Node) -> ImageMap:
        """A ``<texture>`` or ``<bumpmap>``, its image read now so errors carry its place.

        A bump map keeps all three channels as read; the renderer takes their Rec. 709
        luminance as the grey value g (rtref.materials.texture).
        """
        a = self.attrs(node)
        path = self.image_path(node, a["file"])
        common: dict[str, Any] = {
            "file": path,
            "pixels": self.read_pixels(node, a["file"], path),
            "scale": (a["scalex"], a["scaley"]),
            "offset": (a["offsetx"], a["offsety"]),
            "location": node.loc,
        }
        if node.spec is schema.BUMPMAP:
            return BumpMap(height=a["height"], **common)
        return ImageMap(**common)

    def image_path(self, node: Node, raw: str) -> Path:
        """Where ``raw`` (an image or mesh file) points, refusing absolute paths and ``..``
        escapes unless allowed.

        The check is lexical (``sub/../a.png`` stays inside and is fine), and the file
        opened is the normalised path that was checked; symbolic links inside the folder
        are the folder owner's choice and are followed.
        """
        rel = Path(os.path.normpath(raw))
        escapes = (rel.is_absolute() or bool(rel.drive) or bool(rel.root)
                   or rel.parts[:1] == ("..",))
        if escapes and not self.allow_outside_paths:
            raise SceneError(f"<{node.tag}> attribute 'file': found '{show(raw)}', expected a "
                             f"relative path inside the scene's folder {self.base_dir} (paths "
                             "that are absolute or leave it through '..' are refused unless "
                             "allow_outside_paths=True)", node.loc)
        return rel if rel.is_absolute() else self.base_dir / rel

    def read_pixels(self, node: Node, raw: str, path: Path) -> np.ndarray:
        if not path.is_file():
            what = "a folder" if path.is_dir() else "no such file"
            raise SceneError(f"<{node.tag}> attribute 'file': found '{show(raw)}' ({what}: "
                             f"{path}), expected an existing image file", node.loc)
        # Imported here, not at module level: the image module pulls in codecs that the
        # many scenes without textures never need.
        images = importlib.import_module("rtref.io.images")
        try:
            pixels = np.asarray(images.read_image(path), dtype=np.float32)
        except OSError as e:  # ImageReadError is an OSError; so are permission errors
            raise SceneError(f"<{node.tag}> attribute 'file': found '{show(raw)}', expected a "
                             f"readable image file ({e})", node.loc) from None
        if pixels.ndim != 3 or pixels.shape[2] != 3 or 0 in pixels.shape:
            raise SceneError(f"<{node.tag}> attribute 'file': found '{show(raw)}' with pixel "
                             f"array of shape {pixels.shape}, expected an RGB image", node.loc)
        return pixels

def _warn_if_dark(scene: Scene, loc: Location) -> None:
    """Warn when nothing in the scene emits light: the image would be black."""
    lights = any(l.intensity > 0 and max(l.color) > 0 for l in scene.lights)
    emitters = any(o.surface is not None and o.surface.emission is not None
                   and max(o.surface.emission) > 0 for o in scene.objects)
    if not (lights or emitters or scene.background.emits):
        warnings.warn(f"{loc}: <scene> has no light, no emitting surface and a black "
                      "background; it renders black", SceneWarning, stacklevel=3)
