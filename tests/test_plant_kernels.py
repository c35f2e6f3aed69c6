"""The plant's numba kernels (plant_sim.kernels, issue 12): equal to the pure-Python plant they replace.

The oracle is tests/data/plant_reference.npz, written by tests/data/make_plant_reference.py with the plant of
commit aa9dc2c (before the kernels): 4 cases x 5 s open loop (open, fill, slip, lock, break-away, shift,
coast; averaged and switching solenoid; oil at 80 and 20 degC), every state every 10 ms. Compiled and
uncompiled (``NUMBA_DISABLE_JIT=1``), the plant of today gives the same float64 bits. Also: the constants
layouts, no compile once a plant is built, and the on-disk cache of the PWM-average tables.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core import event as numba_event

from plant_sim import pwm_tables as pwm
from plant_sim import table_cache
from plant_sim.actuator import ActuatorParams, derived_constants
from plant_sim.kernels import actuator_physics, mechanics
from plant_sim.kernels.plant_step import plant_steps
from plant_sim.model import Plant, PlantInputs, PlantParams

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).parent.parent


def _reference_module():
    spec = importlib.util.spec_from_file_location("make_plant_reference", DATA / "make_plant_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REFERENCE = _reference_module()


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(DATA / "plant_reference.npz") as data:
        assert tuple(data["columns"]) == REFERENCE.COLUMNS
        return {name: data[name] for name, _, _ in REFERENCE.CASES}


def test_reference_covers_open_fill_slip_lock_and_coast(reference):
    for name, rows in reference.items():
        assert rows.shape == (501, len(REFERENCE.COLUMNS)), name
        slip_rpm = (rows[:, 1] - rows[:, 2]) * 60.0 / (2.0 * np.pi)
        assert rows[0, 6] < -1.5 and rows[:, 6].max() > 3.5, name  # clutch open at the start, then filled
        assert rows[:, 4].sum() > 100 and rows[-1, 5] >= 2, name    # > 1 s locked, locked twice or more
        assert slip_rpm.max() > 100.0 and slip_rpm.min() < -3.0, name  # drive slip and coast (turbine ahead)


@pytest.mark.parametrize("name,oil_temp_degC,pwm_ripple", REFERENCE.CASES)
def test_compiled_plant_equals_reference_bitwise(reference, name, oil_temp_degC, pwm_ripple):
    got = REFERENCE.run_case(oil_temp_degC, pwm_ripple)
    np.testing.assert_array_equal(got, reference[name])


UNCOMPILED_CHECK = """
import importlib.util, sys
import numpy as np
from plant_sim.kernels.plant_step import plant_steps
assert not hasattr(plant_steps, "signatures"), "numba compiled although NUMBA_DISABLE_JIT=1"
spec = importlib.util.spec_from_file_location("ref", sys.argv[1])
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)
with np.load(sys.argv[2]) as data:
    for name, temp, ripple in ref.CASES:
        got = ref.run_case(temp, ripple, 0.3)
        want = data[name][: len(got)]
        bad = np.argwhere(got != want)
        print(name, len(got), "equal" if len(bad) == 0 else f"differs at rows/columns {bad[:5].tolist()}")
"""


def test_uncompiled_plant_equals_reference_bitwise():
    """The same source as plain Python (NUMBA_DISABLE_JIT=1), 0.3 s of each case (about 4 s here)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", UNCOMPILED_CHECK, str(DATA / "make_plant_reference.py"),
                          str(DATA / "plant_reference.npz")], env=env, cwd=REPO, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:4] == [f"{name} 31 equal" for name, _, _ in REFERENCE.CASES], out.stdout


def test_constants_layouts_name_every_index():
    for module, names in ((actuator_physics, actuator_physics.ACTUATOR_CONSTANTS),
                          (mechanics, mechanics.MECHANICS_CONSTANTS)):
        assert len(set(names)) == len(names)
        for i, name in enumerate(names):
            assert getattr(module, name.upper()) == i, name
    for i, name in enumerate(mechanics.MECH_STATE):
        assert getattr(mechanics, "S_" + name.upper()) == i, name
    c = derived_constants(ActuatorParams())
    assert c.array[actuator_physics.C_SOL] == c.c_sol and c.array[actuator_physics.RIPPLE] == 0.0
    assert c.tables.shape == (3, 401) and not c.tables.flags.writeable


def test_nothing_compiles_once_the_plant_is_built():
    """Built, the plant runs without numba compiling: not for ints from a YAML, a shift or a catch-up."""
    for ripple in (False, True):
        params = PlantParams(actuator=dataclasses.replace(ActuatorParams(), pwm_ripple=ripple))
        plant = Plant(params, PlantInputs(throttle_pct=20, duty_pct=65, grade_pct=0, gear=4), 15.0)
        n_signatures = len(plant_steps.signatures)
        with numba_event.install_recorder("numba:compile") as recorder:
            plant.step()
            plant.inputs.duty_pct = 70  # an int, as a scenario file may give it
            plant.set_gear(3)
            plant.advance(0.05)
            plant.actuator.step(plant.t_s, 66)
        assert recorder.buffer == []
        assert len(plant_steps.signatures) == n_signatures == 1
        assert plant.t_s == pytest.approx(0.051, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# the PWM-average tables, cached on disk

NOMINAL_INPUTS = derived_constants(ActuatorParams()).pwm_table_inputs


def _tables_uncached_in_memory():
    return pwm.pwm_tables.__wrapped__(*NOMINAL_INPUTS)  # past the in-process lru_cache, to the disk cache


@pytest.fixture(scope="module")
def built_tables():
    return pwm.build_pwm_tables(*NOMINAL_INPUTS)


def _assert_same_tables(got, want):
    assert len(got) == len(want) == 4
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)


def test_pwm_tables_are_stored_then_read_back(tmp_path, monkeypatch, built_tables):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    _assert_same_tables(_tables_uncached_in_memory(), built_tables)
    files = list((tmp_path / "tcc_hil" / "pwm_tables").iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"

    def no_build(*args):
        raise AssertionError("built although the cache holds the tables")

    monkeypatch.setattr(pwm, "build_pwm_tables", no_build)
    _assert_same_tables(_tables_uncached_in_memory(), built_tables)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "wrong_length", "nan"])
def test_a_corrupt_cache_entry_is_rebuilt(tmp_path, monkeypatch, built_tables, damage):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    _tables_uncached_in_memory()
    (entry,) = (tmp_path / "tcc_hil" / "pwm_tables").iterdir()
    if damage == "garbage":
        entry.write_bytes(b"not a zip file")
    elif damage == "truncated":
        entry.write_bytes(entry.read_bytes()[:20000])
    else:
        arrays = {name: np.array(t) for name, t in zip(pwm.PWM_TABLE_NAMES, built_tables)}
        if damage == "wrong_length":
            arrays["in_of_a"] = arrays["in_of_a"][:-1]
        else:
            arrays["ex_of_a"][7] = np.nan
        np.savez(entry, **arrays)
    _assert_same_tables(_tables_uncached_in_memory(), built_tables)
    rewritten = table_cache.load("pwm_tables", entry.stem, pwm.PWM_TABLE_NAMES, (401, 401, 401, 201))
    _assert_same_tables(rewritten, built_tables)


def test_an_unwritable_cache_falls_back_to_building(tmp_path, monkeypatch, built_tables):
    not_a_folder = tmp_path / "cache"
    not_a_folder.write_text("a file where the cache folder would be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(not_a_folder))
    _assert_same_tables(_tables_uncached_in_memory(), built_tables)
    assert table_cache.store("pwm_tables", "0" * 64, {"a": np.zeros(3)}) is False


def test_the_cache_key_changes_with_every_input_and_the_format(tmp_path, monkeypatch):
    def key(inputs=NOMINAL_INPUTS, version=pwm.FORMAT_VERSION):
        return table_cache.key("pwm_tables", version, pwm.__file__, inputs)

    assert key() == key(tuple(NOMINAL_INPUTS))
    keys = {key()}
    for i, value in enumerate(NOMINAL_INPUTS):
        nudged = list(NOMINAL_INPUTS)
        nudged[i] = float(np.nextafter(value, np.inf))  # one bit of one input
        keys.add(key(tuple(nudged)))
    keys.add(key(version=pwm.FORMAT_VERSION + 1))
    assert len(keys) == len(NOMINAL_INPUTS) + 2
    edited = tmp_path / "pwm_tables.py"
    edited.write_bytes(Path(pwm.__file__).read_bytes() + b"\n# edited\n")
    assert table_cache.key("pwm_tables", pwm.FORMAT_VERSION, str(edited), NOMINAL_INPUTS) != key()


def test_the_cache_lives_under_xdg_cache_home_or_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert table_cache.cache_dir("pwm_tables") == tmp_path / "xdg" / "tcc_hil" / "pwm_tables"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert table_cache.cache_dir("pwm_tables") == tmp_path / "home" / ".cache" / "tcc_hil" / "pwm_tables"


def test_advance_tracked_equals_stepping_and_tracking_the_transducer():
    """Plant.advance_tracked (the transducer's lag inside the kernel call) gives the bits of step() + track()."""
    from plant_sim.pressure_sensor import PressureSensor, PressureSensorParams

    params = PlantParams()
    a = Plant(params, PlantInputs(throttle_pct=30.0, duty_pct=68.0, gear=3), 15.0)
    b = Plant(params, PlantInputs(throttle_pct=30.0, duty_pct=68.0, gear=3), 15.0)
    sensor = PressureSensor(PressureSensorParams(), params.step_s, a.pressure_bar)
    lagged = np.array([a.pressure_bar])
    for k in range(60):  # 0.6 s: the clutch fills and the lag follows a moving pressure
        a.inputs.duty_pct = b.inputs.duty_pct = 68.0 + 10.0 * (k % 7 == 0)
        for _ in range(10):
            a.step()
            sensor.track(a.pressure_bar)
        b.advance_tracked(0.01, lagged, sensor.lag_gain)
        assert lagged[0] == sensor.lagged_bar and b.pressure_bar == a.pressure_bar
    np.testing.assert_array_equal(b.state_vector(), a.state_vector())
    assert 0.0 < sensor.lag_gain < 1.0 and abs(lagged[0] - a.pressure_bar) > 0.0
