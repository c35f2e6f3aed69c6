"""The batch engine's compiled path (hil.engines.fleet, hil.engines.vehicle_kernel): a vehicle's run in one kernel
call gives BatchEngine's log and summary bit for bit (BatchEngine is itself bit-equal to lockstep,
tests/test_batch_engine.py), compiled and uncompiled; runs it does not take go to the Python nodes, saying so."""
from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil.core.config import load_bench_config, with_overrides
from hil.core.scenario import load_scenario
from hil.engines.batch import BatchEngine
from hil.engines.fleet import COMPILED, PYTHON, FleetEngine, fleet_problem
from hil.studies.paper import draw_scenario, montecarlo_jobs

REPO = Path(__file__).parent.parent
CONFIGS = REPO / "configs"


@pytest.fixture(scope="module")
def engines():
    return BatchEngine(), FleetEngine()


def _assert_same_run(python, compiled):
    assert compiled.engine_used == COMPILED and python.engine_used == PYTHON
    assert list(compiled.signals) == list(python.signals)
    for name, want in python.signals.items():
        np.testing.assert_array_equal(compiled.signals[name], want, err_msg=name)
    assert compiled.summary == python.summary


def test_monte_carlo_draws_equal_the_python_nodes(engines):
    """Eight cars of `hil study montecarlo --actuator-spread` (mechanics, torque error, actuator unit, oil
    temperature drawn), 4 s each: every log column and the whole summary equal."""
    cfg = load_bench_config()
    base = load_scenario("paper-combined")
    python, fleet = engines
    for _, _, duration_s, draw in montecarlo_jobs(cfg, None, "paper-combined", 4.0, 8, seed=3, actuator_spread=True):
        scenario = draw_scenario(base, draw, duration_s)
        _assert_same_run(python.run(cfg, scenario), fleet.run(cfg, scenario))


@pytest.mark.parametrize("scenario_name,config_file,overrides,variations", [
    ("actuator-hot-oil", None, {}, None),                                   # scheduled model at 120 degC
    ("actuator-cold-oil", None, {"controller": {"cascade": True}}, None),   # the cascade on the estimate
    ("paper-constant", None, {}, ("actuator_leak_severe",)),                # the monitor confirms a fault
    ("slip-steps", "play-model.yaml", {}, None),                            # unscheduled model with play
    ("initial-error", None, {"observer": {"init_from_predictor": False}}, None),
    ("passenger-load", None, {"diagnosis": {"enabled": False}}, None),     # no monitor
    ("paper-combined", "unscheduled-model.yaml", {"observer": {"robust_design": "blockdiag"}}, None),
    ("slip-steps", None, {"tcu": {"command_plausibility": {"enabled": False}, "duty_max_pct": 90.0}}, None),
    # a rate limit no car keeps: frames rejected by plausibility, E2E INVALID and back, fail-safe entries
    ("slip-steps", None, {"tcu": {"plausibility": {"engine_speed_rate_max_rpm_per_s": 400.0},
                                  "e2e": {"window_size": 4, "min_ok_state_init": 2, "min_ok_state_invalid": 3}}},
     None),
])
def test_scenarios_equal_the_python_nodes(engines, scenario_name, config_file, overrides, variations):
    cfg = load_bench_config(str(CONFIGS / config_file) if config_file else None)
    if overrides:
        cfg = with_overrides(cfg, overrides, "test")
    scenario = dataclasses.replace(load_scenario(scenario_name), duration_s=5.0)
    if variations is not None:
        scenario = dataclasses.replace(scenario, variations=variations)
    python, fleet = engines
    _assert_same_run(python.run(cfg, scenario), fleet.run(cfg, scenario))


def test_rejected_frames_and_fail_safe_are_exercised(engines):
    """The rate-limit case above is not vacuous: frames rejected, E2E left VALID, the fail-safe entered."""
    cfg = with_overrides(load_bench_config(), {"tcu": {"plausibility": {"engine_speed_rate_max_rpm_per_s": 400.0}}},
                         "test")
    summary = engines[1].run(cfg, dataclasses.replace(load_scenario("slip-steps"), duration_s=5.0)).summary
    assert summary["frames"]["rejected_by_reason"].get("plausibility", 0) > 0
    assert summary["e2e"]["failsafe_entries"] > 0
    assert summary["e2e"]["messages"]["PT_Speeds"]["transitions"] > 2


def test_runs_the_kernel_does_not_take_go_to_the_python_nodes(engines):
    cfg = load_bench_config()
    _, fleet = engines
    wltc = dataclasses.replace(load_scenario("wltc"), duration_s=2.0)
    assert "driver or the TCU's shifts" in fleet_problem(wltc)
    assert fleet.run(cfg, wltc).engine_used == PYTHON
    ripple = dataclasses.replace(load_scenario("slip-steps"), duration_s=0.5, variations=("pwm_ripple",))
    assert fleet_problem(ripple) is None and fleet.run(cfg, ripple).engine_used == PYTHON  # the switching coil
    assert fleet.run(cfg, dataclasses.replace(ripple, variations=())).engine_used == COMPILED


UNCOMPILED_CHECK = """
import dataclasses
import numpy as np
from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario
from hil.engines.batch import BatchEngine
from hil.engines.fleet import FleetEngine
from hil.engines.vehicle_kernel import run_vehicle
assert not hasattr(run_vehicle, "signatures"), "numba compiled although NUMBA_DISABLE_JIT=1"
cfg = load_bench_config()
scenario = dataclasses.replace(load_scenario("paper-combined"), duration_s=0.6)
a, b = BatchEngine().run(cfg, scenario), FleetEngine().run(cfg, scenario)
same = b.engine_used == "compiled" and a.summary == b.summary and all(
    np.array_equal(a.signals[c], b.signals[c], equal_nan=True) for c in a.signals)
print("equal" if same else "differs")
"""


def test_uncompiled_kernel_equals_the_python_nodes():
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", UNCOMPILED_CHECK], capture_output=True, text=True, cwd=REPO, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "equal", out.stdout


def test_profile_values_equal_the_profile_called_at_each_time():
    from hil.core.scenario import Profile

    times = np.concatenate(([-1.0, 0.0, 4.0, 4.005, 4.01, 20.0, 25.0], np.arange(0.0, 21.0, 0.01)))
    for points in (((0.0, 60),), ((0, 60), (4, 60), (4.01, 40), (8, 40.5)), ((1.0, 2.0), (1.0, 3.0), (2.0, -1.0))):
        profile = Profile(points)
        np.testing.assert_array_equal(profile.values(times), [profile(t) for t in times.tolist()])


def test_histogram_add_many_equals_adding_one_by_one():
    from tcu_emulator.duration_histogram import DurationHistogramUs

    samples = np.concatenate((np.random.default_rng(5).normal(10_000.0, 300.0, 5000), [0.5, 1.5, 2.5, -3.0, 4e5]))
    one, many = DurationHistogramUs(), DurationHistogramUs()
    for value in samples.tolist():
        one.add(value)
    many.add_many(samples)
    assert many.statistics() == one.statistics() and many.count == one.count
    np.testing.assert_array_equal(many._counts, one._counts)
