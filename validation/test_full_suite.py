"""The full validation suite as pytest: every section at the full budget, no ``fail``.

Not in the default test paths (``tests/``); run with
``pytest validation -m statistical`` (see ``validation/README.md``). Each section writes
its own report under pytest's temporary folder; the verdicts' false-positive rate is the
report's alpha (0.01) per verdict.
"""

import pytest

from rtref.validation import run as report
from rtref.validation.context import FULL


@pytest.mark.slow
@pytest.mark.statistical
@pytest.mark.parametrize("section", [key for key, _ in report.SECTIONS])
def test_section_has_no_failure(section, tmp_path):
    summary = report.run(tmp_path / section, FULL, sections=[section])
    failed = [(v["case"], v["integrator"], v["claim"], v["p_value"], v["note"])
              for v in summary["verdicts"] if v["status"] == "fail"]
    assert not failed
