"""The README's "Reliability" flood row: configs/reliability/flood.yaml (100 % bus load from foreign IDs 3-6 s of
a 10 s run) beside configs/reliability/flood-clean.yaml (the same without the flood), each a few times in real
time over ``hil run --bus remote``.

    .venv/bin/python tools/flood_figures.py [--repeats 3] [--out runs/flood]

Per run, from summary.json: the TCU's deadline misses, period p99 (us), frames rejected, fail-safe entries,
the flood frames sent; and from the TCU's can.blf (received frames before each of its command frames): the
cycles without a new PT_Speeds frame, and the last flood frame after the window's end (in TCU cycles).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

import can

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPEEDS_ID, COMMAND_ID, FLOOD_FROM_ID = 0x100, 0x200, 0x700
FLOOD_TO_S, CYCLE_S = 6.0, 0.01


def _log_figures(run_dir: str) -> tuple[int, float | None]:
    with open(os.path.join(run_dir, "tcu.started"), encoding="utf-8") as fh:
        t0 = json.load(fh)["wall_clock_s"]
    cycles, foreign, speeds = [], 0, 0
    for msg in can.BLFReader(os.path.join(run_dir, "can.blf")):
        if msg.arbitration_id == COMMAND_ID:
            cycles.append((msg.timestamp - t0, foreign, speeds))
            foreign, speeds = 0, 0
        elif msg.arbitration_id >= FLOOD_FROM_ID:
            foreign += 1
        elif msg.arbitration_id == SPEEDS_ID:
            speeds += 1
    without_speeds = sum(1 for t, _, n in cycles[1:] if n == 0)
    last_foreign = max((t for t, n, _ in cycles if n), default=None)
    return without_speeds, None if last_foreign is None else (last_foreign - FLOOD_TO_S) / CYCLE_S


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(PROJECT, "runs", "flood"))
    args = parser.parse_args()
    rows = {}
    for name in ("flood-clean", "flood"):
        rows[name] = []
        for i in range(args.repeats):
            run_dir = os.path.join(args.out, f"{name}-{i}")
            proc = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--scenario",
                                   os.path.join(PROJECT, "configs", "reliability", f"{name}.yaml"), "--out", run_dir],
                                  cwd=PROJECT, capture_output=True, text=True)
            with open(os.path.join(run_dir, "summary.json"), encoding="utf-8") as fh:
                s = json.load(fh)
            without_speeds, last_foreign_cycles = _log_figures(run_dir)
            row = {"exit": proc.returncode, "misses": s["timing"]["deadline_misses"],
                   "p99_us": s["timing"]["period_us"]["p99"], "rejected": s["frames"]["rejected"],
                   "failsafe": s["e2e"]["failsafe_entries"], "flood": s["faults_injected"].get("FLOOD:flood", 0),
                   "cycles_without_speeds": without_speeds, "last_flood_frame_cycles_after": last_foreign_cycles,
                   "warnings": s["warnings"]}
            rows[name].append(row)
            print(name, i, json.dumps(row))
    for name, runs in rows.items():
        print(f"{name}: misses p50 {statistics.median(r['misses'] for r in runs)} "
              f"(max {max(r['misses'] for r in runs)}), p99 {statistics.median(r['p99_us'] for r in runs):.0f} us "
              f"(max {max(r['p99_us'] for r in runs):.0f}), rejected {max(r['rejected'] for r in runs)}, "
              f"fail-safe {max(r['failsafe'] for r in runs)}, flood frames {min(r['flood'] for r in runs)}-"
              f"{max(r['flood'] for r in runs)}, cycles without PT_Speeds "
              f"{statistics.median(r['cycles_without_speeds'] for r in runs)}")


if __name__ == "__main__":
    main()
