"""The real-time figures of ``hil bench``: the bare-loop floor, then the bench's own real-time run right after it.

The floor is the least a 100 Hz loop on this machine can do: an absolute-deadline loop that sleeps
(``time.sleep``) to the next 10 ms slot and does nothing else. Right after it, ``hil run --bus remote`` runs
plant and TCU as two OS processes over python-can-remote on loopback, as every real-time run on a machine
without kernel CAN does (python-can ``virtual`` is in-process only: two processes cannot share it; ``hil run``
refuses it). From that run's ``summary.json``: the TCU's |period deviation|, its deadline misses, the TCU's and
the plant's compute time per cycle (``hil.core.cycle_telemetry``), and the start-up: seconds from launching
``hil run`` to the TCU's first cycle, which sends the first TCC command frame (``tcu.started``, stamped in
that cycle just before the frame goes out). |period deviation| = |start-to-start period - 10 ms|, the same
definition for both loops; quantiles nearest-rank to 1 µs (``DurationHistogramUs``).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from hil.core.cycle_telemetry import CycleTelemetry

PERIOD_S = 0.010
RT_SCENARIO = "slip-steps"
HISTOGRAM_RESOLUTION_US = 1.0  # the ratio's floor never counts as less than this (a p99 below 1 µs rounds to 0)


def bare_loop_floor(duration_s: float, period_s: float = PERIOD_S) -> dict:
    """An absolute-deadline loop of ``period_s`` for ``duration_s``: sleep to the next slot, nothing else.
    A slot started a period or more late is a deadline miss (skipped, as ``PeriodicScheduler`` does)."""
    telemetry = CycleTelemetry(period_s)
    n_cycles = int(round(duration_s / period_s))
    cycles = misses = 0
    due_s = time.monotonic()
    while cycles + misses < n_cycles:
        delay_s = due_s - time.monotonic()
        if delay_s > 0:
            time.sleep(delay_s)
        start_s = time.monotonic()
        telemetry.started(start_s)
        late = max(0, int((start_s - due_s) // period_s))
        misses += late
        due_s += (late + 1) * period_s
        cycles += 1
    return {"cycles": cycles, "deadline_misses": misses, "deadline_miss_ratio": misses / max(1, cycles + misses),
            "period_dev_us": telemetry.period_deviation_us()}


def realtime_run(duration_s: float, out_dir: str, config_path: str | None = None) -> dict:
    """``hil run --bus remote`` for ``duration_s`` in ``out_dir``: the TCU's timing, both nodes' compute time per
    cycle and the start-up. RuntimeError (one line) if the run failed."""
    cmd = [sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--scenario", RT_SCENARIO,
           "--duration", f"{duration_s:g}", "--out", out_dir] + (["--config", config_path] if config_path else [])
    launched_s = time.time()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=duration_s + 180.0)
    try:
        with open(os.path.join(out_dir, "summary.json"), encoding="utf-8") as fh:
            summary = json.load(fh)
        with open(os.path.join(out_dir, "tcu.started"), encoding="utf-8") as fh:
            first_cycle_s = json.load(fh)["wall_clock_s"]
    except (OSError, ValueError, KeyError):
        raise RuntimeError(f"the real-time run wrote no results (exit {proc.returncode}): "
                           f"{(proc.stderr.strip().splitlines() or ['no output'])[-1]}") from None
    if summary["status"] != "ok":
        raise RuntimeError(f"the real-time run {summary['status']}: {summary.get('failure')}")
    timing, plant = summary["timing"], summary["plant"]["timing"]
    cycles, misses = summary["cycles"], timing["deadline_misses"]
    return {"bus": "remote (python-can-remote on 127.0.0.1)", "scenario": RT_SCENARIO, "duration_s": duration_s,
            "cycles": cycles, "deadline_misses": misses, "deadline_miss_ratio": misses / max(1, cycles + misses),
            "period_dev_us": timing["period_deviation_us"], "period_us": timing["period_us"],
            "tcu_compute_us": timing["compute_us"], "plant_compute_us": plant["compute_us"],
            "plant_period_dev_us": plant["period_deviation_us"], "plant_deadline_misses": plant["deadline_misses"],
            "startup_to_first_frame_s": first_cycle_s - launched_s}


def floor_and_realtime(duration_s: float, out_dir: str, config_path: str | None = None) -> dict:
    """The floor, then the real-time run right after it; the ratio of their |period deviation| p99."""
    floor = bare_loop_floor(duration_s)
    rt = realtime_run(duration_s, out_dir, config_path)
    ratio = rt["period_dev_us"]["p99"] / max(floor["period_dev_us"]["p99"], HISTOGRAM_RESOLUTION_US)
    return {"floor": floor, "realtime": rt, "rt_to_floor_p99_ratio": ratio}
