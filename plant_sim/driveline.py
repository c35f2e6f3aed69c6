"""Gearbox, final drive and vehicle road load, reflected to the turbine shaft.

Speeds in rad/s, torques in N m, mass in kg, grade in % (positive uphill). The wheels are rigidly
coupled to the turbine through gear and final drive (no shaft compliance), so the vehicle is one inertia
``I_v`` at the turbine. The road load is the plant kernels' (``plant_sim.kernels.mechanics.road_load_nm``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .kernels.mechanics import AIR_DENSITY_KGPM3, GRAVITY_MPS2, road_load_nm

__all__ = ["AIR_DENSITY_KGPM3", "GRAVITY_MPS2", "GearboxParams", "VehicleParams", "overall_ratio",
           "road_load_at_wheel_nm", "turbine_speed_from_vehicle_radps", "vehicle_inertia_at_turbine_kgm2",
           "vehicle_speed_mps"]


@dataclass(frozen=True)
class GearboxParams:
    # 4-speed Hyundai/Mitsubishi F4A42 family (DESIGN.md §2, public data)
    ratios: tuple[float, ...] = (2.842, 1.529, 1.000, 0.712)
    final_drive_ratio: float = field(default=4.042, metadata={"min": 1.0, "max": 10.0})
    turbine_inertia_kgm2: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})  # guess


@dataclass(frozen=True)
class VehicleParams:
    mass_kg: float = field(default=1400.0, metadata={"min": 500.0, "max": 4000.0})  # incl. driver, guess
    passengers_kg: float = field(default=0.0, metadata={"min": 0.0, "max": 800.0})
    tire_radius_m: float = field(default=0.30, metadata={"min": 0.15, "max": 0.6})  # guess
    wheels_inertia_kgm2: float = field(default=4.0, metadata={"min": 0.0, "max": 20.0})  # 4 wheels, guess
    rolling_resistance: float = field(default=0.013, metadata={"min": 0.0, "max": 0.05})  # 0.012-0.015
    drag_coefficient: float = field(default=0.32, metadata={"min": 0.1, "max": 1.0})
    frontal_area_m2: float = field(default=2.1, metadata={"min": 0.5, "max": 6.0})


def overall_ratio(g: GearboxParams, gear: int) -> float:
    """Turbine speed / wheel speed in ``gear`` (1-based)."""
    if not 1 <= gear <= len(g.ratios):
        raise ValueError(f"gear {gear} outside 1..{len(g.ratios)}")
    return g.ratios[gear - 1] * g.final_drive_ratio


def vehicle_inertia_at_turbine_kgm2(v: VehicleParams, g: GearboxParams, gear: int) -> float:
    """I_v = (m r_w^2 + I_wheels) / (r_t r_f)^2 + I_turbine."""
    r = overall_ratio(g, gear)
    m = v.mass_kg + v.passengers_kg
    return (m * v.tire_radius_m**2 + v.wheels_inertia_kgm2) / (r * r) + g.turbine_inertia_kgm2


def road_load_at_wheel_nm(v: VehicleParams, speed_mps: float, grade_pct: float) -> float:
    """T_l = r_w (m g f_r cos + 0.5 rho C_d A v|v| + m g sin(grade)); rolling resistance opposes motion."""
    return road_load_nm(float(v.mass_kg), float(v.passengers_kg), float(v.tire_radius_m), float(v.rolling_resistance),
                        float(v.drag_coefficient), float(v.frontal_area_m2), float(speed_mps), float(grade_pct))


def turbine_speed_from_vehicle_radps(v: VehicleParams, g: GearboxParams, gear: int, speed_mps: float) -> float:
    return speed_mps / v.tire_radius_m * overall_ratio(g, gear)


def vehicle_speed_mps(v: VehicleParams, g: GearboxParams, gear: int, w_t_radps: float) -> float:
    return w_t_radps / overall_ratio(g, gear) * v.tire_radius_m
