"""On-board actuator monitor: its bound is the observer design's, its debounce, and what it finds."""
import dataclasses
import json

import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.observer_design_setup import design_for_gear
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep
from tcu_emulator.actuator_model import load_actuator_model
from tcu_emulator.diagnosis import CONFIRMED, PASSED, PENDING, ActuatorMonitor, UncertaintyBound

CFG = load_bench_config()


def test_bound_at_the_range_corners_is_the_designs_term_sum():
    design = design_for_gear(CFG, load_actuator_model(CFG.actuator_model_file), 3)
    bound = UncertaintyBound.from_design(design)
    unc = design.uncertainty
    assert bound.at(unc.slip_max_radps, unc.pressure_max_bar) == pytest.approx(design.rho_terms["sum"], rel=1e-12)
    assert bound.at(0.0, 0.0) == pytest.approx(design.rho_terms["torque"] + design.rho_terms["inertia"])
    assert bound.at(-3.0, -1.0) == bound.at(3.0, 1.0)


def test_debounce_pending_then_confirmed_and_latched():
    monitor = ActuatorMonitor({3: UncertaintyBound(10.0, 0.0, 0.0)}, cycle_s=0.01, confirm_s=0.05)
    states = [monitor.step(0.01 * k, 3, w, 0.0, 0.0) for k, w in enumerate([5, 12, 12, 12, 5, 12, 12, 12, 12, 12, 5])]
    assert states == [PASSED, PENDING, PENDING, PENDING, PASSED, PENDING, PENDING, PENDING, PENDING, CONFIRMED,
                      CONFIRMED]
    assert monitor.confirmed_at_s == pytest.approx(0.09) and monitor.first_pending_s == pytest.approx(0.01)
    assert monitor.max_ratio == pytest.approx(1.2)
    assert monitor.step(0.2, 4, 99.0, 0.0, 0.0) == CONFIRMED  # a gear without a bound changes nothing


def _short(name, variations=(), duration_s=3.0):
    base = load_scenario(name)
    return dataclasses.replace(base, duration_s=duration_s, variations=tuple(base.variations) + tuple(variations))


def test_healthy_car_at_the_range_ends_raises_nothing_and_a_weak_supply_is_found():
    healthy = run_lockstep(CFG, _short("paper-combined"), None).summary["diagnosis"]
    assert healthy["state"] == PASSED and healthy["max_ratio"] < 1.0
    faulty = run_lockstep(CFG, _short("initial-error", ["actuator_weak_supply"]), None).summary["diagnosis"]
    assert faulty["state"] == CONFIRMED and faulty["max_ratio"] > 1.0
    assert faulty["confirmed_at_s"] - faulty["first_pending_s"] >= CFG.diagnosis.confirm_s - 0.011


def test_study_diagnosis_writes_its_file(tmp_path):
    code = main(["study", "diagnosis", "--out", str(tmp_path), "--healthy", "passenger-load",
                 "--profiles", "initial-error", "--faults", "actuator_weak_supply"])
    assert code == 0
    data = json.loads((tmp_path / "diagnosis.json").read_text())
    assert data["false_alarms"] == 0 and data["fault_runs"] == 1 and data["detected"] == 1
    run = data["faults"]["actuator_weak_supply@initial-error"]
    assert run["confirmed"] is True and run["predictor_rms_bar"] > 0.5
    assert data["healthy"]["passenger-load"]["confirmed"] is False


def test_unknown_fault_variation_is_bad_input(tmp_path, capsys):
    assert main(["study", "diagnosis", "--out", str(tmp_path), "--faults", "melted_valve"]) == 2
    assert "--faults: no variation named 'melted_valve'" in capsys.readouterr().err
