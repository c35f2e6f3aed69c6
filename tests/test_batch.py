"""``hil batch PLAN --out DIR``: a deterministic grid of lockstep runs; bad plans stop before any run."""
import csv
import json

import pytest

from hil.cli import main
from hil.commands.batch import CSV_COLUMNS


def _plan(tmp_path, text, name="plan.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


SCENARIO = ("name: short\nduration_s: 1.5\ngear: 3\nthrottle_pct: 35\ngrade_pct: 2.5\ninitial_slip_rpm: 80\n"
            "target_slip_rpm: [[0, 80]]\n")


def test_batch_grid_is_the_same_with_one_or_two_workers(tmp_path):
    scenario = _plan(tmp_path, SCENARIO, "short.yaml")
    plan = _plan(tmp_path, f"name: grid\nscenarios: [{scenario}]\nvariations: [[], [mu_high]]\n"
                           "configs: {a: {}, b: {observer: {p11_scale: 10}}}\n")
    assert main(["batch", plan, "--out", str(tmp_path / "one"), "--jobs", "1"]) == 0
    assert main(["batch", plan, "--out", str(tmp_path / "two"), "--jobs", "2"]) == 0
    one = json.loads((tmp_path / "one" / "batch.json").read_text())
    two = json.loads((tmp_path / "two" / "batch.json").read_text())
    assert [r["run"] for r in one["runs"]] == ["short__a", "short__b", "short__mu_high__a", "short__mu_high__b"]
    assert one["runs"] == two["runs"]  # lockstep: the numbers do not depend on the workers
    a, b = one["runs"][0]["metrics"], one["runs"][1]["metrics"]
    assert a["mse_predictor"] == b["mse_predictor"] and a["mse_luenberger"] != b["mse_luenberger"]  # config applied
    with open(tmp_path / "one" / "batch.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == 5 and rows[3][2] == "mu_high"


def test_a_failed_check_makes_the_batch_exit_1(tmp_path):
    scenario = _plan(tmp_path, SCENARIO + "checks: [{metric: cycles, max: 10}]\n", "strict.yaml")
    plan = _plan(tmp_path, f"scenarios: [{scenario}]\n")
    assert main(["batch", plan, "--out", str(tmp_path / "out")]) == 1
    run = json.loads((tmp_path / "out" / "batch.json").read_text())["runs"][0]
    assert run["checks_failed"] == ["cycles <= 10 failed: measured 150"]


@pytest.mark.parametrize("text, fragment", [
    ("scenarios: [slip-steps]\nrepeats: 3\n", "repeats: unknown key"),
    ("scenarios: slip-steps\n", "scenarios: expected a non-empty list"),
    ("scenarios: [slip-steps]\nvariations: [mu_low]\n", "variations: expected a list of lists"),
    ("scenarios: [slip-steps]\nvariations: [[no_such]]\n", "no_such"),
    ("scenarios: [slip-steps]\nconfigs: {x: {observer: {p11_scale: -1}}}\n", "configs.x: observer.p11_scale"),
    ("scenarios: [slip-steps]\nduration_s: 0\n", "duration_s: expected a time > 0 s"),
    ("scenarios: [nope]\n", "scenario 'nope': no such file or name"),
])
def test_bad_plans_are_named_and_nothing_runs(tmp_path, capsys, text, fragment):
    plan = _plan(tmp_path, text)
    assert main(["batch", plan, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and fragment in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_mu_sweep_is_the_readmes_table(tmp_path):
    """README "Batch runs": ``hil batch configs/batch/mu-sweep.yaml`` (6 runs of 10 s, 2 workers), robust-observer
    / predictor MSE in paper-torque-error per clutch mu, with the paper's gains and with p11 x10. Lockstep is
    deterministic: half a unit of the printed last digit."""
    assert main(["batch", "configs/batch/mu-sweep.yaml", "--out", str(tmp_path), "--jobs", "2"]) == 0
    runs = {r["run"]: r for r in json.loads((tmp_path / "batch.json").read_text())["runs"]}
    readme = {"mu_low__": (0.98, 0.98), "": (0.96, 0.81), "mu_high__": (0.94, 0.68)}
    assert len(runs) == 6
    for variation, ratios in readme.items():
        for config, ratio in zip(("paper-gains", "strong-gains"), ratios):
            run = runs[f"paper-torque-error__{variation}{config}"]
            assert run["metrics"]["ratio_observer_predictor"] == pytest.approx(ratio, abs=0.005), run["run"]
            assert run["checks_failed"] == [] and run["frames_rejected"] == 0
