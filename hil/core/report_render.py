"""A ``run_report.Report`` as Markdown (``report.md``) or as one self-contained HTML file (``report.html``).

The HTML needs nothing beside it: styles inline, the plot embedded as a base64 PNG data URI, no script and
no external resource, so it can be mailed to a colleague or attached to a ticket and opens offline.
"""
from __future__ import annotations

import base64
import html
import re

from hil.core.run_report import Report, Table

_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")
_STYLE = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#1a1a1a;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #333;padding-bottom:.2em}h2{font-size:1.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0}th,td{border:1px solid #bbb;padding:.25em .6em;text-align:right}
th{background:#eee}td:first-child,th:first-child{text-align:left}code{background:#f3f3f3;padding:0 .2em}
img{max-width:100%;border:1px solid #ddd}.foot{color:#666;font-size:.9em;margin-top:2em}
"""


def _md_table(table: Table) -> list[str]:
    return ["| " + " | ".join(table.header) + " |", "|" + "---|" * len(table.header),
            *("| " + " | ".join(row) + " |" for row in table.rows)]


def to_markdown(report: Report, image_file: str | None) -> str:
    """The report as Markdown; ``image_file`` (relative) is linked when a plot was drawn."""
    lines = [f"# {report.title}", "", *(f"- {fact}" for fact in report.facts), ""]
    for section in report.sections:
        lines += [f"## {section.title}", ""]
        for block in section.blocks:
            lines += (_md_table(block) if isinstance(block, Table) else [block]) + [""]
    if image_file:
        lines += [f"![signals]({image_file})", ""]
    lines += [f"Regenerate: `{report.regenerate}`", ""]
    return "\n".join(lines)


def inline_html(text: str) -> str:
    """Markdown's inline marks used by the report (backticks, **bold**) as HTML, everything else escaped."""
    escaped = html.escape(text, quote=False)
    return _BOLD.sub(r"<strong>\1</strong>", _CODE.sub(r"<code>\1</code>", escaped))


def _html_table(table: Table) -> str:
    head = "".join(f"<th>{inline_html(h)}</th>" for h in table.header)
    body = "".join("<tr>" + "".join(f"<td>{inline_html(cell)}</td>" for cell in row) + "</tr>" for row in table.rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def to_html(report: Report, png: bytes | None) -> str:
    """The report as one self-contained HTML page; ``png`` (the plot's bytes) is embedded when given."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(report.title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{inline_html(report.title)}</h1>", "<ul>",
             *(f"<li>{inline_html(fact)}</li>" for fact in report.facts), "</ul>"]
    for section in report.sections:
        parts.append(f"<h2>{inline_html(section.title)}</h2>")
        for block in section.blocks:
            parts.append(_html_table(block) if isinstance(block, Table) else f"<p>{inline_html(block)}</p>")
    if png:
        data = base64.b64encode(png).decode("ascii")
        parts += ["<h2>Signals</h2>", f'<img alt="signals over time" src="data:image/png;base64,{data}">']
    parts += [f'<p class="foot">Regenerate: <code>{html.escape(report.regenerate)}</code></p>', "</body></html>", ""]
    return "\n".join(parts)
