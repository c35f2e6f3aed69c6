"""Wiring the plant node from the bench config and a scenario: it gets its bus, codec and parts."""
from __future__ import annotations

from hil.core.config import BenchConfig, ConfigError, apply_variation, build
from hil.core.drive_cycle import load_speed_trace
from hil.core.scenario import Scenario
from plant_sim.driver import DriveCycleDriver
from plant_sim.model import Plant, PlantInputs, PlantParams
from plant_sim.node import PlantNode, PlantNodeParams, frames_carry_node_time


def scenario_plant_params(cfg: BenchConfig, scenario: Scenario) -> PlantParams:
    """Plant parameters: config, then the scenario's named variations in order, then its overrides."""
    params = cfg.plant
    for name in scenario.variations:
        if name not in cfg.variations:
            known = ", ".join(sorted(cfg.variations)) or "none"
            raise ConfigError(f"{scenario.source}: variations: unknown variation {name!r} (known: {known})")
        params = apply_variation(params, cfg.variations[name], f"variation {name}")
    if scenario.plant:
        params = build(PlantParams, scenario.plant, scenario.source, "plant", params)
    return params


def build_plant_node(cfg: BenchConfig, scenario: Scenario, bus, codec, stamp=frames_carry_node_time,
                     node_params: PlantNodeParams | None = None) -> PlantNode:
    """The plant node on ``bus`` (the bench's, with any fault-injecting wrapper already on it), its frames
    stamped by ``stamp``; ``node_params`` replace the config's ``plant_node``."""
    params = scenario_plant_params(cfg, scenario)
    throttle, grade = scenario.throttle(), scenario.grade()
    gear = scenario.gear
    inputs = PlantInputs(throttle_pct=throttle(0.0), duty_pct=0.0, grade_pct=grade(0.0), gear=gear)
    plant = Plant(params, inputs, scenario.initial_speed_kph / 3.6, scenario.initial_slip_rpm)

    node_params = node_params or cfg.plant_node
    shifted_by = 0 if scenario.tcu_shifts else gear  # 0: the gearbox follows the TCU's GearRequest
    if scenario.drive_cycle:
        trace = load_speed_trace(scenario.drive_cycle)
        driver = DriveCycleDriver(trace.t_s, trace.speed_kph)
        period_s = node_params.period_s

        def environment(t_s: float):
            speed_kph = max(plant.outputs().vehicle_speed_mps, 0.0) * 3.6
            throttle_pct, brake_nm = driver.step(t_s, speed_kph, period_s)
            return throttle_pct, grade(t_s), shifted_by, brake_nm
    else:
        def environment(t_s: float):
            return throttle(t_s), grade(t_s), shifted_by, 0.0

    return PlantNode(bus, codec, plant, environment, node_params, stamp=stamp)
