"""The validation report's sections, one module each: ``section(ctx) -> SectionResult``.

:mod:`closed_forms`, :mod:`energy`, :mod:`matrix` (rtref against Mitsuba 3),
:mod:`convergence` (time against accuracy), :mod:`calibration`, :mod:`light_paths` and
:mod:`robustness`; :data:`rtref.validation.run.SECTIONS` lists them in the report's
order. What several sections share (render options, scenes and their references, stated
power, table rows, the biased estimators' verdicts) lives in :mod:`rtref.validation`.
"""
