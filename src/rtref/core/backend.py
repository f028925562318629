"""The one place that picks Dr.Jit's array types, and their precision.

``drjit.auto.ad`` is the CUDA backend where a GPU is present and the LLVM (CPU) backend
otherwise, with automatic differentiation enabled, so that gradients can be taken of any
render without rewriting it. Every other module imports its array types from here.

Precision: ``RTREF_PRECISION=double`` in the environment when this module is
first imported makes ``Float``, ``Array3f``, ``Matrix3f``, ``TensorXf``, ``Texture2f``, ...
the 64-bit types, so that the same code computes every render in float64 and any float32
image can be compared with exact-arithmetic's stand-in. Modules bind these names at their
own import, so the choice is made once per process; :mod:`rtref.core.precision` decides it
(and renders in a child process when a caller asks for the other one).

``NUMPY_FLOAT`` is the matching NumPy dtype (host arrays that become device arrays) and
``ULP`` is ``dr.epsilon(Float)``, half the spacing of floats at 1 (2^-24 or 2^-53): every
tolerance that exists because of rounding is a multiple of it, so it follows the switch.
``Float32``, ``Array3f32`` and ``Array4f32`` are float32 in both precisions, for the
photon kd-tree, which packs float32 bit patterns (:mod:`rtref.photon.kdtree`).
Random numbers stay ``PCG32.next_float32`` in both precisions: the sample values are
exactly representable in float64 and promote without rounding, so a float32 and a float64
render of one seed see the *same* samples and differ by arithmetic alone.
"""

from __future__ import annotations

import os

import numpy as np

from rtref.core import llvm as _llvm

# Must run before Dr.Jit first loads libLLVM (``import drjit`` does); ``import rtref``
# already did it, this covers ``import rtref.core.backend`` alone.
_llvm.configure()

import drjit as dr  # noqa: E402
import drjit.auto.ad as _ad  # noqa: E402
from drjit.auto.ad import (  # noqa: E402
    PCG32,
    Array2u,
    Array3u,
    Bool,
    Float32,
    Float64,
    Int32,
    UInt32,
    UInt64,
)

_llvm.check_loaded(dr)

PRECISIONS = ("single", "double")
PRECISION = os.environ.get("RTREF_PRECISION", "single").strip().lower() or "single"
if PRECISION not in PRECISIONS:
    raise ValueError(f"RTREF_PRECISION={PRECISION!r}: expected 'single' or 'double'")

_SUFFIX = "f64" if PRECISION == "double" else "f"
Float = Float64 if PRECISION == "double" else Float32
Array2f = getattr(_ad, "Array2" + _SUFFIX)
Array3f = getattr(_ad, "Array3" + _SUFFIX)
Array4f = getattr(_ad, "Array4" + _SUFFIX)
Matrix3f = getattr(_ad, "Matrix3" + _SUFFIX)
TensorXf = getattr(_ad, "TensorX" + _SUFFIX)
Texture2f = getattr(_ad, "Texture2" + _SUFFIX)
Array3f32, Array4f32 = _ad.Array3f, _ad.Array4f
NUMPY_FLOAT = np.float64 if PRECISION == "double" else np.float32
ULP = float(dr.epsilon(Float))

Color3f = Array3f

_NUMPY_TYPES = {dr.VarType.Float32: np.float32, dr.VarType.Float64: np.float64,
                dr.VarType.UInt32: np.uint32, dr.VarType.Int32: np.int32,
                dr.VarType.UInt64: np.uint64, dr.VarType.Bool: np.bool_}


def from_numpy(tp, values):
    """A flat Dr.Jit array of type ``tp`` holding a copy of ``values``, in 64-byte
    aligned memory.

    Dr.Jit maps a NumPy buffer without copying and writes its alignment into the code
    of every kernel that reads it: a buffer that is not 64-byte aligned gets byte-aligned
    loads and no packet gathers. NumPy aligns its buffers by chance (16 bytes sure), so
    arrays made straight from NumPy compiled a new kernel for the same scene whenever
    the luck changed. Copying into an aligned buffer makes the code depend on the
    scene's structure alone.
    """
    a = np.ascontiguousarray(values, dtype=_NUMPY_TYPES[dr.type_v(tp)]).ravel()
    raw = np.empty(a.nbytes + 64, np.uint8)
    start = -raw.ctypes.data % 64
    aligned = raw[start:start + a.nbytes].view(a.dtype)
    aligned[:] = a
    return tp(aligned)

__all__ = [
    "dr", "Array2f", "Array2u", "Array3f", "Array3f32", "Array3u", "Array4f", "Array4f32",
    "Bool", "Color3f",
    "Float", "Float32", "Float64", "Int32", "Matrix3f", "NUMPY_FLOAT", "PCG32", "PRECISION",
    "from_numpy",
    "PRECISIONS", "TensorXf", "Texture2f", "UInt32", "UInt64", "ULP",
]
