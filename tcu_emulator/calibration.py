"""The TCU's parameter records as its configuration gives them: the task, the slip controller, the drivetrain.

Plain frozen dataclasses (units in the names, ranges in ``metadata``), apart from the modules that run them so
that reading a configuration (``hil.core.tcu_config``: every ``hil`` command) loads no numba kernel. Each is also
importable from the module that uses it (``tcu_emulator.node``, ``controller``, ``drivetrain_model``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from tcc_can.e2e import E2ESupervisionParams
from tcu_emulator.command_plausibility import CommandPlausibilityParams
from tcu_emulator.plausibility import InputPlausibilityLimits
from tcu_emulator.shift_schedule import ShiftScheduleParams

__all__ = ["DrivetrainCalibration", "SlipControllerParams", "TcuParams"]


@dataclass(frozen=True)
class TcuParams:
    cycle_s: float = field(default=0.01, metadata={"min": 0.001, "max": 0.1})
    input_timeout_cycles: int = field(default=5, metadata={"min": 1, "max": 100})
    # PT_TransStatus comes every 10 cycles: older than this, the model's reference oil temperature is used
    oil_temp_timeout_cycles: int = field(default=30, metadata={"min": 1, "max": 1000})
    duty_min_pct: float = field(default=0.0, metadata={"min": 0.0, "max": 100.0})
    duty_max_pct: float = field(default=100.0, metadata={"min": 0.0, "max": 100.0})
    e2e: E2ESupervisionParams = E2ESupervisionParams()
    plausibility: InputPlausibilityLimits = InputPlausibilityLimits()  # what a car can have (E2E-valid inputs)
    # the solenoid current read-back against the commanded duty: a lost command holds the slip integrator
    command_plausibility: CommandPlausibilityParams = CommandPlausibilityParams()
    # the gear and lock-up schedules, used where a scenario lets the TCU shift (tcu_emulator.shift_schedule)
    shift_schedule: ShiftScheduleParams = ShiftScheduleParams()


@dataclass(frozen=True)
class SlipControllerParams:
    kp_bar_per_rpm: float = field(default=0.004, metadata={"min": 0.0, "max": 1.0})
    ki_bar_per_rpm_s: float = field(default=0.02, metadata={"min": 0.0, "max": 10.0})
    pressure_min_bar: float = field(default=-1.0, metadata={"min": -5.0, "max": 0.0})
    pressure_max_bar: float = field(default=4.0, metadata={"min": 0.0, "max": 10.0})
    feedforward: bool = True
    # cascade (paper's "precise feedback control"): an inner PI closes on the *estimated* pressure
    cascade: bool = False
    inner_kp: float = field(default=0.3, metadata={"min": 0.0, "max": 10.0})        # bar per bar
    inner_ki_per_s: float = field(default=4.0, metadata={"min": 0.0, "max": 100.0})  # bar per bar s
    inner_correction_max_bar: float = field(default=1.0, metadata={"min": 0.0, "max": 5.0})


@dataclass(frozen=True)
class DrivetrainCalibration:
    """Nominal values the TCU is calibrated with (not the plant's truth)."""

    engine_inertia_kgm2: float = field(default=0.2, metadata={"min": 0.01, "max": 2.0})
    vehicle_inertia_by_gear_kgm2: tuple[float, ...] = (1.04, 3.45, 8.01, 15.74)  # at the turbine, 1400 kg
    clutch_gain_nm_per_bar: float = field(default=27.5, metadata={"min": 1.0, "max": 200.0})
    damping_nms_per_rad: float = field(default=1.0, metadata={"min": 0.0, "max": 10.0})
    damping_fade_bar: float = field(default=0.2, metadata={"min": 1e-3, "max": 2.0})  # damping fades in below
    # converter calibration: speed ratio grid, K [rpm/sqrt(N m)], torque ratio (drive side only)
    converter_speed_ratio: tuple[float, ...] = ()
    converter_k_rpm_per_sqrt_nm: tuple[float, ...] = ()
    converter_torque_ratio: tuple[float, ...] = ()
    # road load at the turbine in N m: a0 + a2 * v^2 (v in m/s) divided by overall ratio
    road_load_a0_n: float = 180.0    # m g f_r, 1400 kg, f_r 0.013
    road_load_a2_n_per_mps2: float = 0.40  # 0.5 rho C_d A
    tire_radius_m: float = 0.30
    overall_ratio_by_gear: tuple[float, ...] = (11.487, 6.180, 4.042, 2.878)
