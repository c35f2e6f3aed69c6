"""Torque converter in capacity-factor form, covering drive, coupling and coast (overrun).

Drive (w_e >= w_t >= 0): SR = w_t / w_e, T_p = (n_e / K(SR))^2, T_t = TR(SR) T_p, n_e in rpm, K in
rpm/sqrt(N m). Coupling: above the table's last point (SR 0.94) the capacity 1/K^2 falls linearly to 0
at SR = 1 (no fluid torque without slip) and TR = 1. Coast (w_t > w_e): the turbine drives the
impeller; the same law with the roles swapped, SR' = w_e / w_t, T_p = T_t = -coast_factor (n_t / K(SR'))^2
(TR = 1 in overrun). Torques in N m, positive T_p loads the engine, positive T_t drives the turbine.
No division by zero at standstill: both torques are 0 when both speeds are 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .kernels.mechanics import CONV_CAPACITY, CONV_SR, CONV_TORQUE_RATIO, RADPS_TO_RPM, converter_torques_nm

__all__ = ["RADPS_TO_RPM", "TorqueConverter", "TorqueConverterParams"]
LBFFT_TO_NM = 1.3558179483314004

# Public demo data of an SAE-style converter (DESIGN.md §2): K in rpm/sqrt(lbf ft), TR dimensionless.
SPEED_RATIO_GRID = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.81, 0.82, 0.83, 0.84, 0.85, 0.86, 0.87,
                    0.88, 0.89, 0.90, 0.92, 0.94)
CAPACITY_K_RPM_PER_SQRT_LBFFT = (137.47, 137.07, 135.86, 135.66, 137.57, 140.37, 145.27, 152.87, 162.98,
                                 164.28, 166.18, 167.98, 170.08, 172.78, 175.38, 179.59, 183.59, 189.89,
                                 197.69, 215.90, 244.52)
TORQUE_RATIO = (2.232, 2.075, 1.975, 1.846, 1.720, 1.564, 1.409, 1.254, 1.096, 1.080, 1.061, 1.043, 1.028,
                1.012, 1.002, 1.002, 1.001, 0.998, 0.999, 1.001, 1.002)


@dataclass(frozen=True)
class TorqueConverterParams:
    """K table scaled so that K(0) = ``stall_capacity_k_rpm_per_sqrt_nm`` (2.0 L engine, guess)."""

    stall_capacity_k_rpm_per_sqrt_nm: float = field(default=186.0, metadata={"min": 50.0, "max": 500.0})
    coast_factor: float = field(default=0.6, metadata={"min": 0.05, "max": 2.0})  # overrun capacity, guess


class TorqueConverter:
    """Pure function object: ``torques(w_e_radps, w_t_radps) -> (T_p_nm, T_t_nm)``; ``tables`` the kernels'
    3 x 22 float array (speed ratio, capacity 1/K^2, torque ratio; ``plant_sim.kernels.mechanics``)."""

    def __init__(self, p: TorqueConverterParams):
        k_nm = np.asarray(CAPACITY_K_RPM_PER_SQRT_LBFFT) / math.sqrt(LBFFT_TO_NM)
        k_nm *= p.stall_capacity_k_rpm_per_sqrt_nm / k_nm[0]
        # capacity c = 1/K^2 [N m / rpm^2], extended to 0 at SR = 1 (coupling point)
        self.sr_grid = tuple(SPEED_RATIO_GRID) + (1.0,)
        self.capacity = tuple(float(c) for c in 1.0 / k_nm**2) + (0.0,)
        self.torque_ratio = tuple(TORQUE_RATIO) + (1.0,)
        self.k_rpm_per_sqrt_nm = tuple(float(k) for k in k_nm)
        self.coast_factor = p.coast_factor
        tables = np.empty((3, len(self.sr_grid)))
        tables[CONV_SR], tables[CONV_CAPACITY], tables[CONV_TORQUE_RATIO] = (
            self.sr_grid, self.capacity, self.torque_ratio)
        tables.flags.writeable = False
        self.tables = tables

    def torques(self, w_e_radps: float, w_t_radps: float) -> tuple[float, float]:
        return converter_torques_nm(self.tables, float(self.coast_factor), float(w_e_radps), float(w_t_radps))
