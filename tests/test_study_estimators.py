"""The README's issue-10 table: every estimator in every scenario of `hil study paper`, to its printed digits.

Lockstep is deterministic, so the tolerance is the printed rounding: half a unit of the last digit (ratio and
RMS to 0.005 and 0.0005, the share within 0.1 bar to 0.5 %). Four scenarios of the nine (the other five rows:
tests/test_commands.py pins initial-error; the rest run in the full study).
"""
import json

import pytest

from hil.cli import main

# scenario -> estimator -> (ratio to the reference predictor, RMS bar, share within 0.1 bar in %), README. The
# default TCU model is scheduled by oil temperature: "pred" is the scheduled predictor, "ref" the fixed reference
# model beside it (the denominator); at 80 degC (paper-hils, unit spread) the two are the same model.
README = {
    "paper-hils": {"est": (0.49, 0.094, 69), "luen": (0.33, 0.078, 81), "kf": (0.93, 0.130, 49),
                   "adaptive": (2.39, 0.208, 27), "pred": (1.00, 0.135, 49), "ref": (1.00, 0.135, 49)},
    "actuator-hot-oil": {"est": (0.18, 0.099, 62), "luen": (0.16, 0.091, 70), "kf": (0.23, 0.112, 53),
                         "adaptive": (0.20, 0.102, 61), "pred": (0.23, 0.112, 53), "ref": (1.00, 0.231, 25)},
    "actuator-cold-oil": {"est": (0.45, 0.131, 68), "luen": (0.36, 0.116, 76), "kf": (0.57, 0.147, 50),
                          "adaptive": (0.29, 0.105, 73), "pred": (0.59, 0.150, 49), "ref": (1.00, 0.195, 29)},
    "actuator-unit-spread": {"est": (0.74, 0.149, 42), "luen": (0.62, 0.135, 43), "kf": (0.99, 0.172, 37),
                             "adaptive": (0.19, 0.074, 79), "pred": (1.00, 0.173, 37), "ref": (1.00, 0.173, 37)},
}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study10")
    code = main(["study", "paper", "--scenarios", *README, "--out", str(out)])
    return code, json.loads((out / "study.json").read_text())


@pytest.mark.slow
def test_every_estimator_in_the_actuator_mismatch_scenarios_as_the_readme_prints(study):
    _, data = study
    for scenario, by_estimator in README.items():
        figures = data["scenarios"][scenario]["estimators"]
        assert set(figures) == set(by_estimator), scenario  # every shipped estimator is scored
        for name, (ratio, rms_bar, within_pct) in by_estimator.items():
            f = figures[name]
            assert f["ratio_to_reference"] == pytest.approx(ratio, abs=0.005), (scenario, name)
            assert f["rms_bar"] == pytest.approx(rms_bar, abs=0.0005), (scenario, name)
            assert 100 * f["within_0p1"] == pytest.approx(within_pct, abs=0.5), (scenario, name)


@pytest.mark.slow
def test_the_issue_10_targets_are_named_checks_as_measured(study):
    code, data = study
    acceptance = data["acceptance"]
    assert data["reference_predictor"]["estimator"] == "ref"  # the fixed model beside the scheduled predictor
    assert acceptance["paper_hils_robust_ratio_le_0p5"] is True  # 0.49
    assert acceptance["actuator_hot_oil_default_ratio_le_0p3"] is True  # 0.18 with the oil-temperature schedule
    for scenario in ("actuator_hot_oil", "actuator_cold_oil", "actuator_unit_spread"):
        for check in ("default_ratio_le_0p3", "default_rms_le_0p05_bar", "default_within_0p1_ge_0p95"):
            if (scenario, check) != ("actuator_hot_oil", "default_ratio_le_0p3"):
                assert acceptance[f"{scenario}_{check}"] is False, (scenario, check)
    assert code == 1  # a target missed: the study ran, exit 1
