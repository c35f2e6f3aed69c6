"""Torque-converter clutch (lock-up clutch) friction torque and its stick/slip logic.

T_c = c_eff y + k_c max(P_c, 0) sgn(y) while slipping (y = w_e - w_t in rad/s, T_c in N m, positive T_c
brakes the engine and drives the turbine, i.e. it opposes positive slip). k_c = (2/3) pi mu N_f (R_o^3 - R_i^3)
converts bar to N m. Negative P_c (disengage side higher) opens the clutch: no friction capacity. The viscous term c y is
the *applied* clutch's equivalent damping (paper Eq. 1, slip-control region): it fades in over the first
``damping_fade_bar`` of pressure, c_eff = c min(max(P_c, 0) / fade, 1), so an open clutch transmits nothing
and the converter alone carries the torque (stall, launch). The capacity and the damping are the plant
kernels' (``plant_sim.kernels.mechanics``); the functions here take the parameter dataclass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .kernels.mechanics import applied_damping_nms_per_rad, clutch_capacity_nm

__all__ = ["ClutchParams", "clutch_capacity_nm", "clutch_gain_nm_per_bar", "effective_damping_nms_per_rad",
           "slipping_torque_nm"]

PA_PER_BAR = 1.0e5


@dataclass(frozen=True)
class ClutchParams:
    outer_radius_m: float = field(default=0.125, metadata={"min": 0.05, "max": 0.3})   # guess
    inner_radius_m: float = field(default=0.095, metadata={"min": 0.0, "max": 0.29})   # guess
    friction_coefficient: float = field(default=0.12, metadata={"min": 0.02, "max": 0.3})  # 0.10-0.15
    friction_surfaces: int = field(default=1, metadata={"min": 1, "max": 8})
    damping_nms_per_rad: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})  # 0.5-2, guess
    static_friction_ratio: float = field(default=1.0, metadata={"min": 1.0, "max": 1.5})  # stiction/kinetic
    damping_fade_bar: float = field(default=0.2, metadata={"min": 1e-3, "max": 2.0})  # guess


def clutch_gain_nm_per_bar(p: ClutchParams) -> float:
    """k_c = (2/3) pi mu N_f (R_o^3 - R_i^3) x 1e5 Pa/bar (N m per bar)."""
    return (2.0 / 3.0) * math.pi * p.friction_coefficient * p.friction_surfaces * (
        p.outer_radius_m**3 - p.inner_radius_m**3) * PA_PER_BAR


def effective_damping_nms_per_rad(p: ClutchParams, pressure_bar: float) -> float:
    """c_eff = c min(max(P_c, 0) / fade, 1) in N m s/rad: the damping of the applied clutch."""
    return applied_damping_nms_per_rad(float(p.damping_nms_per_rad), float(p.damping_fade_bar), float(pressure_bar))


def slipping_torque_nm(p: ClutchParams, k_c_nm_per_bar: float, slip_radps: float, pressure_bar: float) -> float:
    """T_c while slipping; sgn(0) = 0 (the lock logic decides what happens at zero slip)."""
    capacity = clutch_capacity_nm(float(k_c_nm_per_bar), float(pressure_bar))
    sign = 1.0 if slip_radps > 0.0 else (-1.0 if slip_radps < 0.0 else 0.0)
    return effective_damping_nms_per_rad(p, pressure_bar) * slip_radps + capacity * sign
