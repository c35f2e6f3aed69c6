"""Design of the disturbance-state Kalman filter (the model: :mod:`tcu_emulator.disturbance_kalman`).

The augmented model ``x = [y, x2, x3, w]`` is discretised once with a zero-order hold over the TCU period
(inputs ``v`` and ``f``), and the steady-state gain comes from the discrete Riccati equation; the result is
a :class:`~tcu_emulator.disturbance_kalman.KalmanDesign`, the record the TCU reads from the design file.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from tcu_emulator.disturbance_kalman import KalmanDesign


@dataclass(frozen=True)
class KalmanTuning:
    """Noise levels, standard deviations per TCU period (units of each state), and slip measurement noise."""

    slip_process_radps: float = 0.3      # white torque-estimate error ~ +-10 N m / I_e over 10 ms
    pressure_process_bar: float = 0.01   # actuator-model error per period
    x3_process: float = 1.0              # bar/s
    disturbance_process_radps2: float = 2.0  # random-walk step of W per period
    slip_measurement_radps: float = 0.01     # 0.1 rpm CAN resolution


def design_kalman(actuator, alpha_per_s: float, beta_radps2_per_bar: float, dt_s: float,
                  tuning: KalmanTuning = KalmanTuning()) -> KalmanDesign:
    """ZOH discretisation and steady-state Kalman gain for the augmented model (raises ValueError if unstable)."""
    b1, b2, a1, a2, d = actuator.b1, actuator.b2, actuator.a1, actuator.a2, actuator.d
    beta = beta_radps2_per_bar
    a = np.array([[-alpha_per_s, -beta, 0.0, 1.0],
                  [0.0, -a1, 1.0, 0.0],
                  [0.0, -a2, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 0.0]])
    b = np.array([[-beta * d, 1.0], [b1, 0.0], [b2, 0.0], [0.0, 0.0]])  # inputs [v, f]
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = expm(big * dt_s)  # [[Phi, Gamma], [0, I]]
    phi, gamma = e[:n, :n], e[:n, n:]
    c = np.array([[1.0, 0.0, 0.0, 0.0]])
    q = np.diag([tuning.slip_process_radps, tuning.pressure_process_bar, tuning.x3_process,
                 tuning.disturbance_process_radps2]) ** 2
    r = np.array([[tuning.slip_measurement_radps**2]])
    p = solve_discrete_are(phi.T, c.T, q, r)  # a priori error covariance
    gain = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
    closed = (np.eye(n) - gain @ c) @ phi
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        raise ValueError("Kalman design: the error dynamics are not stable")
    return KalmanDesign(tuple(map(tuple, phi.tolist())), tuple(map(tuple, gamma.tolist())),
                        tuple(gain.ravel().tolist()), float(d), float(beta), float(dt_s))
