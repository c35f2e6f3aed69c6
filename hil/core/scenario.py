"""Scenarios: what the driver, the road and the TCU's slip target do over time, and which car variation.

A scenario file (YAML) has ``name``, ``duration_s``, ``gear``, ``initial_speed_kph``, ``initial_slip_rpm``,
profiles ``throttle_pct``, ``grade_pct``, ``target_slip_rpm`` (a number, or a list of ``[t_s, value]``
points interpolated linearly and held after the last), optional ``variations`` (names from the bench
config, applied in order), ``plant`` overrides and ``tcu`` options. ``--scenario NAME`` looks for
``configs/scenarios/NAME.yaml``.

A drive cycle: ``drive_cycle: NAME`` (a speed trace, ``hil.core.drive_cycle``) puts a driver in the plant's
environment (``plant_sim.driver``: throttle and brake follow the trace; ``throttle_pct`` is then unused) and
``tcu_shifts: true`` lets the TCU select the gear (``tcu_emulator.shift_schedule``; the plant's gearbox follows
TCU_TccCommand's GearRequest from ``gear`` on) and open the clutch outside its lock-up schedule.
"""
from __future__ import annotations

import bisect
import dataclasses
import math
import os
from dataclasses import dataclass, field

import numpy as np

from hil.core.bench_control import controls_from_list
from hil.core.checks import checks_from_list
from hil.core.config_loader import SCENARIO_DIR, ConfigError, build, read_yaml
from hil.core.faults import faults_from_list
from hil.core.flood import floods_from_list
from hil.core.node_faults import node_faults_from_list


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

    def values(self, t_s: np.ndarray) -> np.ndarray:
        """The profile at every time of ``t_s`` (s), the same float operations as calling it at each."""
        t_s = np.asarray(t_s, dtype=float)
        t, v = np.asarray(self.t, dtype=float), np.asarray(self.v, dtype=float)
        i = np.clip(np.searchsorted(t, t_s, side="right"), 1, max(1, len(t) - 1))  # bisect_right
        if len(t) == 1:
            return np.full(t_s.shape, v[0])
        with np.errstate(divide="ignore", invalid="ignore"):  # at the ends (overwritten below) and at steps
            f = (t_s - t[i - 1]) / (t[i] - t[i - 1])
            out = v[i - 1] + f * (v[i] - v[i - 1])
        out[t_s >= t[-1]] = v[-1]
        out[t_s <= t[0]] = v[0]  # the first test wins, as in __call__
        return out


# physical range of each profile's values: a throttle pedal's travel; a road's grade (the steepest public
# roads are ~35 %); a TCC slip target from coast (negative) to about the converter's stall slip
PROFILE_RANGES = {"throttle_pct": (0.0, 100.0), "grade_pct": (-40.0, 40.0), "target_slip_rpm": (-500.0, 3000.0)}
PROFILE_TIME_MAX_S = 36000.0  # as a scenario's duration_s


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _profile_value(value, where: str, source: str, key: str) -> float:
    lo, hi = PROFILE_RANGES[key]
    if not math.isfinite(value):
        raise ConfigError(f"{source}: {where}: must be finite, got {value!r}")
    if not lo <= value <= hi:
        raise ConfigError(f"{source}: {where}: {value!r} outside [{lo:g}, {hi:g}]")
    return float(value)


def _profile_points(value, key: str, source: str) -> tuple[tuple[float, float], ...]:
    """A profile's ``[t_s, value]`` points (a number: one point at 0 s); times finite, from 0 s and never
    backwards; values finite and inside ``PROFILE_RANGES[key]``. Errors name the file and the key."""
    if _is_number(value):
        return ((0.0, _profile_value(value, key, source, key)),)
    if isinstance(value, list) and value:
        points: list[tuple[float, float]] = []
        for i, point in enumerate(value):
            where = f"{key}[{i}]"
            if not isinstance(point, (list, tuple)) or len(point) != 2 or not all(_is_number(x) for x in point):
                raise ConfigError(f"{source}: {where}: expected [t_s, value]")
            t_s = point[0]
            if not (math.isfinite(t_s) and 0.0 <= t_s <= PROFILE_TIME_MAX_S):
                raise ConfigError(f"{source}: {where}: time must be finite, in [0, {PROFILE_TIME_MAX_S:g}] s, "
                                  f"got {t_s!r}")
            if points and t_s < points[-1][0]:
                raise ConfigError(f"{source}: {where}: time goes backwards")
            points.append((float(t_s), _profile_value(point[1], f"{where}[1]", source, key)))
        return tuple(points)
    raise ConfigError(f"{source}: {key}: expected a number or a list of [t_s, value]")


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
    node_faults: tuple = ()  # hil.core.node_faults.NodeFault entries: nodes killed (real-time runs only)
    floods: tuple = ()  # hil.core.flood.Flood entries: a foreign sender's frames on the bench's bus
    checks: tuple = ()  # hil.scenario_checks.Check entries: pass/fail criteria on summary.json
    controls: tuple = ()  # ((at_s, tcc_can.bench_control.ControlRequest), ...): scripted BENCH_Control (lockstep)
    tcu: TcuScenarioOptions = TcuScenarioOptions()
    drive_cycle: str = ""  # a speed trace's name or path (hil.core.drive_cycle): a driver follows it
    tcu_shifts: bool = False  # the TCU's shift and lock-up schedules select the gear and the clutch mode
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
    fault_list = data.pop("faults", None)
    faults = faults_from_list(fault_list, source)
    node_faults = node_faults_from_list(fault_list, source)
    floods = floods_from_list(fault_list, source)
    checks = checks_from_list(data.pop("checks", None), source)
    controls = controls_from_list(data.pop("control", None), source)
    scenario = build(Scenario, data, source)
    return Scenario(**{**scenario.__dict__, **profiles, "plant": plant, "variations": tuple(variations),
                       "faults": faults, "node_faults": node_faults, "floods": floods, "checks": checks, "controls": controls,
                       "source": source})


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


def duration_problem(duration_s, cycle_s: float) -> str | None:
    """Why ``duration_s`` (s) cannot be a run's length with a TCU cycle of ``cycle_s`` (s), or None: it must be
    a finite number of at least one cycle."""
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)):
        return f"expected a time in s, got {duration_s!r}"
    if not math.isfinite(duration_s):
        return f"must be finite, got {duration_s!r}"
    if not duration_s >= cycle_s:
        return f"{duration_s!r} s is shorter than one TCU cycle ({cycle_s:g} s)"
    return None
