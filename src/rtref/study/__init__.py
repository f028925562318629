"""Comparisons of integrators on the user's scenes, as jobs (``rtref validate SCENE...``).

- :mod:`rtref.study.jobs`: a render as a job, its result, and the folder of finished jobs
  that makes a run resumable;
- :mod:`rtref.study.execute`: one job in this process (rtref's integrators and Mitsuba's);
- :mod:`rtref.study.plan`: the jobs of a comparison (reference, runs, the verdicts' renders);
- :mod:`rtref.study.analysis`: errors, convergence fits and verdicts from finished jobs;
- :mod:`rtref.study.report`: ``summary.json`` (its schema) and ``index.html``;
- :mod:`rtref.study.changes`: what changed against a previous report (``--baseline``);
- :mod:`rtref.study.run`: the command.
"""
