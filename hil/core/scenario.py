"""Scenarios: what the driver, the road and the TCU's slip target do over time, and which car variation.

A scenario file (YAML) has ``name``, ``duration_s``, ``gear``, ``initial_speed_kph``, ``initial_slip_rpm``,
profiles ``throttle_pct``, ``grade_pct``, ``target_slip_rpm`` (a number, or a list of ``[t_s, value]``
points interpolated linearly and held after the last), optional ``variations`` (names from the bench
config, applied in order), ``plant`` overrides and ``tcu`` options. ``--scenario NAME`` looks for
``configs/scenarios/NAME.yaml``.
"""
from __future__ import annotations

import bisect
import dataclasses
import os
from dataclasses import dataclass, field

from hil.core.checks import checks_from_list
from hil.core.config_loader import SCENARIO_DIR, ConfigError, build, read_yaml
from hil.core.faults import faults_from_list


class Profile:
    """Piecewise-linear signal of time; constant before the first and after the last point."""

    def __init__(self, points: tuple[tuple[float, float], ...]):
        self.t = [p[0] for p in points]
        self.v = [p[1] for p in points]

    def __call__(self, t_s: float) -> float:
        t, v = self.t, self.v
        if t_s <= t[0]:
            return v[0]
        if t_s >= t[-1]:
            return v[-1]
        i = bisect.bisect_right(t, t_s)
        f = (t_s - t[i - 1]) / (t[i] - t[i - 1])
        return v[i - 1] + f * (v[i] - v[i - 1])


def _profile_points(value, where: str, source: str) -> tuple[tuple[float, float], ...]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return ((0.0, float(value)),)
    if isinstance(value, list) and value:
        points: list[tuple[float, float]] = []
        for i, point in enumerate(value):
            if (not isinstance(point, (list, tuple)) or len(point) != 2
                    or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in point)):
                raise ConfigError(f"{source}: {where}[{i}]: expected [t_s, value]")
            if points and point[0] < points[-1][0]:
                raise ConfigError(f"{source}: {where}[{i}]: time goes backwards")
            points.append((float(point[0]), float(point[1])))
        return tuple(points)
    raise ConfigError(f"{source}: {where}: expected a number or a list of [t_s, value]")


@dataclass(frozen=True)
class TcuScenarioOptions:
    initial_pressure_error_bar: float = field(default=0.0, metadata={"min": -5.0, "max": 5.0})


@dataclass(frozen=True)
class Scenario:
    name: str = "slip-steps"
    description: str = ""
    duration_s: float = field(default=30.0, metadata={"min": 0.01, "max": 36000.0})
    gear: int = field(default=4, metadata={"min": 1, "max": 4})
    initial_speed_kph: float = field(default=60.0, metadata={"min": 0.0, "max": 250.0})
    initial_slip_rpm: float = field(default=100.0, metadata={"min": -500.0, "max": 3000.0})
    throttle_pct: tuple[tuple[float, float], ...] = ((0.0, 25.0),)
    grade_pct: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    target_slip_rpm: tuple[tuple[float, float], ...] = ((0.0, 60.0),)
    variations: tuple[str, ...] = ()
    plant: dict = field(default_factory=dict)
    faults: tuple = ()  # hil.faults.Fault entries: CAN faults injected on the bench wire
    checks: tuple = ()  # hil.scenario_checks.Check entries: pass/fail criteria on summary.json
    tcu: TcuScenarioOptions = TcuScenarioOptions()
    source: str = "<defaults>"

    def throttle(self) -> Profile:
        return Profile(self.throttle_pct)

    def grade(self) -> Profile:
        return Profile(self.grade_pct)

    def target_slip(self) -> Profile:
        return Profile(self.target_slip_rpm)


PROFILE_KEYS = ("throttle_pct", "grade_pct", "target_slip_rpm")


def scenario_from_mapping(data: dict, source: str) -> Scenario:
    data = dict(data)
    profiles = {}
    for key in PROFILE_KEYS:
        if key in data:
            profiles[key] = _profile_points(data.pop(key), key, source)
    plant = data.pop("plant", {}) or {}
    if not isinstance(plant, dict):
        raise ConfigError(f"{source}: plant: expected a mapping of plant parameter overrides")
    variations = data.pop("variations", ())
    if isinstance(variations, str):
        variations = [variations]
    if not isinstance(variations, (list, tuple)) or not all(isinstance(v, str) for v in variations):
        raise ConfigError(f"{source}: variations: expected a list of variation names")
    faults = faults_from_list(data.pop("faults", None), source)
    checks = checks_from_list(data.pop("checks", None), source)
    scenario = build(Scenario, data, source)
    return Scenario(**{**scenario.__dict__, **profiles, "plant": plant, "variations": tuple(variations),
                       "faults": faults, "checks": checks, "source": source})


def load_scenario(name_or_path: str) -> Scenario:
    """A scenario by name (``configs/scenarios/NAME.yaml``) or by file path."""
    path = name_or_path
    if not os.path.exists(path):
        candidate = os.path.join(SCENARIO_DIR, f"{name_or_path}.yaml")
        if not os.path.exists(candidate):
            known = sorted(f[:-5] for f in os.listdir(SCENARIO_DIR) if f.endswith(".yaml"))
            raise ConfigError(f"scenario {name_or_path!r}: no such file or name (known: {', '.join(known)})")
        path = candidate
    return scenario_from_mapping(read_yaml(path), path)


def with_duration(scenario: Scenario, duration_s: float | None) -> Scenario:
    return scenario if duration_s is None else dataclasses.replace(scenario, duration_s=duration_s)
