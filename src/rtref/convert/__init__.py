"""rtref scenes as equivalent Mitsuba 3 scenes: ``rtref convert`` and ``rtref.to_mitsuba``.

::

    import rtref
    from rtref.convert import to_mitsuba, write_mitsuba_xml, convert

    scene = rtref.load("scenes/default.xml")
    d = to_mitsuba(scene)                    # for mitsuba.load_dict; warns if approximate
    write_mitsuba_xml(scene, "out/default.xml")   # + out/default.*.ply, *.exr
    c = convert(scene, spp=64)               # both, and c.warnings, c.exact
    c = convert(scene, plugins=True)         # exact Phong and mixtures (Python BSDFs)

The converter is exact where Mitsuba has the same thing and approximate, *saying so*,
where it does not: every approximation is a line of :attr:`Conversion.warnings`, a
:class:`ConversionWarning` from :func:`to_mitsuba` and :func:`write_mitsuba_xml`, and a
comment at the top of the XML. The mapping is in :mod:`rtref.convert.mitsuba` (scene,
camera, lights, integrator), :mod:`rtref.convert.shapes`, :mod:`rtref.convert.csg_mesh`
and :mod:`rtref.convert.materials` (with :mod:`rtref.convert.textures` and
:mod:`rtref.convert.approximations`).

Mitsuba 3 has no normalised Phong BSDF, and its ``blendbsdf`` (3.8 - 3.9.1) weights
delta samples of a mixture wrongly; ``plugins=True`` replaces both by Python BSDFs
(:mod:`rtref.convert.mitsuba_plugins`, registered by ``to_dict``; call its
``register()`` before ``mitsuba.load_file`` of such an XML).

Modules: ``plugins`` (the neutral tree), ``mitsuba`` (scene -> tree), ``shapes``,
``tessellate`` and ``csg_mesh`` (geometry), ``materials`` (BSDFs), ``mitsuba_plugins``
(the Python BSDFs), ``to_dict`` and ``xml_writer`` (the two outputs), ``report``
(warnings).
"""

from __future__ import annotations

import contextlib
import sys
import warnings as _warnings
from pathlib import Path

from rtref.convert.mitsuba import Conversion, convert
from rtref.convert.notes import ConversionWarning

__all__ = ["Conversion", "ConversionWarning", "convert", "convert_file", "to_mitsuba",
           "write_mitsuba_xml"]


def _issue(conversion: Conversion, stacklevel: int) -> None:
    for message in conversion.warnings:
        _warnings.warn(message, ConversionWarning, stacklevel=stacklevel + 1)


def to_mitsuba(scene, **options) -> dict:
    """``scene`` as a ``mitsuba.load_dict`` dictionary.

    ``options``: rtref's render options (``width``, ``height``, ``spp``, ``max_depth``,
    ``integrator``, ``seed``, ...) and the converter's ``csg_tolerance`` and
    ``plane_half_size`` (:func:`rtref.convert.mitsuba.convert`). Each approximation is
    issued as a :class:`ConversionWarning`; use :func:`convert` for the list itself.
    Needs Mitsuba; if no variant is set, ``llvm_ad_rgb`` (else ``scalar_rgb``) is chosen.
    """
    conversion = convert(scene, **options)
    _issue(conversion, 2)
    return conversion.to_dict()


def write_mitsuba_xml(scene, out_path, **options) -> Conversion:
    """Write ``scene`` as Mitsuba 3 XML at ``out_path``, its PLY meshes and EXR images
    next to it (``OUT.<name>.ply``, ``OUT.<name>.exr``), loadable by
    ``mitsuba.load_file``. Returns the :class:`Conversion` (its ``warnings``, also issued
    as :class:`ConversionWarning` and written into the XML as a comment)."""
    out = Path(out_path)
    if not out.parent.is_dir():
        raise FileNotFoundError(f"output folder {str(out.parent)!r} does not exist")
    conversion = convert(scene, **options)
    _issue(conversion, 2)
    conversion.write_xml(out)
    return conversion


def convert_file(scene_path, out_path, stderr=None, **options) -> Conversion:
    """What ``rtref convert SCENE -o OUT.xml`` does: load (either format, as
    :func:`rtref.load`: a Mitsuba 3 file is written back as an equivalent one), convert,
    write, and print each warning to ``stderr`` as ``rtref: warning: ...`` (the
    rendering command's form)."""
    from rtref.scene import load, mitsuba_reader

    stderr = stderr if stderr is not None else sys.stderr
    allow = options.pop("allow_outside_paths", False)
    head = b""  # an unreadable file: the rtref reader reports it
    with contextlib.suppress(OSError), open(scene_path, "rb") as f:
        head = f.read(1 << 16)
    # (rtref.load dispatches alike; importing it here would make a loop of packages.)
    read = mitsuba_reader.load if mitsuba_reader.is_mitsuba(head) else load
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        scene = read(scene_path, allow_outside_paths=allow)
    for w in caught:
        print(f"rtref: warning: {w.message}", file=stderr)
    out = Path(out_path)
    if not out.parent.is_dir():
        raise FileNotFoundError(f"output folder {str(out.parent)!r} does not exist")
    conversion = convert(scene, **options)
    for message in conversion.warnings:
        print(f"rtref: warning: {message}", file=stderr)
    written = conversion.write_xml(out)
    print(f"rtref: wrote {out.resolve()} ({'exact' if conversion.exact else 'approximate'}"
          f"; {len(written) - 1} mesh and image files beside it)", file=stderr)
    return conversion
