"""Mechanical plant (DESIGN.md section 2): converter, clutch, driveline, stick/slip and the fixed-step Plant.

Every test compares a number from the plant code with an independent answer: a closed form written
out here, a hand-computed literal, a scipy root (brentq) or a scipy reference integration (solve_ivp).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from plant_sim import actuator as act
from plant_sim.clutch import ClutchParams, clutch_gain_nm_per_bar, slipping_torque_nm
from plant_sim.driveline import GearboxParams, VehicleParams, road_load_at_wheel_nm, vehicle_inertia_at_turbine_kgm2
from plant_sim.engine import Engine, EngineParams
from plant_sim.model import Plant, PlantInputs, PlantParams, PlantParts, plant_rhs
from plant_sim.torque_converter import (
    CAPACITY_K_RPM_PER_SQRT_LBFFT,
    LBFFT_TO_NM,
    SPEED_RATIO_GRID,
    TORQUE_RATIO,
    TorqueConverter,
    TorqueConverterParams,
)

RPM = 60.0 / (2.0 * math.pi)  # rad/s -> rpm, written out independently of the plant module
K_STALL = 186.0               # rpm / sqrt(N m), DESIGN.md default


def _kph(v):
    return v / 3.6


# ------------------------------------------------------------------------------------------------
# 1. open converter at stall

def _stall_run(params: PlantParams):
    """Vehicle held by a huge mass (w_t stays ~0), WOT, duty 0 (P_c < 0): run until n_e is steady."""
    plant = Plant(params, PlantInputs(throttle_pct=100.0, duty_pct=0.0, grade_pct=0.0, gear=1), 0.0, 1000.0)
    assert plant.pressure_bar < 0.0  # duty 0: disengage side higher, clutch open
    prev = None
    for _ in range(40):  # at most 20 s
        plant.advance(0.5)
        n = plant.w_e * RPM
        if prev is not None and abs(n - prev) < 1e-3:
            break
        prev = n
    else:
        pytest.fail("engine speed did not settle at stall")
    return plant


def _stall_root_rpm(engine_params: EngineParams) -> float:
    """Independent answer: T_e(WOT, n) = (n / K_stall)^2, root by brentq on the engine map."""
    engine = Engine(engine_params)
    return brentq(lambda n: engine.torque_request_nm(100.0, n / RPM) - (n / K_STALL) ** 2, 1000.0, 6000.0,
                  xtol=1e-9)


def _check_stall(plant: Plant, n_ref: float):
    n = plant.w_e * RPM
    t_p, _ = plant.parts.converter.torques(plant.w_e, plant.w_t)
    assert abs(plant.w_t * RPM) < 0.1  # vehicle held
    assert plant.pressure_bar < 0.0
    # README "Other plant checks": stall speed 2310.8 rpm (half a unit of the last digit), the root within 1e-5 %
    assert n == pytest.approx(2310.8, abs=0.05)
    assert abs(n - n_ref) / n_ref < 1e-7, f"stall speed {n:.4f} rpm vs {n_ref:.4f} rpm"
    assert abs(t_p - (n / K_STALL) ** 2) / t_p < 0.02
    assert abs(plant.t_e - t_p) / t_p < 0.02, f"T_e {plant.t_e:.1f} N m vs T_p {t_p:.1f} N m"


# Regression: the clutch's viscous term c*y once acted with the clutch open and dragged the stall to
# 839 rpm (against 2311 rpm); it now fades in with pressure (clutch.effective_damping_nms_per_rad).
def test_stall_speed_open_converter_default_params():
    params = PlantParams(vehicle=VehicleParams(mass_kg=1e9))
    _check_stall(_stall_run(params), _stall_root_rpm(params.engine))


def test_stall_speed_open_converter_without_clutch_drag():
    """Same stall with c = 0 (open clutch transmits nothing): measured 2310.8331 rpm vs brentq 2310.8332 rpm."""
    params = PlantParams(vehicle=VehicleParams(mass_kg=1e9), clutch=ClutchParams(damping_nms_per_rad=0.0))
    n_ref = _stall_root_rpm(params.engine)
    assert 2000.0 < n_ref < 2600.0  # a plausible stall speed for a 2.0 L engine and K_stall = 186
    _check_stall(_stall_run(params), n_ref)


# ------------------------------------------------------------------------------------------------
# 2. converter tables and edge cases

def test_converter_finite_on_grid_including_edges():
    tc = TorqueConverter(TorqueConverterParams())
    speeds = [-5.0, -1e-3, 0.0, 1e-9, 1e-3, 1.0, 50.0, 100.0, 250.0, 400.0, 700.0]
    for w_e in speeds:
        for w_t in speeds + [w_e, w_e * (1 - 1e-12), w_e * (1 + 1e-12)]:
            t_p, t_t = tc.torques(w_e, w_t)
            assert math.isfinite(t_p) and math.isfinite(t_t), (w_e, w_t)
            assert abs(t_p) < 1e4 and abs(t_t) < 2.5e4
    assert tc.torques(0.0, 0.0) == (0.0, 0.0)
    # SR exactly 1: coupling point, no fluid torque without slip
    for w in (1e-6, 10.0, 300.0):
        assert tc.torques(w, w) == (0.0, 0.0)


def test_converter_continuity_at_coupling_and_drive_coast_boundary():
    tc = TorqueConverter(TorqueConverterParams())
    w = 200.0
    for d in (1e-4, 1e-6, 1e-8):
        drive = tc.torques(w, w * (1.0 - d))
        coast = tc.torques(w * (1.0 - d), w)
        # capacity falls linearly to 0 at SR = 1 from its value at SR = 0.94: |T| ~ c(0.94) n^2 d / 0.06
        bound = 2.0 * (w * RPM / tc.k_rpm_per_sqrt_nm[-1]) ** 2 * d / 0.06
        for t in drive + coast:
            assert abs(t) <= bound
        assert drive[0] > 0.0 and drive[1] > 0.0 and coast[0] < 0.0 and coast[1] < 0.0
    # continuity across each table point of the drive side
    for sr in SPEED_RATIO_GRID[1:] + (1.0,):
        lo = tc.torques(w, w * (sr - 1e-9))
        hi = tc.torques(w, w * min(sr + 1e-9, 1.0))
        # a jump would be O(1) N m; the slope over 2e-9 of SR gives < 1e-5 N m here
        assert lo[0] == pytest.approx(hi[0], rel=1e-6, abs=1e-5)
        assert lo[1] == pytest.approx(hi[1], rel=1e-6, abs=1e-5)


def test_converter_stall_torque_and_unit_conversion():
    tc = TorqueConverter(TorqueConverterParams())
    for n in (800.0, 2000.0, 3500.0):
        t_p, t_t = tc.torques(n / RPM, 0.0)
        assert t_p == pytest.approx((n / K_STALL) ** 2, rel=1e-12)
        assert t_t == pytest.approx(2.232 * t_p, rel=1e-12)
    # 1 lbf ft = 0.3048 m x 4.4482216152605 N
    assert LBFFT_TO_NM == pytest.approx(0.3048 * 4.4482216152605, rel=1e-15)
    # By hand: K(0) = 137.47 rpm/sqrt(lbf ft); at 2000 rpm T_p = (2000/137.47)^2 = 211.6626 lbf ft
    # = 286.9760 N m, i.e. K(0) = 137.47 / sqrt(1.355818) = 118.0612 rpm/sqrt(N m). A converter scaled to
    # that K(0) is the unscaled table in N m: at SR 0.5 (K 140.37) T_p = (2000/140.37)^2 lbf ft
    # = 275.2408 N m.
    raw = TorqueConverter(TorqueConverterParams(stall_capacity_k_rpm_per_sqrt_nm=118.0612))
    assert raw.torques(2000.0 / RPM, 0.0)[0] == pytest.approx(286.9760, rel=1e-5)
    assert raw.torques(2000.0 / RPM, 1000.0 / RPM)[0] == pytest.approx(275.2408, rel=1e-5)
    # the default table is the SAE shape scaled to K_stall
    for k_lbf, k_nm in zip(CAPACITY_K_RPM_PER_SQRT_LBFFT, tc.k_rpm_per_sqrt_nm):
        assert k_nm == pytest.approx(K_STALL * k_lbf / 137.47, rel=1e-12)


# ------------------------------------------------------------------------------------------------
# 3. lock-up: stick, then break-away

def test_tcc_locks_and_unlocks():
    p = PlantParams()
    plant = Plant(p, PlantInputs(throttle_pct=30.0, duty_pct=95.0, grade_pct=0.0, gear=4), _kph(70.0), 100.0)
    assert plant.pressure_bar > 3.5  # ~3.9 bar: capacity ~105 N m against ~37 N m engine torque
    t_lock = None
    while plant.t_s < 1.0 - 1e-9 and t_lock is None:
        plant.step()
        if plant.locked:
            t_lock = plant.t_s
    assert t_lock is not None, "TCC did not lock within 1 s at 95 % duty"
    # locked for 5 s: max |slip| (measured 0 rpm; the lock is rigid) and the single-inertia motion
    w0, te0 = plant.w_e, plant.t_e
    n_lock, max_slip, ws = int(round(5.0 / p.step_s)), 0.0, []
    for k in range(n_lock):
        plant.step()
        max_slip = max(max_slip, abs(plant.w_e - plant.w_t) * RPM)
        if (k + 1) % 100 == 0:
            ws.append(plant.w_e)
    assert plant.locked and plant.lock_events == 1
    assert max_slip == 0.0, f"locked max |slip| {max_slip:.3g} rpm"  # README: 0 rpm (the lock is rigid)
    # independent: (I_e + I_v) dw/dt = T_e - T_l / (r_t r_f) (T_p = T_t = 0 at SR = 1), T_e lag
    eng, veh = Engine(p.engine), p.vehicle
    ratio = p.gearbox.ratios[3] * p.gearbox.final_drive_ratio
    i_tot = p.engine_inertia_kgm2 + vehicle_inertia_at_turbine_kgm2(veh, p.gearbox, 4)

    def locked_rhs(_t, y):
        t_l = road_load_at_wheel_nm(veh, y[0] / ratio * veh.tire_radius_m, 0.0)
        return [(y[1] - t_l / ratio) / i_tot,
                (eng.torque_request_nm(30.0, y[0]) - y[1]) / p.engine.torque_lag_s]
    t_eval = np.arange(1, 51) * 0.1
    ref = solve_ivp(locked_rhs, (0.0, 5.0), [w0, te0], method="LSODA", t_eval=t_eval, rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(np.array(ws) - ref.y[0])) * RPM < 0.05  # measured ~1e-4 rpm
    # duty 55 % (P_c ~ -0.2 bar): capacity falls below the torque to hold -> slip grows
    plant.inputs.duty_pct = 55.0
    t_drop, t_break, t_10, p_prev = plant.t_s, None, None, plant.pressure_bar
    while plant.t_s < t_drop + 1.0 - 1e-9:
        te_before, w_before = plant.t_e, plant.w_e
        plant.step()
        if t_break is None and not plant.locked:
            t_break = plant.t_s
            # independent hold torque: T_hold = T_e - I_e * (T_e - T_l/ratio) / (I_e + I_v)
            t_l = road_load_at_wheel_nm(veh, w_before / ratio * veh.tire_radius_m, 0.0)
            hold = te_before - p.engine_inertia_kgm2 * (te_before - t_l / ratio) / i_tot
            k_c = clutch_gain_nm_per_bar(p.clutch)
            # broke away at the first step it could not hold
            assert k_c * plant.pressure_bar < hold <= k_c * p_prev
        p_prev = plant.pressure_bar
        if t_10 is None and (plant.w_e - plant.w_t) * RPM > 10.0:
            t_10 = plant.t_s
    assert t_break is not None and t_10 is not None, "TCC did not unlock within 1 s of duty 55 %"
    # README "Other plant checks": break-away 36 ms after the duty drop (1 ms steps: half a step of tolerance);
    # slip > 10 rpm after 45 ms (the actuator, ~5 Hz, within one period)
    assert t_break - t_drop == pytest.approx(0.036, abs=5e-4)
    assert t_10 - t_drop < 0.2
    assert (plant.w_e - plant.w_t) * RPM > 10.0  # drive: the engine runs up, positive slip


# ------------------------------------------------------------------------------------------------
# 4. fixed-step Plant vs solve_ivp of plant_rhs

def _duty(t):
    """Between 62 and 70 %: a slow and a 2 Hz component (exercises the ~5 Hz actuator)."""
    return 66.0 + 2.5 * math.sin(2 * math.pi * 0.3 * t) + 1.5 * math.sin(2 * math.pi * 2.0 * t + 1.0)


def test_plant_matches_solve_ivp_while_slipping():
    p = PlantParams()
    u = PlantInputs(throttle_pct=35.0, duty_pct=_duty(0.0), grade_pct=2.5, gear=3)
    plant = Plant(p, u, _kph(60.0), 100.0)
    x0 = plant.state_vector()
    ts = np.arange(0, 1001) * 0.01
    got = []
    for k in range(len(ts)):
        o = plant.outputs()
        got.append((o.slip_rpm, o.engine_speed_radps * RPM, plant.pressure_bar, o.locked))
        if k == len(ts) - 1:
            break
        for _ in range(10):
            plant.inputs.duty_pct = _duty(plant.t_s + 0.5 * p.step_s)  # duty held over 1 ms, midpoint value
            plant.step()
    got = np.array(got)
    assert not got[:, 3].any() and got[:, 0].min() > 20.0  # stays slipping (measured 48..100 rpm)
    parts = PlantParts(p, 3)

    def rhs(t, x):
        u_t = PlantInputs(throttle_pct=35.0, duty_pct=_duty(t), grade_pct=2.5, gear=3)
        return plant_rhs(t, x, u_t, p, parts)
    ref = solve_ivp(rhs, (0.0, 10.0), x0, method="LSODA", t_eval=ts, rtol=1e-8, atol=1e-9)
    assert ref.status == 0
    slip_ref = (ref.y[0] - ref.y[1]) * RPM
    n_ref = ref.y[0] * RPM
    p_ref = np.array([act.actuator_output_bar(ref.y[3:, k], p.actuator) for k in range(len(ts))])
    err_slip = np.max(np.abs(got[:, 0] - slip_ref))
    err_n = np.max(np.abs(got[:, 1] - n_ref))
    err_p = np.max(np.abs(got[:, 2] - p_ref))
    # README "Other plant checks": max error 0.040 rpm slip, 0.0004 bar P_c (half a unit of the last digit);
    # engine speed 0.039 rpm. Sources: engine request and road load held over 1 ms, duty held over 1 ms, the
    # actuator's sub-steps; far below the ~0.2 bar pressure ripple and the 0.1 rpm slip resolution on CAN.
    assert err_slip == pytest.approx(0.040, abs=5e-4), err_slip
    assert err_n == pytest.approx(0.039, abs=5e-4), err_n
    assert err_p == pytest.approx(0.0004, abs=5e-5), err_p


# ------------------------------------------------------------------------------------------------
# 5. signs and energy

def test_clutch_torque_signs_and_friction_power():
    cp = ClutchParams()
    k_c = clutch_gain_nm_per_bar(cp)
    # k_c = (2/3) pi mu N_f (R_o^3 - R_i^3) 1e5 = (2/3) pi 0.12 (0.125^3 - 0.095^3) 1e5 = 27.539 N m/bar
    assert k_c == pytest.approx(27.5392, rel=1e-4)
    for slip in (-50.0, -1.0, -1e-6, 1e-6, 1.0, 50.0):
        for p_bar in (-1.0, 0.0, 0.5, 4.0):
            t_c = slipping_torque_nm(cp, k_c, slip, p_bar)
            assert t_c * slip >= 0.0  # friction power is dissipated, never generated
            if slip > 0 and p_bar > 0:
                assert t_c > 0.0
                assert t_c == pytest.approx(cp.damping_nms_per_rad * slip + k_c * p_bar, rel=1e-12)
    # open clutch (P_c <= 0) transmits nothing; the viscous term fades in over damping_fade_bar (0.2 bar)
    assert slipping_torque_nm(cp, k_c, 2.0, -1.0) == 0.0
    assert slipping_torque_nm(cp, k_c, 2.0, 0.1) == pytest.approx(0.5 * cp.damping_nms_per_rad * 2.0 + k_c * 0.1)


def test_drive_open_clutch_slip_positive_and_coast_torques_negative():
    p = PlantParams()
    drive = Plant(p, PlantInputs(throttle_pct=30.0, duty_pct=0.0, grade_pct=0.0, gear=4), _kph(40.0), 100.0)
    slips = []
    for _ in range(3000):
        drive.step()
        slips.append(drive.w_e - drive.w_t)
    assert min(slips) > 0.0 and not drive.locked  # measured ~121 rpm
    t_p, t_t = drive.parts.converter.torques(drive.w_e, drive.w_t)
    sr = drive.w_t / drive.w_e  # ~0.9 here: TR ~1
    tr = np.interp(sr, SPEED_RATIO_GRID + (1.0,), TORQUE_RATIO + (1.0,))
    assert t_p > 0.0 and t_t == pytest.approx(tr * t_p, rel=1e-9)
    coast = Plant(p, PlantInputs(throttle_pct=0.0, duty_pct=0.0, grade_pct=0.0, gear=4), _kph(80.0), 0.0)
    coast.advance(3.0)
    assert coast.t_e < 0.0 and coast.w_e < coast.w_t  # engine braking: turbine drives the impeller
    t_p, t_t = coast.parts.converter.torques(coast.w_e, coast.w_t)
    assert t_p < 0.0 and t_t < 0.0  # measured -5.8 N m each at -32 rpm slip
    tc = coast.parts.converter
    for w_e, w_t in ((100.0, 120.0), (0.0, 50.0), (200.0, 200.5)):
        assert all(t < 0.0 for t in tc.torques(w_e, w_t))


# ------------------------------------------------------------------------------------------------
# 6. road load and inertia, closed form

def test_road_load_closed_form_and_vehicle_inertia():
    v = VehicleParams()
    speed, grade = _kph(60.0), 2.5
    a = math.atan(grade / 100.0)
    m, g = 1400.0, 9.81
    expected = 0.30 * (m * g * 0.013 * math.cos(a) + 0.5 * 1.2 * 0.32 * 2.1 * speed**2 + m * g * math.sin(a))
    assert expected == pytest.approx(190.1187, rel=1e-6)
    assert road_load_at_wheel_nm(v, speed, grade) == pytest.approx(expected, rel=1e-12)
    # (m r_w^2 + I_wheels) / (r_t r_f)^2 + I_turbine = (1400 0.09 + 4) / (0.712 4.042)^2 + 0.05
    i_v = vehicle_inertia_at_turbine_kgm2(v, GearboxParams(), 4)
    assert i_v == pytest.approx((1400 * 0.09 + 4.0) / (0.712 * 4.042) ** 2 + 0.05, rel=1e-12)
    assert i_v == pytest.approx(15.7, abs=0.1)
