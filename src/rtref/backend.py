"""The one place that picks Dr.Jit's array types.

``drjit.auto.ad`` is the CUDA backend where a GPU is present and the LLVM (CPU) backend
otherwise, with automatic differentiation enabled, so that gradients can be taken of any
render without rewriting it. Every other module imports its array types from here.
"""

from __future__ import annotations

from rtref import _llvm

# Must run before Dr.Jit first loads libLLVM (``import drjit`` does); ``import rtref``
# already did it, this covers ``import rtref.backend`` alone.
_llvm.configure()

import drjit as dr  # noqa: E402
from drjit.auto.ad import (  # noqa: E402
    PCG32,  # noqa: E402
    Array2f,
    Array2u,
    Array3f,
    Array3u,
    Bool,
    Float,
    Float64,
    Int32,
    Matrix3f,
    TensorXf,
    UInt32,
    UInt64,
)

_llvm.check_loaded(dr)

Color3f = Array3f

__all__ = [
    "dr", "Array2f", "Array2u", "Array3f", "Array3u", "Bool", "Color3f", "Float", "Float64",
    "Int32",
    "Matrix3f", "PCG32", "TensorXf", "UInt32", "UInt64",
]
