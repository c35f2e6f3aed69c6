"""hil study montecarlo: the draws, the actuator spread option and the acceptance block (issue 10)."""
import json

import numpy as np
import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.studies.paper import ACTUATOR_UNITS, OIL_TEMP_RANGE_DEGC, _draw

CFG = load_bench_config()


def test_the_actuator_spread_leaves_the_mechanics_of_each_draw_as_they_were():
    plain = [_draw(rng, CFG) for rng in [np.random.default_rng(1)] for _ in range(20)]
    rng, spread_rng = np.random.default_rng(1), np.random.default_rng([1, 1])
    spread = [_draw(rng, CFG, spread_rng) for _ in range(20)]
    # the actuator draws come from their own generator: every draw's mechanics are the same
    assert [{k: d[k] for k in plain[0]} for d in spread] == plain
    assert all(d["actuator_unit"] in ACTUATOR_UNITS for d in spread)
    assert all(OIL_TEMP_RANGE_DEGC[0] <= d["oil_temp_degC"] <= OIL_TEMP_RANGE_DEGC[1] for d in spread)
    assert len({d["actuator_unit"] for d in spread}) == len(ACTUATOR_UNITS)  # 20 draws hit all three units


def test_montecarlo_with_actuator_spread_writes_its_draws_and_checks(tmp_path):
    code = main(["study", "montecarlo", "--out", str(tmp_path), "--draws", "3", "--duration", "4",
                 "--actuator-spread", "--jobs", "1"])
    data = json.loads((tmp_path / "montecarlo.json").read_text())
    assert data["actuator_spread"] is True and len(data["runs"]) == 3
    rms = np.array([r["rms_observer"] for r in data["runs"]])
    assert data["summary"]["rms_observer"]["p95"] == pytest.approx(float(np.percentile(rms, 95)))
    assert data["acceptance"] == {"no_draw_diverged": not any(r["diverged"] for r in data["runs"]),
                                  "p95_rms_default_le_0p1_bar": float(np.percentile(rms, 95)) <= 0.1}
    assert code == (1 if data["diverged"] else 0)  # exit 1 only for a diverged draw, as before
