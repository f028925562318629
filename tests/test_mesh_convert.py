"""Meshes to Mitsuba: the written PLY and the in-memory ``mitsuba.Mesh`` hold rtref's
world-space triangles exactly, and Mitsuba renders the converted mesh scenes.

Mitsuba reads the files back itself (``mi.load_dict`` of a ``ply`` shape), so a wrong
header, column order, winding, transform or UV would show as a difference here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import rtref
from rtref.convert import convert
from rtref.scene import loads
from rtref.scene.flatten import flatten

# isort: split
import mitsuba as mi  # noqa: E402  (after rtref, which chose a working libLLVM)

mi.set_variant("llvm_ad_rgb")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scenes"))
import make_meshes  # noqa: E402

MESH_XML = ('<scene><camera/><light int="5"><position x="-1" z="2"/></light>'
            '<mesh file="m.ply" scale="0.7" smooth="{smooth}" name="m">'
            '<position x="4" y="0.3" z="-0.2"/><rotate x="0.1" y="-0.05" z="0.2"/>'
            "</mesh></scene>")


def _scene(tmp_path, smooth: bool):
    v, f, n = make_meshes.displaced_sphere(5, amplitude=0.1)
    uv = np.column_stack([v[:, 0] * 0.5 + 0.5, v[:, 2] * 0.25 + 0.5])
    make_meshes.write_ply(tmp_path / "m.ply", v, f, normals=n, uvs=uv)
    return loads(MESH_XML.format(smooth="true" if smooth else "false"), base_dir=tmp_path)


def _buffers(shape):
    pos = np.asarray(shape.vertex_positions_buffer()).reshape(-1, 3)
    faces = np.asarray(shape.faces_buffer()).reshape(-1, 3)
    normals = (np.asarray(shape.vertex_normals_buffer()).reshape(-1, 3)
               if shape.has_vertex_normals() else None)
    uvs = (np.asarray(shape.vertex_texcoords_buffer()).reshape(-1, 2)
           if shape.has_vertex_texcoords() else None)
    return pos, faces, normals, uvs


@pytest.mark.parametrize("smooth", [True, False])
def test_written_ply_reads_back_in_mitsuba(tmp_path, smooth):
    """The PLY beside the XML, loaded by Mitsuba's ``ply`` plugin, has rtref's triangle
    count, faces in order, world vertex positions (float32 of R (s v) + t, bit for bit),
    the file's UVs and the rotated normals (smooth) or none (flat: ``face_normals``).
    Fails for a dropped transform or scale, a reordered column, lost UVs, or normals
    where the mesh is flat (Mitsuba would make smooth ones for a PLY without them)."""
    scene = _scene(tmp_path, smooth)
    (p,) = flatten(scene).primitives
    conversion = convert(scene, width=16, height=12, spp=4, integrator="path")
    assert conversion.exact, conversion.warnings
    out = tmp_path / "out"
    out.mkdir()
    written = conversion.write_xml(out / "scene.xml")
    (ply,) = [w for w in written if w.suffix == ".ply"]
    text = (out / "scene.xml").read_text()
    assert f'value="{"false" if smooth else "true"}"' in text.split(ply.name)[1][:80]
    shape = mi.load_dict({"type": "ply", "filename": str(ply), "face_normals": not smooth})
    pos, faces, normals, uvs = _buffers(shape)
    assert shape.face_count() == p.obj.triangle_count
    np.testing.assert_array_equal(faces, p.obj.faces)
    np.testing.assert_array_equal(pos, p.world_vertices.astype(np.float32))
    np.testing.assert_array_equal(uvs, p.obj.uvs.astype(np.float32))
    if smooth:
        expected = p.obj.normals @ p.rotation.T
        expected /= np.linalg.norm(expected, axis=1, keepdims=True)
        np.testing.assert_allclose(normals, expected, atol=2e-7)
    else:
        assert p.obj.normals is None and not shape.has_vertex_normals()
    from_file = mi.load_file(str(out / "scene.xml"))
    (mesh_shape,) = [s for s in from_file.shapes() if isinstance(s, mi.Mesh)]
    assert mesh_shape.has_vertex_normals() == smooth


def test_to_mitsuba_dict_mesh_is_the_same(tmp_path):
    """The ``load_dict`` form's ``mitsuba.Mesh`` holds the same arrays as the PLY."""
    scene = _scene(tmp_path, smooth=True)
    (p,) = flatten(scene).primitives
    loaded = mi.load_dict(convert(scene, width=16, height=12, spp=4).to_dict())
    (shape,) = [s for s in loaded.shapes() if isinstance(s, mi.Mesh)]
    pos, faces, normals, uvs = _buffers(shape)
    np.testing.assert_array_equal(pos, p.world_vertices.astype(np.float32))
    np.testing.assert_array_equal(faces, p.obj.faces)
    np.testing.assert_array_equal(uvs, p.obj.uvs.astype(np.float32))
    assert normals is not None


def _render(scene, **options) -> np.ndarray:
    conversion = convert(scene, width=48, height=36, spp=16, integrator="path", **options)
    return np.asarray(mi.render(mi.load_dict(conversion.to_dict()), seed=1))


@pytest.mark.parametrize("name", ["cornell-mesh", "emitting-mesh"])
def test_mitsuba_renders_the_mesh_scenes(name):
    """Both shipped mesh scenes convert exactly and render lit; in the Cornell box the
    lamp's front faces down: with its triangles' winding reversed (front up, toward the
    ceiling) the room, lit only by light bounced off the ceiling's back, is much darker.
    Fails if the converter or the reader flips windings."""
    scene = rtref.load(ROOT / "scenes" / "meshes" / f"{name}.xml")
    conversion = convert(scene, width=8, height=8, spp=1)
    assert conversion.exact, conversion.warnings
    image = _render(scene)
    assert np.isfinite(image).all() and image.mean() > 0.05
    if name == "cornell-mesh":
        (lamp,) = [o for o in scene.objects if o.name == "lamp"]
        lamp.faces = np.ascontiguousarray(lamp.faces[:, ::-1])
        assert _render(scene).mean() < 0.2 * image.mean()
