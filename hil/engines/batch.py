"""Batch engine: many vehicles of the closed loop, each the plant and the TCU node on signals instead of CAN frames.

A vehicle is one run of a scenario, as ``hil.engines.lockstep.run_lockstep`` runs it: the plant node
(``plant_sim.node.PlantNode``, its numba kernels) and the TCU node (``tcu_emulator.node.TcuNode``: its E2E
supervision, plausibility, controller, predictor, observers, Kalman filter, monitor) — the same objects built by
the same assembly, on the same simulated 10 ms clock, in the same order (the TCU's cycle on the plant's newest
values, then the plant's 10 ms on the TCU's command). Only their CAN I/O is replaced
(``hil.engines.signal_codec``): a sender hands over, instead of a frame, the values a receiver would decode from
it (the DBC's range clamp, resolution and rounding, by the arithmetic of the compiled layouts,
``tcc_can.frame_layout``), so every figure of a run equals the lockstep run's (``tests/test_batch_engine.py``).

Modelled: the DBC quantisation and range of every signal a node receives; the receivers' plausibility checks;
the E2E state machines (they see one ``OK`` per message per cycle: NODATA, INIT, VALID at the 4th cycle, as in
lockstep); the TCU's input ages and timeouts; the plant's command timeout; ``PT_TransStatus`` every 100 ms.
Not modelled: frames (no bytes, CRC, alive counter, DLC), E2E check failures (no ``ERROR``, ``REPEATED`` or
``WRONGSEQUENCE``: the state machines never leave VALID but by a plausibility rejection), bus timing and load,
frames of messages no node receives (``TCU_Observer``, ``BENCH_PressureSensor``), the CAN log, ``signals.csv``
and summary files. Scenarios with ``faults``, ``floods`` or ``controls`` are refused (they act on frames):
``--engine lockstep`` runs them.

A process runs its vehicles one after the other (:class:`BatchEngine`: the DBC, the TCU's model files and its
observer designs read once per process and configuration); ``hil.engines.pool.map_runs`` spreads chunks of
vehicles over processes or a dask cluster (:func:`vehicle_chunks`). Deterministic: a vehicle's figures do not
depend on its chunk, worker or machine.
"""
from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence

import numpy as np

from hil.core import recorder, tcu_assembly
from hil.core.config import BenchConfig, ConfigError
from hil.core.design_cache import cached_design_estimators
from hil.core.observer_setup import EstimatorDesigns
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import Scenario
from hil.core.signal_log import SignalStore
from hil.core.summary import PlantFacts, RunFacts, build_summary
from hil.engines.pool import CHUNKS_PER_WORKER_THREAD, chunks_of
from hil.engines.signal_codec import SignalChannel, SignalCodec
from tcc_can.codec import Codec
from tcu_emulator.actuator_model import IdentifiedActuator
from tcu_emulator.oil_temperature_schedule import OilTemperatureSchedule
from tcu_emulator.scheduler import PeriodicScheduler, SimClock, period_statistics_us

BATCH_ENGINE, LOCKSTEP_ENGINE = "batch", "lockstep"
ENGINES = (BATCH_ENGINE, LOCKSTEP_ENGINE)  # hil batch / hil study montecarlo --engine
BATCH_MODE = "batch"  # summary.json-like mode of a batch run


def batch_problem(scenario: Scenario) -> str | None:
    """Why the batch engine cannot run ``scenario`` (it has no frames to fault, flood or control), else None."""
    kinds = [key for key, items in (("faults", scenario.faults), ("floods", scenario.floods),
                                    ("controls", scenario.controls)) if items]
    if kinds:
        return (f"scenario {scenario.name}: {', '.join(kinds)} act on CAN frames, which the batch engine does not "
                "model: run it with --engine lockstep")
    return None


class BatchResult:
    """A vehicle's run: its ``summary`` (summary.json's keys, ``mode`` "batch") and ``signals`` (the TCU's log by
    ``signals.csv`` column name, one value per cycle)."""

    def __init__(self, summary: dict, signals: dict[str, np.ndarray], engine_used: str = "python"):
        self.summary = summary
        self.signals = signals
        self.engine_used = engine_used  # python: the nodes' objects; compiled: hil.engines.fleet's kernel


class BatchEngine:
    """Runs vehicles one after the other in this process: ``run(cfg, scenario) -> BatchResult``. Reads the DBC
    once, each TCU model file once and designs each configuration's observers once (from the design cache)."""

    def __init__(self, codec: Codec | None = None):
        self.codec = codec or Codec.from_dbc()
        self._models: dict[str, tuple[IdentifiedActuator, OilTemperatureSchedule | None]] = {}
        self._designs: dict[tuple, EstimatorDesigns] = {}

    def model_and_schedule(self, cfg: BenchConfig) -> tuple[IdentifiedActuator, OilTemperatureSchedule | None]:
        """The TCU's model file of ``cfg``, read once per engine."""
        path = cfg.actuator_model_file
        if path not in self._models:
            self._models[path] = tcu_assembly.load_tcu_model_and_schedule(cfg)
        return self._models[path]

    def designs(self, cfg, model: IdentifiedActuator | None) -> EstimatorDesigns:
        """The observer designs of ``cfg`` (a ``design`` function for ``build_tcu_node``), made once per engine."""
        # what the designs depend on (hil.core.design_cache.design_key, the model file read once above)
        key = (cfg.actuator_model_file, repr(cfg.tcu), repr(cfg.calibration), repr(cfg.observer), repr(cfg.adaptive))
        if key not in self._designs:
            self._designs[key] = cached_design_estimators(cfg, model)
        return self._designs[key]

    def run(self, cfg: BenchConfig, scenario: Scenario) -> BatchResult:
        """One vehicle: ``scenario`` with ``cfg``, as ``run_lockstep(cfg, scenario, None)`` runs it (no files)."""
        problem = batch_problem(scenario)
        if problem:
            raise ConfigError(problem)
        period = cfg.tcu.cycle_s
        if abs(cfg.plant_node.period_s - period) > 1e-12:
            raise ValueError("the batch engine needs plant_node.period_s == tcu.cycle_s")
        codec, channel, sink = SignalCodec(self.codec), SignalChannel(), SignalStore()
        # no rig transducer: its frame has no receiver here, and it never changes the plant (its own generator);
        # without its per-step lag the plant integrates each 10 ms in one kernel call
        node_params = dataclasses.replace(cfg.plant_node, pressure_sensor=dataclasses.replace(
            cfg.plant_node.pressure_sensor, publish=False))
        plant_node = build_plant_node(cfg, scenario, channel.open(), codec, node_params=node_params)
        model, schedule = self.model_and_schedule(cfg)
        tcu = tcu_assembly.build_tcu_node(cfg, scenario, channel.open(), codec, sink, model=model, schedule=schedule,
                                          design=self.designs)
        clock = SimClock(0.0)
        scheduler = PeriodicScheduler(period, clock, t0_s=0.0)  # the lockstep run's times, to the last bit
        n_cycles = int(round(scenario.duration_s / period))
        plant_node.publish(0.0)
        tcu_cycle, plant_tick, wait_next, advance = tcu.cycle, plant_node.tick, scheduler.wait_next, clock.advance
        for _ in range(n_cycles):
            t = wait_next().due_s
            tcu_cycle(t)
            plant_tick(t)
            advance(period)
        signals = sink.signals()
        facts = RunFacts(scenario=scenario.name, mode=BATCH_MODE, bus="signals (no frames)",
                         duration_s=scenario.duration_s,
                         timing={"period_us": period_statistics_us(scheduler.period_histogram),
                                 "deadline_misses": scheduler.deadline_misses, "clock": "simulated"},
                         frames=recorder.frame_statistics(tcu.tx_frames + plant_node.tx_frames,
                                                          [tcu.receiver.stats, plant_node.receiver.stats],
                                                          tcu.saturated_signals + plant_node.saturated_signals),
                         e2e=tcu.e2e_summary(), diagnosis=tcu.monitor.summary() if tcu.monitor is not None else None,
                         expected_cycles=n_cycles,
                         plant=PlantFacts(ticks=int(round(plant_node.plant.t_s / period))),
                         drive_cycle=scenario.drive_cycle)
        return BatchResult(build_summary(facts, signals), signals)


def vehicle_chunks(jobs: Sequence, max_workers: int | None = None) -> list[list]:
    """``jobs`` in chunks of consecutive vehicles for ``map_runs``: a few per worker (balance; one for a single
    worker), each run by one :class:`BatchEngine` (its set-up, ~0.1 s, paid once per chunk)."""
    workers = max(1, max_workers or os.cpu_count() or 1)
    return chunks_of(jobs, 1 if workers == 1 else workers * CHUNKS_PER_WORKER_THREAD)
