"""Compile the TCU's kernels into numba's on-disk cache: ``python -m tcu_emulator.warm_kernels``.

The Makefile's venv step runs it (through ``hil.engines.warm_kernels``, with the plant's), so a run never pays the
compile; where the cache is cold anyway (an edited kernel source), each TCU object compiles its kernel when it is
built, before the first cycle. Each kernel is called once with the argument types the TCU's classes give it (float64 arrays, int64 gear
and sub-step counts, bool flags, float scalars); numba's cache is keyed by those types, not by the shapes.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from tcu_emulator.kernels import adaptive_step, control, drivetrain, kalman_step, observer_step, predictor


def warm() -> None:
    """Call every kernel entry point the TCU's classes call, once, on scratch arrays."""
    a = np.array([[1.0, -1.5, 0.6]])
    b = np.array([[0.0, 0.05, 0.05]])
    poly = np.array([[0.0, 1.0]])
    limits = np.array([[0.0, 100.0, 60.0, 0.0]])
    one = np.ones(1)
    state, play, y, v = np.zeros((1, 2)), np.full(1, 60.0), np.zeros(1), np.zeros(1)
    order = np.array([2], dtype=np.int64)
    predictor.bank_reset(a, b, order, poly, limits, state, play, v, one, 0, 0.0, 0.0, False, 60.0)
    predictor.bank_step(a, b, order, poly, limits, state, play, y, v, one, 0, 0.0, 65.0)
    observer_step.robust_observer_step(np.zeros(30), np.zeros(observer_step.STATE_SIZE), 8, True, True, 0.0,
                                       1.0, 2.0, 3.0)
    observer_step.robust_observer_reset(np.ones(5), np.zeros(observer_step.STATE_SIZE), 1.0, 2.0, 0.0, False, 0.0,
                                        False)
    kalman_step.kalman_step(np.eye(4), np.zeros((4, 2)), np.zeros(4), np.zeros(kalman_step.STATE_SIZE), 0.0,
                            1.0, 2.0, 3.0)
    kalman_step.kalman_reset(np.zeros((4, 4)), np.zeros((4, 2)), 0.0, np.zeros(kalman_step.STATE_SIZE), 1.0, 2.0)
    adaptive_step.adaptive_reset(np.ones(4), np.zeros(adaptive_step.STATE_SIZE), 1.0, 2.0)
    params = np.ones(adaptive_step.PARAMS_SIZE)
    adaptive = np.zeros(adaptive_step.STATE_SIZE)
    adaptive[adaptive_step.S_THETA] = adaptive[adaptive_step.S_THETA_V] = adaptive[adaptive_step.S_KAPPA] = 1.0
    adaptive_step.adaptive_step(np.eye(4), np.zeros(4), np.zeros(4), np.zeros(4), params, adaptive, 1.0, 2.0, 3.0)
    ctl = np.zeros(control.CONTROLLER_SIZE)
    control.slip_controller_step(ctl, np.zeros(1), 60.0, 70.0, 1.0, 0.01, False)
    control.pressure_loop_step(ctl, np.zeros(1), 1.0, 0.9, 0.01)
    control.inverse_map_duty_pct(np.array([0.0, 1.0]), np.array([60.0, 70.0]), 0.5)
    control.monitor_step(np.ones((1, 4)), np.zeros(control.MONITOR_SIZE), 50, 0.0, 1, 1.0, 2.0, 3.0)
    grid, cal = np.array([0.0, 1.0]), np.ones(6)
    drivetrain.converter_torques(grid, grid, grid, 100.0, 90.0)
    drivetrain.road_load_at_turbine_nm(cal, one, 10.0, 1)
    drivetrain.known_slip_dynamics(grid, grid, grid, cal, one, one, 100.0, 90.0, 50.0, 10.0, 1)
    drivetrain.feedforward_pressure_bar(grid, grid, grid, cal, one, one, 100.0, 90.0, 50.0, 10.0, 1)


def main() -> int:
    start = time.perf_counter()
    warm()
    print(f"TCU kernels ready ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
