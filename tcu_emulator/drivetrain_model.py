"""The TCU's own (nominal) model of the mechanical subsystem, from its calibration data.

The TCU knows the car only through CAN and its calibration: converter K/TR tables, nominal inertias,
clutch gain and damping. From the CAN signals it computes the known part of the slip dynamics
(DESIGN.md §4):  f = (T_e - T_p)/I_e - (T_t - T_l/(r_t r_f))/I_v   [rad/s^2],
and the clutch pressure that would balance the engine at steady slip (the controller's feedforward); the arithmetic
is ``tcu_emulator.kernels.drivetrain`` (numba, one source).
Speeds rad/s, torques N m, pressure bar.

The applied clutch's damping fades in over the first ``damping_fade_bar`` of pressure (an open clutch
transmits nothing), c_eff = c fade(P), fade(P) = min(max(P, 0) / damping_fade_bar, 1): the TCU's calibration
of what the clutch does (``damping_fade``). ``f`` and the feedforward keep the full damping (the paper's
model, which the robust, Luenberger and Kalman estimators use); the adaptive estimator
(``tcu_emulator.adaptive_estimator``) models the fade.
"""
from __future__ import annotations

import math

import numpy as np

from tcu_emulator.calibration import DrivetrainCalibration
from tcu_emulator.kernels import drivetrain as kernels
from tcu_emulator.kernels.drivetrain import damping_fade

__all__ = ["DrivetrainCalibration", "DrivetrainModel", "damping_fade"]

RADPS_TO_RPM = 60.0 / (2.0 * math.pi)


class DrivetrainModel:
    """Evaluates the calibrated converter and the known slip-dynamics term ``f``."""

    def __init__(self, cal: DrivetrainCalibration):
        if not cal.converter_speed_ratio:
            raise ValueError("drivetrain calibration needs converter tables")
        n = len(cal.converter_speed_ratio)
        if len(cal.converter_k_rpm_per_sqrt_nm) != n or len(cal.converter_torque_ratio) != n:
            raise ValueError("converter calibration tables must have equal lengths")
        self.cal = cal
        sr = list(cal.converter_speed_ratio) + [1.0]
        capacity = list(1.0 / np.asarray(cal.converter_k_rpm_per_sqrt_nm) ** 2) + [0.0]
        self._sr = np.asarray(sr)
        self._capacity = np.asarray(capacity)
        self._tr = np.asarray(list(cal.converter_torque_ratio) + [1.0])
        self._cal = np.array((cal.engine_inertia_kgm2, cal.road_load_a0_n, cal.road_load_a2_n_per_mps2,
                              cal.tire_radius_m, cal.damping_nms_per_rad, cal.clutch_gain_nm_per_bar), dtype=float)
        self._inertia = np.array(cal.vehicle_inertia_by_gear_kgm2, dtype=float)
        self._ratio = np.array(cal.overall_ratio_by_gear, dtype=float)
        # compiles the kernels (or loads them from numba's cache) now, not in the first cycle
        self.feedforward_pressure_bar(100.0, 90.0, 50.0, 10.0, 1)
        self.known_slip_dynamics(100.0, 90.0, 50.0, 10.0, 1)

    @property
    def kernel_arrays(self) -> tuple:
        """(cal, speed-ratio grid, capacity, torque ratio, inertia by gear, ratio by gear) as the drivetrain
        kernels take them (read-only)."""
        return (self._cal, self._sr, self._capacity, self._tr, self._inertia, self._ratio)

    def converter_torques(self, w_e_radps: float, w_t_radps: float) -> tuple[float, float]:
        """Impeller and turbine torque (N m) in drive; 0 when the engine does not drive the turbine."""
        return kernels.converter_torques(self._sr, self._capacity, self._tr, float(w_e_radps), float(w_t_radps))

    def inertias(self, gear: int) -> tuple[float, float]:
        by_gear = self.cal.vehicle_inertia_by_gear_kgm2
        return self.cal.engine_inertia_kgm2, by_gear[min(max(gear, 1), len(by_gear)) - 1]

    def road_load_at_turbine_nm(self, vehicle_speed_mps: float, gear: int) -> float:
        return kernels.road_load_at_turbine_nm(self._cal, self._ratio, float(vehicle_speed_mps), int(gear))

    def known_slip_dynamics(self, w_e_radps: float, w_t_radps: float, engine_torque_nm: float,
                            vehicle_speed_mps: float, gear: int) -> float:
        """f = (T_e - T_p)/I_e - (T_t - T_l/(r_t r_f))/I_v in rad/s^2 (T_e is the ECU estimate)."""
        return kernels.known_slip_dynamics(self._sr, self._capacity, self._tr, self._cal, self._inertia, self._ratio,
                                           float(w_e_radps), float(w_t_radps), float(engine_torque_nm),
                                           float(vehicle_speed_mps), int(gear))

    def feedforward_pressure_bar(self, w_e_radps: float, w_t_radps: float, engine_torque_nm: float,
                                 vehicle_speed_mps: float, gear: int) -> float:
        """Pressure that makes dy/dt = 0 at the current slip: k_c P = f / (1/I_e + 1/I_v) - c y."""
        return kernels.feedforward_pressure_bar(self._sr, self._capacity, self._tr, self._cal, self._inertia,
                                                self._ratio, float(w_e_radps), float(w_t_radps),
                                                float(engine_torque_nm), float(vehicle_speed_mps), int(gear))
