"""Validation: statistical comparison of renders, calibration, and (helper B) the suite.

:mod:`rtref.validation.stats` decides whether two renders differ at a stated
false-positive rate; :mod:`rtref.validation.metrics` gives relMSE, SMAPE, FLIP and
CIEDE2000 beside it; :mod:`rtref.validation.calibration` measures the verdict's
false-positive rate and detection power; :mod:`rtref.validation.compare` is
``rtref compare``.
"""

from rtref.validation.stats import Comparison, Estimate, compare

__all__ = ["Comparison", "Estimate", "compare"]
