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


# README "On-board diagnosis": per fault, on the nominal car (initial-error) / the worst case (paper-combined):
# confirmed, at [s], max |w|/bound, predictor RMS error [bar]; None where the README prints "-"
README_FAULTS = {
    "actuator_leak": ((False, False), (None, None), (0.74, 0.57), (0.43, 0.15)),
    "actuator_leak_severe": ((True, False), (1.96, None), (1.66, 1.02), (1.51, 0.80)),
    "actuator_sticky": ((False, False), (None, None), (0.91, 0.96), (0.32, 0.14)),
    "actuator_low_modulator": ((False, False), (None, None), (0.82, 0.78), (0.30, 0.33)),
    "actuator_weak_supply": ((True, True), (0.77, 7.11), (1.45, 1.45), (1.25, 1.28)),  # 0.82 s before the estimators started from the predictor
}


@pytest.mark.slow
def test_study_diagnosis_is_the_readmes_table(tmp_path):
    """``hil study diagnosis --out DIR`` (16 lockstep runs, ~30 s): the README's table. Deterministic: half a unit
    of the printed last digit; the confirmation times to the cycle."""
    assert main(["study", "diagnosis", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "diagnosis.json").read_text())
    assert (data["false_alarms"], data["detected"], data["fault_runs"]) == (0, 3, 10)
    healthy = data["healthy"]
    assert list(healthy) == ["paper-constant", "paper-torque-error", "paper-combined", "passenger-load",
                             "initial-error", "slip-steps"]
    assert not any(r["confirmed"] for r in healthy.values())
    ratios = [r["max_ratio"] for r in healthy.values()]
    rms = [r["predictor_rms_bar"] for r in healthy.values()]
    assert min(ratios) == pytest.approx(0.42, abs=0.005) and max(ratios) == pytest.approx(0.77, abs=0.005)
    assert min(rms) == pytest.approx(0.085, abs=5e-4) and max(rms) == pytest.approx(0.132, abs=5e-4)
    for fault, readme in README_FAULTS.items():
        for i, profile in enumerate(("initial-error", "paper-combined")):
            run = data["faults"][f"{fault}@{profile}"]
            confirmed, at_s, ratio, rms_bar = (column[i] for column in readme)
            assert run["confirmed"] is confirmed, (fault, profile)
            if at_s is None:
                assert run["confirmed_at_s"] is None, (fault, profile)
            else:
                assert run["confirmed_at_s"] == pytest.approx(at_s, abs=1e-6), (fault, profile)
            assert run["max_ratio"] == pytest.approx(ratio, abs=0.005), (fault, profile)
            assert run["predictor_rms_bar"] == pytest.approx(rms_bar, abs=0.005), (fault, profile)


def test_unknown_fault_variation_is_bad_input(tmp_path, capsys):
    assert main(["study", "diagnosis", "--out", str(tmp_path), "--faults", "melted_valve"]) == 2
    assert "--faults: no variation named 'melted_valve'" in capsys.readouterr().err
