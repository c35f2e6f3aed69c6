"""Scenario checks on summary.json and ``hil test-scenarios --junit``."""
import xml.etree.ElementTree as ET

import pytest

from hil.cli import main
from hil.core.checks import Check, checks_from_list, evaluate
from hil.core.config import ConfigError

SUMMARY = {"slip_error_rpm": {"steady_rms": 0.36}, "frames": {"rejected": 0}, "scenario": "x"}


@pytest.mark.parametrize("check, message", [
    (Check("slip_error_rpm.steady_rms", max=1.0), None),
    (Check("slip_error_rpm.steady_rms", max=0.1), "slip_error_rpm.steady_rms <= 0.1 failed: measured 0.36"),
    (Check("slip_error_rpm.steady_rms", min=0.5, max=1.0), "0.5 <= slip_error_rpm.steady_rms <= 1 failed: measured 0.36"),
    (Check("frames.rejected", equals=0), None),
    (Check("frames.rejected", equals=1), "frames.rejected == 1 failed: measured 0"),
    (Check("frames.lost", max=1), "frames.lost: not a number in summary.json"),
    (Check("scenario", max=1), "scenario: not a number in summary.json"),
])
def test_evaluate_reports_the_measured_value_against_the_bound(check, message):
    assert evaluate(check, SUMMARY) == message


@pytest.mark.parametrize("entries, fragment", [
    ([{"metric": "a.b"}], "checks[0]: needs max, min or equals"),
    ([{"metric": "a.b", "maximum": 1}], "checks[0].maximum: unknown key"),
    ([{"metric": "a.b", "max": "1"}], "checks[0].max: expected a number"),
    ([{"metric": "a.b", "min": 2, "max": 1}], "checks[0].min: 2 is above max 1"),
    ([{"metric": "a.b", "equals": 1, "max": 2}], "checks[0].equals: cannot be combined"),
    ([{"max": 1}], "checks[0].metric: expected a dotted path"),
    ({"metric": "a"}, "checks: expected a list"),
])
def test_bad_checks_are_named(entries, fragment):
    with pytest.raises(ConfigError) as err:
        checks_from_list(entries, "sc.yaml")
    assert str(err.value).startswith("sc.yaml: ") and fragment in str(err.value)


def _scenario(tmp_path, name, checks):
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nduration_s: 1.0\ngear: 3\nthrottle_pct: 35\ngrade_pct: 2.5\n"
                    f"initial_slip_rpm: 80\ntarget_slip_rpm: [[0, 80]]\nchecks: {checks}\n")
    return str(path)


def test_junit_report_has_a_failure_per_failed_check_and_exit_1(tmp_path, capsys):
    good = _scenario(tmp_path, "good", "[{metric: timing.deadline_misses, equals: 0}]")
    bad = _scenario(tmp_path, "bad", "[{metric: cycles, max: 50}, {metric: cycles, equals: 100}]")
    junit = tmp_path / "report" / "junit.xml"
    code = main(["test-scenarios", "--scenarios", good, bad, "--junit", str(junit), "--out", str(tmp_path / "runs")])
    assert code == 1
    out = capsys.readouterr().out
    assert "pass  good" in out and "FAIL  bad" in out
    root = ET.parse(junit).getroot()
    assert root.tag == "testsuites" and root.get("tests") == "2" and root.get("failures") == "1"
    cases = {c.get("name"): c for c in root.iter("testcase")}
    assert cases["good"].find("failure") is None
    failures = [f.get("message") for f in cases["bad"].findall("failure")]
    assert failures == ["cycles <= 50 failed: measured 100"]
    assert (tmp_path / "runs" / "bad" / "summary.json").exists()


def test_unknown_scenario_is_bad_input_before_anything_runs(tmp_path, capsys):
    good = _scenario(tmp_path, "good", "[]")
    assert main(["test-scenarios", "--scenarios", good, "nope", "--out", str(tmp_path / "runs")]) == 2
    assert "scenario 'nope': no such file or name" in capsys.readouterr().err
    assert not (tmp_path / "runs" / "good").exists()


def test_bad_variation_or_fault_message_and_duplicate_names_stop_before_any_run(tmp_path, capsys):
    good = _scenario(tmp_path, "good", "[]")
    bad_var = tmp_path / "badvar.yaml"
    bad_var.write_text("name: badvar\nduration_s: 1\nvariations: [no_such_variation]\n")
    assert main(["test-scenarios", "--scenarios", good, str(bad_var), "--out", str(tmp_path / "runs")]) == 2
    assert "no_such_variation" in capsys.readouterr().err
    bad_fault = tmp_path / "badfault.yaml"
    bad_fault.write_text("name: badfault\nduration_s: 1\nfaults: [{message: PT_Nope, kind: drop, from_s: 0, to_s: 1}]\n")
    assert main(["test-scenarios", "--scenarios", good, str(bad_fault), "--out", str(tmp_path / "runs")]) == 2
    assert "faults[0].message: 'PT_Nope' is not in the DBC" in capsys.readouterr().err
    twin = tmp_path / "twin.yaml"
    twin.write_text("name: good\nduration_s: 1\n")
    assert main(["test-scenarios", "--scenarios", good, str(twin), "--out", str(tmp_path / "runs")]) == 2
    assert "name 'good' is also" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_control_characters_do_not_break_the_junit_file(tmp_path):
    from hil.studies.scenario_tests import junit_xml

    path = tmp_path / "j.xml"
    junit_xml([{"scenario": "s\x01", "failures": ["ctl\x01x <&> failed"], "passed": [], "time_s": 0.1}]).write(
        str(path), encoding="utf-8", xml_declaration=True)
    failure = ET.parse(path).getroot().find(".//failure")
    assert failure.get("message") == "ctl?x <&> failed"
