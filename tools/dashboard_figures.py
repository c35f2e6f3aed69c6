"""The README's dashboard figure: does watching a run in the browser change the TCU's timing?

    .venv/bin/python tools/dashboard_figures.py [--repeats 3] [--duration 15] [--out runs/dashboard-figures]

Runs ``hil run --bus remote --quiet --duration D`` without and with ``--dashboard`` (then with headless
Chromium on the page, polling as a user's browser does), interleaved so the machine's load falls on both alike,
and prints per setting the median (and range) of the TCU's compute time p99, its period p99, its deadline
misses and the fail-safe entries (summary.json), and with the page the samples it received per second of run.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import threading
import time

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def one_run(out: str, duration_s: float, dashboard: bool, chromium: str) -> dict:
    cmd = [sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--quiet", "--duration", f"{duration_s}",
           "--out", out] + (["--dashboard"] if dashboard else [])
    proc = subprocess.Popen(cmd, cwd=PROJECT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    page_samples = None
    if dashboard:
        from playwright.sync_api import sync_playwright  # only this setting needs the browser

        found = threading.Event()
        url: list[str] = []

        def reader():
            assert proc.stdout is not None
            for line in proc.stdout:
                if line.startswith("dashboard: "):
                    url.append(line.split(" ", 1)[1].strip())
                    found.set()

        threading.Thread(target=reader, daemon=True).start()
        if not found.wait(120):
            proc.kill()
            raise SystemExit("no dashboard URL")
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url[0])
            while proc.poll() is None:
                try:
                    page_samples = page.evaluate("window.__samples")
                except Exception:  # the page went with the server at the run's end
                    break
                time.sleep(0.5)
            browser.close()
    else:
        assert proc.stdout is not None
        proc.stdout.read()
    proc.wait(timeout=180)
    with open(os.path.join(out, "summary.json"), encoding="utf-8") as fh:
        summary = json.load(fh)
    timing = summary["timing"]
    return {"compute_p99_us": (timing.get("compute_us") or {}).get("p99"), "period_p99_us": timing["period_us"]["p99"],
            "deadline_misses": timing["deadline_misses"], "failsafe_entries": summary["e2e"]["failsafe_entries"],
            "page_samples_per_s": None if page_samples is None else page_samples / duration_s}


def _median_range(values: list[float]) -> str:
    return f"{statistics.median(values):.0f} ({min(values):.0f}-{max(values):.0f})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting")
    parser.add_argument("--duration", type=float, default=15.0, help="seconds per run")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--out", default=os.path.join("runs", "dashboard-figures"), help="directory of the runs")
    args = parser.parse_args()
    results: dict[str, list[dict]] = {"--quiet": [], "--quiet --dashboard + Chromium": []}
    for k in range(args.repeats):
        for setting in results:
            out = os.path.join(args.out, f"{'dashboard' if 'dashboard' in setting else 'quiet'}-{k}")
            results[setting].append(one_run(out, args.duration, "dashboard" in setting, args.chromium))
    print("| setting | TCU compute p99 us | TCU period p99 us | deadline misses | fail-safe entries | page samples/s |")
    print("|---|---|---|---|---|---|")
    for setting, runs in results.items():
        page = [r["page_samples_per_s"] for r in runs if r["page_samples_per_s"] is not None]
        print(f"| {setting} | {_median_range([r['compute_p99_us'] for r in runs])} | "
              f"{_median_range([r['period_p99_us'] for r in runs])} | "
              f"{_median_range([r['deadline_misses'] for r in runs])} | "
              f"{_median_range([r['failsafe_entries'] for r in runs])} | {_median_range(page) if page else '-'} |")
    with open(os.path.join(args.out, "dashboard.json"), "w", encoding="utf-8") as fh:
        json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
