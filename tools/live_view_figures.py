"""The README's live-view figure: does the status line's bus listener change the TCU's timing?

    .venv/bin/python tools/live_view_figures.py [--repeats 3] [--duration 20] [--out runs/live-view]

Runs ``hil run --bus remote --duration D`` on a pseudo-terminal (the status line is drawn only on a
terminal) with the live view on and with ``--quiet``, interleaved (on, off, on, off, ...) so the machine's
load falls on both alike, and prints per setting the median (and range) of the TCU's compute time p99
(``timing.compute_us.p99``), its period p99 and its deadline misses, from each run's summary.json. The
view's listener is one more client of the bus server; it sends nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import pty
import statistics
import subprocess
import sys

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def one_run(out: str, duration_s: float, quiet: bool) -> dict:
    cmd = [sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", f"{duration_s}", "--out", out]
    controller, terminal = pty.openpty()  # a terminal, as a user's: the status line is drawn only there
    proc = subprocess.Popen(cmd + (["--quiet"] if quiet else []), cwd=PROJECT, stdout=terminal, stderr=terminal,
                            stdin=subprocess.DEVNULL, close_fds=True)
    os.close(terminal)
    drawn = False  # whether a status line ("\rt ...") reached the terminal
    while True:
        try:
            chunk = os.read(controller, 4096)
        except OSError:  # the run closed the terminal
            break
        if not chunk:
            break
        drawn = drawn or b"\rt " in chunk
    os.close(controller)
    if proc.wait() != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit {proc.returncode}")
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as fh:
        timing = json.load(fh)["timing"]
    return {"status_line_drawn": drawn, "compute_p99_us": (timing.get("compute_us") or {}).get("p99"),
            "period_p99_us": timing["period_us"]["p99"], "deadline_misses": timing["deadline_misses"]}


def _median_range(values: list[float]) -> str:
    return f"{statistics.median(values):.0f} ({min(values):.0f}-{max(values):.0f})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds per run")
    parser.add_argument("--out", default=os.path.join("runs", "live-view"), help="directory of the runs")
    args = parser.parse_args()
    results: dict[str, list[dict]] = {"view on": [], "--quiet": []}
    for k in range(args.repeats):
        for setting in results:
            out = os.path.join(args.out, f"{setting.strip('-').replace(' ', '-')}-{k}")
            results[setting].append(one_run(out, args.duration, quiet=setting == "--quiet"))
    print("| setting | TCU compute p99 us | TCU period p99 us | deadline misses |")
    print("|---|---|---|---|")
    for setting, runs in results.items():
        print(f"| {setting} | {_median_range([r['compute_p99_us'] for r in runs])} | "
              f"{_median_range([r['period_p99_us'] for r in runs])} | "
              f"{_median_range([r['deadline_misses'] for r in runs])} |")
    with open(os.path.join(args.out, "live_view.json"), "w", encoding="utf-8") as fh:
        json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
