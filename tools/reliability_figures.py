"""The README's "Reliability" figures: each kill scenario of configs/reliability/ run a few times in real time.

    .venv/bin/python tools/reliability_figures.py [--repeats 5] [--out runs/reliability]

For each run (``hil run --bus remote --scenario configs/reliability/kill-NODE.yaml``, SIGKILL at the fault's
``at_s``): the exit code and the failure summary.json names; for a killed plant, how many TCU cycles passed
without a plant frame until the TCU's fail-safe (E2E INVALID, duty 0), counted on the TCU's own command frames
in can.blf (one per cycle, row k of signals.csv; in log order a cycle's received frames precede its command),
and the time from the plant's last frame to the fail-safe command; for every run the TCU's last cycle after
the kill, and what the records lost: signals.csv rows and can.blf command frames against the cycles the TCU
ran (``tcu.json``; for a killed TCU, the commands the plant received from it, ``plant.json``).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

import can
import numpy as np

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, PROJECT)

from hil.core.recorder import read_signals_csv  # noqa: E402
from hil.core.scenario import load_scenario  # noqa: E402
from tcc_can.codec import Codec  # noqa: E402

INVALID = 3  # E2E state in signals.csv


def _json(path: str) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except OSError:
        return {}


def measure(out: str, kill_at_s: float) -> dict:
    """The figures of one run directory whose scenario killed a process at ``kill_at_s``."""
    codec = Codec.from_dbc()
    command_id, speeds_id = codec.spec("TCU_TccCommand").frame_id, codec.spec("PT_Speeds").frame_id
    summary = _json(os.path.join(out, "summary.json"))
    signals = read_signals_csv(os.path.join(out, "signals.csv"))
    frames = list(can.BLFReader(os.path.join(out, "can.blf")))
    commands = [m.timestamp for m in frames if m.arbitration_id == command_id]
    failure = summary.get("failure") or {}
    figures: dict = {"status": summary.get("status"), "node": failure.get("node"), "reason": failure.get("reason"),
                     "rows": int(signals["t_s"].size), "blf_commands": len(commands),
                     "tcu_last_cycle_after_kill_ms": round((float(signals["t_s"][-1]) - kill_at_s) * 1e3, 1)}
    plant, tcu = _json(os.path.join(out, "plant.json")), _json(os.path.join(out, "tcu.json"))
    ran = tcu.get("cycles") if tcu else plant.get("receive", {}).get("accepted")  # what the TCU really did
    if ran is not None:
        figures["rows_lost"] = ran - figures["rows"]
        figures["blf_commands_lost"] = ran - len(commands)
    invalid = np.flatnonzero(signals["e2e_speeds_state"] == INVALID)
    speeds = [i for i, m in enumerate(frames) if m.arbitration_id == speeds_id]
    if failure.get("node") == "plant" and speeds and invalid.size and len(commands) == figures["rows"]:
        receiving = sum(m.arbitration_id == command_id for m in frames[:speeds[-1]])  # the cycle with the last frame
        figures["failsafe_after_cycles"] = int(invalid[0]) - receiving
        figures["failsafe_after_ms"] = round((commands[invalid[0]] - frames[speeds[-1]].timestamp) * 1e3, 1)
        figures["duty_at_failsafe_pct"] = float(signals["duty_pct"][invalid[0]])
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default=os.path.join("runs", "reliability"))
    args = parser.parse_args()
    table = {}
    for node in ("plant", "tcu", "server"):
        path = os.path.join(PROJECT, "configs", "reliability", f"kill-{node}.yaml")
        kill_at_s = load_scenario(path).node_faults[0].at_s
        rows = []
        for i in range(args.repeats):
            out = os.path.join(args.out, f"kill-{node}-{i}")
            proc = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--scenario", path,
                                   "--out", out], cwd=PROJECT, capture_output=True, text=True)
            figures = {"exit": proc.returncode, **measure(out, kill_at_s)}
            print(node, i, json.dumps(figures), flush=True)
            rows.append(figures)
        table[node] = rows
    print(f"\nmedian (min-max) over {args.repeats} runs:")
    for node, rows in table.items():
        for key in rows[0]:
            values = [r[key] for r in rows if isinstance(r.get(key), (int, float)) and key != "exit"]
            if values:
                print(f"  {node:6} {key:30} {statistics.median(values):8.1f} ({min(values):g} to {max(values):g})")
        print(f"  {node:6} exit codes {sorted({r['exit'] for r in rows})}, failed nodes {sorted({r['node'] for r in rows})}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
