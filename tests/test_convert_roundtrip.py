"""``rtref convert`` of a Mitsuba 3 scene file writes back an equivalent Mitsuba file.

For every ``scenes/mitsuba/*.xml`` rtref reads: load it, convert it as ``rtref convert``
does (:func:`rtref.convert.convert_file`), and

* Mitsuba loads the written file, and its ``path`` render agrees with Mitsuba's render of
  the original file (:func:`rtref.validation.stats.compare` over ``REPLICAS`` seeds each,
  different seeds on the two sides, alpha 1e-3; both films scaled alike with their
  aspect ratio kept). A wrong camera frame or field of view, a lost ``twosided``, a
  changed colour, index of refraction or emitter fails it; the test also states the
  image-wide error it finds with probability 0.8 and requires it below
  ``POWER_LIMIT``;
* rtref reads the written file back into the same description (objects in order, their
  geometry in world space, surfaces, lights, background, camera, render settings, to
  float32 precision): the converter lost or changed nothing rtref models.

A file rtref refuses (a file of materials another includes) has nothing to convert and
is skipped with the reader's reason; so is one whose conversion is approximate (the
converter's warnings say what differs).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import rtref
from rtref.scene.errors import SceneError
from rtref.validation.stats import Estimate, compare

SCENES = Path(__file__).resolve().parent.parent / "scenes" / "mitsuba"
FILES = sorted(SCENES.glob("*.xml"))
REPLICAS = 16
SPP = 64
ALPHA = 1e-3
POWER_LIMIT = 0.03  # the image-wide relative error the comparison must find (80 %)
MAX_SIZE = (24, 24)
# Fields that name where a value came from, not what it is.
IGNORED = {"location", "name", "file", "source", "base_dir", "parameters"}


def _load(path: Path):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return rtref.load(path)
    except SceneError as e:
        pytest.skip(f"rtref does not read {path.name}: {e}")


def _written(path: Path, tmp_path: Path):
    """``(scene, written file, conversion)``: ``rtref convert`` of ``path``."""
    import io

    from rtref.convert import convert_file

    scene = _load(path)
    out = tmp_path / path.name
    c = convert_file(path, out, stderr=io.StringIO())
    if not c.exact:
        pytest.skip(f"{path.name} converts approximately: {'; '.join(c.warnings)}")
    return scene, out, c


def mitsuba_estimate(path: Path, size, max_depth: int, seed0: int) -> Estimate:
    """Mitsuba's ``path`` on the file at ``path`` (its film resized to ``size``):
    ``REPLICAS`` renders with seeds ``seed0 ...``."""
    import mitsuba as mi

    from rtref.scene.mitsuba_reader import mitsuba_scene

    ms, integ = mitsuba_scene(path, "path", size[0], size[1], max_depth)
    return Estimate.from_renders([np.asarray(mi.render(ms, integrator=integ, spp=SPP,
                                                       seed=seed0 + s), np.float64)
                                  for s in range(REPLICAS)])


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_written_file_renders_as_the_original_in_mitsuba(path, tmp_path):
    from rtref.rendering.options import resolve_options
    from rtref.validation.sections.imported import render_size

    scene, out, _ = _written(path, tmp_path)
    r = scene.render
    size = render_size(r.width, r.height, *MAX_SIZE)
    depth = resolve_options(scene).max_depth
    original = mitsuba_estimate(path, size, depth, 0)
    written = mitsuba_estimate(out, size, depth, REPLICAS)
    c = compare(written, original, alpha=ALPHA)
    assert c.verdict == "same", (path.name, c.p_value, c.metrics)
    assert c.power["image"] < POWER_LIMIT, c.power


def _grey(pixels: np.ndarray) -> np.ndarray:
    from rtref.materials.texture import LUMINANCE

    p = np.asarray(pixels, np.float64)
    return p[..., 0] if p.shape[-1] == 1 else p[..., :3] @ np.asarray(LUMINANCE)


def _differences(a, b, where: str) -> list[str]:
    """Where the two descriptions differ (floats to float32 precision)."""
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        if type(a) is not type(b):
            return [f"{where}: {type(a).__name__} != {type(b).__name__}"]
        return [d for f in dataclasses.fields(a) if f.name not in IGNORED
                for d in _differences(getattr(a, f.name), getattr(b, f.name),
                                      f"{where}.{f.name}")]
    if (isinstance(a, list) and isinstance(b, list)) or (
            isinstance(a, tuple) and isinstance(b, tuple)
            and any(dataclasses.is_dataclass(x) for x in a + b)):
        if len(a) != len(b):
            return [f"{where}: {len(a)} != {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _differences(x, y, f"{where}[{i}]")]
    if a is None or b is None or isinstance(a, (str, bool, Path)):
        return [] if a == b else [f"{where}: {a!r} != {b!r}"]
    x, y = np.asarray(a), np.asarray(b)
    if where.endswith((".bumpmap.pixels", ".mix.weight.pixels", ".map.pixels")):
        # A bump map, a textured weight or parameter is its grey value
        # (rtref.materials.texture): RGB texels and their luminance, as the converter
        # writes them, are the same values.
        x, y = _grey(x), _grey(y)
    if x.shape != y.shape:
        return [f"{where}: shape {x.shape} != {y.shape}"]
    if x.dtype.kind in "iub":
        return [] if np.array_equal(x, y) else [f"{where}: {a!r} != {b!r}"]
    if not np.allclose(x, y, rtol=2e-6, atol=2e-6):
        return [f"{where}: {a!r} != {b!r}"]
    return []


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_written_file_reads_back_as_the_same_description(path, tmp_path):
    scene, out, _ = _written(path, tmp_path)
    again = _load(out)
    assert not _differences(scene, again, "scene"), _differences(scene, again, "scene")


def test_the_comparison_tells_a_changed_file():
    """The description comparison finds a 1e-4 change of one colour channel."""
    scene = _load(SCENES / "cornell.xml")
    other = _load(SCENES / "cornell.xml")
    s = other.objects[0].surface
    s.color = (s.color[0] * (1 + 1e-4), *s.color[1:])
    assert _differences(scene, other, "scene") == [
        f"scene.objects[0].surface.color: {scene.objects[0].surface.color!r} != "
        f"{s.color!r}"]


def test_rtref_convert_writes_a_mitsuba_file_back(tmp_path, capsys):
    """The command itself on a Mitsuba file (it read only rtref's format before: "found
    child element <default>")."""
    from rtref.cli import main

    out = tmp_path / "cornell.xml"
    assert main(["convert", str(SCENES / "cornell.xml"), "-o", str(out)]) == 0
    assert "(exact;" in capsys.readouterr().err
    assert _differences(_load(SCENES / "cornell.xml"), _load(out), "scene") == []


MITSUBA_FILES = [p for p in FILES if p.stem != "mesh-materials"]  # an include file


@pytest.mark.parametrize("path", MITSUBA_FILES, ids=[p.stem for p in MITSUBA_FILES])
def test_every_mitsuba_file_converts_back_and_loads(path):
    """The Mitsuba files rtref reads, converted back, load from the dictionary (as the
    validation suite's references load them), twice in one process. Fails where two
    bitmaps share one image: Mitsuba's bitmap takes the tensor it is given, and a second
    bitmap given the same one was refused (``plastic-textured.xml``: two spheres, one
    PNG)."""
    import mitsuba as mi

    from rtref.convert import convert

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = rtref.load(path)
        conversion = convert(scene, width=16, height=12, spp=2)
    for _ in range(2):
        assert len(mi.load_dict(conversion.to_dict()).shapes()) > 0
