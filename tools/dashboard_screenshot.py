"""The README's dashboard screenshot: a real-time run watched (and steered) in headless Chromium.

    .venv/bin/python tools/dashboard_screenshot.py [--scenario slip-steps] [--duration 16] [--at 15]
        [--set target_slip_rpm=90@6] [--out docs/dashboard.png]

Runs ``hil run --bus remote --dashboard --scenario S --duration D``, opens the printed URL in Chromium
(Playwright, /usr/bin/chromium), optionally types values into the page's controls at given run times
(``--set FIELD=VALUE@T``, repeatable; ``--set release@T`` presses "release all"), and saves a screenshot
at run time ``--at`` s. Prints the samples the page had then and the run's summary lines.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import threading
import time

from playwright.sync_api import sync_playwright

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_set(text: str) -> tuple[float, str, str | None]:
    """``FIELD=VALUE@T`` -> (T, FIELD, VALUE); ``release@T`` -> (T, 'release', None)."""
    what, at = text.rsplit("@", 1)
    if what == "release":
        return float(at), "release", None
    field, value = what.split("=", 1)
    return float(at), field, value


def run_time_s(page) -> float:
    """The run time the page shows (its status line ``t 12.3/16 s``), or 0 before the first sample."""
    match = re.match(r"t ([0-9.]+)", page.locator("#status").inner_text())
    return float(match.group(1)) if match else 0.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="slip-steps")
    parser.add_argument("--duration", type=float, default=16.0, help="run length, s")
    parser.add_argument("--at", type=float, default=15.0, help="run time of the screenshot, s")
    parser.add_argument("--set", action="append", default=[], type=parse_set, metavar="FIELD=VALUE@T")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--out", default=os.path.join("docs", "dashboard.png"))
    parser.add_argument("--run-dir", default=os.path.join("runs", "dashboard-screenshot"))
    args = parser.parse_args()
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--dashboard", "--quiet",
                             "--scenario", args.scenario, "--duration", f"{args.duration}", "--out", args.run_dir],
                            cwd=PROJECT, stdout=subprocess.PIPE, text=True)
    lines: list[str] = []
    url_found = threading.Event()

    def reader():
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("dashboard: "):
                url_found.set()

    threading.Thread(target=reader, daemon=True).start()
    if not url_found.wait(120):
        proc.kill()
        raise SystemExit("no dashboard URL:\n" + "".join(lines))
    url = next(line for line in lines if line.startswith("dashboard: ")).split(" ", 1)[1].strip()
    pending = sorted(args.set)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=args.chromium)
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.goto(url)
        page.wait_for_function("window.__samples > 0", timeout=60_000)
        while run_time_s(page) < args.at:
            if pending and run_time_s(page) >= pending[0][0]:
                _, field, value = pending.pop(0)
                if field == "release":
                    page.click("#release")
                else:
                    page.fill(f"#ctl-{field}", value)
                    page.click(f"button[data-set='{field}']")
            time.sleep(0.05)
        time.sleep(0.3)  # the next poll drawn
        page.screenshot(path=os.path.join(PROJECT, args.out))
        print(f"screenshot {args.out} at t {run_time_s(page):.1f} s, {page.evaluate('window.__samples')} samples, "
              f"page: {page.locator('#status').inner_text()!r}, overrides: {page.locator('#overrides').inner_text()!r}")
        browser.close()
    proc.wait(timeout=180)
    print("".join(line for line in lines if not line.startswith(("bus:", "dashboard:"))), end="")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
