"""``BENCH_Control``: live overrides of the scenario's profiles, sent by a script, a panel or the dashboard.

One frame states the whole override set (as a CANoe panel sends its state): ``ControlOverrides`` is a bit
mask (``OVERRIDE_BITS``: 1 target slip, 2 throttle, 4 grade, 8 gear); each set bit's value replaces the
scenario's from the frame's arrival on, each clear bit leaves (or gives back) that input to the scenario's
profile. The newest valid frame wins and holds until the next (a mask of 0 releases everything). The plant
takes throttle, grade and gear; the TCU takes the target slip.

The message is event-triggered (no cycle time in the DBC): it is E2E-protected (CRC over the data ID of its
counter, profile 2) but its counter is not supervised for sequence, since senders come and go.
"""
from __future__ import annotations

from dataclasses import dataclass

TARGET_SLIP, THROTTLE, GRADE, GEAR = 1, 2, 4, 8
OVERRIDE_BITS = {"target_slip_rpm": TARGET_SLIP, "throttle_pct": THROTTLE, "grade_pct": GRADE, "gear": GEAR}
SIGNALS = {"target_slip_rpm": "ControlTargetSlip", "throttle_pct": "ControlThrottle", "grade_pct": "ControlGrade",
           "gear": "ControlGear"}
MASK_SIGNAL = "ControlOverrides"


@dataclass(frozen=True)
class ControlRequest:
    """What to override (None: follow the scenario). ``release=True``: give every input back (mask 0)."""

    target_slip_rpm: float | None = None
    throttle_pct: float | None = None
    grade_pct: float | None = None
    gear: int | None = None
    release: bool = False

    def signal_values(self) -> dict[str, float]:
        """The frame's physical values (DBC names): the mask and every overridden value (0 for the rest)."""
        values: dict[str, float] = {name: 0 for name in SIGNALS.values()}
        mask = 0
        if not self.release:
            for field_name, bit in OVERRIDE_BITS.items():
                value = getattr(self, field_name)
                if value is not None:
                    mask |= bit
                    values[SIGNALS[field_name]] = value
        values[MASK_SIGNAL] = mask
        return values

    @property
    def is_empty(self) -> bool:
        return not self.release and all(getattr(self, name) is None for name in OVERRIDE_BITS)


class ControlOverrides:
    """A node's latched overrides: ``take(values)`` with a decoded ``BENCH_Control`` frame; ``value(name,
    scenario_value)`` the input to use (the override if its bit is set, else the scenario's)."""

    def __init__(self) -> None:
        self.mask = 0
        self._values: dict[str, float] = {}
        self.frames = 0  # valid BENCH_Control frames taken

    def take(self, values: dict) -> None:
        self.mask = int(values[MASK_SIGNAL])
        self._values = {name: float(values[signal]) for name, signal in SIGNALS.items()}
        self.frames += 1

    def value(self, name: str, scenario_value: float) -> float:
        return self._values[name] if self.mask & OVERRIDE_BITS[name] else scenario_value
