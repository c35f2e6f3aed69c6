"""``hil study diagnosis --out DIR``: the on-board actuator monitor against healthy cars and actuator faults.

Healthy runs (the paper's scenarios: parameters at the ends of their ranges, torque-estimate noise; and the
nominal car) must raise no fault; the actuator-fault variations (``configs/default.yaml``: ``actuator_*``)
run on a nominal-car profile and on the worst-case one (paper-combined), and each either is confirmed by
the monitor or not. ``DIR/diagnosis.json``: per run ``confirmed``, ``confirmed_at_s``, ``max_ratio`` (of
|w| to the uncertainty bound; > 1 needed) and the pure predictor's RMS error (how large the fault is in
bar), and the totals ``false_alarms``, ``detected``, ``fault_runs``. Exit 1 if any healthy run raised a
fault (a false alarm is a failed check); a missed fault is reported, not a failure: the monitor detects
only what exceeds the design's uncertainty (tcu_emulator.diagnosis). The predictor's RMS error is the run
summary's (``pressure_error_bar.estimators.pred.rms_bar``: the estimation window of ``hil.core.metrics``).
"""
from __future__ import annotations

import dataclasses
import math
import os

from hil.core import recorder
from hil.core.config import load_bench_config
from hil.core.extras import available, plot_skipped
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep
from hil.studies.diagnosis_plot import diagnosis_plot_data, plot_diagnosis

HEALTHY_SCENARIOS = ("paper-constant", "paper-torque-error", "paper-combined", "passenger-load", "initial-error",
                     "slip-steps")
FAULT_PROFILES = ("initial-error", "paper-combined")
FAULT_VARIATIONS = ("actuator_leak", "actuator_leak_severe", "actuator_sticky", "actuator_low_modulator",
                    "actuator_weak_supply")


MONITOR_COLUMNS = ("t_s", "diag_ratio", "diag_state")  # what diagnosis.png draws of each run


def _run(cfg, scenario, out_dir: str | None, traces: dict) -> dict:
    """One run's record for diagnosis.json; its monitor columns go to ``traces[scenario.name]``."""
    result = run_lockstep(cfg, scenario, out_dir)
    traces[scenario.name] = {c: result.signals[c] for c in MONITOR_COLUMNS}
    diag = result.summary["diagnosis"] or {}
    predictor = result.summary["pressure_error_bar"]["estimators"].get("pred") or {}
    return {"confirmed": diag.get("state") == "CONFIRMED", "confirmed_at_s": diag.get("confirmed_at_s"),
            "first_pending_s": diag.get("first_pending_s"), "max_ratio": diag.get("max_ratio"),
            "predictor_rms_bar": predictor.get("rms_bar")}


def run_diagnosis(args) -> int:
    cfg = load_bench_config(args.config)
    if not cfg.diagnosis.enabled:
        raise ValueError("diagnosis.enabled is false in the config: nothing to study")
    unknown = [v for v in args.faults if v not in cfg.variations]
    if unknown:
        raise ValueError(f"--faults: no variation named {unknown[0]!r} in the config's variations")
    keep = os.path.join(args.out, "runs") if args.keep_runs else None
    healthy: dict[str, dict] = {}
    traces: dict[str, dict] = {}
    for name in args.healthy:
        scenario = load_scenario(name)
        healthy[scenario.name] = _run(cfg, scenario, keep and os.path.join(keep, scenario.name), traces)
    faults = {}
    for profile in args.profiles:
        base = load_scenario(profile)
        for variation in args.faults:
            scenario = dataclasses.replace(base, name=f"{variation}@{base.name}",
                                           variations=tuple(base.variations) + (variation,))
            faults[scenario.name] = {"variation": variation, "profile": base.name,
                                     **_run(cfg, scenario, keep and os.path.join(keep, scenario.name), traces)}
    false_alarms = sum(1 for r in healthy.values() if r["confirmed"])
    detected = sum(1 for r in faults.values() if r["confirmed"])
    result = {"healthy": healthy, "faults": faults, "false_alarms": false_alarms, "detected": detected,
              "fault_runs": len(faults),
              "monitor": {"confirm_s": cfg.diagnosis.confirm_s,
                          "rule": "CONFIRMED when |w| / bound > 1 for confirm_s; bound = the observer design's "
                                  "uncertainty bound at the operating point"}}
    os.makedirs(args.out, exist_ok=True)
    recorder.write_json(os.path.join(args.out, "diagnosis.json"), result)

    def fmt(x, spec):
        return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)

    print(f"{'run':<44} {'fault':>6} {'at s':>6} {'max |w|/bound':>14} {'pred rms bar':>13}")
    for name, r in list(healthy.items()) + list(faults.items()):
        print(f"{name:<44} {'YES' if r['confirmed'] else 'no':>6} {fmt(r['confirmed_at_s'], '.2f'):>6} "
              f"{fmt(r['max_ratio'], '.2f'):>14} {fmt(r['predictor_rms_bar'], '.3f'):>13}")
    print(f"false alarms {false_alarms} of {len(healthy)} healthy runs; detected {detected} of {len(faults)} "
          f"fault runs; written {os.path.join(args.out, 'diagnosis.json')}")
    plot_path = os.path.join(args.out, "diagnosis.png")
    if available("matplotlib"):
        plot_diagnosis(diagnosis_plot_data(healthy, faults, traces), plot_path)
    else:
        print(plot_skipped(plot_path))
    return 1 if false_alarms else 0
