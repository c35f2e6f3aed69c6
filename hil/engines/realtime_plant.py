"""``hil plant``: the plant node in real time on any bus."""
from __future__ import annotations

import os

import can

from hil.core import recorder
from hil.core.bus import open_bus
from hil.core.config import BenchConfig, BusConfig
from hil.core.cycle_telemetry import CycleTelemetry
from hil.core.faults import check_faults, frames_dropped, injected_faults, with_faults
from hil.core.frame_clock import FrameClock
from hil.core.mf4_export import MF4_FILE, check_log_formats, write_mf4
from hil.core.parent_watch import die_with_parent
from hil.core.plant_assembly import build_plant_node
from hil.engines.stop import StopRequest
from tcc_can.codec import Codec
from tcu_emulator.scheduler import PeriodicScheduler, RealClock, period_statistics_us

PLANT_RESULT_FILE = "plant.json"
PLANT_READY_FILE = "plant.ready"


def run_plant_realtime(cfg: BenchConfig, scenario, bus_cfg: BusConfig, duration_s: float, out_dir: str,
                       wait_for_tcu: bool = True, log_formats: tuple[str, ...] = ()) -> dict:
    """``hil plant``: publish every 10 ms in real time until ``duration_s`` or SIGTERM/SIGINT.

    With ``wait_for_tcu`` the simulation holds its initial state (still publishing) until the first TCC
    command arrives, so a TCU started a moment later meets the scenario's initial condition. A bus error stops
    it cleanly (plant.json written), then raises one line; started by ``hil run``, it stops when that dies.
    ``timing.compute_us``: each integrating cycle's execution time (its start to the end of its ticks, CAN in
    and out included), ``timing.period_deviation_us``: |period - period_s| of every cycle ({p50, p99, max}, µs).
    ``log_formats`` (with ``out_dir``): the plant's own CAN logs there (``recorder.LOG_FORMATS``; none by
    default: in ``hil run`` the TCU's are the run's), ``can.mf4`` at the end with the decoded frames only.
    """
    die_with_parent()
    codec = Codec.from_dbc()
    check_faults(scenario, codec, node_faults_allowed=True)  # before the bus is opened; hil run kills nodes
    check_log_formats(log_formats)
    frame_clock = FrameClock(wall_clock=True)  # frames carry the wall-clock time they are sent at
    can_log = None
    if out_dir and log_formats:
        os.makedirs(out_dir, exist_ok=True)
        can_log = recorder.CanLog(recorder.can_log_paths(out_dir, log_formats), defer_flushes=True)
    bus = open_bus(bus_cfg)
    bus = with_faults(recorder.LoggedBus(bus, can_log) if can_log is not None else bus, scenario, codec,
                      frame_clock)
    try:
        node = build_plant_node(cfg, scenario, bus, codec, stamp=frame_clock)
    except BaseException:
        bus.shutdown()
        raise
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
        open(os.path.join(out_dir, PLANT_READY_FILE), "w").close()  # tells 'hil run' the plant is on the bus
    clock = RealClock()
    period = cfg.plant_node.period_s
    scheduler = PeriodicScheduler(period, clock)
    telemetry = CycleTelemetry(period)  # compute time per cycle that integrates, |period deviation| of every cycle
    t0 = clock.now()
    started = not wait_for_tcu
    sim_t = 0.0
    ticks = 0
    failure = None
    stop = StopRequest()
    try:
        while clock.now() - t0 < duration_s and not stop.requested:
            timing = scheduler.wait_next()
            telemetry.started(timing.start_s)
            if not started:
                node.receive_commands(sim_t)
                started = node.last_command_s > -1.0
                node.publish(sim_t)
                if started:
                    node.last_command_s = sim_t
                if can_log is not None:
                    can_log.flush_if_due()
                continue
            for k in range(timing.missed_before + 1):  # stay with real time after a stall, publish once
                node.tick(sim_t, publish=k == timing.missed_before)
                sim_t += period
                ticks += 1
            telemetry.worked(timing.start_s, clock.now())
            if can_log is not None:
                can_log.flush_if_due()  # after the cycle's work, not in its compute time
    except (can.CanError, OSError) as exc:  # the bus went away: report it after writing the results
        failure = f"bus failed after {ticks} ticks: {exc}"
    finally:
        stop.ignore()  # a second signal must not cut the files short
        if can_log is not None:
            can_log.stop()
        try:
            bus.shutdown()
        except (can.CanError, OSError):
            pass
    try:  # the results written, the handlers the node found go back
        result = {"ticks": ticks, "sim_time_s": sim_t, "tx": node.tx_frames - frames_dropped(bus), "failure": failure,
                  "saturated": node.saturated_signals, "faults_injected": injected_faults(bus),
                  "receive": {"accepted": node.receiver.stats.accepted, "lost": node.receiver.stats.lost,
                              "rejected_by_reason": dict(node.receiver.stats.rejected_by_reason),
                              "ignored_by_reason": dict(node.receiver.stats.ignored_by_reason)},
                  "timing": {"period_us": period_statistics_us(scheduler.period_histogram),
                             "deadline_misses": scheduler.deadline_misses, "compute_us": telemetry.compute_us(),
                             "period_deviation_us": telemetry.period_deviation_us()}}
        if out_dir:
            os.makedirs(out_dir, exist_ok=True)
            recorder.write_json(os.path.join(out_dir, PLANT_RESULT_FILE), result)
        if can_log is not None and recorder.MF4_FORMAT in log_formats and os.path.exists(can_log.path):
            write_mf4(os.path.join(out_dir, MF4_FILE), can_log.path)  # no signals.csv: the time base is the first frame
        if failure:
            raise RuntimeError(failure)
        return result
    finally:
        stop.restore()
