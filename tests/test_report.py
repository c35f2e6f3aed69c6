"""``hil report RUN_DIR``: the report holds the run's own numbers; bad directories are named."""
import json

import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.scenario import scenario_from_mapping
from hil.engines.lockstep import run_lockstep


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    scenario = scenario_from_mapping({"name": "report-me", "duration_s": 3.0, "gear": 3, "throttle_pct": 35,
                                      "grade_pct": 2.5, "initial_slip_rpm": 80, "target_slip_rpm": [[0, 80]],
                                      "faults": [{"message": "PT_Speeds", "kind": "corrupt_crc",
                                                  "from_s": 2.0, "to_s": 2.1}]}, "<test>")
    run_lockstep(load_bench_config(), scenario, str(out))
    return out


def test_report_holds_the_runs_numbers(run_dir):
    assert main(["report", str(run_dir)]) == 0
    text = (run_dir / "report.md").read_text()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert text.startswith("# Run report: report-me\n")
    assert f"TCU cycles: {summary['cycles']}" in text and summary["cycles"] == 300
    # the robust observer's RMS, recomputed from signals.csv, is the summary's
    assert f"| robust observer | {summary['pressure_error_bar']['rms']:.4f} |" in text
    assert f"| predictor | {summary['pressure_error_bar']['predictor']['rms']:.4f} |" in text
    # 10 frames of 10 ms in [2.0, 2.1) s; after 10 bad CRCs the next good frame's counter has jumped 11
    assert "rejected 11 (crc 10, sequence 1)" in text and "Injected: PT_Speeds:corrupt_crc 10." in text
    c = summary["e2e"]["messages"]["PT_Speeds"]["cycles_by_state"]
    assert c["INIT"] == 3  # VALID at the 4th good frame (AUTOSAR: the first one only leaves NODATA)
    assert f"| PT_Speeds | 0 | 3 | {c['VALID']} |" in text
    assert (run_dir / "report.png").stat().st_size > 10_000


def test_a_run_without_files_has_the_figures_of_one_with_them(run_dir):
    """Figures come from signals.csv when the run writes one, from memory otherwise: the same samples, the same
    numbers to the file's 6 digits."""
    summary = json.loads((run_dir / "summary.json").read_text())
    scenario = scenario_from_mapping({"name": "report-me", "duration_s": 3.0, "gear": 3, "throttle_pct": 35,
                                      "grade_pct": 2.5, "initial_slip_rpm": 80, "target_slip_rpm": [[0, 80]],
                                      "faults": [{"message": "PT_Speeds", "kind": "corrupt_crc",
                                                  "from_s": 2.0, "to_s": 2.1}]}, "<test>")
    memory = run_lockstep(load_bench_config(), scenario, None).summary
    for name, f in summary["pressure_error_bar"]["estimators"].items():
        g = memory["pressure_error_bar"]["estimators"][name]
        assert (g["samples"], g["within_0p1"], g["convergence_s"]) == (f["samples"], f["within_0p1"],
                                                                      f["convergence_s"]), name
        assert g["mse_bar2"] == pytest.approx(f["mse_bar2"], rel=1e-5), name
    assert memory["slip_error_rpm"]["steady_samples"] == summary["slip_error_rpm"]["steady_samples"]
    assert memory["slip_error_rpm"]["rms"] == pytest.approx(summary["slip_error_rpm"]["rms"], rel=1e-9)


def test_bad_run_directories_are_named(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'nope'}: no such run directory\n"
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "summary.json").write_text("{}")
    assert main(["report", str(tmp_path / "half")]) == 2
    assert "no signals.csv (not a run directory" in capsys.readouterr().err
    (tmp_path / "half" / "signals.csv").write_text("t_s,slip_rpm\n0,1\n")
    assert main(["report", str(tmp_path / "half")]) == 2
    assert "missing column 'target_slip_rpm'" in capsys.readouterr().err
