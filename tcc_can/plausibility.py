"""Plausibility of a decoded frame against the DBC: every signal inside its ``[minimum, maximum]``, every
signal with a ``VAL_`` table at one of its values.

A frame can pass E2E (CRC and counter right) and still carry a value its signal's layout can encode but the
DBC says never occurs: ``TccDuty`` is 16 bits at 0.01 % (up to 655.35 %) for a range of 0-100 %; ``TccMode``
4 bits for the 5 modes of its value table. A sender never sends such values (``codec.FrameSender`` clamps to
the range), so a receiver that gets one has a faulty or foreign sender: ``FrameReceiver`` rejects the frame
(``plausibility``, an E2E ERROR). The physical checks of a node's inputs build on this one
(``tcu_emulator.plausibility``).
"""
from __future__ import annotations


class DbcRanges:
    """``problem(name, values)``: None if every signal of DBC message ``name`` is inside its DBC range (and a
    value of its ``VAL_`` table), else one line saying which is not. Messages not given are not checked."""

    def __init__(self, specs) -> None:
        self._checks: dict[str, tuple] = {}
        for spec in specs:
            checks = []
            for signal in spec.message.signals:
                if signal.name in (spec.crc_signal, spec.counter_signal):
                    continue  # checked by E2E
                choices = frozenset(int(v) for v in signal.choices) if signal.choices else None
                if signal.minimum is not None or signal.maximum is not None or choices:
                    checks.append((signal.name, signal.minimum, signal.maximum, choices))
            self._checks[spec.name] = tuple(checks)

    def checks(self, name: str) -> tuple:
        """Message ``name``'s checks: ``(signal, minimum | None, maximum | None, value table | None)`` each."""
        return self._checks.get(name, ())

    def problem(self, name: str, values: dict) -> str | None:
        for signal, lo, hi, choices in self._checks.get(name, ()):
            value = values[signal]
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                return f"{name}.{signal} {value:g} outside its DBC range [{lo:g}, {hi:g}]"
            if choices is not None and value not in choices:
                return f"{name}.{signal} {value:g} is not in its value table ({', '.join(map(str, sorted(choices)))})"
        return None
