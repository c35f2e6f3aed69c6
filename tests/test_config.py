"""Config: YAML -> frozen dataclasses; bad keys, types and ranges are one-line errors naming file and key."""
import pytest

from hil.core.config import ConfigError, load_bench_config
from hil.core.scenario import load_scenario


def _write(tmp_path, text, name="bench.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_default_config_loads_with_its_values():
    cfg = load_bench_config()
    assert cfg.plant.clutch.friction_coefficient == 0.12
    assert cfg.plant.step_s == 0.001
    assert cfg.calibration.vehicle_inertia_by_gear_kgm2[3] == pytest.approx(15.74)
    assert "full_load" in cfg.variations


def test_yaml_overrides_only_what_it_names(tmp_path):
    cfg = load_bench_config(_write(tmp_path, "plant:\n  clutch:\n    damping_nms_per_rad: 2.0\n"))
    assert cfg.plant.clutch.damping_nms_per_rad == 2.0
    assert cfg.plant.clutch.friction_coefficient == 0.12  # dataclass default kept


@pytest.mark.parametrize("text, message", [
    ("plant:\n  clutch:\n    frictoin_coefficient: 0.1\n", "plant.clutch.frictoin_coefficient: unknown key"),
    ("plant:\n  engine_inertia_kgm2: heavy\n", "plant.engine_inertia_kgm2: expected a number"),
    ("plant:\n  step_s: 0.01\n", "plant.step_s: 0.01 outside [1e-05, 0.001]"),
    ("tcu:\n  input_timeout_cycles: 2.5\n", "tcu.input_timeout_cycles: expected an integer"),
    ("controller:\n  feedforward: 1\n", "controller.feedforward: expected true/false"),
    ("bus: [1, 2]\n", "bus: expected a mapping"),
    ("plant: {clutch: {damping_nms_per_rad: .nan}}\n", "plant.clutch.damping_nms_per_rad: must be finite"),
    ("variations:\n  heavy: {plant: {vehicle: {mass_kgs: 2000}}}\n", "plant.vehicle.mass_kgs: unknown key"),
])
def test_bad_values_name_file_and_key(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_bench_config(path)
    assert str(info.value).startswith(path)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_invalid_yaml_and_missing_file(tmp_path):
    path = _write(tmp_path, "plant: {clutch: [\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_bench_config(path)
    with pytest.raises(ConfigError, match="file not found"):
        load_bench_config(str(tmp_path / "nope.yaml"))


def test_scenario_profiles_and_errors(tmp_path):
    s = load_scenario("slip-steps")
    target = s.target_slip()
    assert target(0.0) == 80 and target(12.0) == 40 and target(100.0) == 60
    bad = _write(tmp_path, "name: x\ntarget_slip_rpm: [[2, 50], [1, 40]]\n", "s.yaml")
    with pytest.raises(ConfigError, match=r"target_slip_rpm\[1\]: time goes backwards"):
        load_scenario(bad)
    bad = _write(tmp_path, "name: x\ngear: 7\n", "s2.yaml")
    with pytest.raises(ConfigError, match="gear: 7 outside"):
        load_scenario(bad)
    with pytest.raises(ConfigError, match="no such file or name"):
        load_scenario("no-such-scenario")


def test_partial_user_file_keeps_the_default_file(tmp_path):
    cfg = load_bench_config(_write(tmp_path, "controller:\n  kp_bar_per_rpm: 0.002\n"))
    assert cfg.controller.kp_bar_per_rpm == 0.002
    assert len(cfg.calibration.converter_speed_ratio) == 21  # from configs/default.yaml
    assert "mu_high" in cfg.variations


@pytest.mark.parametrize("text, message", [
    ("tcu:\n  duty_min_pct: 80\n  duty_max_pct: 20\n", "tcu.duty_min_pct must be below tcu.duty_max_pct"),
    ("calibration:\n  vehicle_inertia_by_gear_kgm2: [1.0, 2.0]\n",
     "calibration.vehicle_inertia_by_gear_kgm2: needs 4 entries"),
    ("observer:\n  friction_coefficient_range: [0.2, 0.1]\n", "observer.friction_coefficient_range: needs 0 <= low"),
    ("observer:\n  model: arx\n", "observer.model: 'arx' is not hammerstein or reduced"),
])
def test_cross_field_errors_name_the_file(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_bench_config(path)
    assert str(info.value).startswith(path) and message in str(info.value)
