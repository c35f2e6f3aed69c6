"""The README's idle-gap figure: how much slower is the same TCU cycle when it runs once every 10 ms of wall clock?

    .venv/bin/python tools/idle_gap_figures.py [--repeats 3] [--cycles 1000] [--gap-ms 9.5]

Builds the plant and the TCU node of ``slip-steps`` on the in-process lockstep bus with the assembly ``hil run
--lockstep`` uses (without its CAN log and fault wrappers), and times each TCU cycle (``TcuNode.cycle``: its
frames in, the TCU, its frames out, its ``signals.csv`` row; the file's once-a-second flush after the timed
part, as in every engine; ``time.perf_counter``) back to back, and with a real sleep of ``--gap-ms`` after each
period, as a 100 Hz task sleeps between its cycles. Interleaved (back to back, with gap, ...), so the machine's
load falls on both alike; prints the median over the repeats of each setting's p50 and p99 (µs). The work
is the same in both: what differs is what sleeping costs the next cycle (caches, the CPU's wake-up).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

import numpy as np

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, PROJECT)

from hil.core.bus import LockstepChannel  # noqa: E402
from hil.core.config import load_bench_config  # noqa: E402
from hil.core.frame_clock import FrameClock  # noqa: E402
from hil.core.plant_assembly import build_plant_node  # noqa: E402
from hil.core.scenario import load_scenario  # noqa: E402
from hil.core.signal_log import SIGNALS_FILE, CsvSignalSink  # noqa: E402
from hil.core.tcu_assembly_with_design import build_tcu_node  # noqa: E402
from tcc_can.codec import Codec  # noqa: E402


def tcu_cycle_us(cycles: int, gap_s: float, out_dir: str) -> np.ndarray:
    """The TCU's cycle time (µs) of ``cycles`` lockstep periods, each followed by a sleep of ``gap_s``."""
    cfg, scenario, codec = load_bench_config(), load_scenario("slip-steps"), Codec.from_dbc()
    channel = LockstepChannel(f"idle-gap-{os.getpid()}")
    plant_bus, tcu_bus = channel.open(), channel.open()
    sink = CsvSignalSink(os.path.join(out_dir, SIGNALS_FILE), defer_flushes=True)
    plant = build_plant_node(cfg, scenario, plant_bus, codec, stamp=FrameClock())
    tcu = build_tcu_node(cfg, scenario, tcu_bus, codec, sink, stamp=FrameClock())
    period = cfg.tcu.cycle_s
    times = np.empty(cycles)
    try:
        plant.publish(0.0)
        for k in range(cycles):
            t = k * period
            start = time.perf_counter()
            tcu.cycle(t)
            times[k] = (time.perf_counter() - start) * 1e6
            sink.flush_if_due()
            plant.tick(t)
            if gap_s:
                time.sleep(gap_s)
    finally:
        sink.close()
        plant_bus.shutdown()
        tcu_bus.shutdown()
    return times[100:]  # the first second: start-up transients of caches and the loop


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting")
    parser.add_argument("--cycles", type=int, default=1000, help="TCU cycles per run (the first 100 not counted)")
    parser.add_argument("--gap-ms", type=float, default=9.5, help="the sleep after each period, ms")
    args = parser.parse_args()
    settings = {"back to back": 0.0, f"{args.gap_ms:g} ms sleep after each": args.gap_ms / 1e3}
    figures: dict[str, list[tuple[float, float]]] = {name: [] for name in settings}
    with tempfile.TemporaryDirectory() as out_dir:
        for _ in range(args.repeats):
            for name, gap_s in settings.items():
                us = tcu_cycle_us(args.cycles, gap_s, out_dir)
                figures[name].append((float(np.percentile(us, 50)), float(np.percentile(us, 99))))
    for name, runs in figures.items():
        p50 = statistics.median(r[0] for r in runs)
        p99 = statistics.median(r[1] for r in runs)
        print(f"{name:28s} TCU cycle p50 {p50:6.0f} us  p99 {p99:6.0f} us  ({len(runs)} runs)")
    base = statistics.median(r[0] for r in figures["back to back"])
    for name, runs in list(figures.items())[1:]:
        print(f"p50 ratio, {name} / back to back: {statistics.median(r[0] for r in runs) / base:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
