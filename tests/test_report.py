"""``hil report RUN_DIR``: the report holds the run's own numbers; bad directories are named."""
import html
import json

import numpy as np
import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.report_plot import failsafe_spans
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


def _html_numbers_match_markdown(run_dir):
    """report.html holds the same content as report.md: every table cell and the embedded plot."""
    md = (run_dir / "report.md").read_text()
    page = (run_dir / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>")
    # self-contained: no link, script or resource outside the page
    assert "http://" not in page and "https://" not in page and "<script" not in page
    lines = md.splitlines()
    for line, after in zip(lines, lines[1:] + [""]):
        if line.startswith("| ") and not after.startswith("|---"):  # a body row (a header row precedes |---|)
            cells = [c.strip().replace("**", "") for c in line.strip("|").split("|")]
            row = "<tr>" + "".join(f"<td>{html_cell(c)}</td>" for c in cells) + "</tr>"
            assert row in page.replace("<strong>", "").replace("</strong>", ""), row
    return page


def html_cell(text):
    return html.escape(text, quote=False)


def test_html_report_is_self_contained_with_the_markdowns_numbers(run_dir):
    assert main(["report", str(run_dir)]) == 0
    page = _html_numbers_match_markdown(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert f"<td>robust observer</td><td>{summary['pressure_error_bar']['rms']:.4f}</td>" in page
    assert 'src="data:image/png;base64,' in page  # the plot travels inside the page
    assert "Status: <strong>ok</strong>." in page


def test_report_of_a_replay_directory(run_dir, tmp_path):
    out = tmp_path / "replayed"
    assert main(["replay", str(run_dir / "can.blf"), "--out", str(out)]) == 0
    assert main(["report", str(out)]) == 0
    page = _html_numbers_match_markdown(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "replay" and f"TCU cycles: {summary['cycles']}" in page
    assert "<h2>Replay</h2>" in page


def test_report_of_a_hil_tcu_directory(tmp_path):
    """'hil tcu' alone writes tcu.json, not summary.json (no plant, no bench truth): a report is made of it."""
    assert main(["design-observer", "--out", str(tmp_path)]) == 0
    run = tmp_path / "tcu-run"
    assert main(["tcu", "-i", "virtual", "-c", "report-tcu", "--duration", "0.2", "--out", str(run),
                 "--observer-design", str(tmp_path / "observer.yaml")]) == 0
    assert not (run / "summary.json").exists()
    assert main(["report", str(run)]) == 0
    node = json.loads((run / "tcu.json").read_text())
    md = (run / "report.md").read_text()
    assert md.startswith("# Run report: hil tcu\n") and f"TCU cycles: {node['cycles']}" in md
    assert "estimates not scored" in md  # no BENCH_PressureTrue frame on a bus without a plant
    assert f"Sent {node['tx']}, received 0," in (run / "report.html").read_text()


def test_run_with_report_records_the_check_verdicts(tmp_path):
    scenario = tmp_path / "short.yaml"
    scenario.write_text("name: short\nduration_s: 1.0\ngear: 3\nthrottle_pct: 35\ntarget_slip_rpm: [[0, 80]]\n"
                        "checks:\n  - {metric: e2e.failsafe_entries, equals: 0}\n  - {metric: cycles, min: 1000}\n")
    out = tmp_path / "run"
    main(["run", "--lockstep", "--scenario", str(scenario), "--out", str(out), "--report"])
    summary = json.loads((out / "summary.json").read_text())
    assert [c["passed"] for c in summary["checks"]] == [True, False]  # 100 cycles in 1 s: min 1000 fails
    md = (out / "report.md").read_text()
    assert "1 of 2 passed." in md and "| 1000 <= cycles | **FAIL** |" in md
    assert (out / "report.html").is_file() and (out / "report.png").is_file()


def test_failsafe_spans_cover_the_invalid_cycles():
    t = np.arange(10) * 0.01
    speeds = np.array([2, 2, 3, 3, 2, 2, 2, 2, 3, 3])
    torque = np.array([2, 2, 2, 2, 2, 3, 2, 2, 2, 2])
    spans = failsafe_spans({"t_s": t, "e2e_speeds_state": speeds, "e2e_torque_state": torque})
    assert np.array(spans) == pytest.approx(np.array([(0.02, 0.04), (0.05, 0.06), (0.08, 0.10)]))
