"""Input holes: every bad input file or flag is exit 2 with one line naming the file and the key, and a
refused start leaves no run directory behind. YAML numbers are YAML 1.2's (``1e308``, ``1e-3``)."""
import math

import pytest

from hil.cli import main
from hil.core import yaml_loader
from hil.core.config import ConfigError, load_bench_config
from hil.core.scenario import load_scenario


def _write(tmp_path, text, name="bench.yaml"):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return str(path)


@pytest.mark.parametrize("text, value", [
    ("1e308", 1e308), ("1e-3", 1e-3), ("1.0e3", 1000.0), ("-2.5E+2", -250.0), (".5", 0.5), ("3.", 3.0),
    ("12", 12), ("-7", -7), ("010", 10), ("0o17", 15), ("0x1F", 31),
])
def test_yaml_12_numbers(text, value):
    """YAML 1.1 (PyYAML) reads 1e308, 1e-3 and 1.0e3 as strings and 010 as octal 8; the bench reads YAML 1.2."""
    got = yaml_loader.load(f"a: {text}\n")["a"]
    assert got == value and type(got) is type(value)


@pytest.mark.parametrize("text, kind", [(".inf", math.inf), ("-.inf", -math.inf)])
def test_yaml_infinities_and_strings_stay(text, kind):
    assert yaml_loader.load(f"a: {text}\n")["a"] == kind
    assert math.isnan(yaml_loader.load("a: .nan\n")["a"])
    assert yaml_loader.load("a: 1_000\nb: 1:30\nc: abc\n") == {"a": "1_000", "b": "1:30", "c": "abc"}


def test_exponent_without_a_dot_is_accepted_in_a_config(tmp_path):
    cfg = load_bench_config(_write(tmp_path, "controller:\n  kp_bar_per_rpm: 4e-3\n  ki_bar_per_rpm_s: 2E-2\n"))
    assert cfg.controller.kp_bar_per_rpm == 0.004 and cfg.controller.ki_bar_per_rpm_s == 0.02


def test_yaml_merge_keys_may_be_overridden():
    assert yaml_loader.load("x: &x {a: 1, b: 2}\ny: {<<: *x, a: 3}\n")["y"] == {"a": 3, "b": 2}


# each case: file content, what the one line must say after "FILE: "
CONFIG_HOLES = [
    ("tcu:\n  cycle_s: 0.01\n  cycle_s: 0.02\n", "line 3: duplicate key 'cycle_s'"),
    ("controller: {kp_bar_per_rpm: 0.004}\ncontroller: {kp_bar_per_rpm: 0.005}\n", "line 2: duplicate key 'controller'"),
    ("observer:\n  damping_range_nms_per_rad: [1.0]\n",
     "observer.damping_range_nms_per_rad: expected a list of 2 values, got 1"),
    ("observer:\n  friction_coefficient_range: [0.1, 0.12, 0.15]\n",
     "observer.friction_coefficient_range: expected a list of 2 values, got 3"),
    ("plant: {clutch: {damping_nms_per_rad: 1e309}}\n", "plant.clutch.damping_nms_per_rad: must be finite"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "not a UTF-8 text file (byte 0x89 at offset 0)"),
    (b"tcu:\n  cycle_s: 0.01\n\x00\x01: 1\n", "not a YAML text file (character #x0000 at offset 21)"),
]


@pytest.mark.parametrize("text, message", CONFIG_HOLES)
def test_config_holes_name_file_and_key(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_bench_config(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)
    assert "\n" not in str(info.value)


SCENARIO_HOLES = [
    ("target_slip_rpm: .nan\n", "target_slip_rpm: must be finite, got nan"),
    ("throttle_pct: 250\n", "throttle_pct: 250 outside [0, 100]"),
    ("throttle_pct: -1\n", "throttle_pct: -1 outside [0, 100]"),
    ("throttle_pct: [[0, 30], [1, 101]]\n", "throttle_pct[1][1]: 101 outside [0, 100]"),
    ("grade_pct: [[0, .inf]]\n", "grade_pct[0][1]: must be finite, got inf"),
    ("grade_pct: 45\n", "grade_pct: 45 outside [-40, 40]"),
    ("target_slip_rpm: [[0, 60], [.nan, 80]]\n", "target_slip_rpm[1]: time must be finite"),
    ("target_slip_rpm: [[-1, 60]]\n", "target_slip_rpm[0]: time must be finite, in [0, 36000] s, got -1"),
    ("target_slip_rpm: 4000\n", "target_slip_rpm: 4000 outside [-500, 3000]"),
    ("duration_s: .nan\n", "duration_s: must be finite"),
    ("gear: 3\ngear: 4\n", "line 3: duplicate key 'gear'"),
]


@pytest.mark.parametrize("text, message", SCENARIO_HOLES)
def test_scenario_holes_name_file_and_key(tmp_path, text, message):
    path = _write(tmp_path, "name: bad\n" + text, "scenario.yaml")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: ") and message in str(info.value)


def _run_refused(argv, capsys, out):
    code = main([*argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize("duration, message", [
    ("nan", "--duration: must be finite, got nan"), ("inf", "--duration: must be finite, got inf"),
    ("1e-9", "--duration: 1e-09 s is shorter than one TCU cycle (0.01 s)"),
    ("0", "--duration: 0.0 s is shorter than one TCU cycle"), ("-1", "--duration: -1.0 s is shorter"),
])
def test_duration_must_be_finite_and_one_cycle_at_least(duration, message, capsys, tmp_path):
    out = tmp_path / "run"
    assert message in _run_refused(["run", "--lockstep", f"--duration={duration}"], capsys, out)
    assert not out.exists()


@pytest.mark.parametrize("text, message", CONFIG_HOLES[:3] + CONFIG_HOLES[-2:])
def test_config_holes_on_the_command_line(text, message, capsys, tmp_path):
    path = _write(tmp_path, text)
    out = tmp_path / "run"
    assert f"{path}: " in _run_refused(["run", "--lockstep", "--config", path], capsys, out)
    assert not out.exists()


@pytest.mark.parametrize("text, message", SCENARIO_HOLES[:2])
def test_scenario_holes_on_the_command_line(text, message, capsys, tmp_path):
    path = _write(tmp_path, "name: bad\n" + text, "scenario.yaml")
    out = tmp_path / "run"
    assert f"error: {path}: {message}" in _run_refused(["run", "--lockstep", "--scenario", path], capsys, out)
    assert not out.exists()


def test_a_start_refused_after_the_directory_was_made_removes_it(capsys, tmp_path):
    """The lockstep engine makes the run directory, then builds the nodes: a model file that is not there
    refuses the run there; the directory it made goes again, one the user made stays."""
    config = _write(tmp_path, f"actuator_model_file: {tmp_path / 'missing.yaml'}\n")
    out = tmp_path / "run"
    assert "actuator model file not found" in _run_refused(["run", "--lockstep", "--config", config], capsys, out)
    assert not out.exists()
    scenario = _write(tmp_path, "name: x\nvariations: [no_such_variation]\n", "scenario.yaml")
    assert "unknown variation 'no_such_variation'" in _run_refused(
        ["run", "--lockstep", "--scenario", scenario], capsys, out)
    assert not out.exists()
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    _run_refused(["run", "--lockstep", "--config", config], capsys, out)
    assert (out / "notes.txt").read_text() == "mine"
