"""Lockstep: both nodes in one process, each on its own python-can ``virtual`` Bus, on a simulated clock.

Plant and TCU each on their own python-can ``virtual`` Bus on one private channel; every 10 ms the TCU
runs its cycle on the plant's latest frames, then the plant applies the received duty and integrates the
next 10 ms. Deterministic and as fast as the CPU allows.
"""
from __future__ import annotations

import dataclasses
import functools
import os
import uuid

import numpy as np

from hil.core import recorder
from hil.core.bus import open_bus
from hil.core.config import BenchConfig, BusConfig
from hil.core.plant_assembly import build_plant_node
from hil.core.summary import PlantFacts, RunFacts, build_summary, injected_faults
from hil.core.tcu_assembly import build_tcu_node
from tcc_can.codec import Codec
from tcu_emulator.node import SIGNAL_COLUMNS
from tcu_emulator.scheduler import PeriodicScheduler, SimClock, period_statistics_us


class LockstepResult:
    def __init__(self, summary: dict, tcu, plant_node):
        self.summary = summary
        self.tcu = tcu
        self.plant_node = plant_node

    @functools.cached_property
    def signals(self) -> dict[str, np.ndarray]:
        """The run's signals by ``signals.csv`` column name, one value per TCU cycle."""
        rows = np.asarray(self.tcu.rows, dtype=float).reshape(-1, len(SIGNAL_COLUMNS))
        return {name: rows[:, i] for i, name in enumerate(SIGNAL_COLUMNS)}


def run_lockstep(cfg: BenchConfig, scenario, out_dir: str | None, codec: Codec | None = None,
                 duty_schedule=None, model=None, observers=None, plant_bench_frame: bool | None = None,
                 write_files: bool = True) -> LockstepResult:
    """Run ``scenario`` in lockstep; write the run directory when ``out_dir`` is given."""
    codec = codec or Codec.from_dbc()
    channel = f"lockstep-{uuid.uuid4().hex[:12]}"
    bus_cfg = BusConfig(interface="virtual", channel=channel)
    if out_dir and write_files:
        os.makedirs(out_dir, exist_ok=True)
    plant_bus = open_bus(bus_cfg, lockstep=True)
    tcu_bus = open_bus(bus_cfg, lockstep=True)
    writer = None
    try:
        clock = SimClock(0.0)
        plant_node = build_plant_node(cfg, scenario, plant_bus, codec)
        if plant_bench_frame is not None:
            plant_node.params = dataclasses.replace(plant_node.params, publish_bench_frame=plant_bench_frame)
        tcu = build_tcu_node(cfg, scenario, tcu_bus, codec, duty_schedule=duty_schedule,
                             model=model, observers=observers)
        if out_dir and write_files:  # the log is opened only once both nodes stand
            writer = tcu.frame_log = recorder.CanLog(os.path.join(out_dir, recorder.CAN_LOG_FILE))
        period = cfg.tcu.cycle_s
        if abs(cfg.plant_node.period_s - period) > 1e-12:
            raise ValueError("lockstep needs plant_node.period_s == tcu.cycle_s")
        scheduler = PeriodicScheduler(period, clock, t0_s=0.0)
        n_cycles = int(round(scenario.duration_s / period))
        plant_node.publish(0.0)
        interrupted = False
        try:
            for _ in range(n_cycles):
                timing = scheduler.wait_next()
                t = timing.due_s
                tcu.cycle(t, late=timing.missed_before > 0)
                plant_node.tick(t)
                clock.advance(period)
        except KeyboardInterrupt:  # keep what was computed: write the run directory, then report
            interrupted = True
    finally:
        if writer is not None:
            writer.stop()
        plant_bus.shutdown()
        tcu_bus.shutdown()
    task_timing = {"period_us": period_statistics_us(scheduler.periods_us),
                   "deadline_misses": scheduler.deadline_misses, "clock": "simulated"}
    duration_s = round(len(tcu.rows) * period, 6) if interrupted else scenario.duration_s
    result = LockstepResult({}, tcu, plant_node)
    if out_dir and write_files:
        signals_path = os.path.join(out_dir, "signals.csv")
        recorder.write_signals_csv(signals_path, tcu.rows)
        signals = recorder.read_signals_csv(signals_path)  # the figures are the file's, as hil report's
    else:
        signals = result.signals
    facts = RunFacts(scenario=scenario.name, mode="lockstep", bus=f"virtual:{channel}", duration_s=duration_s,
                     timing=task_timing,
                     frames=recorder.frame_statistics(tcu.tx_frames + plant_node.tx_frames,
                                                      [tcu.receiver.stats, plant_node.receiver.stats],
                                                      tcu.saturated_signals + plant_node.saturated_signals),
                     e2e=tcu.e2e_summary(), diagnosis=tcu.monitor.summary() if tcu.monitor is not None else None,
                     faults_injected=injected_faults(plant_node, tcu), interrupted=interrupted,
                     expected_cycles=n_cycles, plant=PlantFacts(ticks=int(round(plant_node.plant.t_s / period))))
    result.summary = build_summary(facts, signals)
    if out_dir and write_files:
        recorder.write_json(os.path.join(out_dir, "summary.json"), result.summary)
    if interrupted:
        raise KeyboardInterrupt
    return result
