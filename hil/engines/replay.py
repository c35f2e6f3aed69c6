"""Replay: run the TCU's estimators on a recorded CAN log (any python-can format).

The log's TCU frames (``TCU_TccCommand``, ``TCU_Observer``) mark the recorded TCU's cycles; at each one the
input frames recorded up to that moment are played on a python-can ``virtual`` bus into a fresh TCU node,
which runs its cycle with the duty and mode the recorded TCU really commanded (``TcuNode.cycle(applied=)``):
its controller output is ignored, its E2E supervision, predictor and observers run exactly as on the
bench. So a bench log replays to the same estimates, and a log from a car or a rig gets the estimates of
any other observer design (``--config``). Writes a run directory (``summary.json`` with ``mode: replay``
and ``replay.vs_log``: the replayed against the recorded estimates; ``signals.csv``; ``can.blf``).
"""
from __future__ import annotations

import math
import os
import uuid

import can

from hil.core import recorder
from hil.core.config_loader import ConfigError
from hil.core.extras import require
from hil.core.frame_clock import FrameClock
from hil.core.scenario import Scenario
from hil.core.signal_log import SIGNALS_FILE, CsvSignalSink
from hil.core.summary import RunFacts, build_summary
from hil.core.tcu_assembly_with_design import build_tcu_node
from tcc_can.codec import Codec
from tcu_emulator.scheduler import period_statistics_us
from tcu_emulator.signal_columns import OBSERVER_FRAME_ESTIMATES, estimate_column

TCU_SENT = ("TCU_TccCommand", "TCU_Observer")
# (signals.csv column, TCU_Observer signal) of each estimate the recorded TCU published
VS_LOG = tuple((estimate_column(name), signal) for signal, name in OBSERVER_FRAME_ESTIMATES)


def read_log(path: str, channel: str | None = None) -> list[can.Message]:
    """The data frames of a python-can log file (format by suffix: .blf, .asc, .log, .csv, .trc, .mf4 ...),
    in time order. A log of several channels needs ``channel`` (the bench is one bus)."""
    if not os.path.isfile(path):
        raise ConfigError(f"{path}: no such log file")
    suffix = os.path.splitext(path)[1] or "(no suffix)"
    if suffix.lower() == ".mf4":
        require("asammdf", "reading an .mf4 log")
    try:
        reader = can.LogReader(path)
    except ValueError as exc:  # python-can: no reader for the suffix
        raise ConfigError(f"{path}: {exc}") from None
    except Exception as exc:  # a reader that fails on the file's header
        raise ConfigError(f"{path}: not a readable {suffix} CAN log ({type(exc).__name__}: {exc})") from None
    try:
        with reader:
            frames = [msg for msg in reader if not (msg.is_error_frame or msg.is_remote_frame)]
    except Exception as exc:  # the readers raise many kinds on a file that is not their format
        raise ConfigError(f"{path}: not a readable {suffix} CAN log ({type(exc).__name__}: {exc})") from None
    channels = sorted({str(m.channel) for m in frames if m.channel is not None})
    if channel is not None:
        frames = [m for m in frames if str(m.channel) == channel]
        if not frames:
            raise ConfigError(f"{path}: no frames on channel {channel!r} (channels: {', '.join(channels) or 'none'})")
    elif len(channels) > 1:
        raise ConfigError(f"{path}: frames of channels {', '.join(channels)}: choose the bench's with --channel")
    frames.sort(key=lambda m: m.timestamp)  # stable: frames of equal time keep the log's order
    return frames


def recorded_cycles(frames: list[can.Message], codec: Codec, cycle_s: float) -> list[tuple[float, dict]]:
    """``[(t_s, {message: values})]``: one entry per recorded TCU cycle. The frames the TCU sends in one cycle
    belong together until one of them comes again or half a cycle has passed (on a real bus they follow
    each other a fraction of a millisecond apart); ``t_s`` is the cycle's first frame."""
    by_id = {codec.spec(name).frame_id: name for name in TCU_SENT}
    receiver = codec.receiver(list(TCU_SENT))
    cycles: list[tuple[float, dict]] = []
    seen: set[str] = set()
    for msg in frames:
        name = by_id.get(msg.arbitration_id)
        if name is None:
            continue
        decoded = receiver.decode(msg)
        if not cycles or name in seen or msg.timestamp - cycles[-1][0] >= 0.5 * cycle_s:
            cycles.append((msg.timestamp, {}))
            seen = set()
        seen.add(name)
        if decoded is not None:
            cycles[-1][1][name] = decoded[1]
    return cycles


def run_replay(cfg, log_path: str, out_dir: str, channel: str | None = None) -> dict:
    codec = Codec.from_dbc()
    frames = read_log(log_path, channel)
    cycles = recorded_cycles(frames, codec, cfg.tcu.cycle_s)
    if not any("TCU_TccCommand" in sent for _, sent in cycles):
        raise ConfigError(f"{log_path}: no valid TCU_TccCommand frames: the estimators need the duty the "
                          "recorded TCU commanded, and its cycles")
    tcu_ids = {codec.spec(name).frame_id for name in TCU_SENT}
    inputs = [m for m in frames if m.arbitration_id not in tcu_ids]
    os.makedirs(out_dir, exist_ok=True)
    channel = f"replay-{uuid.uuid4().hex[:12]}"
    t0 = cycles[0][0]
    player = can.Bus(interface="virtual", channel=channel)
    writer = recorder.CanLog(os.path.join(out_dir, recorder.CAN_LOG_FILE))
    node_bus = recorder.LoggedBus(can.Bus(interface="virtual", channel=channel), writer)
    sink = CsvSignalSink(os.path.join(out_dir, SIGNALS_FILE))
    try:
        # the recorded target slip, so that the slip-error statistics compare against what was asked
        targets = tuple((t - t0, float(sent["TCU_TccCommand"]["TargetSlip"])) for t, sent in cycles
                        if "TCU_TccCommand" in sent) or ((0.0, 0.0),)
        scenario = Scenario(name="replay", target_slip_rpm=targets, source=log_path)
        # the replayed TCU's frames carry the recording's time
        node = build_tcu_node(cfg, scenario, node_bus, codec, sink, stamp=FrameClock(offset_s=t0))
        duty, mode = 0.0, 0
        recorded = []
        i = 0
        for t_s, sent in cycles:
            while i < len(inputs) and inputs[i].timestamp <= t_s + 1e-6:
                player.send(inputs[i])
                i += 1
            command = sent.get("TCU_TccCommand")
            if command is not None:  # otherwise the previous command holds (as the actuator holds it)
                duty, mode = float(command["TccDuty"]), int(command["TccMode"])
            node.cycle(t_s - t0, applied=(duty, mode))
            recorded.append(sent.get("TCU_Observer"))
            while player.recv(timeout=0.0) is not None:  # the replayed TCU's output: logged by the node
                pass
    finally:
        sink.close()
        writer.stop()
        player.shutdown()
        node_bus.shutdown()
    signals = recorder.read_signals_csv(sink.path)  # the figures are the file's, as hil report's
    vs_log: dict[str, float | int | None] = {"cycles_compared": sum(1 for r in recorded if r is not None)}
    for column, signal in VS_LOG:
        diffs = [abs(value - rec[signal]) for value, rec in zip(signals[column], recorded)
                 if rec is not None and math.isfinite(value)]
        vs_log[f"{column[:-4]}_max_abs_diff_bar"] = float(max(diffs)) if diffs else None
    periods = [(b[0] - a[0]) * 1e6 for a, b in zip(cycles, cycles[1:])]
    timing = {"period_us": period_statistics_us(periods), "deadline_misses": 0, "clock": "recorded"}
    facts = RunFacts(scenario=scenario.name, mode="replay", bus=f"log:{os.path.abspath(log_path)}",
                     duration_s=round(cycles[-1][0] - t0 + cfg.tcu.cycle_s, 6), timing=timing,
                     frames=recorder.frame_statistics(node.tx_frames, [node.receiver.stats], node.saturated_signals),
                     e2e=node.e2e_summary(), diagnosis=node.monitor.summary() if node.monitor is not None else None,
                     faults_injected={},  # a replay injects none: the log holds the recorded run's as they were
                     expected_cycles=len(cycles),
                     replay={"log": os.path.abspath(log_path), "log_frames": len(frames),
                             "input_frames_played": i, "vs_log": vs_log})
    summary = build_summary(facts, signals)
    recorder.write_json(os.path.join(out_dir, "summary.json"), summary)
    return summary
