"""Numerical robustness: the hard-case suite and the fuzzer.

:mod:`rtref.robustness.hard_cases` renders the scenes of ``scenes/hard/`` in float32 and
float64 and checks each against what it must show; :mod:`rtref.robustness.analytic`
holds the independent NumPy float64 references; :mod:`rtref.robustness.fuzz` generates
and mutates scenes and checks that every one ends in a render or a clean scene error.
"""
