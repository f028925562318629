"""The neutral plugin tree as a ``mitsuba.load_dict`` dictionary.

Transforms become ``ScalarTransform4f`` / ``ScalarTransform3f``, points
``ScalarPoint3f``, texel arrays ``TensorXf`` (a bitmap's ``data``), and each mesh an
in-memory ``mitsuba.Mesh`` (vertex normals and UVs where the mesh has them) whose BSDF
and emitter are loaded first (a ``Mesh`` built from Python takes them through its
``Properties``), so no file is written. The objects belong to Mitsuba's current variant;
if none is set, ``llvm_ad_rgb`` (else ``scalar_rgb``) is.
"""

from __future__ import annotations

from rtref.convert.plugins import RGB, ImageData, MeshData, Point, Transform3, Transform4

__all__ = ["materialize", "mitsuba_module"]


def mitsuba_module():
    """``mitsuba`` with a variant set (importing rtref first chose a working libLLVM)."""
    import mitsuba as mi

    if mi.variant() is None:
        for variant in ("llvm_ad_rgb", "scalar_rgb"):
            if variant in mi.variants():
                mi.set_variant(variant)
                break
    return mi


def _mesh(mi, d: dict):
    data: MeshData = d["data"]
    props = mi.Properties()
    for slot in ("bsdf", "emitter"):
        if slot in d:
            props[slot] = mi.load_dict(_plugin(mi, d[slot]))
    mesh = mi.Mesh(data.name, data.vertex_count, data.face_count, props,
                   has_vertex_normals=data.normals is not None,
                   has_vertex_texcoords=data.uvs is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(data.positions.ravel())
    if data.normals is not None:
        params["vertex_normals"] = mi.Float(data.normals.ravel())
    if data.uvs is not None:
        params["vertex_texcoords"] = mi.Float(data.uvs.ravel())
    params["faces"] = mi.UInt32(data.faces.ravel())
    params.update()
    return mesh


def _value(mi, v):
    if isinstance(v, dict):
        return _plugin(mi, v)
    if isinstance(v, RGB):
        return {"type": "rgb", "value": list(v.value)}
    if isinstance(v, Point):
        return mi.ScalarPoint3f(*v.value)
    if isinstance(v, Transform4):
        return mi.ScalarTransform4f(v.matrix.tolist())
    if isinstance(v, Transform3):
        return mi.ScalarTransform3f(v.matrix.tolist())
    if isinstance(v, ImageData):
        # A tensor of its own for every bitmap that uses the image: Mitsuba's bitmap
        # takes the tensor it is given (it is empty afterwards), so a second bitmap
        # given the same one failed ("raw tensor has dimension 0").
        return mi.TensorXf(v.pixels)
    return v


def _plugin(mi, d: dict):
    if d["type"] == "mesh":
        return _mesh(mi, d)
    if d["type"] == "envmap":  # an envmap takes its texels as a Bitmap, not a tensor
        return {k: mi.Bitmap(v.pixels) if isinstance(v, ImageData) else _value(mi, v)
                for k, v in d.items()}
    return {k: _value(mi, v) for k, v in d.items()}


def materialize(tree: dict) -> dict:
    """The ``mitsuba.load_dict`` form of ``tree`` (module docstring)."""
    mi = mitsuba_module()
    return _plugin(mi, tree)
