"""The report's HTML tables: the verdict table of rendered comparisons (its head and one
row per verdict, with images and the p-value histogram) and a plain table of text cells."""

from __future__ import annotations

from rtref.validation.context import Verdict, esc, fmt, img_tag, status_cell
from rtref.validation.stated_power import power_cell

__all__ = ["TABLE_HEAD", "table", "verdict_row"]


def verdict_row(v: Verdict, images: list[str], hist: str) -> str:
    m = v.measured
    cells = "".join(img_tag(src, t, 96) for src, t in images)
    return (f"<tr><td>{esc(v.case)}</td><td>{esc(v.integrator)}</td>{status_cell(v)}"
            f"<td>{fmt(v.p_value)}</td><td>{power_cell(m)}</td>"
            f"<td>{fmt(m.get('relative_bias'))}</td>"
            f"<td>{fmt(m.get('relmse'))}</td><td>{fmt(m.get('max_abs_z'))}</td>"
            f"<td>{fmt(m.get('seconds'))}</td><td class='imgs'>{cells}</td>"
            f"<td>{hist}</td><td>{esc(v.note)}</td></tr>")


TABLE_HEAD = ("<table><tr><th>case</th><th>integrator</th><th>verdict</th><th>p</th>"
              "<th>detects at 80 % (image)</th><th>bias (rel.)</th><th>relMSE</th>"
              "<th>max |z|</th><th>s</th>"
              "<th>test / reference / z map</th><th>p histogram</th><th>note</th></tr>")


def table(header: list[str], rows: list[list]) -> str:
    """A table of escaped text cells under ``header``."""
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"
