"""Image input and output: linear float32 RGB in memory; EXR, PNG and JPEG on disk.

Numpy only (no Dr.Jit): every function accepts what ``numpy.asarray`` converts,
Dr.Jit tensors included. Files are written atomically (:mod:`rtref.io.atomic`).
"""

from rtref.io.atomic import (
    ImageWriteError,
    atomic_path,
    atomic_paths,
    atomic_write,
    check_targets,
)
from rtref.io.images import (
    VARIANCE_DOF,
    WRITE_SUFFIXES,
    ImageReadError,
    exr_attribute,
    read_image,
    srgb_decode,
    srgb_encode,
    to_srgb8,
    write_exr,
    write_image,
    write_png,
)

__all__ = [
    "VARIANCE_DOF",
    "WRITE_SUFFIXES",
    "ImageReadError",
    "ImageWriteError",
    "atomic_path",
    "atomic_paths",
    "atomic_write",
    "check_targets",
    "exr_attribute",
    "read_image",
    "srgb_decode",
    "srgb_encode",
    "to_srgb8",
    "write_exr",
    "write_image",
    "write_png",
]
