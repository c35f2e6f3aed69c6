"""The report files of a run directory: ``report.md``, ``report.html`` (self-contained) and ``report.png``.

One writer for ``hil report RUN_DIR`` and ``hil run --report``: content from ``run_report``, formats from
``report_render``, the plot from ``report_plot`` (when matplotlib, the ``[plot]`` extra, is installed).
"""
from __future__ import annotations

import os

from hil.core.extras import available, plot_skipped
from hil.core.report_plot import plot_run
from hil.core.report_render import to_html, to_markdown
from hil.core.run_report import build_report, load_run

REPORT_FILE = "report.md"
HTML_FILE = "report.html"
PLOT_FILE = "report.png"


def write_report(run_dir: str) -> list[str]:
    """Write report.md, report.html and (with matplotlib) report.png into ``run_dir``; the names written.

    ConfigError (one line) when ``run_dir`` is not a run directory.
    """
    summary, signals = load_run(run_dir)
    report = build_report(run_dir, summary, signals)
    plot_path = os.path.join(run_dir, PLOT_FILE)
    png: bytes | None = None
    written = [REPORT_FILE, HTML_FILE]
    if available("matplotlib"):
        plot_run(signals, plot_path, f"{summary.get('scenario', '')} ({summary.get('mode', '')})")
        with open(plot_path, "rb") as fh:
            png = fh.read()
        written.append(PLOT_FILE)
    else:
        print(plot_skipped(plot_path))
    with open(os.path.join(run_dir, REPORT_FILE), "w", encoding="utf-8") as fh:
        fh.write(to_markdown(report, PLOT_FILE if png else None))
    with open(os.path.join(run_dir, HTML_FILE), "w", encoding="utf-8") as fh:
        fh.write(to_html(report, png))
    return written
