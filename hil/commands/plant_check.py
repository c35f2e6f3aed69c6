"""``hil plant-check --out DIR``: measure the plant's hydraulic actuator as a bench engineer would.

Slow up/down duty sweeps (steady-state map and hysteresis), a duty step (natural frequency, damping),
written to ``DIR/actuator.json`` with a plot ``DIR/actuator.png``. Runs the plant's actuator on a
simulated clock at the plant step (no bus needed: the actuator has no feedback from the mechanics).
"""
from __future__ import annotations

import json
import os

from hil.core.config import load_bench_config
from hil.core.extras import available, plot_skipped
from hil.core.plant_assembly import scenario_plant_params
from hil.core.scenario import Scenario
from hil.studies.actuator_check import characterise, plot_characterisation

ACTUATOR_FILE = "actuator.json"


def run_plant_check(args) -> int:
    cfg = load_bench_config(args.config)
    scenario = Scenario(variations=tuple(args.variation or ()), source="--variation")
    params = scenario_plant_params(cfg, scenario).actuator
    result = characterise(params)
    result["variations"] = list(args.variation or [])
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, ACTUATOR_FILE)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(result, fh, indent=2)
        fh.write("\n")
    print(f"zero-pressure duty      {result['zero_pressure_duty_pct']:.2f} %")
    print(f"hysteresis width        {result['hysteresis_width_pct']:.2f} % duty")
    print(f"natural frequency       {result['natural_frequency_hz']:.2f} Hz, damping ratio {result['damping_ratio']:.3f}")
    print(f"max pressure            {result['max_pressure_bar']:.2f} bar")
    print(f"slope breaks            {result['slope_break_duties_pct']} % duty")
    print(f"solenoid pressure       {result['solenoid_pressure_min_bar']:.2f} .. "
          f"{result['solenoid_pressure_max_bar']:.2f} bar")
    print("steady-state map (duty %: up / down bar):")
    duty, up, down = result["map_duty_pct"], result["map_pressure_up_bar"], result["map_pressure_down_bar"]
    for i in range(0, len(duty), 5):
        print(f"  {duty[i]:5.1f}: {up[i]:6.3f} / {down[i]:6.3f}")
    plot_path = os.path.join(args.out, "actuator.png")
    if available("matplotlib"):
        plot_characterisation(result, plot_path)
        print(f"written {path} and actuator.png")
    else:
        print(f"written {path}")
        print(plot_skipped(plot_path))
    return 0


def add_arguments(p) -> None:
    p.add_argument("--out", required=True, help="directory for actuator.json and actuator.png")
    p.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    p.add_argument("--variation", action="append", help="apply a named plant variation (repeatable)")
    p.set_defaults(func=run_plant_check)
