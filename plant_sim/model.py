"""Plant assembly: engine, torque converter with lock-up clutch, gearbox, vehicle and hydraulic actuator.

State (slipping): x = [w_e (rad/s), w_t (rad/s), T_e (N m, engine torque after its lag), actuator...].
Mechanics (DESIGN.md §2, paper Eq. 1):

    I_e dw_e/dt = T_e - T_p - T_c
    I_v dw_t/dt = T_t + T_c - T_l / (r_t r_f)
    dT_e/dt     = (T_req(throttle, w_e) - T_e) / tau

``plant_rhs`` is the continuous right-hand side for ``scipy.integrate.solve_ivp`` (slipping phase).
``Plant`` is the fixed-step integrator the plant node runs: each ``step_s`` (1 ms) it advances the
actuator with its own stable stepper, holds P_c, and advances the mechanics with RK4; the engine torque
request and the road load are evaluated once per step (held over 1 ms). The lock-up clutch sticks when
slip crosses zero and the capacity holds the torque it must transmit; it breaks away when it cannot.
The step is one numba kernel (``plant_sim.kernels.plant_step``, mechanics in ``plant_sim.kernels.mechanics``)
over the state arrays and the constants packed once per gear (``PlantParts.constants``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import actuator as act
from .actuator_stepper import ActuatorStepper
from .clutch import (
    ClutchParams,
    clutch_gain_nm_per_bar,
    slipping_torque_nm,
)
from .driveline import (
    GearboxParams,
    VehicleParams,
    overall_ratio,
    road_load_at_wheel_nm,
    turbine_speed_from_vehicle_radps,
    vehicle_inertia_at_turbine_kgm2,
)
from .engine import Engine, EngineParams
from .kernels.mechanics import (
    MECH_STATE,
    MECHANICS_CONSTANTS,
    S_LOCK_EVENTS,
    S_LOCKED,
    S_PRESSURE_BAR,
    S_T_E,
    S_T_S,
    S_W_E,
    S_W_T,
)
from .kernels.plant_step import plant_steps, plant_steps_tracked
from .torque_converter import RADPS_TO_RPM, TorqueConverter, TorqueConverterParams


@dataclass(frozen=True)
class PlantParams:
    engine_inertia_kgm2: float = field(default=0.2, metadata={"min": 0.05, "max": 1.0})  # 0.15-0.25, guess
    step_s: float = field(default=0.001, metadata={"min": 1e-5, "max": 0.001})  # >= 1 kHz
    engine: EngineParams = EngineParams()
    converter: TorqueConverterParams = TorqueConverterParams()
    clutch: ClutchParams = ClutchParams()
    gearbox: GearboxParams = GearboxParams()
    vehicle: VehicleParams = VehicleParams()
    actuator: act.ActuatorParams = act.ActuatorParams()


@dataclass
class PlantInputs:
    """What drives the plant: driver throttle (%), TCC PWM duty (%), road grade (%), engaged gear, and the
    service brakes' torque at the wheels (N m, >= 0; opposes motion)."""

    throttle_pct: float = 20.0
    duty_pct: float = 0.0
    grade_pct: float = 0.0
    gear: int = 4
    brake_nm: float = 0.0


class PlantParts:
    """Parameter-derived objects built once (tables, gains, inertias) for one gear; ``constants`` packs them
    for the mechanics kernel (float64, layout ``MECHANICS_CONSTANTS``, read-only)."""

    def __init__(self, p: PlantParams, gear: int):
        self.p = p
        self.gear = gear
        self.engine = Engine(p.engine)
        self.converter = TorqueConverter(p.converter)
        self.k_c = clutch_gain_nm_per_bar(p.clutch)
        self.i_e = p.engine_inertia_kgm2
        self.i_v = vehicle_inertia_at_turbine_kgm2(p.vehicle, p.gearbox, gear)
        self.ratio = overall_ratio(p.gearbox, gear)
        e, c, v = p.engine, p.clutch, p.vehicle
        values = {
            "step_s": p.step_s, "i_e": self.i_e, "i_v": self.i_v, "ratio": self.ratio, "k_c": self.k_c,
            "torque_lag_s": e.torque_lag_s, "static_friction_ratio": c.static_friction_ratio,
            "clutch_damping": c.damping_nms_per_rad, "damping_fade_bar": c.damping_fade_bar,
            "mass_kg": v.mass_kg, "passengers_kg": v.passengers_kg, "tire_radius_m": v.tire_radius_m,
            "rolling_resistance": v.rolling_resistance, "drag_coefficient": v.drag_coefficient,
            "frontal_area_m2": v.frontal_area_m2, "friction_torque_nm": e.friction_torque_nm,
            "idle_speed_rpm": e.idle_speed_rpm, "idle_gain_nm_per_rpm": e.idle_gain_nm_per_rpm,
            "idle_torque_max_nm": e.idle_torque_max_nm, "coast_factor": p.converter.coast_factor,
        }
        self.constants = np.array([float(values[name]) for name in MECHANICS_CONSTANTS], dtype=np.float64)
        self.constants.flags.writeable = False


def plant_rhs(t_s: float, x: np.ndarray, u: PlantInputs, p: PlantParams, parts: PlantParts) -> np.ndarray:
    """dx/dt of the slipping plant (for solve_ivp reference runs). ``parts`` must match ``u.gear``."""
    w_e, w_t, t_e = x[0], x[1], x[2]
    xa = x[3:]
    p_c = act.actuator_output_bar(xa, p.actuator)
    t_p, t_t = parts.converter.torques(w_e, w_t)
    t_c = slipping_torque_nm(p.clutch, parts.k_c, w_e - w_t, p_c)
    speed_mps = w_t / parts.ratio * p.vehicle.tire_radius_m
    t_l = road_load_at_wheel_nm(p.vehicle, speed_mps, u.grade_pct) + u.brake_nm * np.tanh(speed_mps / 0.1)
    request = parts.engine.torque_request_nm(u.throttle_pct, w_e)
    dx = np.empty_like(x, dtype=float)
    dx[0] = (t_e - t_p - t_c) / parts.i_e
    dx[1] = (t_t + t_c - t_l / parts.ratio) / parts.i_v
    dx[2] = parts.engine.torque_derivative(t_e, request)
    dx[3:] = act.actuator_rhs(t_s, xa, u.duty_pct, p.actuator)
    return dx


@dataclass
class PlantOutputs:
    """Signals of the plant at the current time (the CAN frames are built from these)."""

    t_s: float = 0.0
    engine_speed_radps: float = 0.0
    turbine_speed_radps: float = 0.0
    engine_torque_nm: float = 0.0
    pressure_bar: float = 0.0
    locked: bool = False
    vehicle_speed_mps: float = 0.0

    @property
    def slip_radps(self) -> float:
        return self.engine_speed_radps - self.turbine_speed_radps

    @property
    def slip_rpm(self) -> float:
        return self.slip_radps * RADPS_TO_RPM


class Plant:
    """Fixed-step plant. ``advance(dt_s, inputs)`` integrates ``dt_s`` in steps of ``params.step_s``.

    The state is two float arrays the kernel updates in place: the mechanics (``MECH_STATE``: time s,
    w_e and w_t rad/s, T_e N m, locked, lock events, P_c bar; read and set through the attributes of those
    names) and the actuator's ``actuator.x``.
    """

    def __init__(self, params: PlantParams, inputs: PlantInputs, vehicle_speed_mps: float,
                 slip_rpm: float = 100.0, engine_torque_nm: float | None = None):
        self.params = params
        self.inputs = inputs
        self.parts = PlantParts(params, inputs.gear)
        self._s = np.zeros(len(MECH_STATE))
        w_t = turbine_speed_from_vehicle_radps(params.vehicle, params.gearbox, inputs.gear, vehicle_speed_mps)
        self.w_t = w_t
        self.w_e = w_t + slip_rpm / RADPS_TO_RPM
        self.t_e = (self.parts.engine.torque_request_nm(inputs.throttle_pct, self.w_e)
                    if engine_torque_nm is None else engine_torque_nm)
        self.locked = False
        self.t_s = 0.0
        self.actuator = ActuatorStepper(params.actuator, params.step_s, duty_pct=inputs.duty_pct)
        self.pressure_bar = act.actuator_output_bar(self.actuator.x, params.actuator)
        self.lock_events = 0
        self._steps(0)  # compiles the kernel (or loads it from numba's cache) now, not in the first cycle

    # -- the state, kept in the kernel's array ----------------------------------------------------
    @property
    def t_s(self) -> float:
        return float(self._s[S_T_S])

    @t_s.setter
    def t_s(self, value: float) -> None:
        self._s[S_T_S] = value

    @property
    def w_e(self) -> float:
        """Engine speed (rad/s)."""
        return float(self._s[S_W_E])

    @w_e.setter
    def w_e(self, value: float) -> None:
        self._s[S_W_E] = value

    @property
    def w_t(self) -> float:
        """Turbine speed (rad/s)."""
        return float(self._s[S_W_T])

    @w_t.setter
    def w_t(self, value: float) -> None:
        self._s[S_W_T] = value

    @property
    def t_e(self) -> float:
        """Engine torque after its lag (N m)."""
        return float(self._s[S_T_E])

    @t_e.setter
    def t_e(self, value: float) -> None:
        self._s[S_T_E] = value

    @property
    def locked(self) -> bool:
        return bool(self._s[S_LOCKED])

    @locked.setter
    def locked(self, value: bool) -> None:
        self._s[S_LOCKED] = 1.0 if value else 0.0

    @property
    def lock_events(self) -> int:
        return int(self._s[S_LOCK_EVENTS])

    @lock_events.setter
    def lock_events(self, value: int) -> None:
        self._s[S_LOCK_EVENTS] = value

    @property
    def pressure_bar(self) -> float:
        """P_c held over the last step (bar)."""
        return float(self._s[S_PRESSURE_BAR])

    @pressure_bar.setter
    def pressure_bar(self, value: float) -> None:
        self._s[S_PRESSURE_BAR] = value

    @property
    def kernel_arrays(self) -> tuple:
        """``plant_steps``'s first nine arguments for the engaged gear: the mechanics state and constants, the
        converter and full-load tables, the actuator state, constants and tables, its sub-step (s) and count; the
        states are updated in place by the kernel."""
        parts, actuator = self.parts, self.actuator
        return (self._s, parts.constants, parts.converter.tables, parts.engine.full_load, actuator.x,
                actuator.constants, actuator.tables, actuator.sub_step_s, actuator.n_sub)

    def set_gear(self, gear: int) -> None:
        """Change the engaged gear (instantaneous shift; turbine speed follows the vehicle)."""
        if gear == self.parts.gear:
            return
        speed_mps = self.w_t / self.parts.ratio * self.params.vehicle.tire_radius_m
        self.parts = PlantParts(self.params, gear)
        self.w_t = turbine_speed_from_vehicle_radps(self.params.vehicle, self.params.gearbox, gear, speed_mps)
        if self.locked:
            self.w_e = self.w_t
        self.inputs.gear = gear

    def _steps(self, n_steps: int) -> None:
        parts, actuator, u = self.parts, self.actuator, self.inputs
        plant_steps(self._s, parts.constants, parts.converter.tables, parts.engine.full_load, actuator.x,
                    actuator.constants, actuator.tables, actuator.sub_step_s, actuator.n_sub, float(u.duty_pct),
                    float(u.throttle_pct), float(u.grade_pct), float(u.brake_nm), n_steps)

    def step(self) -> None:
        """Advance one ``step_s``: actuator first (P_c held over the step), then the mechanics."""
        self._steps(1)

    def advance_tracked(self, dt_s: float, lagged: np.ndarray, lag_gain: float) -> None:
        """``advance(dt_s)``, with a first-order lag on P_c after every step: ``lagged[0] += lag_gain (P_c -
        lagged[0])`` (bar; a rig transducer's, ``pressure_sensor.PressureSensor``), in the same kernel call."""
        parts, actuator, u = self.parts, self.actuator, self.inputs
        plant_steps_tracked(self._s, parts.constants, parts.converter.tables, parts.engine.full_load, actuator.x,
                            actuator.constants, actuator.tables, actuator.sub_step_s, actuator.n_sub,
                            float(u.duty_pct), float(u.throttle_pct), float(u.grade_pct), float(u.brake_nm),
                            int(round(dt_s / self.params.step_s)), lagged, float(lag_gain))

    def advance(self, dt_s: float) -> None:
        """Integrate ``dt_s`` (a whole number of ``step_s``)."""
        self._steps(int(round(dt_s / self.params.step_s)))

    def outputs(self) -> PlantOutputs:
        return PlantOutputs(self.t_s, self.w_e, self.w_t, self.t_e, self.pressure_bar, self.locked,
                            self.w_t / self.parts.ratio * self.params.vehicle.tire_radius_m)

    def state_vector(self) -> np.ndarray:
        """x = [w_e, w_t, T_e, actuator states] as ``plant_rhs`` uses it."""
        return np.concatenate(([self.w_e, self.w_t, self.t_e], np.asarray(self.actuator.x, dtype=float)))
