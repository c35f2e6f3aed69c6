"""The bench configuration: the TCU side (``hil.core.tcu_config``) plus the plant's sections.

Every parameter dataclass of the bench is filled by ``hil.core.config_loader.build``: an unknown key, a
wrong type or a value outside the field's ``metadata`` range raises ``ConfigError`` whose message names
the file and the dotted key. Precedence: dataclass defaults < ``configs/default.yaml`` < ``--config FILE``
< CLI flags (applied by the commands).
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

from hil.core.config_loader import (
    CONFIG_DIR,
    DEFAULT_CONFIG_PATH,
    SCENARIO_DIR,
    ConfigError,
    build,
    read_config_file,
    read_yaml,
    resolve_file_keys,
    resolve_path,
)
from hil.core.tcu_config import BusConfig, DiagnosisConfig, ObserverConfig, TcuSideConfig, check_tcu_consistency
from plant_sim.model import PlantParams
from plant_sim.node import PlantNodeParams

__all__ = ["CONFIG_DIR", "DEFAULT_CONFIG_PATH", "SCENARIO_DIR", "BenchConfig", "BusConfig",
           "ConfigError", "DiagnosisConfig", "ObserverConfig", "apply_variation", "build", "load_bench_config",
           "read_yaml", "with_overrides"]


@dataclass(frozen=True)
class BenchConfig(TcuSideConfig):
    """The whole bench: the TCU side and the plant."""

    plant: PlantParams = PlantParams()
    plant_node: PlantNodeParams = PlantNodeParams()
    variations: dict = field(default_factory=dict)  # name -> {plant: {...}} overrides, checked on use


def load_bench_config(path: str | None = None) -> BenchConfig:
    """The bench configuration: dataclass defaults < ``configs/default.yaml`` < ``path`` (if given).

    A user file needs to name only what it changes; its keys are checked and errors name that file.
    """
    cfg, variations = _apply_file(BenchConfig(), {}, DEFAULT_CONFIG_PATH)
    if path and os.path.abspath(path) != os.path.abspath(DEFAULT_CONFIG_PATH):
        cfg, variations = _apply_file(cfg, variations, path)
    _check_consistency(cfg, path or DEFAULT_CONFIG_PATH)
    model_file = resolve_path(cfg.actuator_model_file, CONFIG_DIR)  # a dataclass default no file changed
    return dataclasses.replace(cfg, variations=variations, actuator_model_file=model_file)


def with_overrides(cfg: BenchConfig, overrides: dict, source: str, relative_to: str = ".") -> BenchConfig:
    """``cfg`` with a mapping of config overrides applied (checked like a config file; errors name
    ``source``). The actuator model file, if overridden, resolves like one given in a file in ``relative_to``."""
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: expected a mapping of config overrides")
    if "variations" in overrides:
        raise ConfigError(f"{source}: variations: define variations in a config file, not in overrides")
    out = build(BenchConfig, resolve_file_keys(overrides, relative_to), source, base=cfg)
    _check_consistency(out, source)
    return dataclasses.replace(out, variations=cfg.variations)


def _apply_file(base: BenchConfig, variations: dict, path: str) -> tuple[BenchConfig, dict]:
    data = read_config_file(path)
    extra = data.pop("variations", {}) or {}
    if not isinstance(extra, dict):
        raise ConfigError(f"{path}: variations: expected a mapping of name -> overrides")
    cfg = build(BenchConfig, data, path, base=base)
    for name, overrides in extra.items():
        apply_variation(cfg.plant, overrides, f"{path} (variation {name})")  # check early
    return cfg, {**variations, **extra}


def _check_consistency(cfg: BenchConfig, source: str) -> None:
    """Cross-field checks that a single key's range cannot express (TCU side, then the plant's)."""
    check_tcu_consistency(cfg, source, n_gears=len(cfg.plant.gearbox.ratios))
    if abs(cfg.plant_node.period_s - cfg.tcu.cycle_s) > 1e-12:
        raise ConfigError(f"{source}: plant_node.period_s must equal tcu.cycle_s (one CAN cycle)")


def apply_variation(plant: PlantParams, overrides: dict, source: str) -> PlantParams:
    """Plant parameters with a named variation's ``plant:`` overrides applied (checked like the config)."""
    if not isinstance(overrides, dict) or set(overrides) - {"plant"}:
        raise ConfigError(f"{source}: a variation holds only a 'plant' mapping")
    return build(PlantParams, overrides.get("plant") or {}, source, "plant", plant)
