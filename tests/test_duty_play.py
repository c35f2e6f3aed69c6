"""The duty play operator (valve hysteresis) and the play-Hammerstein identification."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from tcu_design import identification as idf
from tcu_emulator.actuator_model import DutyPlay, Predictor, play_array

DT = 0.01
U_OFF = 60.0


def test_play_on_a_triangle_wave_follows_the_closed_form():
    # triangle 50 -> 70 -> 50 %, h = 2 %: rising output u - h (after the first 2 % of travel from the
    # start, where it stays at 50), at the top it holds 68 % until the input has fallen to 66 %, then u + h
    up = np.linspace(50.0, 70.0, 201)
    down = np.linspace(70.0, 50.0, 201)[1:]
    out = play_array(np.concatenate([up, down]), 2.0)
    expect_up = np.maximum(up - 2.0, 50.0)
    expect_down = np.minimum(down + 2.0, 68.0)
    np.testing.assert_allclose(out, np.concatenate([expect_up, expect_down]), atol=1e-12)
    # the band is 2 h wide: the same input 60 % gives 58 % rising, 62 % falling
    assert out[100] == pytest.approx(58.0) and out[200 + 100] == pytest.approx(62.0)


def test_play_zero_width_is_identity_and_bad_width_is_refused():
    u = np.array([60.0, 61.3, 59.2, 75.0])
    np.testing.assert_array_equal(play_array(u, 0.0), u)
    with pytest.raises(ValueError, match="halfwidth_pct"):
        DutyPlay(-1.0)
    with pytest.raises(ValueError, match="halfwidth_pct"):
        DutyPlay(math.nan)
    with pytest.raises(ValueError, match="play_halfwidth_pct"):
        idf.fit_hammerstein(idf.multisine(seed=1), np.zeros(1024), 1, U_OFF, play_halfwidth_pct=-0.5)


def test_play_reset_starts_at_the_centre():
    p = DutyPlay(1.5, 70.0)
    assert p.step(71.0) == 70.0          # inside the band: no output change
    assert p.step(72.0) == pytest.approx(70.5)
    p.reset(65.0)
    assert p.step(64.0) == 65.0 and p.step(63.0) == pytest.approx(64.5)


B, A, _ = scipy.signal.cont2discrete(([0.1 * (2 * math.pi * 5) ** 2], [1.0, 2 * 0.6 * 2 * math.pi * 5,
                                                                       (2 * math.pi * 5) ** 2]), DT, "zoh")
B = np.ravel(B)


def play_plant(u, h):
    up = play_array(u, h)
    return scipy.signal.lfilter(B, A, (1.0 + 0.02 * (up - U_OFF)) * (up - U_OFF))


U_FIT = idf.multisine(seed=1, amplitude_pct=20.0)
U_VAL = idf.multisine(seed=2, amplitude_pct=20.0)


def test_select_play_recovers_the_hysteresis_width_of_a_play_hammerstein_system():
    rng = np.random.default_rng(5)
    yf = play_plant(U_FIT, 1.5) + 0.02 * rng.standard_normal(U_FIT.size)
    yv = play_plant(U_VAL, 1.5) + 0.02 * rng.standard_normal(U_VAL.size)
    widths = np.arange(0.0, 3.01, 0.25)
    model, scores, table = idf.select_play(U_FIT, yf, U_VAL, yv, widths, range(0, 3), U_OFF, DT)
    assert model.play_halfwidth_pct == 1.5
    assert set(table) == set(float(w) for w in widths)
    assert table[1.5]["sim_mse"] < 0.2 * table[0.0]["sim_mse"]
    assert model.degree == 1 and set(scores) == {0, 1, 2}


def test_select_play_keeps_no_play_for_a_system_without_hysteresis():
    rng = np.random.default_rng(6)
    yf = play_plant(U_FIT, 0.0) + 0.02 * rng.standard_normal(U_FIT.size)
    yv = play_plant(U_VAL, 0.0) + 0.02 * rng.standard_normal(U_VAL.size)
    model, _, table = idf.select_play(U_FIT, yf, U_VAL, yv, [0.0, 0.5, 1.0], range(0, 3), U_OFF, DT)
    assert model.play_halfwidth_pct == 0.0
    assert table[0.0]["sim_mse"] < table[1.0]["sim_mse"]


@pytest.fixture(scope="module")
def play_result():
    rng = np.random.default_rng(8)
    yf = play_plant(U_FIT, 1.0) + 0.02 * rng.standard_normal(U_FIT.size)
    yv = play_plant(U_VAL, 1.0) + 0.02 * rng.standard_normal(U_VAL.size)
    return idf.identify(U_FIT, yf, U_VAL, yv, DT, play_halfwidths_pct=[0.0, 0.5, 1.0, 1.5])


def test_model_file_round_trips_the_play_and_the_predictor_runs_it(play_result, tmp_path):
    path = idf.write_model_yaml(play_result, tmp_path / "model.yaml", {"excitation": {}})
    from tcu_emulator.actuator_model import load_actuator_model

    model = load_actuator_model(path)
    assert model.hammerstein_play_halfwidth_pct == 1.0
    assert model.play_halfwidth_pct("reduced") == 0.0
    # the real-time predictor equals the offline model (play, phi, lfilter), started at rest at 60 %
    duty = np.concatenate([[60.0], U_VAL[:400]])
    pred = Predictor(model, "hammerstein")
    pred.reset(0.0, 60.0)
    out = np.array([pred.step(float(u)) for u in duty])
    ham = play_result.hammerstein
    ref = scipy.signal.lfilter(ham.b, ham.a, ham.input_signal(duty))
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-9)
    assert pred.input_v == pytest.approx(float(ham.input_signal(duty)[-1]), abs=1e-12)
    # reset elsewhere: at rest at 75 % (the play starts at the centre of its band, not where it was)
    pred.reset(None, 75.0)
    assert pred.input_v == pytest.approx(model.nonlinearity(75.0))
    p_ss = model.static_pressure_bar(75.0)
    assert [pred.step(75.0) for _ in range(50)] == pytest.approx([p_ss] * 50, rel=1e-9)
    pred.step(76.0)  # 1 % up: inside the band, the played duty stays at 75 %
    assert pred.input_v == pytest.approx(model.nonlinearity(75.0))
    assert pred.step(76.0) == pytest.approx(p_ss, rel=1e-9)


def test_static_prediction_ignores_the_play(play_result):
    # a held duty sits at the centre of the band: the static map does not depend on the order of points
    ham = play_result.hammerstein
    grid = np.array([70.0, 50.0, 65.0])
    np.testing.assert_allclose(idf.static_prediction(ham, grid),
                               [idf.static_prediction(ham, [g])[0] for g in grid], rtol=1e-12)
    # and it is where the model settles when the duty is held: 30 s of 70 % through play, phi and the linear part
    settled = scipy.signal.lfilter(ham.b, ham.a, ham.input_signal(np.full(3000, 70.0)))[-1]
    assert ham.play_halfwidth_pct == 1.0
    assert idf.static_prediction(ham, [70.0])[0] == pytest.approx(settled, rel=1e-9)


def test_bad_play_width_in_the_model_file_is_named(play_result, tmp_path):
    import yaml

    from tcu_emulator.actuator_model import load_actuator_model

    path = idf.write_model_yaml(play_result, tmp_path / "model.yaml", {"excitation": {}})
    data = yaml.safe_load(path.read_text())
    data["hammerstein"]["play_halfwidth_pct"] = -2.0
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"model.yaml: key 'hammerstein.play_halfwidth_pct' must be within"):
        load_actuator_model(path)


class _SpyEstimator:
    """Stands in for the robust observer (``est``): records the model input ``v`` it is given each cycle."""

    name = "est"

    def __init__(self) -> None:
        self.v: list[float] = []

    def select(self, gear: int) -> None:
        pass

    def reset(self, slip_radps: float, pressure_error_bar: float) -> None:
        self.v.clear()

    def step(self, slip_radps: float, v: float, f: float) -> float:
        self.v.append(v)
        return 0.0


def test_tcu_estimators_get_the_played_input(play_result):
    """With a play model the observers run on ``phi(u_p) (u_p - u_off)`` of the *played* duty, which the TCU's
    predictor computes: recomputed from the raw duty it would differ inside the hysteresis band."""
    from hil.core.config import load_bench_config
    from hil.core.scenario import scenario_from_mapping
    from hil.engines.lockstep import run_lockstep

    model = idf.actuator_from_result(play_result, {"excitation": {}})
    spy = _SpyEstimator()
    scenario = scenario_from_mapping({"name": "play", "duration_s": 3.0, "gear": 3,
                                      "target_slip_rpm": [[0, 60], [1.5, 60], [1.51, 40]]}, "<test>")
    signals = run_lockstep(load_bench_config(), scenario, None, model=model, estimators=[spy]).signals
    duty = signals["duty_pct"][-len(spy.v):]
    expected = model.nonlinearity_array(play_array(duty, model.hammerstein_play_halfwidth_pct))
    np.testing.assert_allclose(spy.v, expected, rtol=0, atol=1e-9)
    raw = model.nonlinearity_array(duty)
    assert np.max(np.abs(raw - expected)) > 0.1  # the play matters in this run (% of v)
