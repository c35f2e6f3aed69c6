"""The bench logger's record of the bench-only pressure frames: the truth and the rig's transducer.

``BENCH_PressureTrue`` (the plant's true pressure) and ``BENCH_PressureSensor`` (as the rig's transducer gives
it, ``plant_sim.pressure_sensor``) are for the bench alone: the TCU never receives the sensed one and only
logs the true one. A :class:`BenchPressureRecord` listens to the bus beside the TCU (``run_lockstep(...,
bench_listener=...)``), checks each frame as any receiver does (DLC, E2E CRC and counter) and keeps the
values by the period their timestamp falls on, so they line up with the TCU's rows (``t_s = k * period``:
the frames a TCU cycle reads were sent at its own time).
"""
from __future__ import annotations

import math

import can
import numpy as np

from tcc_can import messages
from tcc_can.codec import Codec

SIGNALS = {messages.PRESSURE_TRUE: "PressureTrue", messages.PRESSURE_SENSOR: "PressureSensed"}


class BenchPressureRecord(can.Listener):
    """Per bench frame, its pressure (bar) by cycle index ``round(timestamp / period_s)``."""

    def __init__(self, codec: Codec, period_s: float):
        self.period_s = period_s
        self.receiver = codec.receiver(list(SIGNALS))
        self.by_cycle: dict[str, dict[int, float]] = {name: {} for name in SIGNALS}

    def on_message_received(self, msg: can.Message) -> None:
        decoded = self.receiver.decode(msg)
        if decoded is None:
            return
        name, values = decoded
        self.by_cycle[name][int(round(msg.timestamp / self.period_s))] = float(values[SIGNALS[name]])

    def series(self, name: str, t_s: np.ndarray) -> np.ndarray:
        """Message ``name``'s pressure (bar) at each time of ``t_s`` (s); NaN where no frame was sent then."""
        values = self.by_cycle[name]
        return np.array([values.get(int(round(t / self.period_s)), math.nan) for t in t_s], dtype=float)
