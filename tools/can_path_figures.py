"""Figures of the CAN path (issue 12): µs per frame and per lockstep period, the cantools path beside the
compiled one, python-can ``virtual`` beside the lockstep bus, the CAN log written at once beside kept until its
flush; and the wall time of a whole lockstep run with its files.

    python tools/can_path_figures.py frames [--repeats 7] [--frames 3000]   # per frame, interleaved repeats
    python tools/can_path_figures.py loop --scenario paper-combined --duration 20 [--bus lockstep|virtual]

``frames`` runs both paths of each part in the same process, alternating, and prints medians (min-max) of
the repeats as JSON; "per period" multiplies by the frames of one lockstep period (6 sent, 4 checked and
decoded, 6 through the bus, 6 in the TCU's log). The "cantools" path is what tcc_can.codec did before the
compiled layouts (clamp, ``Message.encode``, ``cantools.autosar`` CRC; CRC check, ``Message.decode``).
``loop`` prints the wall and CPU seconds of one ``run_lockstep`` writing its run directory (compare checkouts by
running it from each, interleaved). Wall-clock figures: compare on one machine only.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import tempfile
import time
import uuid

import can
from cantools.autosar.end_to_end import apply_profile2_crc, check_profile2_crc
from e2e.p02 import e2e_p02_check

from hil.core import recorder
from hil.core.bus import LockstepChannel
from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep
from tcc_can.codec import Codec

PLANT_VALUES = {
    "PT_Speeds": {"SlipSpeed": 81.3, "EngineSpeed": 2203.25, "TurbineSpeed": 2121.75},
    "PT_EngineTorque": {"EngineTorqueEst": 121.7, "ThrottlePos": 31.5, "Gear": 3, "VehicleSpeed": 72.31,
                        "SolenoidCurrent": 0.62},
    "BENCH_PressureTrue": {"PressureTrue": 2.113, "SolenoidPressure": 1.402, "TccDutyApplied": 64.2},
    "BENCH_PressureSensor": {"PressureSensed": 2.101},
    "TCU_TccCommand": {"TccDuty": 64.2, "TccMode": 1, "TargetSlip": 80.0},
    "TCU_Observer": {"PressureEst": 2.09, "PressurePred": 2.12, "PressureLuen": 2.08, "ObserverStatus": 2},
}
DECODED_PER_PERIOD = ("PT_Speeds", "PT_EngineTorque", "BENCH_PressureTrue", "TCU_TccCommand")
FRAMES_PER_PERIOD = 6


class CantoolsSender:
    """tcc_can.codec.FrameSender before the compiled layouts, for the figures: the same clamp, then
    cantools' encode and cantools.autosar's CRC."""

    def __init__(self, spec):
        self.spec = spec
        self.counter = 0
        self._values = {s.name: 0 for s in spec.message.signals}
        self._limits = {s.name: (s.minimum, s.maximum) for s in spec.message.signals
                        if s.minimum is not None and s.maximum is not None}

    def build(self, values, timestamp_s=0.0):
        merged, limits = self._values, self._limits
        for name, value in values.items():
            lo, hi = limits.get(name, (None, None))
            if value != value:
                value = 0
            elif lo is not None and not lo <= value <= hi:
                value = lo if value < lo else hi
            merged[name] = value
        merged[self.spec.counter_signal] = self.counter
        merged[self.spec.crc_signal] = 0
        raw = self.spec.message.encode(merged, scaling=True, strict=False)
        payload = apply_profile2_crc(raw, self.spec.data_ids[self.counter])
        self.counter = (self.counter + 1) % 16
        return can.Message(arbitration_id=self.spec.frame_id, data=payload, is_extended_id=False,
                           timestamp=timestamp_s)


def cantools_check_decode(spec, msg, last_counter):
    """tcc_can.codec.FrameReceiver's per-frame path before: DLC, cantools CRC check, counter, cantools decode."""
    data = msg.data
    if len(data) != spec.message.length:
        return None
    counter = data[1] & 0x0F
    if not check_profile2_crc(data, spec.data_ids[counter]):
        return None
    if last_counter.get(spec.frame_id) == counter:
        return None
    last_counter[spec.frame_id] = counter
    return spec.message.decode(data, decode_choices=False, scaling=True)


def _us_per_frame(fn, n):
    start = time.perf_counter()
    fn(n)
    return (time.perf_counter() - start) / n * 1e6


def _summary(samples):
    return {"median": round(statistics.median(samples), 3), "min": round(min(samples), 3),
            "max": round(max(samples), 3), "n": len(samples)}


def frame_figures(repeats: int, n: int) -> dict:
    codec = Codec.from_dbc()
    names = [name for name in PLANT_VALUES if name in codec.specs]
    frames = {name: codec.sender(name).build(PLANT_VALUES[name]) for name in names}
    ids = {name: bytes(codec.spec(name).data_ids) for name in names}

    def crc_cantools(k):
        spec = codec.spec("PT_Speeds")
        msg = frames["PT_Speeds"]
        for _ in range(k):
            check_profile2_crc(msg.data, spec.data_ids[msg.data[1] & 0x0F])

    def crc_e2e(k):
        msg, data_ids = frames["PT_Speeds"], ids["PT_Speeds"]
        for _ in range(k):
            e2e_p02_check(msg.data, data_ids, length=0)

    def encode_with(make_sender):
        senders = [(make_sender(name), PLANT_VALUES[name]) for name in names]

        def run(k):
            for i in range(k):
                sender, values = senders[i % len(senders)]
                sender.build(values, 0.01 * i)
        return run

    def decode_cantools(k):
        specs = [codec.spec(name) for name in DECODED_PER_PERIOD]
        streams = [[CantoolsSender(spec).build(PLANT_VALUES[spec.name]) for _ in range(16)] for spec in specs]
        last: dict = {}
        for i in range(k):
            j = i % len(specs)
            cantools_check_decode(specs[j], streams[j][(i // len(specs)) % 16], last)

    def decode_compiled(k):
        receiver = codec.receiver(list(DECODED_PER_PERIOD))
        streams = [[codec.sender(name).build(PLANT_VALUES[name]) for _ in range(16)] for name in DECODED_PER_PERIOD]
        for i in range(k):
            j = i % len(streams)
            receiver.decode(streams[j][(i // len(streams)) % 16])

    def bus_with(open_pair):
        def run(k):
            a, b = open_pair()
            msgs = [frames[name] for name in names]
            try:
                for i in range(k):
                    a.send(msgs[i % len(msgs)])
                    b.recv(0.0)
            finally:
                a.shutdown()
                b.shutdown()
        return run

    def virtual_pair():
        channel = f"figures-{uuid.uuid4().hex[:8]}"
        return [can.Bus(interface="virtual", channel=channel, receive_own_messages=False, preserve_timestamps=True)
                for _ in range(2)]

    def lockstep_pair():
        channel = LockstepChannel("figures")
        return channel.open(), channel.open()

    def log_with(buffered):
        def run(k):
            with tempfile.TemporaryDirectory() as tmp:
                path = os.path.join(tmp, "can.blf")
                log = recorder.CanLog(path) if buffered else _ImmediateLog(path)
                msgs = [frames[name] for name in names]
                for i in range(k):  # 600 frames per second of frame time, as the TCU's log of a lockstep run
                    msg = msgs[i % len(msgs)]
                    log.on_message_received(can.Message(arbitration_id=msg.arbitration_id, data=msg.data,
                                                        is_extended_id=False, timestamp=i / 600.0))
                log.stop()
        return run

    parts = {
        "e2e_check": {"cantools": crc_cantools, "autosar_e2e": crc_e2e},
        "encode_crc": {"cantools": encode_with(lambda name: CantoolsSender(codec.spec(name))),
                       "compiled": encode_with(codec.sender)},
        "check_decode": {"cantools": decode_cantools, "compiled": decode_compiled},
        "bus_send_recv": {"virtual": bus_with(virtual_pair), "lockstep": bus_with(lockstep_pair)},
        "can_log": {"at_once": log_with(False), "buffered": log_with(True)},
    }
    per_period = {"encode_crc": FRAMES_PER_PERIOD, "check_decode": len(DECODED_PER_PERIOD),
                  "bus_send_recv": FRAMES_PER_PERIOD, "can_log": FRAMES_PER_PERIOD, "e2e_check": 1}
    samples: dict = {part: {path: [] for path in paths} for part, paths in parts.items()}
    for _ in range(repeats):  # interleaved: every path of every part once per repeat
        for part, paths in parts.items():
            for path, fn in paths.items():
                samples[part][path].append(_us_per_frame(fn, n))
    out: dict = {"repeats": repeats, "frames_per_repeat": n, "us_per_frame": {}, "us_per_period": {}}
    for part, paths in samples.items():
        out["us_per_frame"][part] = {path: _summary(s) for path, s in paths.items()}
        out["us_per_period"][part] = {path: round(statistics.median(s) * per_period[part], 2)
                                      for path, s in paths.items()}
    return out


class _ImmediateLog(can.Listener):
    """The CAN log as it was: every frame written at once, committed at the first frame and once a second."""

    def __init__(self, path):
        self.writer = recorder.DurableBLFWriter(path)
        self._next = -float("inf")

    def on_message_received(self, msg):
        msg.channel = None
        self.writer.on_message_received(msg)
        if msg.timestamp >= self._next:
            self.writer.commit()
            self._next = msg.timestamp + recorder.FLUSH_EVERY_S

    def stop(self):
        self.writer.stop()


def loop_figure(scenario_name: str, duration_s: float, bus: str | None) -> dict:
    cfg = load_bench_config(None)
    scenario = dataclasses.replace(load_scenario(scenario_name), duration_s=duration_s)
    kwargs = {} if bus is None else {"bus": bus}
    with tempfile.TemporaryDirectory() as tmp:
        start, start_cpu = time.perf_counter(), time.process_time()
        run_lockstep(cfg, scenario, os.path.join(tmp, "run"), **kwargs)
        wall_s, cpu_s = time.perf_counter() - start, time.process_time() - start_cpu
    # the CPU time of this process is the steadier figure on a shared machine (the wall clock counts waits too)
    return {"scenario": scenario_name, "sim_s": duration_s, "wall_s": round(wall_s, 4), "cpu_s": round(cpu_s, 4),
            "realtime_factor": round(duration_s / wall_s, 2), "us_per_period": round(wall_s / duration_s * 1e4, 1),
            "cpu_us_per_period": round(cpu_s / duration_s * 1e4, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="what", required=True)
    frames = sub.add_parser("frames")
    frames.add_argument("--repeats", type=int, default=7)
    frames.add_argument("--frames", type=int, default=3000)
    loop = sub.add_parser("loop")
    loop.add_argument("--scenario", default="paper-combined")
    loop.add_argument("--duration", type=float, default=20.0)
    loop.add_argument("--bus", choices=("lockstep", "virtual"), help="run_lockstep's bus (omit: its default)")
    args = parser.parse_args()
    if args.what == "frames":
        print(json.dumps(frame_figures(args.repeats, args.frames), indent=1))
    else:
        print(json.dumps(loop_figure(args.scenario, args.duration, args.bus)))


if __name__ == "__main__":
    main()
