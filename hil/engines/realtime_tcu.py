"""``hil tcu``: the TCU node's 100 Hz task in real time on any bus."""
from __future__ import annotations

import os
import time

import can

from hil.core import recorder
from hil.core.bus import open_bus
from hil.core.cycle_telemetry import CycleTelemetry
from hil.core.faults import check_faults, frames_dropped, injected_faults, with_faults
from hil.core.frame_clock import FrameClock
from hil.core.mf4_export import MF4_FILE, check_log_formats, write_mf4
from hil.core.parent_watch import die_with_parent
from hil.core.signal_log import SIGNALS_FILE, CsvSignalSink
from hil.core.summary import error_summary
from hil.core.tcu_assembly import build_tcu_node
from hil.core.tcu_config import BusConfig, TcuSideConfig
from hil.engines.stop import StopRequest
from tcc_can.codec import Codec
from tcu_emulator.duration_histogram import DurationHistogramUs
from tcu_emulator.scheduler import PeriodicScheduler, RealClock, period_statistics_us

TCU_RESULT_FILE = "tcu.json"
TCU_STARTED_FILE = "tcu.started"  # {"wall_clock_s": time of cycle 0}: where t = 0 s of the run is


def run_tcu_realtime(cfg: TcuSideConfig, scenario, bus_cfg: BusConfig, duration_s: float, out_dir: str,
                     observer_design_file: str | None = None,
                     log_formats: tuple[str, ...] = recorder.DEFAULT_LOG_FORMATS) -> dict:
    """``hil tcu``: the 100 Hz task in real time for ``duration_s``; writes signals.csv, can.blf, tcu.json.

    ``log_formats``: its CAN logs (``recorder.LOG_FORMATS``): ``can.blf``, ``can.asc``, ``can.log`` as it runs,
    ``can.mf4`` at the end (from can.blf and signals.csv, on the time base of tcu.started).

    ``timing``: the scheduler's ``period_us`` and ``deadline_misses``, and ``compute_us`` (each cycle's execution
    time, from its start to the end of its work: CAN in, the TCU, CAN out, the logs' rows; the logs'
    once-a-second flush runs after it, in the slot's idle time: ``log_flush_us``) and ``period_deviation_us``
    (|period - cycle_s|), all {p50, p99, max} in µs (``hil.core.cycle_telemetry``).

    Both logs reach the disk at least once a second, so a killed TCU keeps all but its last second; a bus
    error (e.g. the python-can-remote server gone) stops the task cleanly with the files written, then
    raises one line. Started by ``hil run``, it stops (SIGTERM) when that parent dies.
    """
    die_with_parent()
    codec = Codec.from_dbc()
    check_faults(scenario, codec, node_faults_allowed=True)  # before the bus is opened; hil run kills nodes
    check_log_formats(log_formats)
    os.makedirs(out_dir, exist_ok=True)
    frame_clock = FrameClock(wall_clock=True)  # frames carry the wall-clock time they are sent at
    # both logs reach the disk at least once a second, flushed after a cycle's work (not in its compute time)
    can_log = recorder.CanLog(recorder.can_log_paths(out_dir, log_formats), defer_flushes=True)
    sink = CsvSignalSink(os.path.join(out_dir, SIGNALS_FILE), defer_flushes=True)
    bus = with_faults(recorder.LoggedBus(open_bus(bus_cfg), can_log), scenario, codec, frame_clock)
    try:
        node = build_tcu_node(cfg, scenario, bus, codec, sink, stamp=frame_clock,
                              observer_design_file=observer_design_file)
    except BaseException:
        bus.shutdown()
        raise
    clock = RealClock()
    period = cfg.tcu.cycle_s
    scheduler = PeriodicScheduler(period, clock)
    telemetry = CycleTelemetry(period)  # compute time per cycle (TET) and |period deviation|
    log_flush = DurationHistogramUs()  # the logs' flushes after the cycles that made one due (µs)
    n_cycles = int(round(duration_s / period))
    t0 = None
    t0_wall_s = None  # the wall-clock time of cycle 0 (tcu.started): where the frames' t = 0 s is
    failure = None
    stop = StopRequest()
    try:
        while scheduler.index < n_cycles and not stop.requested:
            timing = scheduler.wait_next()
            telemetry.started(timing.start_s)
            if t0 is None:
                t0 = timing.due_s
                t0_wall_s = time.time()
                recorder.write_json(os.path.join(out_dir, TCU_STARTED_FILE), {"wall_clock_s": t0_wall_s})
            node.cycle(timing.due_s - t0, late=timing.missed_before > 0)
            worked_s = clock.now()
            telemetry.worked(timing.start_s, worked_s)
            if can_log.flush_if_due() | sink.flush_if_due():  # both, in the slot's idle time
                log_flush.add((clock.now() - worked_s) * 1e6)
    except (can.CanError, OSError) as exc:  # the bus went away: keep what was recorded, then report
        failure = f"bus failed after {node.k} cycles: {exc}"
    finally:
        stop.ignore()  # a second signal must not cut the files short
        sink.close()
        can_log.stop()
        try:
            bus.shutdown()
        except (can.CanError, OSError):
            pass
    try:  # the results written, the handlers the node found go back
        stats = node.receiver.stats
        result = {"cycles": node.k, "tx": node.tx_frames - frames_dropped(bus), "saturated": node.saturated_signals,
                  "e2e": node.e2e_summary(), "faults_injected": injected_faults(bus),
                  "diagnosis": node.monitor.summary() if node.monitor is not None else None,
                  "receive": {"accepted": stats.accepted, "lost": stats.lost,
                              "rejected_by_reason": dict(stats.rejected_by_reason),
                              "ignored_by_reason": dict(stats.ignored_by_reason)},
                  "timing": {"period_us": period_statistics_us(scheduler.period_histogram),
                             "deadline_misses": scheduler.deadline_misses, "clock": "monotonic",
                             "compute_us": telemetry.compute_us(), "period_deviation_us": telemetry.period_deviation_us(),
                             "log_flush_us": log_flush.statistics()},
                  # the figures of what signals.csv holds (hil run's summary.json recomputes the same from it)
                  "errors": error_summary(recorder.read_signals_csv(sink.path)),
                  "can_log": can_log.order_statistics(),  # frames the log put back in time order (recorder.CanLog)
                  "failure": failure}
        recorder.write_json(os.path.join(out_dir, TCU_RESULT_FILE), result)
        if recorder.MF4_FORMAT in log_formats and os.path.exists(os.path.join(out_dir, recorder.CAN_LOG_FILE)):
            write_mf4(os.path.join(out_dir, MF4_FILE), os.path.join(out_dir, recorder.CAN_LOG_FILE),
                      os.path.join(out_dir, SIGNALS_FILE), t0_s=t0_wall_s)
        if failure:
            raise RuntimeError(f"{failure} (signals.csv and can.blf in {out_dir} hold what was recorded)")
        return result
    finally:
        stop.restore()
