"""A further estimator beside the paper's observer: steady-state Kalman filter with a disturbance state.

DESIGN.md §4 invites estimators on the same model. State ``x = [y, x2, x3, w]``: slip (rad/s), the identified
actuator in observer canonical form (P_c = x2 + d v, bar), and ``w`` (rad/s^2), the lumped uncertainty W of
the slip row modelled as a random walk, so a slowly varying torque/parameter error is estimated instead of
being read as pressure:

    y'  = -alpha y - beta (x2 + d v) + f + w
    x2' = -a1 x2 + x3 + b1 v,   x3' = -a2 x2 + b2 v,   w' = noise

Discretised once with a zero-order hold over the TCU period (inputs v, f of the period that ended); the
steady-state gain comes from the discrete Riccati equation (``tcu_design.kalman_design``, scipy, at design
time only); the TCU reads the result as a :class:`KalmanDesign` from the design file. The runtime class runs a
numba kernel over its arrays: no scipy in the 100 Hz loop.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tcu_emulator.kernels.kalman_step import STATE_SIZE, kalman_reset, kalman_step


@dataclass(frozen=True)
class KalmanDesign:
    """Discrete model and steady-state gain (row-major 4x4 ``phi``, 4x2 ``gamma`` for [v, f], 4 ``gain``)."""

    phi: tuple[tuple[float, ...], ...]
    gamma: tuple[tuple[float, float], ...]
    gain: tuple[float, ...]
    d: float
    beta: float
    dt_s: float


class DisturbanceKalman:
    """Runtime filter: ``reset(slip_radps, pressure_bar)``, ``step(slip_radps, v, f_radps2) -> P_c bar``.

    ``step`` gets this cycle's slip and this cycle's commanded ``v``; the prediction uses the previous
    cycle's ``v`` and ``f`` (held over the period that just ended), like ``RobustObserver``. The period's
    arithmetic is ``tcu_emulator.kernels.kalman_step`` (numba, one source).
    """

    def __init__(self, design: KalmanDesign):
        self.design = design
        self._phi = np.array(design.phi, dtype=float)
        self._gamma = np.array(design.gamma, dtype=float)
        self._k = np.array(design.gain, dtype=float)
        self._d = float(design.d)
        self._state = np.zeros(STATE_SIZE)
        self.pressure_bar = 0.0
        # compiles the kernel (or loads it from numba's cache) now, not in the first cycle; on a scratch state
        kalman_step(self._phi, self._gamma, self._k, np.zeros(STATE_SIZE), self._d, 0.0, 0.0, 0.0)
        kalman_reset(self._phi, self._gamma, self._d, np.zeros(STATE_SIZE), 0.0, 0.0)

    @property
    def x(self) -> list[float]:
        """``[y rad/s, x2 bar, x3 bar/s, w rad/s^2]``."""
        return [float(v) for v in self._state[:4]]

    def reset(self, slip_radps: float, pressure_bar: float = 0.0) -> None:
        """Slip ``slip_radps``, the actuator in its steady state at ``pressure_bar`` (the input that holds it
        held), no disturbance; the first step takes the slip-row term ``f`` of its own cycle."""
        kalman_reset(self._phi, self._gamma, self._d, self._state, float(slip_radps), float(pressure_bar))
        self.pressure_bar = float(pressure_bar)

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float:
        p = kalman_step(self._phi, self._gamma, self._k, self._state, self._d, float(slip_radps), float(v),
                        float(f_radps2))
        self.pressure_bar = p
        return p

    def adopt_state(self, other: DisturbanceKalman) -> None:
        """Continue from ``other``'s estimate (the design of another gear)."""
        self._state[:] = other._state
        self.pressure_bar = other.pressure_bar

    @property
    def kernel_arrays(self) -> tuple:
        """(phi, gamma, gain, d) as ``kalman_step`` and ``kalman_reset`` take them (read-only)."""
        return (self._phi, self._gamma, self._k, self._d)

    @property
    def kernel_state(self) -> np.ndarray:
        """The state the kernels update in place (``kalman_step``'s layout)."""
        return self._state

    @property
    def disturbance_radps2(self) -> float:
        return float(self._state[3])
