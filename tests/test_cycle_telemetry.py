"""Compute time per cycle (TET) and |period deviation|: exact on a made-up clock; present and finite in runs.

The runs' wall-clock figures depend on the machine and its load: the tests assert keys, finiteness and order
(p50 <= p99 <= max), never a value.
"""
import dataclasses
import json
import math
import os
import subprocess
import sys

import pytest

from hil.core.config import load_bench_config
from hil.core.cycle_telemetry import CycleTelemetry
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEYS = {"p50", "p99", "max"}


def test_compute_and_period_deviation_of_a_made_up_schedule():
    telemetry = CycleTelemetry(0.010)
    starts_s = [0.0, 0.0101, 0.0199, 0.0300, 0.0405]  # periods 10.1, 9.8, 10.1, 10.5 ms
    works_s = [0.0003, 0.0002, 0.0004, 0.0010, 0.0003]
    for start_s, work_s in zip(starts_s, works_s):
        telemetry.started(start_s)
        telemetry.worked(start_s, start_s + work_s)
    assert telemetry.period_deviation.count == 4 and telemetry.compute.count == 5
    # |dev| 100, 200, 100, 500 µs; nearest rank round(q (n - 1)) of the sorted 100, 100, 200, 500
    assert telemetry.period_deviation_us() == {"p50": 200.0, "p99": 500.0, "max": 500.0}
    assert telemetry.compute_us() == {"p50": 300.0, "p99": 1000.0, "max": 1000.0}


def test_before_any_cycle_the_figures_are_zero():
    telemetry = CycleTelemetry(0.010)
    telemetry.started(1.0)  # one start: no period yet
    assert telemetry.period_deviation_us() == telemetry.compute_us() == {"p50": 0.0, "p99": 0.0, "max": 0.0}


def _finite_ordered(figures: dict) -> None:
    assert set(figures) == KEYS
    assert all(math.isfinite(v) and v >= 0 for v in figures.values())
    assert figures["p50"] <= figures["p99"] <= figures["max"] and figures["max"] > 0


def test_lockstep_reports_the_tcu_and_plant_compute_per_cycle():
    cfg = load_bench_config(None)
    scenario = load_scenario("slip-steps")
    summary = run_lockstep(cfg, dataclasses.replace(scenario, duration_s=0.5), None).summary
    _finite_ordered(summary["timing"]["compute_us"])
    _finite_ordered(summary["plant"]["timing"]["compute_us"])
    assert set(summary["timing"]["period_us"]) == KEYS  # kept as it was


@pytest.mark.two_process
def test_a_real_time_run_reports_compute_and_period_deviation_of_both_nodes(tmp_path):
    pytest.importorskip("can_remote")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", "1.5",
                           "--out", str(out)], cwd=PROJECT, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr  # a scenario check missed in 1.5 s is recorded, not an exit 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok", summary["failure"]
    for timing in (summary["timing"], summary["plant"]["timing"]):
        assert set(timing["period_us"]) == KEYS
        _finite_ordered(timing["compute_us"])
        _finite_ordered(timing["period_deviation_us"])
        assert timing["deadline_misses"] >= 0
