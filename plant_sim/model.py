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
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import actuator as act
from .actuator_stepper import ActuatorStepper
from .clutch import (
    ClutchParams,
    clutch_capacity_nm,
    clutch_gain_nm_per_bar,
    effective_damping_nms_per_rad,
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
    """What drives the plant: driver throttle (%), TCC PWM duty (%), road grade (%), engaged gear."""

    throttle_pct: float = 20.0
    duty_pct: float = 0.0
    grade_pct: float = 0.0
    gear: int = 4


class PlantParts:
    """Parameter-derived objects built once (tables, gains, inertias) for one gear."""

    def __init__(self, p: PlantParams, gear: int):
        self.p = p
        self.gear = gear
        self.engine = Engine(p.engine)
        self.converter = TorqueConverter(p.converter)
        self.k_c = clutch_gain_nm_per_bar(p.clutch)
        self.i_e = p.engine_inertia_kgm2
        self.i_v = vehicle_inertia_at_turbine_kgm2(p.vehicle, p.gearbox, gear)
        self.ratio = overall_ratio(p.gearbox, gear)


def plant_rhs(t_s: float, x: np.ndarray, u: PlantInputs, p: PlantParams, parts: PlantParts) -> np.ndarray:
    """dx/dt of the slipping plant (for solve_ivp reference runs). ``parts`` must match ``u.gear``."""
    w_e, w_t, t_e = x[0], x[1], x[2]
    xa = x[3:]
    p_c = act.actuator_output_bar(xa, p.actuator)
    t_p, t_t = parts.converter.torques(w_e, w_t)
    t_c = slipping_torque_nm(p.clutch, parts.k_c, w_e - w_t, p_c)
    speed_mps = w_t / parts.ratio * p.vehicle.tire_radius_m
    t_l = road_load_at_wheel_nm(p.vehicle, speed_mps, u.grade_pct)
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
    """Fixed-step plant. ``advance(dt_s, inputs)`` integrates ``dt_s`` in steps of ``params.step_s``."""

    def __init__(self, params: PlantParams, inputs: PlantInputs, vehicle_speed_mps: float,
                 slip_rpm: float = 100.0, engine_torque_nm: float | None = None):
        self.params = params
        self.inputs = inputs
        self.parts = PlantParts(params, inputs.gear)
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

    # -- one fixed step ---------------------------------------------------------------------------
    def _slip_derivs(self, w_e, w_t, t_e, request, t_l_turbine, friction_nm, damping):
        """Slipping-phase derivatives; ``friction_nm`` = capacity x the slip direction at the step start
        (held over the step so RK4's stages never see the friction flip sign at zero slip)."""
        t_p, t_t = self.parts.converter.torques(w_e, w_t)
        t_c = damping * (w_e - w_t) + friction_nm
        tau = self.params.engine.torque_lag_s
        return ((t_e - t_p - t_c) / self.parts.i_e, (t_t + t_c - t_l_turbine) / self.parts.i_v,
                (request - t_e) / tau)

    def _hold_torque_nm(self, w, t_e, t_l_turbine):
        """Clutch torque needed to keep w_e = w_t = w, and the common acceleration (rad/s^2)."""
        t_p, t_t = self.parts.converter.torques(w, w)
        i_e, i_v = self.parts.i_e, self.parts.i_v
        accel = (t_e - t_p + t_t - t_l_turbine) / (i_e + i_v)
        return t_e - t_p - i_e * accel, accel

    def step(self) -> None:
        """Advance one ``step_s``: actuator first (P_c held over the step), then the mechanics."""
        p = self.params
        h = p.step_s
        u = self.inputs
        self.pressure_bar = p_c = self.actuator.step(self.t_s, u.duty_pct)
        cap = clutch_capacity_nm(self.parts.k_c, p_c)
        damping = effective_damping_nms_per_rad(p.clutch, p_c)
        w_e, w_t, t_e = self.w_e, self.w_t, self.t_e
        speed_mps = w_t / self.parts.ratio * p.vehicle.tire_radius_m
        t_l_turbine = road_load_at_wheel_nm(p.vehicle, speed_mps, u.grade_pct) / self.parts.ratio
        request = self.parts.engine.torque_request_nm(u.throttle_pct, w_e)
        tau = p.engine.torque_lag_s
        if self.locked:
            hold, _ = self._hold_torque_nm(w_e, t_e, t_l_turbine)
            if abs(hold) <= cap * p.clutch.static_friction_ratio:
                # locked: one inertia I_e + I_v; RK4 on (w, T_e)
                def f(w, te):
                    return self._hold_torque_nm(w, te, t_l_turbine)[1], (request - te) / tau
                k1 = f(w_e, t_e)
                k2 = f(w_e + 0.5 * h * k1[0], t_e + 0.5 * h * k1[1])
                k3 = f(w_e + 0.5 * h * k2[0], t_e + 0.5 * h * k2[1])
                k4 = f(w_e + h * k3[0], t_e + h * k3[1])
                w = w_e + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                self.w_e = self.w_t = w
                self.t_e = t_e + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
                self.t_s += h
                return
            self.locked = False
        d = self._slip_derivs
        old_slip = w_e - w_t
        if old_slip == 0.0:  # just broke away: slip in the direction of the torque the clutch could not hold
            hold, _ = self._hold_torque_nm(w_e, t_e, t_l_turbine)
            direction = 1.0 if hold > 0.0 else -1.0
        else:
            direction = 1.0 if old_slip > 0.0 else -1.0
        cap = direction * cap
        k1 = d(w_e, w_t, t_e, request, t_l_turbine, cap, damping)
        k2 = d(w_e + 0.5 * h * k1[0], w_t + 0.5 * h * k1[1], t_e + 0.5 * h * k1[2], request, t_l_turbine, cap, damping)
        k3 = d(w_e + 0.5 * h * k2[0], w_t + 0.5 * h * k2[1], t_e + 0.5 * h * k2[2], request, t_l_turbine, cap, damping)
        k4 = d(w_e + h * k3[0], w_t + h * k3[1], t_e + h * k3[2], request, t_l_turbine, cap, damping)
        new_w_e = w_e + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        new_w_t = w_t + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        self.t_e = t_e + h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        new_slip = new_w_e - new_w_t
        if new_slip * direction <= 0.0:
            # slip reached zero inside the step: stick if the clutch can hold the common motion
            i_e, i_v = self.parts.i_e, self.parts.i_v
            w = (i_e * new_w_e + i_v * new_w_t) / (i_e + i_v)  # momentum-conserving lock-up
            hold, _ = self._hold_torque_nm(w, self.t_e, t_l_turbine)
            if abs(hold) <= abs(cap) * p.clutch.static_friction_ratio:
                new_w_e = new_w_t = w
                self.locked = True
                self.lock_events += 1
        self.w_e, self.w_t = new_w_e, new_w_t
        self.t_s += h

    def advance(self, dt_s: float) -> None:
        """Integrate ``dt_s`` (a whole number of ``step_s``)."""
        n = int(round(dt_s / self.params.step_s))
        for _ in range(n):
            self.step()

    def outputs(self) -> PlantOutputs:
        return PlantOutputs(self.t_s, self.w_e, self.w_t, self.t_e, self.pressure_bar, self.locked,
                            self.w_t / self.parts.ratio * self.params.vehicle.tire_radius_m)

    def state_vector(self) -> np.ndarray:
        """x = [w_e, w_t, T_e, actuator states] as ``plant_rhs`` uses it."""
        return np.concatenate(([self.w_e, self.w_t, self.t_e], np.asarray(self.actuator.x, dtype=float)))
