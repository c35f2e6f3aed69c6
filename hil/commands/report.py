"""``hil report RUN_DIR``: a readable report of a run directory -> ``report.md``, ``report.html``, ``report.png``.

Any run directory a command writes: ``hil run`` (lockstep or real time), ``hil replay``, a study's scenario,
or ``hil tcu`` alone (from its ``tcu.json``). The content is ``hil.core.run_report`` (status and warnings,
check verdicts, timing, frames, E2E and faults, slip tracking, each estimator's pressure error recomputed from
``signals.csv`` over the window of ``hil.core.metrics``, so it equals ``summary.json`` for a run of this bench);
``report.html`` is the same content as one self-contained page (plot embedded, nothing external).
"""
from __future__ import annotations

from hil.core.report_files import write_report


def run_report_cmd(args) -> int:
    written = write_report(args.run_dir)
    print(f"written {', '.join(written)} in {args.run_dir}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("run_dir", help="a run directory (summary.json or a 'hil tcu' tcu.json, and signals.csv)")
    p.set_defaults(func=run_report_cmd)
