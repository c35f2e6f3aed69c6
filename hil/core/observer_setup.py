"""The TCU's estimators and actuator monitor, built from stored designs, and the design file they are read from.

The runtime half of the observer setup (DESIGN.md §4): the ``hil tcu`` process loads it, so it imports neither
scipy nor ``tcu_design``. The designs are made before the 100 Hz loop, by ``hil design-observer`` or by the
bench's own process (:mod:`hil.core.observer_design_setup`, which also writes the file). The design file
(YAML): ``gears: {gear: ObserverDesign.to_dict() + report}``, ``kalman: {gear: KalmanDesign fields}``,
``adaptive: {gear: AdaptiveDesign.to_dict()}``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import yaml

from hil.core.config_loader import ConfigError
from hil.core.tcu_config import TcuSideConfig
from tcu_emulator.adaptive_estimator import AdaptiveDesign, AdaptiveEstimator
from tcu_emulator.diagnosis import ActuatorMonitor, UncertaintyBound
from tcu_emulator.disturbance_kalman import DisturbanceKalman, KalmanDesign
from tcu_emulator.gear_schedule import GearScheduledObserver
from tcu_emulator.observer import RobustObserver
from tcu_emulator.observer_records import ObserverDesign
from tcu_emulator.signal_columns import ADAPTIVE, KALMAN, LUENBERGER, ROBUST


@dataclass(frozen=True)
class EstimatorDesigns:
    """One design per gear for the observers (the robust and the Luenberger one share it) and the Kalman filter."""

    observers: dict[int, ObserverDesign]
    kalman: dict[int, KalmanDesign]
    adaptive: dict[int, AdaptiveDesign] = field(default_factory=dict)  # none: no adaptive estimator
    luenberger: dict[int, ObserverDesign] = field(default_factory=dict)  # none: the robust observer's designs


def gears(cfg: TcuSideConfig) -> range:
    """The gears the TCU has a calibration for: 1 .. number of vehicle inertias."""
    return range(1, len(cfg.calibration.vehicle_inertia_by_gear_kgm2) + 1)


def read_design_file(path: str) -> dict:
    """The design file, parsed once (libyaml's parser where installed, PyYAML's safe constructor: the objects
    ``yaml.safe_load`` gives; a 30 kB file took ~0.1 s a parse in pure Python, and was parsed 11 times)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise ConfigError(f"{path}: observer design file not found") from None
    try:
        data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))  # noqa: S506 (a safe loader)
    except yaml.YAMLError:
        data = yaml.safe_load(text)  # PyYAML's own parser words the error
    return data or {}


def _design(data: dict, path: str, gear: int, key: str = "gears") -> ObserverDesign:
    try:
        return ObserverDesign.from_dict(data[key][gear])
    except (KeyError, TypeError):
        raise ConfigError(f"{path}: {key}.{gear}: no observer design for gear {gear}") from None


def read_design(path: str, gear: int, key: str = "gears") -> ObserverDesign:
    """One gear's observer design (re-checked on load) from the design file."""
    return _design(read_design_file(path), path, gear, key)


def _luenberger(data: dict, path: str, cfg: TcuSideConfig) -> dict[int, ObserverDesign]:
    """The Luenberger observer's own designs (``luenberger:``, written where the robust design is not the
    block-diagonal one); none if the file has no such key (it shares the robust observer's)."""
    return {g: _design(data, path, g, "luenberger") for g in gears(cfg)} if "luenberger" in data else {}


def _kalman(data: dict, path: str) -> dict[int, KalmanDesign]:
    if "kalman" not in data:
        raise ConfigError(f"{path}: kalman: no Kalman designs (write the file with 'hil design-observer')")
    return {int(g): KalmanDesign(tuple(map(tuple, k["phi"])), tuple(map(tuple, k["gamma"])), tuple(k["gain"]),
                                 k["d"], k["beta"], k["dt_s"]) for g, k in data["kalman"].items()}


def _adaptive(data: dict, path: str) -> dict[int, AdaptiveDesign]:
    """The adaptive estimator's designs per gear; none if the file has no ``adaptive`` key (an older file)."""
    try:
        return {int(g): AdaptiveDesign.from_dict(a) for g, a in (data.get("adaptive") or {}).items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: adaptive: {exc}") from None


def read_estimator_designs(path: str, cfg: TcuSideConfig) -> EstimatorDesigns:
    """Every gear's observer design (re-checked on load), the Kalman and the adaptive designs, from the file
    (read and parsed once)."""
    data = read_design_file(path)
    return EstimatorDesigns({g: _design(data, path, g) for g in gears(cfg)}, _kalman(data, path),
                            _adaptive(data, path), luenberger=_luenberger(data, path, cfg))


def build_observers(cfg: TcuSideConfig, designs: EstimatorDesigns) -> list[GearScheduledObserver]:
    """The TCU's estimators, named (``signal_columns``): robust ``est``, Luenberger ``luen``, Kalman ``kf``,
    adaptive ``adaptive`` (where the designs hold one);
    each scheduled by the CAN gear over one design per gear; the Luenberger observer is the paper's
    block-diagonal design with eta = 0 (the robust one's where that is block-diagonal too). A further estimator is one more entry here (its log column comes by itself)."""
    dt = cfg.tcu.cycle_s
    robust = GearScheduledObserver(ROBUST, {g: RobustObserver(d, dt) for g, d in designs.observers.items()})
    luenberger = GearScheduledObserver(LUENBERGER, {g: RobustObserver(d, dt, eta_override=0.0)
                                                    for g, d in (designs.luenberger or designs.observers).items()})
    estimators = [robust, luenberger, build_kalman(designs.kalman)]
    if designs.adaptive:
        estimators.append(GearScheduledObserver(ADAPTIVE, {g: AdaptiveEstimator(a) for g, a in designs.adaptive.items()}))
    return estimators


def build_monitor(cfg: TcuSideConfig, designs: dict[int, ObserverDesign]) -> ActuatorMonitor:
    """The actuator monitor: the observer designs' uncertainty bounds per gear (tcu_emulator.diagnosis)."""
    return ActuatorMonitor({g: UncertaintyBound.from_design(d) for g, d in designs.items()}, cfg.tcu.cycle_s,
                           cfg.diagnosis.confirm_s)


def build_kalman(designs: dict[int, KalmanDesign]) -> GearScheduledObserver:
    return GearScheduledObserver(KALMAN, {g: DisturbanceKalman(d) for g, d in designs.items()})
