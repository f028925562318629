"""Validation: statistical comparison of renders, its calibration, and the suite.

:mod:`rtref.validation.stats` decides whether two renders differ at a stated
false-positive rate; :mod:`rtref.validation.metrics` gives relMSE, SMAPE, FLIP and
CIEDE2000 beside it; :mod:`rtref.validation.rejection` measures the verdict's
false-positive rate and detection power; :mod:`rtref.validation.compare` is
``rtref compare``. ``rtref validate`` is :mod:`rtref.validation.run`, which runs the
report's sections (:mod:`rtref.validation.sections`, one module each) on the library
modules here: references (closed forms, :mod:`references`; every light path,
:mod:`caustic_refs`), scenes, render options, the biased estimators' verdicts
(:mod:`biased`, :mod:`bias_model`), stated power and the report's tables.
"""

from rtref.validation.stats import Comparison, Estimate, compare

__all__ = ["Comparison", "Estimate", "compare"]
