"""The drive cycle's parts: the shipped WLTC class 3b trace against the regulation's figures (GTR No. 15:
1800 s, v_max 131.3 km/h, 23.27 km; the sum of the 1 Hz samples is the wltp package's checksum 83758.6 km/h),
the driver (plant side), the brake in the plant, the TCU's shift and lock-up schedules."""
import math

import numpy as np
import pytest

from hil.core import metrics
from hil.core.config_loader import ConfigError
from hil.core.drive_cycle import load_speed_trace
from plant_sim.driver import DriveCycleDriver, DriverParams
from plant_sim.model import Plant, PlantInputs, PlantParams, plant_rhs
from tcu_emulator.shift_schedule import ShiftSchedule, ShiftScheduleParams


def test_wltc_class3b_length_max_speed_distance():
    trace = load_speed_trace("wltc_class3b")
    assert len(trace.t_s) == 1801 and trace.t_s[0] == 0.0 and trace.duration_s == 1800.0
    assert max(trace.speed_kph) == 131.3
    assert trace.distance_km() == pytest.approx(23.27, abs=0.005)
    assert sum(trace.speed_kph) == pytest.approx(83758.6, abs=0.05)
    assert trace.speed_kph[0] == trace.speed_kph[-1] == 0.0


def test_unknown_cycle_and_bad_rows_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="known: wltc_class3b"):
        load_speed_trace("nedc-nope")
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,speed_kph\n0,0\n0,5\n")
    with pytest.raises(ConfigError, match="row 3"):
        load_speed_trace(str(bad))


# -- the driver (plant side) ------------------------------------------------------------------------------
def test_driver_opens_the_throttle_below_the_trace_and_brakes_above_it():
    params = DriverParams(kp_pct_per_kph=5.0, ki_pct_per_kph_s=0.0, preview_s=0.0, brake_max_nm=2000.0)
    driver = DriveCycleDriver((0.0, 10.0), (0.0, 100.0), params)
    assert driver.target_kph(5.0) == 50.0 and driver.target_kph(20.0) == 100.0
    assert driver.step(5.0, 46.0, 0.01) == (20.0, 0.0)  # 4 km/h slow: 5 %/kph x 4
    assert driver.step(5.0, 54.0, 0.01) == (0.0, 400.0)  # 4 km/h fast: 20 % pedal of 2000 N m
    assert driver.step(5.0, 0.0, 0.01) == (100.0, 0.0)  # saturated


def test_driver_integral_holds_a_steady_error_to_zero_and_does_not_wind_up():
    driver = DriveCycleDriver((0.0, 100.0), (50.0, 50.0), DriverParams(kp_pct_per_kph=0.0, ki_pct_per_kph_s=2.0))
    for _ in range(100):  # 1 km/h slow for 1 s: the integral grows 2 %/s
        driver.step(0.0, 49.0, 0.01)
    assert driver.integral_pct == pytest.approx(2.0)
    for _ in range(10000):  # 100 s far below: the pedal saturates, the integral stops at the pedal range
        driver.step(0.0, 0.0, 0.01)
    assert driver.integral_pct == 100.0
    driver.step(0.0, 60.0, 0.01)  # above the trace: integrates down at once
    assert driver.integral_pct < 100.0


def test_driver_looks_preview_s_ahead():
    driver = DriveCycleDriver((0.0, 10.0), (0.0, 100.0), DriverParams(kp_pct_per_kph=1.0, ki_pct_per_kph_s=0.0,
                                                                      preview_s=1.0))
    assert driver.step(4.0, 40.0, 0.01)[0] == pytest.approx(10.0)  # the trace at 5 s: 50 km/h


# -- the brake in the plant ----------------------------------------------------------------------------
def test_brake_torque_decelerates_the_vehicle_inertia_as_newton_says():
    """One 1 ms step with the clutch open: the brake adds B tanh(v/0.1) / ratio to the load at the turbine,
    so w_t falls by h B / (ratio I_v) more than without it (first order in h; converter feedback negligible)."""
    def stepped(brake_nm: float) -> Plant:
        plant = Plant(PlantParams(), PlantInputs(throttle_pct=20.0, gear=2, brake_nm=brake_nm), 50 / 3.6, 150.0)
        plant.step()
        return plant
    free, braked = stepped(0.0), stepped(2000.0)
    parts = free.parts
    speed_mps = 50 / 3.6
    expected = 0.001 * 2000.0 * math.tanh(speed_mps / 0.1) / (parts.ratio * parts.i_v)
    assert free.w_t - braked.w_t == pytest.approx(expected, rel=1e-3)
    rhs = plant_rhs(0.0, Plant(PlantParams(), PlantInputs(gear=2), 50 / 3.6).state_vector(), PlantInputs(gear=2,
                    brake_nm=2000.0), PlantParams(), parts)[1] - plant_rhs(
        0.0, Plant(PlantParams(), PlantInputs(gear=2), 50 / 3.6).state_vector(), PlantInputs(gear=2), PlantParams(),
        parts)[1]
    assert rhs == pytest.approx(-expected / 0.001, rel=1e-9)


def test_a_braked_car_at_rest_stays_at_rest_against_the_converters_creep():
    plant = Plant(PlantParams(), PlantInputs(throttle_pct=0.0, gear=1, brake_nm=3300.0), 0.0, 750.0)
    plant.advance(5.0)
    assert abs(plant.outputs().vehicle_speed_mps) < 0.02  # creep held to under 2 cm/s, never backwards
    assert plant.outputs().vehicle_speed_mps >= 0.0


# -- the TCU's shift and lock-up schedules -------------------------------------------------------------
def _schedule(**kw) -> ShiftSchedule:
    return ShiftSchedule(ShiftScheduleParams(**kw), 4)


def test_upshift_at_the_up_line_released_clutch_first_then_the_request_then_reapply():
    s = _schedule()
    assert s.up_kph(1, 0.0) == 18.0 and s.up_kph(1, 45.0) == pytest.approx(34.0) and s.up_kph(3, 100.0) == 135.0
    assert s.update(0.0, 17.9, 5.0, 1) is False and s.requested_gear == 1  # 1st: no lock-up
    s.update(2.0, 18.0, 5.0, 1)  # on the line: the shift is decided, the clutch stays released
    assert (s.target_gear, s.requested_gear) == (2, 1)
    s.update(2.19, 19.0, 5.0, 1)
    assert s.requested_gear == 1
    s.update(2.2, 19.0, 5.0, 1)  # release_before_shift_s 0.2 s later the request goes out
    assert s.requested_gear == 2 and s.shifts == 1


def test_hysteresis_no_downshift_between_the_lines_and_min_gear_time():
    s = _schedule()
    s.update(0.0, 30.0, 5.0, 2)
    for k in range(300):  # 3 s between the 2->1 (10 km/h) and 1->2 (18 km/h) lines at light throttle... in 2nd
        s.update(0.01 * k, 12.0, 5.0, 2)
    assert s.requested_gear == 2 and s.shifts == 0
    s.update(3.0, 9.9, 5.0, 2)
    s.update(3.2, 9.9, 5.0, 2)
    assert s.requested_gear == 1
    s.update(3.5, 60.0, 5.0, 1)  # 0.3 s after the downshift: too early for the next shift
    assert s.target_gear == 1
    s.update(4.7, 60.0, 5.0, 1)  # 1.5 s after it
    assert s.target_gear == 2


def test_lockup_only_in_the_lockup_gears_above_its_speed_with_throttle_and_settled_after_a_shift():
    s = _schedule()
    assert s.update(0.0, 50.0, 20.0, 3) is True
    assert s.update(0.01, 50.0, 0.0, 3) is False  # overrun: the clutch opens
    assert s.update(0.02, 36.0, 20.0, 3) is True  # hysteresis: still above lockup_off_kph
    assert s.update(0.03, 34.9, 20.0, 3) is False
    assert s.update(0.04, 38.0, 20.0, 3) is False  # not back on below lockup_on_kph
    assert s.update(0.05, 40.0, 20.0, 3) is True
    s = _schedule()
    s.update(0.0, 56.0, 5.0, 3)  # at the 3->4 line: shift decided, clutch released at once
    assert s.update(0.01, 56.0, 5.0, 3) is False
    s.update(0.2, 56.0, 5.0, 3)
    assert s.requested_gear == 4
    assert s.update(0.5, 56.0, 5.0, 3) is False  # the gearbox has not shifted yet
    assert s.update(1.1, 56.0, 5.0, 4) is False  # in 4th, 0.9 s after the request
    assert s.update(1.2, 56.0, 5.0, 4) is True  # reapply_after_shift_s 1.0 s


def test_schedules_without_hysteresis_or_in_the_wrong_shape_are_refused():
    with pytest.raises(ValueError, match="hysteresis"):
        _schedule(down_light_kph=(10.0, 35.0, 42.0))
    with pytest.raises(ValueError, match="3 speeds"):
        _schedule(up_light_kph=(18.0, 35.0))
    with pytest.raises(ValueError, match="lockup_gears"):
        _schedule(lockup_gears=(5,))


# -- the figures (hil.core.metrics.drive_cycle_figures) -------------------------------------------------
def test_drive_cycle_figures_against_hand_computed_values():
    t = np.arange(0.0, 4.0, 0.5)  # 8 samples; slip control from 1.0 s, scored from 2.0 s (SETTLE_S 1 s)
    signals = {"t_s": t, "inputs_valid": np.ones(8), "vehicle_speed_kph": np.array([0, 1, 2, 3, 4, 5, 6, 7.0]),
               "gear": np.array([1, 1, 2, 2, 3, 2, 3, 4.0]), "mode": np.array([0, 0, 1, 1, 1, 1, 1, 0.0]),
               "pressure_true_bar": np.ones(8), "pressure_demand_bar": np.zeros(8),
               "pressure_est_bar": np.array([9, 9, 9, 9, 1.3, 0.9, 1.0, 9.0]), "pressure_kf_bar": np.full(8, np.nan)}
    f = metrics.drive_cycle_figures(signals, np.array([0, 1, 2, 3, 4, 5, 6, 4.0]))  # last sample 3 km/h fast
    assert f["speed_rms_kph"] == pytest.approx(math.sqrt(9 / 8)) and f["speed_max_abs_kph"] == 3.0
    assert (f["gears_used"], f["gear_max"], f["gear_changes"]) == (4, 4, 5)
    assert f["slip_control_share"] == 5 / 8 and f["slip_control_samples"] == 3  # 2.0, 2.5, 3.0 s
    assert f["slip_control"] == {"est": {"rms": pytest.approx(math.sqrt((0.09 + 0.01) / 3)),
                                         "max_abs": pytest.approx(0.3)}}  # kf: no finite value, no figures
