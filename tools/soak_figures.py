"""The README's long-run figure: a real-time soak over ``--bus remote``, RSS of every process sampled from /proc.

    .venv/bin/python tools/soak_figures.py [--duration 3600] [--every 30] [--out runs/soak]

Runs ``hil run --bus remote --duration D --out OUT`` and samples VmRSS (MB) of the run's processes (plant,
TCU, bus server, found as the children of ``hil run`` by their command line) every ``--every`` seconds into
``OUT/rss.csv``. At the end it writes ``OUT/soak.json``: per process the RSS at 60 s (after start-up), at
the end, the growth between them (MB) and the slope over the second half of the run (kB/s, least squares);
and from summary.json the status, deadline misses and period p99 of both nodes, rejects, fail-safe entries
and warnings. Not a test (an hour of wall clock); the README quotes its output.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROLES = (("plant", ("hil.cli", "plant")), ("tcu", ("hil.cli", "tcu")), ("server", ("remote",)))


def _children(pid: int) -> list[int]:
    kids: list[int] = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/children", encoding="ascii") as fh:
                kids += [int(k) for k in fh.read().split()]
        except OSError:
            pass
    return kids


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _roles(parent: int) -> dict[str, int]:
    found: dict[str, int] = {}
    for pid in _children(parent):
        cmd = _cmdline(pid)
        for role, words in ROLES:
            if role not in found and all(w in cmd for w in words):
                found[role] = pid
                break
    return found


def _fit_kb_per_s(times_s: list[float], rss_mb: list[float]) -> float | None:
    if len(times_s) < 3:
        return None
    slope_mb_per_s = np.polyfit(np.asarray(times_s), np.asarray(rss_mb), 1)[0]
    return round(float(slope_mb_per_s) * 1024.0, 3)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3600.0, help="run length, s")
    parser.add_argument("--every", type=float, default=30.0, help="RSS sampling interval, s")
    parser.add_argument("--out", default=os.path.join("runs", "soak"), help="run directory")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    cmd = [sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", f"{args.duration}",
           "--out", args.out]
    run = subprocess.Popen(cmd, cwd=PROJECT)
    samples: dict[str, list[tuple[float, float]]] = {role: [] for role, _ in ROLES}
    t0 = time.monotonic()
    with open(os.path.join(args.out, "rss.csv"), "w", encoding="utf-8") as csv:
        csv.write("t_s,role,rss_mb\n")
        while run.poll() is None:
            t_s = time.monotonic() - t0
            for role, pid in _roles(run.pid).items():
                rss = _rss_mb(pid)
                if rss is not None:
                    samples[role].append((t_s, rss))
                    csv.write(f"{t_s:.1f},{role},{rss:.3f}\n")
            csv.flush()
            time.sleep(args.every)
    with open(os.path.join(args.out, "summary.json"), encoding="utf-8") as fh:
        summary = json.load(fh)
    figures: dict = {"command": " ".join(["hil", *cmd[3:]]), "exit_code": run.returncode,
                     "status": summary.get("status"), "warnings": summary.get("warnings"),
                     "tcu_timing": summary.get("timing"), "plant_timing": (summary.get("plant") or {}).get("timing"),
                     "frames": summary.get("frames"), "e2e": summary.get("e2e"), "rss": {}}
    for role, series in samples.items():
        settled = [(t, r) for t, r in series if t >= 60.0]
        if not settled:
            continue
        half = [(t, r) for t, r in settled if t >= settled[-1][0] / 2.0]
        figures["rss"][role] = {"at_60s_mb": round(settled[0][1], 2), "end_mb": round(settled[-1][1], 2),
                                "growth_mb": round(settled[-1][1] - settled[0][1], 2),
                                "second_half_slope_kb_per_s": _fit_kb_per_s([t for t, _ in half],
                                                                            [r for _, r in half]),
                                "samples": len(series)}
    with open(os.path.join(args.out, "soak.json"), "w", encoding="utf-8") as fh:
        json.dump(figures, fh, indent=2)
    print(json.dumps(figures["rss"], indent=2))
    return run.returncode


if __name__ == "__main__":
    raise SystemExit(main())
