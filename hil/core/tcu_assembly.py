"""Wiring the TCU node from the bench config and a scenario: it gets its bus, codec, parts and log sink.

Nothing here imports the plant, scipy or ``tcu_design``: the TCU process (``hil tcu``) loads this module. Its
estimators come from designs read from a design file, or from a ``design`` function the caller passes: the
bench's own processes pass the design half (:mod:`hil.core.tcu_assembly_with_design`), ``hil tcu`` passes none.
"""
from __future__ import annotations

from collections.abc import Callable

from hil.core.config_loader import ConfigError
from hil.core.observer_setup import EstimatorDesigns, build_monitor, build_observers, read_estimator_designs
from hil.core.scenario import Scenario
from hil.core.tcu_config import TcuSideConfig
from tcu_emulator.actuator_model import (
    IdentifiedActuator,
    Predictor,
    actuator_from_dict,
    load_actuator_model,
    read_model_file,
)
from tcu_emulator.controller import PressureLoop, SlipController
from tcu_emulator.drivetrain_model import DrivetrainModel
from tcu_emulator.node import TcuNode, frames_carry_node_time
from tcu_emulator.oil_temperature_schedule import (
    DEFAULT_REFERENCE_OIL_TEMP_DEGC,
    OilTemperatureSchedule,
    ScheduledPredictor,
    load_oil_temperature_schedule,
    schedule_from_dict,
)
from tcu_emulator.shift_schedule import ShiftSchedule
from tcu_emulator.signal_columns import KALMAN


def load_tcu_actuator_model(cfg: TcuSideConfig) -> IdentifiedActuator:
    try:
        return load_actuator_model(cfg.actuator_model_file)
    except FileNotFoundError:
        raise ConfigError(f"{cfg.actuator_model_file}: actuator model file not found "
                          "(run 'hil identify --out DIR' and point actuator_model_file at DIR/model.yaml)") from None


def load_tcu_model_and_schedule(cfg: TcuSideConfig) -> tuple[IdentifiedActuator, OilTemperatureSchedule | None]:
    """The TCU's actuator model and its oil-temperature schedule (None without one), the file read once."""
    path = cfg.actuator_model_file
    try:
        data = read_model_file(path)
        return actuator_from_dict(data, source=str(path)), schedule_from_dict(data, source=str(path))
    except FileNotFoundError:
        raise ConfigError(f"{path}: actuator model file not found "
                          "(run 'hil identify --out DIR' and point actuator_model_file at DIR/model.yaml)") from None
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def load_tcu_oil_temperature_schedule(cfg: TcuSideConfig) -> OilTemperatureSchedule | None:
    """The model file's oil-temperature schedule (``oil_temperature_schedule``), None if it has none."""
    try:
        return load_oil_temperature_schedule(cfg.actuator_model_file)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


DesignEstimators = Callable[[TcuSideConfig, IdentifiedActuator | None], EstimatorDesigns]


def estimator_designs(cfg: TcuSideConfig, model: IdentifiedActuator | None, design_file: str | None,
                      design: DesignEstimators | None) -> EstimatorDesigns:
    """The designs from ``design_file`` (read, re-checked; no scipy) if given, else made by ``design``; with
    neither a ``ConfigError`` (this process does not run the design)."""
    if design_file:
        return read_estimator_designs(design_file, cfg)
    if design is None:
        raise ConfigError("no observer design file: write one with 'hil design-observer --out DIR' and give it "
                          "with --observer-design DIR/observer.yaml or observer.design_file")
    return design(cfg, model)


def build_tcu_node(cfg: TcuSideConfig, scenario: Scenario, bus, codec, signal_sink, stamp=frames_carry_node_time,
                   duty_schedule=None, model: IdentifiedActuator | None = None, estimators=None,
                   observer_design_file: str | None = None, design: DesignEstimators | None = None,
                   schedule: OilTemperatureSchedule | None = None) -> TcuNode:
    """The TCU node on ``bus`` (the bench's, with any fault-injecting or logging wrapper already on it), its rows
    going to ``signal_sink``, its frames stamped by ``stamp``. ``estimators=None`` builds the robust, Luenberger
    and Kalman estimators (one design per gear, read from ``observer_design_file`` or the config's
    ``observer.design_file``, else made by ``design``: :func:`estimator_designs`); ``()`` runs without them
    (predictor only); else a list of named estimators (``tcu_emulator.estimator``). The model file's
    ``oil_temperature_schedule`` (or ``schedule``, beside a given ``model``) makes the predictor a scheduled one,
    with the file's top-level model as the fixed reference predictor beside it (``pressure_ref_bar``)."""
    if model is None and duty_schedule is None:
        model, schedule = load_tcu_model_and_schedule(cfg)
    drivetrain = DrivetrainModel(cfg.calibration)
    if model is not None and abs(model.sample_time_s - cfg.tcu.cycle_s) > 1e-9:
        raise ConfigError(f"{cfg.actuator_model_file}: sample_time_s {model.sample_time_s} s differs from the "
                          f"TCU cycle tcu.cycle_s {cfg.tcu.cycle_s} s (identify at the TCU's rate)")
    design_file = observer_design_file or cfg.observer.design_file
    designs = None
    if estimators is None:
        estimators = ()
        if model is not None:
            designs = estimator_designs(cfg, model, design_file, design)  # once, for the estimators and the monitor
            estimators = build_observers(cfg, designs)
    kalman = next((e for e in estimators if e.name == KALMAN), None)
    monitor = None
    if kalman is not None and hasattr(kalman, "disturbance_radps2") and cfg.diagnosis.enabled:
        monitor = build_monitor(cfg, (designs or estimator_designs(cfg, model, design_file, design)).observers)
    predictor: Predictor | ScheduledPredictor | None = None
    reference: Predictor | None = None
    if model is not None:
        if schedule is None:
            predictor = Predictor(model, cfg.observer.model)
        else:  # the fixed reference model runs beside the scheduled one, for the log
            predictor = ScheduledPredictor(schedule, model, cfg.observer.model)
            reference = Predictor(model, cfg.observer.model)
    return TcuNode(bus, codec, cfg.tcu, drivetrain, model, SlipController(cfg.controller),
                   predictor, scenario.target_slip(),
                   signal_sink, estimators=estimators, duty_schedule=duty_schedule,
                   initial_pressure_error_bar=scenario.tcu.initial_pressure_error_bar,
                   pressure_loop=PressureLoop(cfg.controller) if cfg.controller.cascade else None,
                   model_kind=cfg.observer.model, monitor=monitor, monitored=KALMAN if monitor else None,
                   stamp=stamp, init_from_predictor=cfg.observer.init_from_predictor, reference_predictor=reference,
                   reference_oil_temp_degC=(DEFAULT_REFERENCE_OIL_TEMP_DEGC if schedule is None
                                            else schedule.reference_oil_temp_degC),
                   shift_schedule=(ShiftSchedule(cfg.tcu.shift_schedule, len(cfg.calibration.overall_ratio_by_gear))
                                   if scenario.tcu_shifts else None))
