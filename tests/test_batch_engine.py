"""The batch engine (hil.engines.batch): signals quantised as the codec's frames carry them, and every figure of a
vehicle equal to its lockstep run's."""
import dataclasses
import json
import math

import numpy as np
import pytest

from hil.cli import main
from hil.core.config import ConfigError, load_bench_config
from hil.core.scenario import load_scenario
from hil.engines.batch import BatchEngine, batch_problem, vehicle_chunks
from hil.engines.lockstep import run_lockstep
from hil.engines.signal_codec import SignalChannel, SignalCodec, SignalQuantiser
from hil.studies.paper import draw_scenario, estimator_metrics, montecarlo_jobs
from tcc_can.codec import Codec

CFG = load_bench_config()
CODEC = Codec.from_dbc()


def _payload_signals(spec):
    return [s for s in spec.message.signals if s.name not in (spec.crc_signal, spec.counter_signal)]


def _values_near_steps(rng, signal, n):
    """Values around and beyond the signal's range, many of them on or next to half a step (rounding ties)."""
    lo, hi, scale = signal.minimum, signal.maximum, signal.scale
    span = hi - lo
    uniform = rng.uniform(lo - 0.1 * span, hi + 0.1 * span, n)
    ties = (np.round(rng.uniform(lo, hi, n) / scale) + 0.5) * scale
    edges = [lo, hi, lo - scale, hi + scale, lo + scale / 2, hi - scale / 2, 0.0, -0.0, math.nan, math.inf,
             -math.inf, scale / 2, -scale / 2, 3 * scale / 2]
    return [float(v) for v in uniform] + [float(v) for v in ties] + edges


@pytest.mark.parametrize("name", sorted(CODEC.specs))
def test_quantised_values_are_what_a_receiver_decodes_from_the_codecs_frame(name):
    """Every signal of every message: the quantiser gives exactly the decoded value of FrameSender's frame (clamp,
    NaN as 0, rounding ties, types), and counts the same saturated values."""
    spec = CODEC.spec(name)
    signals = _payload_signals(spec)
    rng = np.random.default_rng(sum(map(ord, name)))
    columns = {s.name: _values_near_steps(rng, s, 300) for s in signals}
    n = len(next(iter(columns.values())))
    sender, receiver, quantiser = CODEC.sender(name), CODEC.receiver([name]), SignalQuantiser(spec)
    for i in range(n):
        values = {s: columns[s][(i * (k + 1)) % n] for k, s in enumerate(columns)}  # mixes the columns' rows
        decoded = receiver.decode(sender.build(values))
        assert decoded is not None
        expected = {s: v for s, v in decoded[1].items() if s in columns}
        got = quantiser.quantise(values)
        assert got == expected, (name, values)
        assert [type(v) for v in got.values()] == [type(v) for v in expected.values()]
    assert quantiser.saturated == sender.saturated > 0


def test_signals_reach_the_other_handles_in_send_order_and_only_messages_someone_receives_are_sent():
    codec, channel = SignalCodec(CODEC), SignalChannel()
    plant_bus, tcu_bus = channel.open(), channel.open()
    receiver = codec.receiver(["PT_Speeds", "PT_EngineTorque"])
    speeds, observer = codec.sender("PT_Speeds"), codec.sender("TCU_Observer")
    speeds.send(plant_bus, {"SlipSpeed": 80.04, "EngineSpeed": 2000.1, "TurbineSpeed": 1920.0}, 0.0)
    observer.send(plant_bus, {"ObserverStatus": 2, "PressureEst": 1.0, "PressurePred": 1.0, "PressureLuen": 1.0}, 0.0)
    speeds.send(plant_bus, {"SlipSpeed": -1e9, "EngineSpeed": math.nan, "TurbineSpeed": 0.0}, 0.01)
    assert plant_bus.recv() is None  # a handle does not get its own
    first, second = tcu_bus.recv(), tcu_bus.recv()
    assert tcu_bus.recv() is None  # TCU_Observer has no receiver: not put on the wire
    assert first == ("PT_Speeds", {"SlipSpeed": pytest.approx(80.0), "EngineSpeed": 2000.0, "TurbineSpeed": 1920.0})
    assert second[1] == {"SlipSpeed": -3276.8, "EngineSpeed": 0.0, "TurbineSpeed": 0.0} and speeds.saturated == 2
    assert receiver.decode(first) == first and receiver.take_status("PT_Speeds") == "OK"
    assert receiver.take_status("PT_Speeds") == "NONEWDATA" and receiver.stats.accepted == 1


def test_an_implausible_value_is_rejected_as_the_frame_would_be():
    codec = SignalCodec(CODEC)
    receiver = codec.receiver(["PT_EngineTorque"], plausibility=lambda name, values: "gear 9" if values["Gear"] > 4 else None)
    assert receiver.decode(("PT_EngineTorque", {"Gear": 9})) is None
    assert receiver.take_status("PT_EngineTorque") == "ERROR" and receiver.stats.rejected_by_reason == {"plausibility": 1}
    assert receiver.last_implausibility == "gear 9"


def _same_signals(a: dict, b: dict) -> list[str]:
    assert a.keys() == b.keys()
    return [k for k in a if not np.array_equal(a[k], b[k], equal_nan=True)]


def _draws(n, duration_s, seed):
    jobs = montecarlo_jobs(CFG, None, "paper-combined", duration_s, n, seed, actuator_spread=True)
    base = load_scenario("paper-combined")
    return [(job[3], draw_scenario(base, job[3], duration_s)) for job in jobs]


def test_monte_carlo_draws_are_the_lockstep_runs_to_the_last_bit():
    """Five cars of the Monte Carlo with the actuator spread (units a, b, c, oil 20-120 degC): every column of the
    TCU's log and every figure of the summary the studies read are identical to the lockstep run's."""
    engine = BatchEngine()
    draws = _draws(5, 3.0, seed=1)
    assert {d["actuator_unit"] for d, _ in draws} == {None, "actuator_unit_b", "actuator_unit_c"}  # every unit
    for draw, scenario in draws:
        lock, batch = run_lockstep(CFG, scenario, None), engine.run(CFG, scenario)
        assert _same_signals(lock.signals, batch.signals) == [], draw
        assert estimator_metrics(batch.summary) == estimator_metrics(lock.summary)
        for key in ("pressure_error_bar", "slip_error_rpm", "e2e", "diagnosis", "cycles"):
            assert batch.summary[key] == lock.summary[key], key
        assert batch.summary["mode"] == "batch" and batch.summary["frames"]["rejected"] == 0


@pytest.mark.parametrize("name", ["slip-steps", "actuator-hot-oil", "initial-error"])
def test_other_scenarios_and_a_cascade_config_are_the_lockstep_runs(name):
    scenario = dataclasses.replace(load_scenario(name), duration_s=2.5)
    cfg = dataclasses.replace(CFG, controller=dataclasses.replace(CFG.controller, cascade=True)) \
        if name == "initial-error" else CFG
    lock, batch = run_lockstep(cfg, scenario, None), BatchEngine().run(cfg, scenario)
    assert _same_signals(lock.signals, batch.signals) == []
    assert batch.summary["pressure_error_bar"] == lock.summary["pressure_error_bar"]


def test_a_vehicle_does_not_depend_on_the_vehicles_run_before_it_in_its_process():
    (_, a), (_, b) = _draws(2, 1.5, seed=3)
    alone = BatchEngine().run(CFG, b)
    engine = BatchEngine()
    engine.run(CFG, a)
    after = engine.run(CFG, b)
    assert _same_signals(alone.signals, after.signals) == [] and alone.summary == after.summary


def test_scenarios_acting_on_frames_are_refused_in_one_line():
    scenario = load_scenario("faults-e2e")
    problem = batch_problem(scenario)
    assert problem is not None and "faults" in problem and "--engine lockstep" in problem and "\n" not in problem
    with pytest.raises(ConfigError, match="faults act on CAN frames"):
        BatchEngine().run(CFG, scenario)
    assert batch_problem(load_scenario("paper-combined")) is None


def test_vehicle_chunks_are_consecutive_and_complete():
    jobs = list(range(23))
    chunks = vehicle_chunks(jobs, 2)
    assert len(chunks) == 8 and [j for c in chunks for j in c] == jobs
    assert vehicle_chunks(jobs, 1) == [jobs]  # one worker: one engine, set up once


def test_hil_study_montecarlo_gives_the_same_draws_on_either_engine(tmp_path):
    """The batch engine is the default; --engine lockstep the old path: montecarlo.json's runs are identical."""
    args = ["study", "montecarlo", "--draws", "3", "--duration", "2", "--actuator-spread", "--seed", "4"]
    code_batch = main(args + ["--out", str(tmp_path / "batch"), "--jobs", "2"])
    code_lock = main(args + ["--out", str(tmp_path / "lock"), "--jobs", "1", "--engine", "lockstep"])
    batch = json.loads((tmp_path / "batch" / "montecarlo.json").read_text())
    lock = json.loads((tmp_path / "lock" / "montecarlo.json").read_text())
    assert (batch["engine"], lock["engine"]) == ("batch", "lockstep") and code_batch == code_lock
    assert batch["runs"] == lock["runs"] and batch["summary"] == lock["summary"] and len(batch["runs"]) == 3
    assert (batch["engines_used"], lock["engines_used"]) == ({"compiled": 3}, {"lockstep": 3})  # hil.engines.fleet


def test_hil_study_montecarlo_refuses_a_scenario_with_faults_unless_lockstep(tmp_path, capsys):
    assert main(["study", "montecarlo", "--draws", "1", "--scenario", "faults-e2e", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: scenario faults-e2e: faults") and err.count("\n") == 1
    assert not (tmp_path / "montecarlo.json").exists()


SHORT = ("name: short\nduration_s: 1.5\ngear: 3\nthrottle_pct: 35\ngrade_pct: 2.5\ninitial_slip_rpm: 80\n"
         "target_slip_rpm: [[0, 80]]\n")


def test_hil_batch_gives_the_same_runs_on_either_engine(tmp_path):
    (tmp_path / "short.yaml").write_text(SHORT)
    plan = tmp_path / "plan.yaml"
    plan.write_text(f"scenarios: [{tmp_path / 'short.yaml'}]\nvariations: [[], [mu_high]]\n"
                    "configs: {a: {}, b: {observer: {p11_scale: 10}}}\n")
    assert main(["batch", str(plan), "--out", str(tmp_path / "batch"), "--jobs", "2"]) == 0
    assert main(["batch", str(plan), "--out", str(tmp_path / "lock"), "--engine", "lockstep", "--jobs", "1"]) == 0
    batch = json.loads((tmp_path / "batch" / "batch.json").read_text())
    lock = json.loads((tmp_path / "lock" / "batch.json").read_text())
    assert (batch["engine"], lock["engine"]) == ("batch", "lockstep") and len(batch["runs"]) == 4
    assert batch["runs"] == lock["runs"]
    assert (tmp_path / "batch" / "batch.csv").read_text() == (tmp_path / "lock" / "batch.csv").read_text()


@pytest.mark.parametrize("plan_text, fragment", [
    ("scenarios: [faults-e2e]\n", "scenario faults-e2e: faults act on CAN frames"),
    ("scenarios: [slip-steps]\nkeep_runs: true\n", "keep_runs: the batch engine writes no run directories"),
])
def test_hil_batch_refuses_what_needs_frames_in_one_line(tmp_path, capsys, plan_text, fragment):
    plan = tmp_path / "plan.yaml"
    plan.write_text(plan_text)
    assert main(["batch", str(plan), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and fragment in err and "--engine lockstep" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()
