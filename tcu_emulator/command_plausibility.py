"""Command-loss plausibility: is the duty the TCU commands what the solenoid really gets?

A real TCU's driver stage measures the solenoid coil current; here the plant sends it back on
``PT_EngineTorque`` (``SolenoidCurrent``, A). The TCU expects, for the duties it commanded, the coil current of
a first-order coil: the steady current ``full_current_A * duty / 100`` reached with the coil's time constant
(one step per TCU cycle). The read-back belongs to a command between 1 and ``latency_cycles`` cycles old, so
the lowest expectation over that window, minus ``tolerance_A``, is what the read-back must at least show.
Below it for ``confirm_cycles`` cycles in a row the command is *lost* (e.g. the plant's command timeout opened
the clutch while the TCU's inputs stayed VALID); the first read-back back above it clears the loss.
Only a missing current is checked (a current above the expectation is no command loss).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field


@dataclass(frozen=True)
class CommandPlausibilityParams:
    """The coil as the TCU's calibration knows it, and how far below its expectation a read-back may be."""

    enabled: bool = True
    full_current_A: float = field(default=1.0, metadata={"min": 0.01, "max": 10.0})  # 12 V over 12 ohm at 100 %
    coil_time_constant_s: float = field(default=0.0025, metadata={"min": 0.0, "max": 1.0})  # L/R = 30 mH / 12 ohm
    # below the expectation: supply 10.5 V instead of 12 V (-0.125 A at 100 %), coil resistance +-2 %, 0.005 A steps
    tolerance_A: float = field(default=0.2, metadata={"min": 0.0, "max": 10.0})
    latency_cycles: int = field(default=2, metadata={"min": 1, "max": 20})  # command -> plant -> read-back
    confirm_cycles: int = field(default=3, metadata={"min": 1, "max": 100})


class CommandPlausibility:
    """Once per TCU cycle: ``check(read_back_A) -> lost`` with this cycle's read-back (A), then
    ``commanded(duty_pct)`` with the duty (%) sent this cycle. ``cycles_lost``: cycles with the command lost;
    ``entries``: how often a loss was confirmed."""

    def __init__(self, p: CommandPlausibilityParams, cycle_s: float):
        self.p = p
        self._decay = math.exp(-cycle_s / p.coil_time_constant_s) if p.coil_time_constant_s > 0.0 else 0.0
        self._expected_A: deque[float] = deque([0.0], maxlen=p.latency_cycles)  # after each past command
        self._below = 0
        self.lost = False
        self.cycles_lost = 0
        self.entries = 0

    @property
    def decay_per_cycle(self) -> float:
        """The modelled coil's exp(-cycle / tau): how much of the last expected current one cycle keeps."""
        return self._decay

    @property
    def expected_min_A(self) -> float:
        """The lowest coil current (A) the commands of the latency window lead to."""
        return min(self._expected_A)

    def check(self, read_back_A: float) -> bool:
        """Compare this cycle's read-back (A) with the commands sent before it; returns whether the command is lost."""
        p = self.p
        if not p.enabled:
            return False
        if read_back_A < self.expected_min_A - p.tolerance_A:
            self._below += 1
        else:
            self._below = 0
        was_lost = self.lost
        self.lost = self._below >= p.confirm_cycles
        if self.lost:
            self.cycles_lost += 1
            if not was_lost:
                self.entries += 1
        return self.lost

    def commanded(self, duty_pct: float) -> None:
        """The duty (%) sent this cycle: the coil current expected one cycle later (first-order coil)."""
        steady_A = self.p.full_current_A * duty_pct / 100.0
        last_A = self._expected_A[-1]
        self._expected_A.append(steady_A + (last_A - steady_A) * self._decay)

    def summary(self) -> dict:
        return {"command_loss_cycles": self.cycles_lost, "command_loss_entries": self.entries}
