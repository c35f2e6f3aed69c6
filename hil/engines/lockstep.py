"""Lockstep: both nodes in one process, each on its own ``can.BusABC``, on a simulated clock.

Plant and TCU each on their own handle of one private channel, the in-process lockstep bus
(``hil.core.bus.LockstepChannel``) or, with ``bus="virtual"``, python-can's ``virtual`` interface (the same
frames in the same order, several times slower); every 10 ms the TCU runs its cycle on the plant's latest
frames, then the plant applies the received duty and integrates the next 10 ms. Deterministic and as fast
as the CPU allows.
"""
from __future__ import annotations

import dataclasses
import os
import time
import uuid

import can
import numpy as np

from hil.core import recorder
from hil.core.bench_control import ControlScript
from hil.core.bus import LockstepChannel, open_bus
from hil.core.config import BenchConfig, BusConfig
from hil.core.cycle_telemetry import CycleTelemetry
from hil.core.faults import check_faults, frames_dropped, injected_faults, with_faults
from hil.core.flood import FloodSender
from hil.core.frame_clock import FrameClock
from hil.core.mf4_export import MF4_FILE, check_log_formats, write_mf4
from hil.core.plant_assembly import build_plant_node
from hil.core.progress import Progress
from hil.core.signal_log import SIGNALS_FILE, CsvSignalSink, SignalStore
from hil.core.summary import PlantFacts, RunFacts, build_summary
from hil.core.tcu_assembly_with_design import build_tcu_node
from tcc_can.codec import Codec
from tcu_emulator.scheduler import PeriodicScheduler, SimClock, period_statistics_us

LOCKSTEP_BUS, VIRTUAL_BUS = "lockstep", "virtual"
LOCKSTEP_BUSES = (LOCKSTEP_BUS, VIRTUAL_BUS)


class LockstepResult:
    """A lockstep run: its ``summary`` (summary.json), the two nodes, and ``signals``: the TCU's log by
    ``signals.csv`` column name, one value per cycle (from the in-memory store when the run wrote no files,
    else read back from the ``signals.csv`` it wrote)."""

    def __init__(self, summary: dict, tcu, plant_node, signals: dict[str, np.ndarray]):
        self.summary = summary
        self.tcu = tcu
        self.plant_node = plant_node
        self.signals = signals


def run_lockstep(cfg: BenchConfig, scenario, out_dir: str | None, codec: Codec | None = None,
                 duty_schedule=None, model=None, estimators=None, plant_bench_frame: bool | None = None,
                 write_files: bool = True, bench_listener: can.Listener | None = None,
                 bus: str = LOCKSTEP_BUS, progress: bool = False,
                 log_formats: tuple[str, ...] = recorder.DEFAULT_LOG_FORMATS) -> LockstepResult:
    """Run ``scenario`` in lockstep; write the run directory when ``out_dir`` is given (``signals.csv`` and
    ``can.blf`` stream as the run goes), else keep the signals in memory (``signal_log.SignalStore``).
    ``bench_listener`` gets every frame the CAN log gets (a bench logger: e.g. the bench-only frames).
    ``bus``: ``"lockstep"`` (the in-process bus) or ``"virtual"`` (python-can's). ``progress``: a progress line
    with ETA on stderr for a run that takes longer than 2 s of wall clock (``hil run --lockstep``).
    ``log_formats``: the CAN logs of the run directory (``recorder.LOG_FORMATS``: ``can.blf``, ``can.asc``,
    ``can.log`` as the run goes; ``can.mf4`` at the end, from can.blf and signals.csv)."""
    if bus not in LOCKSTEP_BUSES:
        raise ValueError(f"lockstep bus {bus!r}: expected one of {', '.join(LOCKSTEP_BUSES)}")
    codec = codec or Codec.from_dbc()
    check_faults(scenario, codec)  # before any bus is opened
    check_log_formats(log_formats)
    channel = f"lockstep-{uuid.uuid4().hex[:12]}"
    if bus == VIRTUAL_BUS:
        bus_cfg = BusConfig(interface="virtual", channel=channel)

        def open_handle() -> can.BusABC:
            return open_bus(bus_cfg, lockstep=True)
    else:
        open_handle = LockstepChannel(channel).open
    run_dir = out_dir if write_files else None
    if run_dir:
        os.makedirs(run_dir, exist_ok=True)
    plant_clock, tcu_clock = FrameClock(), FrameClock()  # frames carry simulated time, from 0
    # the logs flush once a second after the period's work, as in real time: not in the nodes' compute_us
    can_log = recorder.CanLog(recorder.can_log_paths(run_dir, log_formats), defer_flushes=True) if run_dir else None
    csv_sink = CsvSignalSink(os.path.join(run_dir, SIGNALS_FILE), defer_flushes=True) if run_dir else None
    sink = csv_sink if csv_sink is not None else SignalStore()
    plant_bus = with_faults(open_handle(), scenario, codec, plant_clock)
    tcu_bus = open_handle()
    if can_log is not None:
        tcu_bus = recorder.LoggedBus(tcu_bus, can_log)
    if bench_listener is not None:
        tcu_bus = recorder.LoggedBus(tcu_bus, bench_listener)
    tcu_bus = with_faults(tcu_bus, scenario, codec, tcu_clock)
    # a flood is a third client on the channel: it sees the cycle's bench frames, fills what is left of the slot
    flood = FloodSender(open_handle(), scenario.floods, codec.bitrate(), cfg.tcu.cycle_s) \
        if scenario.floods else None
    # scripted BENCH_Control overrides (the scenario's control: list): another client, like a panel
    control = ControlScript(open_handle(), codec, scenario.controls) if scenario.controls else None
    try:
        clock = SimClock(0.0)
        node_params = cfg.plant_node if plant_bench_frame is None else dataclasses.replace(
            cfg.plant_node, publish_bench_frame=plant_bench_frame)
        plant_node = build_plant_node(cfg, scenario, plant_bus, codec, stamp=plant_clock, node_params=node_params)
        tcu = build_tcu_node(cfg, scenario, tcu_bus, codec, sink, stamp=tcu_clock, duty_schedule=duty_schedule,
                             model=model, estimators=estimators)
        period = cfg.tcu.cycle_s
        if abs(cfg.plant_node.period_s - period) > 1e-12:
            raise ValueError("lockstep needs plant_node.period_s == tcu.cycle_s")
        scheduler = PeriodicScheduler(period, clock, t0_s=0.0)
        tcu_compute, plant_compute = CycleTelemetry(period), CycleTelemetry(period)
        n_cycles = int(round(scenario.duration_s / period))
        plant_node.publish(0.0)
        interrupted = False
        # in simulated seconds, a step per second of them: the check costs nothing per 10 ms cycle
        bar = Progress(int(round(scenario.duration_s)), f"lockstep {scenario.name} (simulated s)",
                       quiet=not progress, delay_s=2.0)
        per_second = max(1, int(round(1.0 / period)))
        try:
            for k in range(n_cycles):
                if k % per_second == 0 and k:
                    bar.advance()
                timing = scheduler.wait_next()
                t = timing.due_s
                start_s = time.perf_counter()  # compute time per cycle, wall clock (timing.compute_us)
                tcu.cycle(t, late=timing.missed_before > 0)
                tcu_done_s = time.perf_counter()
                plant_node.tick(t)
                tcu_compute.worked(start_s, tcu_done_s)
                plant_compute.worked(tcu_done_s, time.perf_counter())
                if can_log is not None:
                    can_log.flush_if_due()
                if csv_sink is not None:
                    csv_sink.flush_if_due()
                if flood is not None:
                    flood.slot(t)
                if control is not None:
                    control.slot(t)
                clock.advance(period)
            bar.advance(max(0, bar.total - bar.done))  # the last second
        except KeyboardInterrupt:  # keep what was computed: write the run directory, then report
            interrupted = True
        bar.close()
    finally:
        sink.close()
        if can_log is not None:
            can_log.stop()
        plant_bus.shutdown()
        tcu_bus.shutdown()
        if flood is not None:
            flood.shutdown()
        if control is not None:
            control.shutdown()
    # the figures are the file's when there is one, as hil report's
    signals = sink.signals() if isinstance(sink, SignalStore) else recorder.read_signals_csv(sink.path)
    task_timing = {"period_us": period_statistics_us(scheduler.period_histogram),
                   "deadline_misses": scheduler.deadline_misses, "clock": "simulated",
                   "compute_us": tcu_compute.compute_us()}  # wall-clock µs: not deterministic, unlike the rest
    duration_s = round(tcu.k * period, 6) if interrupted else scenario.duration_s
    facts = RunFacts(scenario=scenario.name, mode="lockstep", bus=f"{bus}:{channel}", duration_s=duration_s,
                     timing=task_timing,
                     frames=recorder.frame_statistics(tcu.tx_frames + plant_node.tx_frames
                                                      - frames_dropped(tcu_bus, plant_bus),
                                                      [tcu.receiver.stats, plant_node.receiver.stats],
                                                      tcu.saturated_signals + plant_node.saturated_signals),
                     e2e=tcu.e2e_summary(), diagnosis=tcu.monitor.summary() if tcu.monitor is not None else None,
                     faults_injected={**injected_faults(plant_bus, tcu_bus),
                                      **(flood.counts() if flood is not None else {})}, interrupted=interrupted,
                     expected_cycles=n_cycles, plant=PlantFacts(ticks=int(round(plant_node.plant.t_s / period)),
                                                       timing={"compute_us": plant_compute.compute_us()}),
                     drive_cycle=scenario.drive_cycle)
    summary = build_summary(facts, signals)
    if run_dir:
        recorder.write_json(os.path.join(run_dir, "summary.json"), summary)
        if recorder.MF4_FORMAT in log_formats:  # frames and signals.csv on the run's time base: both from 0 s
            write_mf4(os.path.join(run_dir, MF4_FILE), os.path.join(run_dir, recorder.CAN_LOG_FILE),
                      os.path.join(run_dir, SIGNALS_FILE), t0_s=0.0)
    if interrupted:
        raise KeyboardInterrupt
    return LockstepResult(summary, tcu, plant_node, signals)
