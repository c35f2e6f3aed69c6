"""Write tests/data/tcu_reference.npz: the TCU's log of short closed-loop runs, the oracle of its kernels.

Run with the tree whose TCU the kernels must equal: ``python tests/data/make_tcu_reference.py`` (written at commit
e886822, the pure-Python TCU before tcu_emulator/kernels). Each case is one vehicle on the batch engine (the
plant's numba kernels, the TCU node on quantised signals; hil/engines/batch.py); every numeric column of the
TCU's log, every 10 ms. Together they exercise: the oil-temperature scheduled predictor (80, 120, 20 degC on CAN)
and the fixed one, the play operator, the robust, Luenberger, Kalman and adaptive estimators (mu off: adapting),
their gear scheduling (a drive cycle's shifts), the lock-up schedule, the cascade pressure loop and the actuator
monitor confirming a leak.
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from hil.core.config import load_bench_config, with_overrides
from hil.core.scenario import load_scenario
from hil.engines.batch import BatchEngine

OUT = Path(__file__).parent / "tcu_reference.npz"
CONFIG_DIR = Path(__file__).parent.parent.parent / "configs"

# name, scenario, seconds, config file (None: the default), config overrides, variations (None: the scenario's)
CASES = (
    ("paper_combined", "paper-combined", 6.0, None, {}, None),
    ("hot_oil", "actuator-hot-oil", 4.0, None, {}, None),
    ("cold_oil_cascade", "actuator-cold-oil", 4.0, None, {"controller": {"cascade": True}}, None),
    ("leak_monitor", "paper-constant", 4.0, None, {}, ("actuator_leak_severe",)),
    ("unscheduled_play", "slip-steps", 4.0, "play-model.yaml", {}, None),
    ("wltc_shifts", "wltc", 120.0, None, {}, None),
)


def run_case(case, fraction: float = 1.0) -> tuple[tuple[str, ...], np.ndarray]:
    """``(columns, rows)`` of one case (its first ``fraction`` of the duration), numeric columns only."""
    _, scenario_name, duration_s, config_file, overrides, variations = case
    cfg = load_bench_config(str(CONFIG_DIR / config_file) if config_file else None)
    if overrides:
        cfg = with_overrides(cfg, overrides, "make_tcu_reference")
    scenario = dataclasses.replace(load_scenario(scenario_name), duration_s=round(duration_s * fraction, 2))
    if variations is not None:
        scenario = dataclasses.replace(scenario, variations=variations)
    signals = BatchEngine().run(cfg, scenario).signals
    columns = tuple(sorted(name for name, values in signals.items() if np.asarray(values).dtype.kind in "fiub"))
    return columns, np.column_stack([np.asarray(signals[c], dtype=float) for c in columns])


def main() -> int:
    arrays = {}
    for case in CASES:
        columns, rows = run_case(case)
        arrays[case[0]] = rows
        arrays[case[0] + "_columns"] = np.array(columns)
        print(case[0], rows.shape)
    np.savez_compressed(OUT, **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main())
