"""Truth actuator (plant_sim.actuator): the measured properties DESIGN.md section 3 asks for.

Every figure is measured on simulated time with the 1 ms stepper (hil.studies.actuator_check); no
wall-clock assertions.  The characterisation is the README's command, ``hil plant-check --out DIR``, run once
per module (about 6 s); its ``actuator.json`` is what the tests read.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math

import numpy as np
import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.plant_assembly import scenario_plant_params
from hil.core.scenario import Scenario
from hil.studies.actuator_check import (
    fit_second_order,
    hysteresis_sweep,
    hysteresis_width_pct,
    slope_breaks_pct,
    steady_state_map,
    step_response,
)
from plant_sim.actuator import (
    IDX_SOLENOID,
    N_STATES,
    STATE_NAMES,
    ActuatorParams,
    actuator_output_bar,
    actuator_rhs,
)
from plant_sim.actuator_stepper import ActuatorStepper, actuator_initial_state

NOMINAL = ActuatorParams()


@pytest.fixture(scope="module")
def plant_check(tmp_path_factory) -> dict:
    """``hil plant-check --out DIR`` once: exit code, its ``actuator.json``, what it printed, the directory."""
    out = tmp_path_factory.mktemp("plant-check")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["plant-check", "--out", str(out)])
    return {"code": code, "json": json.loads((out / "actuator.json").read_text()), "stdout": printed.getvalue(),
            "dir": out}


@pytest.fixture(scope="module")
def char(plant_check) -> dict:
    return plant_check["json"]


def _map(char):
    d = np.array(char["map_duty_pct"])
    return d, np.array(char["map_pressure_up_bar"]), np.array(char["map_pressure_down_bar"])


# --- interface ---------------------------------------------------------------------------------


def test_state_layout_and_rhs_shape():
    assert N_STATES == len(STATE_NAMES) == 9
    x = actuator_initial_state(NOMINAL, 70.0)
    dx = actuator_rhs(0.0, x, 70.0, NOMINAL)
    assert x.shape == dx.shape == (N_STATES,)
    assert np.all(np.isfinite(dx))


def test_initial_state_at_60_pct_is_zero_pressure_and_steady():
    x = actuator_initial_state(NOMINAL, 60.0)
    assert abs(actuator_output_bar(x, NOMINAL)) < 0.02
    dx = actuator_rhs(0.0, x, 60.0, NOMINAL)
    assert abs(dx[7]) < 1e-3 and abs(dx[8]) < 1e-3  # chamber pressures settled [bar/s]


def test_every_float_parameter_is_ranged_and_default_inside():
    for f in dataclasses.fields(ActuatorParams):
        if f.type in ("float", float):
            lo, hi = f.metadata["min"], f.metadata["max"]
            assert lo <= getattr(NOMINAL, f.name) <= hi, f.name


def test_reset_returns_to_settled_state():
    st = ActuatorStepper(NOMINAL, 1e-3, duty_pct=60.0)
    for k in range(300):
        st.step(k * 1e-3, 80.0)
    st.reset(70.0)
    np.testing.assert_allclose(st.x, actuator_initial_state(NOMINAL, 70.0), atol=1e-12)


# --- pilot stage -------------------------------------------------------------------------------


@pytest.mark.parametrize("duty_pct", [10.0, 60.0, 95.0])
def test_modulator_regulates_about_4_bar(duty_pct):
    x = actuator_initial_state(NOMINAL, duty_pct)
    assert 3.9 <= x[2] <= 4.15


def test_solenoid_pressure_spans_0_to_4_bar(char):
    ps = np.array(char["map_solenoid_up_bar"])
    assert char["solenoid_pressure_min_bar"] < 0.05
    assert 3.8 <= char["solenoid_pressure_max_bar"] <= 4.2
    assert np.all(np.diff(ps) >= -1e-3)  # rises with duty


# --- steady-state map --------------------------------------------------------------------------


def test_zero_pressure_within_2_pct_of_60(char):
    d, up, down = _map(char)
    assert abs(char["zero_pressure_duty_pct"] - 60.0) <= 2.0
    # each branch enters the 0 bar plateau (the overlap dead band) within 60 +- 2 %
    k_up = int(np.argmax(up > -0.05))
    k_down = int(np.nonzero(down > 0.05)[0][0]) - 1  # last duty of the falling branch at ~0 bar, from above
    assert 58.0 <= d[k_up] <= 62.0
    assert 58.0 <= d[k_down + 1] <= 62.0


def test_map_monotone_above_60_and_negative_below(char):
    d, up, _ = _map(char)
    above = d >= 60.0
    assert np.all(np.diff(up[above]) >= -1e-3)
    core = (d >= 66.0) & (d <= 90.0)
    assert np.all(np.diff(up[core]) > 0.02)
    assert up[d == 40.0][0] < -0.5 and up[d == 20.0][0] < -1.5


def test_map_reaches_3_5_bar_near_full_duty(char):
    d, up, down = _map(char)
    assert np.all(up[d >= 95.0] >= 3.5)
    assert char["max_pressure_bar"] >= 3.5


def test_map_slope_breaks_near_75_and_90_pct(char):
    d, up, _ = _map(char)
    breaks = char["slope_break_duties_pct"]
    b75 = [b for b in breaks if 73.0 <= b <= 78.0]
    b90 = [b for b in breaks if 88.0 <= b <= 92.0]
    assert b75 and b90, breaks
    slope = np.diff(up)  # bar per % on the 1 % grid: slope[k] between d[k] and d[k+1]
    k = int(np.argmin(abs(d - b75[0])))
    before, after = slope[k - 4:k - 1].mean(), slope[k + 1:k + 4].mean()
    assert after < 0.8 * before  # the inner spring: a local slope drop of ~1/3
    # nearly discontinuous at ~90 %: one 1 % step rises > 3x the slope just below it
    k = int(np.argmax(slope * ((d[:-1] >= 85) & (d[:-1] < 95))))
    assert 88.0 <= d[k] <= 92.0
    assert slope[k] > 3.0 * slope[k - 4:k - 1].mean()
    assert np.ptp(up[d >= 92.0]) < 0.01  # saturated above it: the solenoid valve stays latched


def test_slope_breaks_pct_finds_a_kink():
    d = np.arange(60.0, 101.0)
    y = np.where(d < 80.0, 0.1 * (d - 60.0), 2.0 + 0.02 * (d - 80.0))
    assert slope_breaks_pct(d, y, n=1) == [80.0]


# --- hysteresis ----------------------------------------------------------------------------------


def test_hysteresis_2_to_4_pct_wide_near_60(char):
    assert 2.0 <= char["hysteresis_width_pct"] <= 4.0


def test_hysteresis_is_rate_and_amplitude_independent():
    """Dahl friction holds its force at rest: the loop width depends neither on the sweep rate nor, once
    the sweep reverses the friction fully, on its amplitude (within 0.2 % duty)."""
    widths = [hysteresis_width_pct(*hysteresis_sweep(NOMINAL, lo, hi, rate))
              for lo, hi, rate in ((54.0, 70.0, 2.0), (54.0, 70.0, 0.5), (45.0, 80.0, 1.0))]
    assert min(widths) > 2.0
    assert max(widths) - min(widths) < 0.2


# --- dynamics ------------------------------------------------------------------------------------


def test_step_response_natural_frequency_4_to_6_hz(char):
    """Step 65 -> 72 % duty, least-squares 2nd-order fit: f_n ~ 5.4 Hz, zeta ~ 0.65 (stated)."""
    assert 4.0 <= char["natural_frequency_hz"] <= 6.0
    assert 0.5 <= char["damping_ratio"] <= 0.8


def test_fit_second_order_recovers_a_known_system():
    wn, zeta = 2 * math.pi * 5.0, 0.4
    t = np.linspace(0.0, 1.5, 1501)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 2.0 + 0.5 * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    fn, z = fit_second_order(t, y)
    assert abs(fn - 5.0) < 1e-3 and abs(z - 0.4) < 1e-3


def test_stepper_agrees_with_radau():
    """1 ms stepper (4 ROS2 sub-steps) vs solve_ivp Radau rtol 1e-8, 2 s duty profile: max 0.0099 bar (README
    "Other plant checks"; half a unit of its last digit)."""
    from scipy.integrate import solve_ivp

    profile = [(0.0, 60.0), (0.2, 70.0), (0.6, 66.0), (1.0, 80.0), (1.4, 58.0), (1.7, 72.0)]
    t_end, dt = 2.0, 1e-3
    n = int(round(t_end / dt))
    grid = np.arange(n + 1) * dt
    x0 = actuator_initial_state(NOMINAL, 60.0)
    st = ActuatorStepper(NOMINAL, dt, x0=x0)
    duty = np.empty(n)
    for t_s, d in profile:
        duty[int(round(t_s / dt)):] = d
    y_step = np.empty(n + 1)
    y_step[0] = actuator_output_bar(x0, NOMINAL)
    for k in range(n):
        y_step[k + 1] = st.step(grid[k], duty[k])
    y_ref = np.empty(n + 1)
    x = x0
    edges = [t for t, _ in profile] + [t_end]
    for j, (t0, d) in enumerate(profile):
        k0, k1 = int(round(t0 / dt)), int(round(edges[j + 1] / dt))
        sol = solve_ivp(lambda t, xx, d=d: actuator_rhs(t, xx, d, NOMINAL), (grid[k0], grid[k1]), x,
                        method="Radau", rtol=1e-8, atol=1e-10, t_eval=grid[k0:k1 + 1])
        assert sol.success
        y_ref[k0:k1 + 1] = sol.y[7] - sol.y[8]
        x = sol.y[:, -1]
    err = np.abs(y_step - y_ref)
    assert err.max() == pytest.approx(0.0099, abs=5e-5)
    assert np.sqrt(np.mean(err ** 2)) < 0.005


@pytest.mark.parametrize("temp_degC", [-30.0, 80.0, 150.0])
@pytest.mark.parametrize("duty_pct", [0.0, 100.0])
def test_stepper_stable_at_the_extremes(temp_degC, duty_pct):
    p = ActuatorParams(oil_temp_degC=temp_degC)
    st = ActuatorStepper(p, 1e-3, x0=actuator_initial_state(NOMINAL, 60.0))
    out = [st.step(k * 1e-3, duty_pct) for k in range(1000)]
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(st.x))
    assert -10.0 < min(out) and max(out) < 10.0
    assert abs(st.x[4]) < 1.3  # spool within its stops [mm]


# --- ripple --------------------------------------------------------------------------------------


def test_ripple_off_output_is_smooth():
    """Constant duty after a step: no chatter from the friction model or the integrator."""
    st = ActuatorStepper(NOMINAL, 1e-3, duty_pct=60.0)
    y = np.array([st.step(k * 1e-3, 70.0) for k in range(3000)])
    tail = y[1000:]
    slope = np.diff(tail)
    moving = slope[np.abs(slope) > 1e-12]
    assert np.count_nonzero(np.diff(np.sign(moving))) == 0  # monotone settling
    assert np.ptp(y[2000:]) < 1e-6


def test_ripple_on_peak_to_peak_at_70_pct():
    p = dataclasses.replace(NOMINAL, pwm_ripple=True)
    st = ActuatorStepper(p, 1e-3, x0=actuator_initial_state(NOMINAL, 70.0))
    y = np.array([st.step(k * 1e-3, 70.0) for k in range(2000)])[1000:]
    # README actuator table: 0.164 bar peak-to-peak (half a unit of the last digit), target 0.1-0.2 bar
    assert np.ptp(y) == pytest.approx(0.164, abs=5e-4)
    assert 0.0 <= st.x[IDX_SOLENOID] <= 4.2


def test_ripple_mean_close_to_averaged_model():
    """Both approached from below the same way: the averaged model is the period mean of the switching
    one within 0.1 bar at 70 % (dither removes the friction offset, the inner spring rectifies a bit)."""
    p = dataclasses.replace(NOMINAL, pwm_ripple=True)
    avg = steady_state_map(NOMINAL, [70.0], settle_s=1.0)[0]
    rip = steady_state_map(p, [70.0], settle_s=1.0)[0]
    assert abs(rip - avg) < 0.1


# --- temperature -----------------------------------------------------------------------------------


def test_oil_temperature_changes_time_constant_and_gain():
    cold = ActuatorParams(oil_temp_degC=20.0)
    t, y80 = step_response(NOMINAL, 65.0, 72.0, 1.5)
    _, y20 = step_response(cold, 65.0, 72.0, 1.5)
    f80, _ = fit_second_order(t, y80)
    f20, _ = fit_second_order(t, y20)
    assert f20 < 0.85 * f80  # cold oil: dashpot ~7x more viscous (friction keeps part of the speed)
    # gain: less leak flow at 20 degC, so less spool travel and droop (the inner spring engages later)
    p80 = steady_state_map(NOMINAL, [85.0], settle_s=1.0)[0]
    p20 = steady_state_map(cold, [85.0], settle_s=1.0)[0]
    assert p20 - p80 > 0.3


# --- outputs ---------------------------------------------------------------------------------------


def test_plant_check_writes_actuator_json_png_and_its_figures(plant_check):
    assert plant_check["code"] == 0
    char = plant_check["json"]
    for key in ("zero_pressure_duty_pct", "hysteresis_width_pct", "natural_frequency_hz", "damping_ratio",
                "max_pressure_bar"):
        assert isinstance(char[key], float)
    for key in ("map_duty_pct", "map_pressure_up_bar", "map_pressure_down_bar"):
        assert len(char[key]) == 101 and all(isinstance(v, float) for v in char[key])
    assert char["map_duty_pct"][0] == 0.0 and char["map_duty_pct"][-1] == 100.0
    assert char["variations"] == []
    png = plant_check["dir"] / "actuator.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 1000
    # what the command prints is the README's actuator table, digit for digit
    printed = plant_check["stdout"].splitlines()
    for line in ("zero-pressure duty      60.04 %",
                 "hysteresis width        2.91 % duty",
                 "natural frequency       5.39 Hz, damping ratio 0.645",
                 "max pressure            3.75 bar",
                 "slope breaks            [63.0, 76.0, 91.0] % duty",
                 "solenoid pressure       0.00 .. 4.07 bar"):
        assert line in printed, line


def test_plant_check_figures_are_the_readmes(char):
    """README "Actuator figures" (``hil plant-check``). Simulated time, deterministic: each tolerance is half a
    unit of the README's last printed digit."""
    readme = {"zero_pressure_duty_pct": (60.04, 0.005), "hysteresis_width_pct": (2.91, 0.005),
              "natural_frequency_hz": (5.39, 0.005), "damping_ratio": (0.645, 0.0005),
              "max_pressure_bar": (3.75, 0.005),  # rising branch
              "solenoid_pressure_min_bar": (0.00, 0.005), "solenoid_pressure_max_bar": (4.07, 0.005)}
    for key, (value, tol) in readme.items():
        assert char[key] == pytest.approx(value, abs=tol), key
    d, up, down = _map(char)
    assert down.max() == pytest.approx(3.86, abs=0.005)  # max pressure, falling branch
    assert char["slope_break_duties_pct"] == [63.0, 76.0, 91.0]
    # the break at 91 %: the rising map jumps 3.28 -> 3.74 bar from 90 to 91 % duty
    assert up[d == 90.0][0] == pytest.approx(3.28, abs=0.005) and up[d == 91.0][0] == pytest.approx(3.74, abs=0.005)


def test_hot_oil_is_faster_with_a_lower_gain(char):
    """README actuator table, row ``hot_oil`` (120 degC; ``hil plant-check --variation hot_oil``): 8.5 Hz, max
    2.47 bar (half a unit of the last digit). Measured with the functions and arguments ``characterise`` uses
    for these two figures (the 65 -> 72 % step fit, the maximum of the rising map), without the sweeps this row
    does not print (2 s instead of 6 s)."""
    cfg = load_bench_config()
    hot = scenario_plant_params(cfg, Scenario(variations=("hot_oil",), source="<test>")).actuator
    assert hot.oil_temp_degC == 120.0
    t, y = step_response(hot, 65.0, 72.0, 1.5)
    f_hz, _ = fit_second_order(t, y)
    max_bar = float(np.max(steady_state_map(hot, np.arange(0.0, 101.0, 1.0))))
    assert f_hz == pytest.approx(8.5, abs=0.05)
    assert max_bar == pytest.approx(2.47, abs=0.005)
    assert f_hz > char["natural_frequency_hz"] and max_bar < char["max_pressure_bar"]
