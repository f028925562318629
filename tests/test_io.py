"""Unit tests for rtref.io: sRGB, EXR/PNG round trips, reading odd formats, atomic writes."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from PIL import Image

from rtref.io import (
    WRITE_SUFFIXES,
    ImageReadError,
    ImageWriteError,
    atomic_write,
    read_image,
    srgb_decode,
    srgb_encode,
    to_srgb8,
    write_exr,
    write_image,
    write_png,
)


def _random_image(h: int = 5, w: int = 7, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).random((h, w, 3), dtype=np.float32)


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ---- sRGB ----


def test_srgb_known_values():
    assert srgb_encode(0.5) == pytest.approx(0.7353569830524495, abs=1e-7)
    assert srgb_encode(np.float64(0.5)) == pytest.approx(0.7353569830524495, rel=1e-15)
    assert srgb_decode(np.float64(0.5)) == pytest.approx(0.21404114048223255, rel=1e-15)
    # 8-bit 128 and 188, the usual middle greys
    assert srgb_decode(np.float64(128 / 255)) == pytest.approx(0.21586050011389926, rel=1e-14)
    assert srgb_decode(np.float64(188 / 255)) == pytest.approx(0.502886458032569, rel=1e-14)
    # the two pieces: linear below the knee, power above
    assert srgb_decode(np.float64(0.04045)) == pytest.approx(0.04045 / 12.92, rel=1e-15)
    assert srgb_encode(np.float64(0.0031308)) == pytest.approx(0.0031308 * 12.92, rel=1e-15)
    assert srgb_encode(np.float64(0.04045 / 12.92)) == pytest.approx(0.04045, rel=1e-15)
    assert srgb_encode(np.float64(0.1)) == pytest.approx(1.055 * 0.1 ** (1 / 2.4) - 0.055)
    for v in (0.0, 1.0):
        assert srgb_encode(np.float64(v)) == v
        assert srgb_decode(np.float64(v)) == v


def test_srgb_encode_decode_inverse():
    x = np.linspace(0.0, 1.0, 100_001)
    np.testing.assert_allclose(srgb_decode(srgb_encode(x)), x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(srgb_encode(srgb_decode(x)), x, rtol=1e-12, atol=1e-15)
    # float32 in, float32 out, still accurate
    x32 = x.astype(np.float32)
    y32 = srgb_decode(srgb_encode(x32))
    assert y32.dtype == np.float32
    np.testing.assert_allclose(y32, x32, rtol=1e-5, atol=1e-7)


def test_srgb_encode_clamps_and_maps_nan_to_zero():
    out = srgb_encode(np.array([-1.0, np.nan, 2.0, np.inf, -np.inf]))
    np.testing.assert_array_equal(out, [0.0, 0.0, 1.0, 1.0, 0.0])


def test_srgb_monotonic_and_continuous_at_knee():
    x = np.linspace(0.0, 0.01, 10_001)
    y = srgb_encode(x)
    assert np.all(np.diff(y) > 0)
    c = np.linspace(0.03, 0.05, 10_001)
    assert np.all(np.diff(srgb_decode(c)) > 0)


def test_srgb_matches_colour_science():
    import colour

    x = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(srgb_encode(x), colour.models.eotf_inverse_sRGB(x), atol=1e-12)
    np.testing.assert_allclose(srgb_decode(x), colour.models.eotf_sRGB(x), atol=1e-12)


# ---- EXR ----


def test_exr_round_trip_is_exact(tmp_path):
    img = _random_image() * 100.0
    img[0, 0] = [np.inf, -np.inf, np.nan]  # stored as they are
    img[0, 1] = [-0.0, 1e-40, 3e38]  # signed zero, denormal, near max
    path = tmp_path / "out.exr"
    write_exr(path, img)
    back = read_image(path)
    assert back.dtype == np.float32 and back.shape == img.shape
    assert back.tobytes() == img.tobytes()  # bit for bit, NaN and -0 included


def test_exr_has_exactly_rgb_float_channels(tmp_path):
    path = tmp_path / "out.exr"
    write_image(str(path), _random_image(3, 4))
    with OpenEXR.File(str(path), separate_channels=True) as exr:
        channels = exr.channels()
        assert sorted(channels) == ["B", "G", "R"]
        assert all(c.type() == OpenEXR.FLOAT for c in channels.values())
        assert channels["R"].pixels.shape == (3, 4)


def test_exr_accepts_strided_and_float64_and_grey(tmp_path):
    # OpenEXR ignores numpy strides: a channel view must be copied first.
    big = np.random.default_rng(1).random((6, 8, 4))  # float64, 4 channels
    view = big[::2, ::-1, 1:]
    write_exr(tmp_path / "a.exr", view)
    np.testing.assert_array_equal(read_image(tmp_path / "a.exr"), view.astype(np.float32))

    grey = np.arange(12, dtype=np.float32).reshape(3, 4)
    write_exr(tmp_path / "g.exr", grey)
    np.testing.assert_array_equal(read_image(tmp_path / "g.exr"), np.dstack([grey] * 3))
    write_exr(tmp_path / "g1.exr", grey[..., None])
    np.testing.assert_array_equal(read_image(tmp_path / "g1.exr"), np.dstack([grey] * 3))


def test_exr_reads_y_channel_half_and_ignores_alpha(tmp_path):
    y = np.linspace(0, 4, 20, dtype=np.float16).reshape(4, 5)
    OpenEXR.File({}, {"Y": y}).write(str(tmp_path / "y.exr"))
    np.testing.assert_array_equal(read_image(tmp_path / "y.exr"), np.dstack([y] * 3))

    rgba = {c: np.full((2, 3), v, np.float32) for c, v in zip("RGBA", (1, 2, 3, 4), strict=True)}
    OpenEXR.File({}, rgba).write(str(tmp_path / "rgba.exr"))
    assert read_image(tmp_path / "rgba.exr")[1, 2].tolist() == [1, 2, 3]


def test_exr_without_colour_channels_is_an_error(tmp_path):
    OpenEXR.File({}, {"Z": np.ones((2, 2), np.float32)}).write(str(tmp_path / "z.exr"))
    with pytest.raises(ImageReadError, match=r"z\.exr.*no R, G, B or Y.*Z"):
        read_image(tmp_path / "z.exr")


# ---- PNG / JPEG ----


def test_png_round_trip_within_one_step(tmp_path):
    img = _random_image(16, 9)
    write_png(tmp_path / "out.png", img)
    back = read_image(tmp_path / "out.png")
    assert back.dtype == np.float32 and back.shape == img.shape
    # one 8-bit step, measured where the quantisation happens: in encoded values
    assert np.max(np.abs(srgb_encode(back) - srgb_encode(img))) <= 0.5 / 255 + 1e-6


def test_png_exposure_clamp_and_nan(tmp_path):
    img = np.array([[[0.25, 0.5, 4.0], [np.nan, -1.0, np.inf]]], dtype=np.float32)
    write_image(tmp_path / "out.png", img, exposure=1.0)  # x2: 0.5, 1, 8
    pixels = np.asarray(Image.open(tmp_path / "out.png"))
    assert pixels.dtype == np.uint8 and pixels.shape == (1, 2, 3)
    assert pixels[0, 0].tolist() == [188, 255, 255]  # round(255 * 0.73536) = 188
    assert pixels[0, 1].tolist() == [0, 0, 255]
    np.testing.assert_array_equal(to_srgb8(img, exposure=1.0), pixels)


def test_png_rounds_to_nearest(tmp_path):
    # linear values whose encodings are k/255 exactly must give k back
    k = np.arange(256)
    img = srgb_decode(k / 255.0).reshape(1, 256, 1)
    assert to_srgb8(img)[0, :, 0].tolist() == k.tolist()


def test_png_row_zero_is_top(tmp_path):
    img = np.zeros((4, 3, 3), np.float32)
    img[0, :, 0] = 1.0  # red top row
    write_png(tmp_path / "top.png", img)
    with Image.open(tmp_path / "top.png") as im:
        assert im.getpixel((1, 0)) == (255, 0, 0)  # Pillow's (x, y), y = 0 at the top
        assert im.getpixel((1, 3)) == (0, 0, 0)
    back = read_image(tmp_path / "top.png")
    assert back[0, :].tolist() == [[1.0, 0.0, 0.0]] * 3
    assert np.all(back[1:] == 0.0)


def test_jpeg_written_and_read(tmp_path):
    img = np.full((8, 8, 3), 0.2, np.float32)
    write_image(tmp_path / "out.JPG", img)
    with Image.open(tmp_path / "out.JPG") as im:
        assert im.format == "JPEG"
    np.testing.assert_allclose(read_image(tmp_path / "out.JPG"), img, atol=0.01)


def test_grey_and_palette_png_expand_to_rgb(tmp_path):
    Image.fromarray(np.array([[0, 128, 255]], np.uint8), mode="L").save(tmp_path / "g.png")
    back = read_image(tmp_path / "g.png")
    assert back.shape == (1, 3, 3)
    np.testing.assert_allclose(back[0, :, 0], srgb_decode(np.array([0, 128, 255]) / 255))
    assert np.all(back[..., 0] == back[..., 2])

    im = Image.fromarray(np.array([[[255, 0, 0], [0, 0, 255]]], np.uint8), mode="RGB")
    im.convert("P", palette=Image.Palette.ADAPTIVE).save(tmp_path / "p.png")
    assert read_image(tmp_path / "p.png").tolist() == [[[1, 0, 0], [0, 0, 1]]]
    im.save(tmp_path / "p.gif")
    assert read_image(tmp_path / "p.gif").tolist() == [[[1, 0, 0], [0, 0, 1]]]


def test_alpha_is_dropped(tmp_path):
    rgba = np.array([[[255, 0, 0, 0], [0, 255, 0, 128]]], np.uint8)
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "a.png")
    assert read_image(tmp_path / "a.png").tolist() == [[[1, 0, 0], [0, 1, 0]]]
    Image.fromarray(rgba[..., [0, 3]], mode="LA").save(tmp_path / "la.png")
    assert read_image(tmp_path / "la.png").tolist() == [[[1, 1, 1], [0, 0, 0]]]


def _png_bytes(pixels: np.ndarray, color_type: int) -> bytes:
    """A 16-bit PNG, cycling through all five row filters (None, Sub, Up, Average, Paeth)."""
    h, w, c = pixels.shape
    raw = pixels.astype(">u2").view(np.uint8).reshape(h, w * c * 2).astype(np.int32)
    bpp = c * 2
    rows = []
    for y in range(h):
        x = raw[y]
        up = raw[y - 1] if y else np.zeros_like(x)
        left = np.concatenate([np.zeros(bpp, np.int32), x[:-bpp]])
        upleft = np.concatenate([np.zeros(bpp, np.int32), up[:-bpp]])
        f = y % 5
        if f == 0:
            pred = np.zeros_like(x)
        elif f == 1:
            pred = left
        elif f == 2:
            pred = up
        elif f == 3:
            pred = (left + up) // 2
        else:
            p = left + up - upleft
            pa, pb, pc = np.abs(p - left), np.abs(p - up), np.abs(p - upleft)
            pred = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, up, upleft))
        rows.append(bytes([f]) + ((x - pred) % 256).astype(np.uint8).tobytes())

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", w, h, 16, color_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(b"".join(rows)))
        + chunk(b"IEND", b"")
    )


@pytest.mark.parametrize(("channels", "color_type"), [(1, 0), (2, 4), (3, 2), (4, 6)])
def test_16bit_png_keeps_all_16_bits(tmp_path, channels, color_type):
    words = np.random.default_rng(channels).integers(0, 65536, (10, 9, channels))
    words[0, 0] = 65535
    words[0, 1] = 1  # lost by an 8-bit decode
    path = tmp_path / "deep.png"
    path.write_bytes(_png_bytes(words, color_type))
    back = read_image(path)
    assert back.shape == (10, 9, 3)
    grey = channels < 3
    expected = srgb_decode(words[..., [0, 0, 0] if grey else [0, 1, 2]] / 65535.0)
    np.testing.assert_allclose(back, expected, rtol=1e-6, atol=1e-9)
    assert back[0, 0, 0] == 1.0 and 0.0 < back[0, 1, 0] < 2e-6


# ---- Read errors ----


def test_read_missing_file(tmp_path):
    with pytest.raises(ImageReadError, match=r"nope\.png.*no such file"):
        read_image(tmp_path / "nope.png")


def test_read_text_file_renamed_png(tmp_path):
    (tmp_path / "text.png").write_text("not an image\n")
    with pytest.raises(ImageReadError, match=r"text\.png.*not an image") as info:
        read_image(tmp_path / "text.png")
    assert isinstance(info.value, OSError)
    assert info.value.path == tmp_path / "text.png"


def test_read_bad_exr_and_truncated_png(tmp_path):
    (tmp_path / "bad.exr").write_text("hello")
    with pytest.raises(ImageReadError, match=r"bad\.exr.*not an OpenEXR file"):
        read_image(tmp_path / "bad.exr")

    write_exr(tmp_path / "ok.exr", _random_image(64, 64))
    data = (tmp_path / "ok.exr").read_bytes()
    (tmp_path / "cut.exr").write_bytes(data[: len(data) // 2])
    with pytest.raises(ImageReadError, match=r"cut\.exr"):
        read_image(tmp_path / "cut.exr")

    write_png(tmp_path / "ok.png", _random_image(64, 64))
    data = (tmp_path / "ok.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(ImageReadError, match=r"cut\.png"):
        read_image(tmp_path / "cut.png")


def test_read_folder_is_an_error(tmp_path):
    with pytest.raises(ImageReadError):
        read_image(tmp_path)


# ---- Write errors and atomicity ----


def test_unknown_suffix(tmp_path):
    for name in ("out.tif", "out"):
        with pytest.raises(ImageWriteError, match=r"unknown image format.*\.exr, \.png"):
            write_image(tmp_path / name, _random_image())
    assert _files(tmp_path) == []
    assert set(WRITE_SUFFIXES) == {".exr", ".png", ".jpg", ".jpeg"}


def test_missing_folder(tmp_path):
    target = tmp_path / "no" / "such" / "out.exr"
    with pytest.raises(ImageWriteError, match=r"folder '.*such' does not exist") as info:
        write_image(target, _random_image())
    assert isinstance(info.value, OSError)
    assert not (tmp_path / "no").exists()


def test_target_is_a_folder(tmp_path):
    (tmp_path / "dir.png").mkdir()
    with pytest.raises(ImageWriteError, match="is a folder"):
        write_png(tmp_path / "dir.png", _random_image())


def test_bad_shape_is_a_value_error(tmp_path):
    for bad in (np.zeros((2, 2, 4)), np.zeros(5), np.zeros((0, 3, 3)), [["a"]]):
        with pytest.raises(ValueError, match="image must"):
            write_image(tmp_path / "x.exr", bad)
    assert _files(tmp_path) == []


def test_failed_write_leaves_target_untouched(tmp_path):
    target = tmp_path / "out.exr"
    target.write_bytes(b"old contents")

    def failing(temp: Path) -> None:
        assert temp.parent == tmp_path and temp.suffix == ".exr"
        assert temp.name.startswith(".out.tmp-")
        temp.write_bytes(b"half a new file")
        raise KeyboardInterrupt  # an interrupted render, not only an Exception

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, failing)
    assert target.read_bytes() == b"old contents"
    assert _files(tmp_path) == ["out.exr"]


def test_library_failure_leaves_no_temp_file(tmp_path, monkeypatch):
    target = tmp_path / "out.png"
    target.write_bytes(b"old")

    def broken_save(self, fp, format=None, **params):
        Path(fp).write_bytes(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", broken_save)
    with pytest.raises(ImageWriteError, match=r"out\.png.*disk full"):
        write_png(target, _random_image())
    assert target.read_bytes() == b"old"
    assert _files(tmp_path) == ["out.png"]


def test_successful_write_replaces_and_cleans_up(tmp_path):
    target = tmp_path / "out.exr"
    target.write_bytes(b"old contents")
    target.chmod(0o640)
    img = _random_image()
    write_image(target, img)
    assert _files(tmp_path) == ["out.exr"]
    assert (target.stat().st_mode & 0o777) == 0o640
    np.testing.assert_array_equal(read_image(target), img)
    assert atomic_write(tmp_path / "new.txt", lambda p: p.write_text("x")) == tmp_path / "new.txt"
    assert (tmp_path / "new.txt").read_text() == "x"


# ---- Dr.Jit tensors ----


def test_accepts_drjit_tensor(tmp_path):
    from rtref.core.backend import TensorXf
    img = _random_image(3, 4)
    tensor = TensorXf(img)
    write_image(tmp_path / "t.exr", tensor)
    np.testing.assert_array_equal(read_image(tmp_path / "t.exr"), img)
    write_image(tmp_path / "t.png", tensor)
    assert read_image(tmp_path / "t.png").shape == (3, 4, 3)
