"""Wiring the TCU node from the bench config and a scenario: it gets its bus, codec, parts and log sink.

Nothing here imports the plant: the TCU process (``hil tcu``) loads this module and not ``plant_sim``.
"""
from __future__ import annotations

from hil.core.config_loader import ConfigError
from hil.core.observer_setup import build_monitor, build_observers, observer_designs
from hil.core.scenario import Scenario
from hil.core.tcu_config import TcuSideConfig
from tcu_emulator.actuator_model import IdentifiedActuator, Predictor, load_actuator_model
from tcu_emulator.controller import PressureLoop, SlipController
from tcu_emulator.drivetrain_model import DrivetrainModel
from tcu_emulator.node import TcuNode, frames_carry_node_time
from tcu_emulator.signal_columns import KALMAN


def load_tcu_actuator_model(cfg: TcuSideConfig) -> IdentifiedActuator:
    try:
        return load_actuator_model(cfg.actuator_model_file)
    except FileNotFoundError:
        raise ConfigError(f"{cfg.actuator_model_file}: actuator model file not found "
                          "(run 'hil identify --out DIR' and point actuator_model_file at DIR/model.yaml)") from None


def build_tcu_node(cfg: TcuSideConfig, scenario: Scenario, bus, codec, signal_sink, stamp=frames_carry_node_time,
                   duty_schedule=None, model: IdentifiedActuator | None = None, estimators=None,
                   observer_design_file: str | None = None) -> TcuNode:
    """The TCU node on ``bus`` (the bench's, with any fault-injecting or logging wrapper already on it), its rows
    going to ``signal_sink``, its frames stamped by ``stamp``. ``estimators=None`` designs the robust, Luenberger
    and Kalman estimators (one design per gear, or read from ``observer_design_file``); ``()`` runs without
    them (predictor only); else a list of named estimators (``tcu_emulator.estimator``)."""
    if model is None and duty_schedule is None:
        model = load_tcu_actuator_model(cfg)
    drivetrain = DrivetrainModel(cfg.calibration)
    if model is not None and abs(model.sample_time_s - cfg.tcu.cycle_s) > 1e-9:
        raise ConfigError(f"{cfg.actuator_model_file}: sample_time_s {model.sample_time_s} s differs from the "
                          f"TCU cycle tcu.cycle_s {cfg.tcu.cycle_s} s (identify at the TCU's rate)")
    design_file = observer_design_file or cfg.observer.design_file
    designs = None
    if estimators is None:
        estimators = ()
        if model is not None:
            designs = observer_designs(cfg, model, design_file)  # once, for the estimators and the monitor
            estimators = build_observers(cfg, model, design_file, designs)
    kalman = next((e for e in estimators if e.name == KALMAN), None)
    monitor = None
    if kalman is not None and hasattr(kalman, "disturbance_radps2") and cfg.diagnosis.enabled:
        monitor = build_monitor(cfg, designs or observer_designs(cfg, model, design_file))
    return TcuNode(bus, codec, cfg.tcu, drivetrain, model, SlipController(cfg.controller),
                   Predictor(model, cfg.observer.model) if model is not None else None, scenario.target_slip(),
                   signal_sink, estimators=estimators, duty_schedule=duty_schedule,
                   initial_pressure_error_bar=scenario.tcu.initial_pressure_error_bar,
                   pressure_loop=PressureLoop(cfg.controller) if cfg.controller.cascade else None,
                   model_kind=cfg.observer.model, monitor=monitor, monitored=KALMAN if monitor else None,
                   stamp=stamp)
