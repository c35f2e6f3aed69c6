"""The rig's pressure transducer (plant_sim.pressure_sensor) and its bench frame BENCH_PressureSensor.

Noise statistics against independent answers: for Gaussian noise of sigma at least the quantisation step q,
the quantisation error is nearly uniform on [-q/2, q/2] and independent of the signal (Widrow), so the
sensed-minus-true error has mean ~0 and variance sigma^2 + q^2/12; without noise a constant pressure reads
as its nearest grid level; the lag's step response is 1 - exp(-t/tau).
"""
import dataclasses
import math

import numpy as np
import pytest

from hil.core.bench_pressure import BenchPressureRecord
from hil.core.config import load_bench_config, with_overrides
from hil.core.scenario import load_scenario, with_duration
from hil.engines.lockstep import run_lockstep
from plant_sim.pressure_sensor import PressureSensor, PressureSensorParams, quantised_bar
from tcc_can import messages
from tcc_can.codec import Codec

STEP_S = 0.001


def _samples(params: PressureSensorParams, true_bar: float, n: int) -> np.ndarray:
    sensor = PressureSensor(params, STEP_S, true_bar)
    out = np.empty(n)
    for k in range(n):
        for _ in range(10):  # one 10 ms frame period of plant steps
            sensor.track(true_bar)
        out[k] = sensor.sample()
    return out


@pytest.mark.parametrize("sigma, q", [(0.01, 0.01), (0.02, 0.005), (0.01, 0.0), (0.05, 0.02)])
def test_noise_statistics_are_the_configured_ones(sigma, q):
    n = 40_000
    true_bar = 1.23456
    sensed = _samples(PressureSensorParams(noise_sigma_bar=sigma, quantisation_step_bar=q), true_bar, n)
    error = sensed - true_bar
    expected_std = math.sqrt(sigma**2 + q**2 / 12.0)
    assert abs(error.mean()) < 4.0 * expected_std / math.sqrt(n)  # unbiased (4 standard errors)
    assert error.std() == pytest.approx(expected_std, rel=0.02)  # the std's standard error is 0.35 %
    if q > 0.0:
        levels = sensed / q
        assert np.max(np.abs(levels - np.round(levels))) < 1e-9  # every sample on the grid
        assert np.min(np.abs(np.diff(np.unique(sensed)))) == pytest.approx(q, rel=1e-9)  # steps of q
        # the levels spread as the noise does: about 8 sigma / q of them are visited in 40,000 draws
        assert np.unique(sensed).size >= int(6.0 * sigma / q)


def test_without_noise_a_pressure_reads_as_its_nearest_level():
    params = PressureSensorParams(noise_sigma_bar=0.0, quantisation_step_bar=0.01, lag_time_constant_s=0.0)
    for true_bar, level in ((1.234, 1.23), (1.236, 1.24), (-0.004, 0.0), (-0.006, -0.01), (2.0, 2.0)):
        assert _samples(params, true_bar, 3) == pytest.approx([level] * 3, abs=1e-12)
    assert quantised_bar(0.123456, 0.0) == 0.123456


def test_the_lag_is_first_order_at_the_plant_step():
    tau = 0.002
    sensor = PressureSensor(PressureSensorParams(noise_sigma_bar=0.0, quantisation_step_bar=0.0,
                                                 lag_time_constant_s=tau), STEP_S, 0.0)
    response = []
    for _ in range(10):
        sensor.track(1.0)
        response.append(sensor.sample())
    expected = [1.0 - math.exp(-(k + 1) * STEP_S / tau) for k in range(10)]
    assert response == pytest.approx(expected, abs=1e-12)
    assert not PressureSensor(PressureSensorParams(lag_time_constant_s=0.0), STEP_S, 0.0).has_lag


def test_seeded_and_deterministic():
    p = PressureSensorParams(seed=5)
    assert np.array_equal(_samples(p, 1.0, 200), _samples(p, 1.0, 200))
    assert not np.array_equal(_samples(p, 1.0, 200), _samples(dataclasses.replace(p, seed=6), 1.0, 200))


def _held_duty_run(cfg, duty_pct: float, duration_s: float):
    codec = Codec.from_dbc()
    bench = BenchPressureRecord(codec, cfg.tcu.cycle_s)
    scenario = with_duration(load_scenario("identification"), duration_s)
    n = int(round(duration_s / cfg.tcu.cycle_s))
    signals = run_lockstep(cfg, scenario, None, codec=codec, duty_schedule=[duty_pct] * n, write_files=False,
                           bench_listener=bench).signals
    t = signals["t_s"]
    return signals, bench.series(messages.PRESSURE_TRUE, t), bench.series(messages.PRESSURE_SENSOR, t)


def test_the_bench_frame_carries_the_configured_noise():
    """On the bus, at a held 70 % duty: BENCH_PressureSensor minus BENCH_PressureTrue has the configured
    statistics (no lag here, so the two are of the same instant), and the truth a bench logger reads is the
    one the TCU logs."""
    sigma, q = 0.02, 0.005
    cfg = with_overrides(load_bench_config(), {"plant_node": {"pressure_sensor": {
        "noise_sigma_bar": sigma, "quantisation_step_bar": q, "lag_time_constant_s": 0.0}}}, "<test>")
    signals, true_bar, sensed_bar = _held_duty_run(cfg, 70.0, 30.0)
    settled = signals["t_s"] >= 2.0
    assert np.array_equal(true_bar[settled], signals["pressure_true_bar"][settled])
    assert np.ptp(true_bar[settled]) < 0.01  # held duty: the truth stands still
    error = (sensed_bar - true_bar)[settled]
    n = error.size
    # the truth itself travels at 1 mbar: its rounding adds 0.001^2 / 12 of variance, the sensor's reading the same
    expected_std = math.sqrt(sigma**2 + q**2 / 12.0 + 2 * 0.001**2 / 12.0)
    assert abs(error.mean()) < 4.0 * expected_std / math.sqrt(n)
    assert error.std() == pytest.approx(expected_std, rel=0.06)  # 2800 samples: the std's standard error 1.3 %
    assert np.max(np.abs(sensed_bar[settled] / q - np.round(sensed_bar[settled] / q))) < 1e-6


def test_the_sensor_frame_changes_nothing_the_tcu_sees():
    """The TCU's log (every column, every cycle) is the same with and without BENCH_PressureSensor on the bus:
    the frame is the bench's, and its noise comes from its own generator."""
    cfg = load_bench_config()
    off = with_overrides(cfg, {"plant_node": {"pressure_sensor": {"publish": False}}}, "<test>")
    scenario = with_duration(load_scenario("paper-combined"), 3.0)
    with_frame = run_lockstep(cfg, scenario, None, write_files=False)
    without = run_lockstep(off, scenario, None, write_files=False)
    assert with_frame.summary["frames"]["tx"] == without.summary["frames"]["tx"] + 301  # each period and at 0
    assert with_frame.signals.keys() == without.signals.keys()
    for name, column in with_frame.signals.items():
        assert np.array_equal(column, without.signals[name], equal_nan=True), name
