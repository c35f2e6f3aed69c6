"""The design cache: the same designs as designing anew, a key that follows its inputs, no harm when corrupt or
unwritable, and a warm ``hil run --lockstep`` that never loads the design code."""
import dataclasses
import os
import subprocess
import sys

import pytest

from hil.core import design_cache
from hil.core.config import load_bench_config
from hil.core.observer_design_setup import design_all_gears, design_estimators, write_designs
from hil.core.scenario import load_scenario
from hil.core.tcu_assembly import load_tcu_actuator_model
from hil.engines.lockstep import run_lockstep

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CFG = load_bench_config(None)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return tmp_path / "xdg" / "tcc_hil" / "designs"


def _entries(cache):
    return sorted(cache.iterdir()) if cache.exists() else []


def test_cached_designs_equal_designing_anew_cold_and_warm(cache):
    model = load_tcu_actuator_model(CFG)
    fresh = design_estimators(CFG, model)
    cold = design_cache.cached_design_estimators(CFG, model)
    assert len(_entries(cache)) == 1
    warm = design_cache.cached_design_estimators(CFG, model)
    assert cold == fresh and warm == fresh  # every float of every gear's design, exactly
    assert set(warm.observers) == {1, 2, 3, 4} and warm.adaptive and warm.luenberger


def test_a_lockstep_run_is_the_same_with_a_cold_and_a_warm_cache(cache):
    scenario = dataclasses.replace(load_scenario("paper-combined"), duration_s=3.0)
    cold = run_lockstep(CFG, scenario, None)
    warm = run_lockstep(CFG, scenario, None)
    assert len(_entries(cache)) == 1
    assert warm.summary["pressure_error_bar"] == cold.summary["pressure_error_bar"]
    for column in ("pressure_est_bar", "pressure_luen_bar", "pressure_kf_bar", "pressure_adaptive_bar"):
        assert warm.signals[column].tobytes() == cold.signals[column].tobytes()


def test_the_key_follows_the_model_file_and_the_tcu_sections_not_the_plant(tmp_path):
    base = design_cache.design_key(CFG, design_cache.ESTIMATORS)
    assert design_cache.design_key(CFG, design_cache.ESTIMATORS) == base
    assert design_cache.design_key(CFG, design_cache.TCU_FILE) != base
    other_model = tmp_path / "model.yaml"
    other_model.write_bytes(open(CFG.actuator_model_file, "rb").read() + b"\n# edited\n")
    changed = [dataclasses.replace(CFG, actuator_model_file=str(other_model)),
               dataclasses.replace(CFG, observer=dataclasses.replace(CFG.observer, p11_scale=10.0)),
               dataclasses.replace(CFG, tcu=dataclasses.replace(CFG.tcu, cycle_s=0.02)),
               dataclasses.replace(CFG, adaptive=dataclasses.replace(CFG.adaptive, window_s=CFG.adaptive.window_s * 2))]
    keys = {design_cache.design_key(c, design_cache.ESTIMATORS) for c in changed}
    assert len(keys) == 4 and base not in keys
    plant_only = dataclasses.replace(CFG, plant_node=dataclasses.replace(CFG.plant_node, publish_bench_frame=False))
    assert design_cache.design_key(plant_only, design_cache.ESTIMATORS) == base


def test_a_corrupt_entry_is_designed_anew_and_replaced(cache):
    model = load_tcu_actuator_model(CFG)
    design_cache.cached_design_estimators(CFG, model)
    (entry,) = _entries(cache)
    for junk in ("{not json", '{"observers": {"1": {"p11": 1.0}}}', "[]"):
        entry.write_text(junk)
        assert design_cache.cached_design_estimators(CFG, model) == design_estimators(CFG, model)
        assert entry.read_text() != junk


def test_an_unwritable_cache_designs_and_keeps_nothing(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))  # its 'tcc_hil' folder cannot be made
    model = load_tcu_actuator_model(CFG)
    assert design_cache.cached_design_estimators(CFG, model) == design_estimators(CFG, model)
    out = tmp_path / "observer_design.yaml"
    design_cache.write_tcu_design_file(CFG, load_tcu_actuator_model, str(out))
    assert out.read_text().startswith("gears:")


def test_the_tcu_design_file_is_the_one_written_without_the_cache(cache, tmp_path):
    direct = tmp_path / "direct.yaml"
    write_designs(str(direct), design_all_gears(CFG, load_tcu_actuator_model(CFG)), CFG)
    for name in ("cold.yaml", "warm.yaml"):
        design_cache.write_tcu_design_file(CFG, load_tcu_actuator_model, str(tmp_path / name))
        assert (tmp_path / name).read_bytes() == direct.read_bytes()
    assert len(_entries(cache)) == 1


DESIGN_MODULES_LOADED = ("import sys; from hil.cli import main; main(['run', '--lockstep', '--duration', '0.2', "
                         "'--out', sys.argv[1]]); print(sorted(m for m in sys.modules if m.startswith('tcu_design') "
                         "or m == 'hil.core.observer_design_setup')[:2])")


def test_a_warm_lockstep_run_never_loads_the_design_code(tmp_path):
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    loaded = []
    for run in ("cold", "warm"):
        proc = subprocess.run([sys.executable, "-c", DESIGN_MODULES_LOADED, str(tmp_path / run)], cwd=PROJECT,
                              env=env, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        loaded.append(proc.stdout.strip().splitlines()[-1])
    assert loaded == ["['hil.core.observer_design_setup', 'tcu_design']", "[]"]
