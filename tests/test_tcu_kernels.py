"""The TCU's numba kernels (tcu_emulator.kernels, issue 12): equal to the pure-Python TCU they replace.

The oracle is tests/data/tcu_reference.npz, written by tests/data/make_tcu_reference.py with the TCU of commit
e886822 (before the kernels): six closed-loop runs on the batch engine (scheduled and fixed predictors, the play
operator, the robust, Luenberger, Kalman and adaptive estimators, gear scheduling over a drive cycle's shifts, the
cascade, the monitor confirming a leak), every numeric column of the TCU's log every 10 ms. Compiled and
uncompiled (``NUMBA_DISABLE_JIT=1``), the TCU of today gives the same float64 bits.
"""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).parent.parent


def _reference_module():
    spec = importlib.util.spec_from_file_location("make_tcu_reference", DATA / "make_tcu_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REFERENCE = _reference_module()


@pytest.fixture(scope="module")
def reference() -> dict[str, tuple[tuple[str, ...], np.ndarray]]:
    with np.load(DATA / "tcu_reference.npz") as data:
        return {case[0]: (tuple(str(c) for c in data[case[0] + "_columns"]), data[case[0]]) for case in REFERENCE.CASES}


def test_reference_exercises_every_estimator_state_and_a_gear_change(reference):
    """What the oracle covers (else equality would prove little): adaptation, the monitor's confirmation, shifts."""
    def column(case, name):
        columns, rows = reference[case]
        return rows[:, columns.index(name)]

    assert {0, 1, 2, 3} <= set(column("cold_oil_cascade", "adaptive_status").astype(int))  # INIT..AMBIGUOUS
    assert 2 in set(column("leak_monitor", "diag_state").astype(int))  # CONFIRMED
    assert {1, 2, 3} <= set(column("wltc_shifts", "gear").astype(int))
    assert {120.0, 20.0} <= {column("hot_oil", "oil_temp_degC")[-1], column("cold_oil_cascade", "oil_temp_degC")[-1]}
    for case, (columns, rows) in reference.items():
        assert np.isfinite(rows[50:, columns.index("pressure_est_bar")]).all(), case


@pytest.mark.parametrize("case", REFERENCE.CASES, ids=[case[0] for case in REFERENCE.CASES])
def test_compiled_tcu_equals_reference_bitwise(reference, case):
    columns, rows = REFERENCE.run_case(case)
    want_columns, want = reference[case[0]]
    assert columns == want_columns
    np.testing.assert_array_equal(rows, want)


UNCOMPILED_CHECK = """
import importlib.util, sys
import numpy as np
from tcu_emulator.kernels.observer_step import robust_observer_step
assert not hasattr(robust_observer_step, "signatures"), "numba compiled although NUMBA_DISABLE_JIT=1"
spec = importlib.util.spec_from_file_location("ref", sys.argv[1])
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)
with np.load(sys.argv[2]) as data:
    for case in ref.CASES:
        fraction = 0.05 if case[0] == "wltc_shifts" else 0.5
        columns, got = ref.run_case(case, fraction)
        want = data[case[0]][: len(got)]
        bad = np.argwhere(~((got == want) | (np.isnan(got) & np.isnan(want))))
        print(case[0], len(got), "equal" if len(bad) == 0 else f"differs at rows/columns {bad[:5].tolist()}")
"""


def test_uncompiled_tcu_equals_reference_bitwise():
    """The same kernels as plain Python (``NUMBA_DISABLE_JIT=1``, the plant's too) on the first part of each case."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", UNCOMPILED_CHECK, str(DATA / "make_tcu_reference.py"),
                          str(DATA / "tcu_reference.npz")], capture_output=True, text=True, cwd=REPO, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert len(lines) == len(REFERENCE.CASES) and all(line.endswith(" equal") for line in lines), out.stdout


def test_no_kernel_compiles_once_the_tcu_is_built():
    """Every kernel compiles (or loads from numba's cache) when its object is built, with the argument types of the
    run: no compile mid-run, one signature per kernel, also where a scenario or a decoded frame gives an int; and
    ``python -m tcu_emulator.warm_kernels`` compiles exactly those signatures (run first here)."""
    from numba.core import event as numba_event

    from hil.core import tcu_assembly
    from hil.core.config import load_bench_config, with_overrides
    from hil.core.design_cache import cached_design_estimators
    from hil.core.plant_assembly import build_plant_node
    from hil.core.scenario import load_scenario
    from hil.core.signal_log import SignalStore
    from hil.engines.signal_codec import SignalChannel, SignalCodec
    from tcc_can.codec import Codec
    from tcc_can.enums import TccMode
    from tcu_emulator.kernels import adaptive_step, control, drivetrain, kalman_step, observer_step, predictor
    from tcu_emulator.warm_kernels import warm

    warm()
    cfg = with_overrides(load_bench_config(), {"controller": {"cascade": True}}, "test")
    scenario = load_scenario("paper-combined")
    channel, codec = SignalChannel(), SignalCodec(Codec.from_dbc())
    tcu = tcu_assembly.build_tcu_node(cfg, scenario, channel.open(), codec, SignalStore(),
                                      design=lambda c, model: cached_design_estimators(c, model))
    plant = build_plant_node(cfg, scenario, channel.open(), codec)
    plant.publish(0.0)
    tcu.monitor.step(0.0, 3, 1, 2, 3)  # ints where floats are expected
    tcu.controller.step(60, 70, 1, 0.01)
    tcu.drivetrain.feedforward_pressure_bar(300, 280, 100, 20, 3.0)
    with numba_event.install_recorder("numba:compile") as recorder:
        for k in range(300):
            tcu.cycle(k * 0.01)
            plant.tick(k * 0.01)
        for est in tcu.estimators:
            est.step(10, 5, 3)  # ints
    assert recorder.buffer == [] and tcu.estimating and tcu.mode == TccMode.SLIP_CONTROL  # estimating
    kernels = [predictor.bank_step, predictor.bank_reset, observer_step.robust_observer_step,
               observer_step.robust_observer_reset, kalman_step.kalman_step, kalman_step.kalman_reset,
               adaptive_step.adaptive_step, adaptive_step.adaptive_reset, control.slip_controller_step, control.pressure_loop_step,
               control.monitor_step, control.inverse_map_duty_pct, drivetrain.feedforward_pressure_bar,
               drivetrain.known_slip_dynamics]
    assert [len(kernel.signatures) for kernel in kernels] == [1] * len(kernels)
