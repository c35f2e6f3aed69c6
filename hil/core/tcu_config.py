"""The TCU side of the bench configuration: bus, TCU, controller, calibration, observer, diagnosis.

The TCU process (``hil tcu``) loads only this part (``load_tcu_config``): it never imports the plant. The
same files hold the plant's sections (``plant``, ``plant_node``, ``variations``), which the bench's
``hil.core.config.load_bench_config`` checks.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

from hil.core.config_loader import (
    CONFIG_DIR,
    DEFAULT_CONFIG_PATH,
    ConfigError,
    build,
    read_config_file,
    resolve_path,
)
from tcu_emulator.calibration import DrivetrainCalibration, SlipControllerParams, TcuParams

PLANT_SECTIONS = ("plant", "plant_node", "variations")  # what the TCU side leaves to the bench


@dataclass(frozen=True)
class BusConfig:
    """Which transport: ``virtual``, ``remote``, ``socketcan`` (channel vcan0...) or any python-can interface."""

    interface: str = "virtual"
    channel: str = "tcc-hil"
    bitrate: int = field(default=500_000, metadata={"min": 10_000, "max": 1_000_000})
    remote_url: str = ""  # empty: hil run --bus remote serves on a free loopback port; a node joins :54701
    remote_token: str = ""  # optional: the bench's server admits only clients that know it


@dataclass(frozen=True)
class ObserverConfig:
    """Robust observer design choices and the uncertainty ranges it must withstand (DESIGN.md §4).

    Ranges are what the TCU designer assumes of the car (paper Sec. 2), not the plant's truth.
    """

    model: str = "hammerstein"  # which identified actuator model the observer uses: hammerstein | reduced
    design_file: str = ""  # empty: the bench designs it from the model file and these ranges; hil tcu needs one
    damping_range_nms_per_rad: tuple[float, float] = (0.5, 2.0)
    friction_coefficient_nominal: float = field(default=0.12, metadata={"min": 0.01, "max": 1.0})
    friction_coefficient_range: tuple[float, float] = (0.10, 0.15)
    passenger_mass_range_kg: tuple[float, float] = (0.0, 400.0)
    vehicle_mass_nominal_kg: float = field(default=1400.0, metadata={"min": 300.0, "max": 5000.0})
    torque_error_max_nm: float = field(default=10.0, metadata={"min": 0.0, "max": 200.0})
    slip_max_rpm: float = field(default=300.0, metadata={"min": 1.0, "max": 5000.0})
    pressure_max_bar: float = field(default=4.5, metadata={"min": 0.1, "max": 20.0})
    vehicle_torque_max_nm: float = field(default=120.0, metadata={"min": 0.0, "max": 2000.0})
    l1_per_s: float = field(default=20.0, metadata={"min": -1.0, "max": 1.0e4})
    # p11 scales the pressure-state gains [l2, l3] = p11 P22^-1 [-beta, 0]; as a multiple of 10/beta^2
    p11_scale: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e4})
    eps_radps: float = field(default=0.5, metadata={"min": 1e-4, "max": 100.0})
    eta_margin: float = field(default=1.2, metadata={"min": 1.0, "max": 100.0})
    # every estimator starts where the predictor starts (the model's steady state at the first duty), plus the
    # scenario's initial error; false: at 0 bar plus that error (before issue 10)
    init_from_predictor: bool = True
    # the robust observer's Lyapunov structure (README "The observer"; the default measured best there: full, dc_trust
    # 0.1, boundary layer from the noise): blockdiag (the paper's: the switching term
    # acts on the slip row only) | full (P full: blockdiag in sliding coordinates; the switching term reaches the
    # pressure states, reading dc_trust of a slow slip-row residual as pressure; band_gain_per_s: extra x2 gain;
    # both used by full only)
    robust_design: str = "full"
    dc_trust: float = field(default=0.1, metadata={"min": 0.0, "max": 0.99})
    band_gain_per_s: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0e4})
    # boundary layer: fixed (eps_radps) | noise (sized from the slip resolution and the torque-error bound)
    boundary_layer: str = "noise"
    slip_resolution_rpm: float = field(default=0.1, metadata={"min": 0.0, "max": 100.0})


@dataclass(frozen=True)
class AdaptiveConfig:
    """The adaptive estimator ``adaptive`` (tcu_emulator.adaptive_estimator; designed in tcu_design.adaptive_design).

    ``actuator_gain_tolerance``: how far (ratio - 1) the actuator's gain may be off its identified model; with
    the mu range it splits the gain error slip sees between mu and the actuator (0: the actuator trusted).
    """

    pressure_error_noise_bar_per_sqrt_s: float = field(default=0.3, metadata={"min": 1e-4, "max": 100.0})
    actuator_gain_tolerance: float = field(default=0.2, metadata={"min": 0.0, "max": 10.0})
    filter_rate_per_s: float = field(default=5.0, metadata={"min": 0.1, "max": 50.0})
    window_s: float = field(default=5.0, metadata={"min": 0.1, "max": 600.0})
    excitation_window_s: float = field(default=1.0, metadata={"min": 0.05, "max": 600.0})
    excitation_min_bar: float = field(default=0.05, metadata={"min": 0.0, "max": 5.0})
    slip_min_rpm: float = field(default=10.0, metadata={"min": 0.0, "max": 1000.0})
    gain_error_threshold: float = field(default=0.03, metadata={"min": 0.0, "max": 1.0})


@dataclass(frozen=True)
class DiagnosisConfig:
    """On-board diagnosis of the actuator (tcu_emulator.diagnosis): debounce of the monitor."""

    enabled: bool = True
    confirm_s: float = field(default=0.5, metadata={"min": 0.01, "max": 60.0})


@dataclass(frozen=True)
class TcuSideConfig:
    """What the TCU process needs of the bench configuration."""

    bus: BusConfig = BusConfig()
    tcu: TcuParams = TcuParams()
    controller: SlipControllerParams = SlipControllerParams()
    calibration: DrivetrainCalibration = DrivetrainCalibration()
    actuator_model_file: str = "configs/actuator_model_scheduled.yaml"  # as configs/default.yaml: by oil temperature
    observer: ObserverConfig = ObserverConfig()
    adaptive: AdaptiveConfig = AdaptiveConfig()
    diagnosis: DiagnosisConfig = DiagnosisConfig()


def load_tcu_config(path: str | None = None) -> TcuSideConfig:
    """The TCU side of the configuration: defaults < ``configs/default.yaml`` < ``path``; plant sections skipped."""
    cfg = TcuSideConfig()
    for source in [DEFAULT_CONFIG_PATH] + ([path] if path and os.path.abspath(path) != os.path.abspath(
            DEFAULT_CONFIG_PATH) else []):
        data = {k: v for k, v in read_config_file(source).items() if k not in PLANT_SECTIONS}
        cfg = build(TcuSideConfig, data, source, base=cfg)
    check_tcu_consistency(cfg, path or DEFAULT_CONFIG_PATH)
    return dataclasses.replace(cfg, actuator_model_file=resolve_path(cfg.actuator_model_file, CONFIG_DIR))


def check_tcu_consistency(cfg: TcuSideConfig, source: str, n_gears: int | None = None) -> None:
    """Cross-field checks of the TCU side that a single key's range cannot express; ``n_gears`` is the
    plant's gear count where the bench knows it (else the calibration's tables must agree in length)."""
    if cfg.tcu.duty_min_pct >= cfg.tcu.duty_max_pct:
        raise ConfigError(f"{source}: tcu.duty_min_pct must be below tcu.duty_max_pct")
    e2e_problems = cfg.tcu.e2e.problems()
    if e2e_problems:
        raise ConfigError(f"{source}: tcu.e2e: {e2e_problems[0]}")
    plausibility_problems = cfg.tcu.plausibility.problems()
    if plausibility_problems:
        raise ConfigError(f"{source}: tcu.plausibility: {plausibility_problems[0]}")
    cal = cfg.calibration
    n_gears = len(cal.vehicle_inertia_by_gear_kgm2) if n_gears is None else n_gears
    for key in ("vehicle_inertia_by_gear_kgm2", "overall_ratio_by_gear"):
        if len(getattr(cal, key)) != n_gears:
            raise ConfigError(f"{source}: calibration.{key}: needs {n_gears} entries (one per gear)")
    lengths = {len(cal.converter_speed_ratio), len(cal.converter_k_rpm_per_sqrt_nm), len(cal.converter_torque_ratio)}
    if len(lengths) != 1 or 0 in lengths:
        raise ConfigError(f"{source}: calibration.converter_*: the three converter tables need equal, non-zero lengths")
    oc = cfg.observer
    for key in ("damping_range_nms_per_rad", "friction_coefficient_range", "passenger_mass_range_kg"):
        lo, hi = getattr(oc, key)
        if not 0 <= lo <= hi:
            raise ConfigError(f"{source}: observer.{key}: needs 0 <= low <= high, got [{lo}, {hi}]")
    if oc.model not in ("hammerstein", "reduced"):
        raise ConfigError(f"{source}: observer.model: {oc.model!r} is not hammerstein or reduced")
    if oc.robust_design not in ("blockdiag", "full"):
        raise ConfigError(f"{source}: observer.robust_design: {oc.robust_design!r} is not blockdiag or full")
    if oc.boundary_layer not in ("fixed", "noise"):
        raise ConfigError(f"{source}: observer.boundary_layer: {oc.boundary_layer!r} is not fixed or noise")
