"""The transmission oil temperature on CAN (PT_TransStatus, 100 ms, E2E profile 2), the TCU's use of it, and the
actuator model scheduled by it (configs/actuator_model_scheduled.yaml, tcu_emulator.oil_temperature_schedule)."""
import dataclasses
from pathlib import Path

import can
import numpy as np
import pytest
from cantools.autosar.end_to_end import check_profile2_crc

from hil.core.config import load_bench_config
from hil.core.config_loader import CONFIG_DIR
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.engines.lockstep import run_lockstep
from tcc_can import e2e, messages
from tcc_can.codec import REJECT_CRC, REJECT_PLAUSIBILITY, Codec
from tcu_emulator.actuator_model import Predictor, load_actuator_model
from tcu_emulator.node import CanInputs
from tcu_emulator.oil_temperature_schedule import ScheduledPredictor, load_oil_temperature_schedule
from tcu_emulator.plausibility import InputPlausibility, InputPlausibilityLimits

CODEC = Codec.from_dbc()
CFG = load_bench_config()


def test_the_frame_round_trips_with_e2e_profile_2():
    """3 bytes: CRC, counter, TransOilTemp (1 degC, offset -40); data IDs 208..223; 100 ms."""
    spec = CODEC.spec(messages.TRANS_STATUS)
    assert spec.frame_id == 0x120 and spec.message.length == 3 and spec.cycle_time_ms == 100
    assert spec.data_ids == tuple(range(208, 224))
    signal = spec.message.get_signal_by_name("TransOilTemp")
    assert (signal.scale, signal.offset, signal.minimum, signal.maximum) == (1, -40, -40, 215)
    sender, receiver = CODEC.sender(messages.TRANS_STATUS), CODEC.receiver([messages.TRANS_STATUS])
    for k, temp in enumerate((-40.0, 20.0, 87.4, 87.6, 215.0)):
        msg = sender.build({"TransOilTemp": temp})
        assert msg.data[2] == round(temp + 40) and msg.data[1] & 0x0F == k
        assert check_profile2_crc(msg.data, 208 + k)
        name, values = receiver.decode(msg)
        assert name == messages.TRANS_STATUS and values["TransOilTemp"] == round(temp)
        assert receiver.take_status(messages.TRANS_STATUS) == e2e.OK
    bad = sender.build({"TransOilTemp": 80.0})
    bad.data[2] ^= 0x01
    assert receiver.decode(bad) is None and receiver.stats.rejected_by_reason == {REJECT_CRC: 1}


def test_an_out_of_range_temperature_is_a_plausibility_reject():
    """E2E-valid 151 degC (and -41 would not encode): above the fluid's 150 degC limit, rejected as plausibility."""
    check = InputPlausibility(InputPlausibilityLimits(), CODEC, 4, 0.01, CanInputs())
    receiver = CODEC.receiver([messages.TRANS_STATUS], plausibility=check.problem)
    sender = CODEC.sender(messages.TRANS_STATUS)
    assert receiver.decode(sender.build({"TransOilTemp": 150.0}))[1]["TransOilTemp"] == 150
    assert receiver.decode(sender.build({"TransOilTemp": 151.0})) is None
    assert receiver.stats.rejected_by_reason == {REJECT_PLAUSIBILITY: 1}
    assert receiver.last_implausibility == "TransOilTemp 151 degC outside [-40, 150] degC"
    assert receiver.take_status(messages.TRANS_STATUS) == e2e.ERROR


def _run(oil_temp_degC, faults=(), duration_s=3.0, out_dir=None):
    scenario = scenario_from_mapping({"name": "oil", "duration_s": duration_s, "gear": 3, "initial_speed_kph": 60,
                                      "initial_slip_rpm": 60, "throttle_pct": 35, "target_slip_rpm": 60,
                                      "plant": {"actuator": {"oil_temp_degC": oil_temp_degC}},
                                      "faults": list(faults)}, "oil.yaml")
    return run_lockstep(CFG, scenario, out_dir)


def test_the_plant_publishes_its_oil_temperature_every_100_ms(tmp_path):
    result = _run(57.3, out_dir=str(tmp_path))
    frames = [m for m in can.BLFReader(str(tmp_path / "can.blf")) if m.arbitration_id == 0x120]
    t = np.array([m.timestamp for m in frames])
    assert len(frames) == 30 and np.allclose(np.diff(t), 0.1, atol=1e-6)
    decoded = [CODEC.spec(messages.TRANS_STATUS).message.decode(m.data)["TransOilTemp"] for m in frames]
    assert decoded == [57] * 30  # 57.3 degC at the signal's 1 degC
    assert [m.data[1] & 0x0F for m in frames[:17]] == [*range(16), 0]
    assert result.summary["frames"]["rejected"] == 0 and result.summary["warnings"] == []


def test_the_tcu_logs_the_plants_oil_temperature_within_the_signals_resolution():
    """oil_temp_degC equals the plant's 57.3 / 120 degC within 0.5 degC (1 degC steps, rounded) from the first
    cycle that has a frame; oil_temp_from_can 1 throughout (the first frame arrives in the first cycle)."""
    for temp in (57.3, 120.0):
        s = _run(temp, duration_s=1.0).signals
        assert np.all(s["oil_temp_from_can"] == 1)
        assert np.max(np.abs(s["oil_temp_degC"] - temp)) <= 0.5


def test_a_lost_temperature_frame_falls_back_to_the_reference_temperature():
    """PT_TransStatus dropped 1-2 s: the TCU's last frame before the loss is the one of its 0.90 s cycle; 31
    cycles later (older than oil_temp_timeout_cycles 30) it says so (oil_temp_from_can 0) and uses the model's
    reference 80 degC, until the first frame after the loss (its 2.10 s cycle)."""
    s = _run(120.0, faults=[{"message": "PT_TransStatus", "kind": "drop", "from_s": 1.0, "to_s": 2.0}]).signals
    t, temp, from_can = s["t_s"], s["oil_temp_degC"], s["oil_temp_from_can"]
    lost = from_can == 0
    assert t[lost][0] == pytest.approx(1.21) and t[lost][-1] == pytest.approx(2.09) and lost.sum() == 89
    assert np.all(temp[lost] == 80.0) and np.all(temp[~lost] == 120.0)


# -- the actuator model scheduled by oil temperature ---------------------------------------------------------
@pytest.fixture(scope="module")
def scheduled():
    path = str(Path(CONFIG_DIR) / "actuator_model_scheduled.yaml")
    return load_actuator_model(path), load_oil_temperature_schedule(path)


def test_the_scheduled_file_holds_three_points_and_the_reference_model_on_top(scheduled):
    """20, 80, 120 degC; the top level (what the observers are designed on and pressure_ref_bar runs) is the
    80 degC point and numerically the fixed reference model configs/actuator_model.yaml."""
    reference, schedule = scheduled
    fixed = load_actuator_model(str(Path(CONFIG_DIR) / "actuator_model.yaml"))
    assert schedule.temps_degC == (20.0, 80.0, 120.0) and schedule.reference_oil_temp_degC == 80.0
    fields = [f.name for f in dataclasses.fields(fixed) if f.name != "source"]
    assert all(getattr(reference, f) == getattr(fixed, f) == getattr(schedule.models[1], f) for f in fields)
    assert schedule.models[0].hammerstein_continuous != fixed.hammerstein_continuous


def test_the_scheduled_predictor_at_a_scheduling_point_is_that_points_model(scheduled):
    """At 20 / 80 / 120 degC the prediction, its static curve and (scaled to the reference's gain) its input v are
    exactly the identified model's of that temperature; half-way, the outputs' mean; clamped beyond the ends."""
    reference, schedule = scheduled
    rng = np.random.default_rng(3)
    duty = np.clip(65.0 + 1.5 * rng.standard_normal(300).cumsum(), 40.0, 95.0)
    gain = lambda m: sum(m.hammerstein_b) / sum(m.hammerstein_a)  # noqa: E731
    outputs = {}
    for temp, model in zip(schedule.temps_degC, schedule.models):
        sched, plain = ScheduledPredictor(schedule, reference), Predictor(model)
        sched.set_oil_temp_degC(temp)
        sched.reset(None, 65.0)
        plain.reset(None, 65.0)
        got = [(sched.step(d), sched.input_v) for d in duty]
        want = [(plain.step(d), plain.input_v * gain(model) / gain(reference)) for d in duty]
        assert np.array(got) == pytest.approx(np.array(want), rel=1e-12, abs=1e-12)
        assert sched.static_pressure_bar(72.0) == model.static_pressure_bar(72.0)
        outputs[temp] = np.array(got)[:, 0]
    sched = ScheduledPredictor(schedule, reference)
    sched.set_oil_temp_degC(100.0)
    sched.reset(None, 65.0)
    assert np.array([sched.step(d) for d in duty]) == pytest.approx(0.5 * (outputs[80.0] + outputs[120.0]))
    for beyond, end in ((-10.0, 20.0), (140.0, 120.0)):
        sched = ScheduledPredictor(schedule, reference)
        sched.set_oil_temp_degC(beyond)
        sched.reset(None, 65.0)
        assert np.array([sched.step(d) for d in duty]) == pytest.approx(outputs[end], abs=1e-12)


def _lockstep_pressure_errors(config_path, scenario_name):
    result = run_lockstep(load_bench_config(config_path), load_scenario(scenario_name), None)
    return result.summary["pressure_error_bar"]["estimators"]


def test_on_a_hot_oil_plant_the_scheduled_predictor_beats_the_unscheduled_one():
    """actuator-hot-oil (120 degC) with configs/scheduled-model.yaml: the TCU's scheduled predictor ``pred`` has
    MSE 0.0125 bar^2 against the fixed reference model's 0.0535 (``ref``, run beside it on the same duty);
    the robust observer on it 0.0097 (README "Oil temperature"). At 80 degC (initial-error) the scheduled
    predictor is the reference: the same MSE, and the same as the default configuration's."""
    hot = _lockstep_pressure_errors(str(Path(CONFIG_DIR) / "scheduled-model.yaml"), "actuator-hot-oil")
    assert hot["pred"]["mse_bar2"] == pytest.approx(0.0125, abs=5e-5)
    assert hot["ref"]["mse_bar2"] == pytest.approx(0.0535, abs=5e-5)
    assert hot["pred"]["mse_bar2"] < 0.25 * hot["ref"]["mse_bar2"]
    assert hot["est"]["mse_bar2"] == pytest.approx(0.0097, abs=5e-5)
    nominal = _lockstep_pressure_errors(str(Path(CONFIG_DIR) / "scheduled-model.yaml"), "initial-error")
    default = _lockstep_pressure_errors(None, "initial-error")
    assert nominal["pred"]["mse_bar2"] == nominal["ref"]["mse_bar2"] == default["pred"]["mse_bar2"]
    assert nominal["est"]["mse_bar2"] == default["est"]["mse_bar2"]


def test_hil_identify_writes_one_file_with_a_model_per_oil_temperature(tmp_path, scheduled):
    """``hil identify --sensor none --oil-temps-degC 80,120 --schedule-phi multisine``: one model file, its points
    the 80 and 120 degC models of configs/actuator_model_scheduled.yaml (both from the multisine there), residuals
    per point; the top level the 80 degC one."""
    from hil.cli import main

    assert main(["identify", "--sensor", "none", "--oil-temps-degC", "80,120", "--schedule-phi", "multisine",
                 "--out", str(tmp_path)]) == 0
    path = str(tmp_path / "model.yaml")
    schedule = load_oil_temperature_schedule(path)
    assert schedule.temps_degC == (80.0, 120.0) and schedule.reference_oil_temp_degC == 80.0
    shipped = scheduled[1]
    for got, want in zip(schedule.models, shipped.models[1:]):
        assert got.hammerstein_poly == want.hammerstein_poly and got.hammerstein_a == want.hammerstein_a
        assert got.metrics["validation"]["mse_hammerstein"] == want.metrics["validation"]["mse_hammerstein"]
    assert load_actuator_model(path).hammerstein_b == shipped.models[1].hammerstein_b
