"""From the identified actuator model and the configured ranges to the TCU's observers (DESIGN.md §4).

The design runs once, before the 100 Hz loop (it imports scipy); the runtime observer does not.
Inertia range: the vehicle inertia at the turbine scales with vehicle mass, so the passenger-mass range
maps to ``I_v,nom * (m_nom + m_pass) / m_nom`` (the wheels' and turbine's share is small and ignored
for the range only). Clutch gain range: ``k_c,nom * mu / mu_nom``.
"""
from __future__ import annotations

import dataclasses
import math

import yaml

from hil.core.config_loader import ConfigError
from hil.core.tcu_config import TcuSideConfig
from tcu_emulator.diagnosis import ActuatorMonitor, UncertaintyBound
from tcu_emulator.disturbance_kalman import DisturbanceKalman, KalmanDesign, design_kalman
from tcu_emulator.gear_schedule import GearScheduledObserver
from tcu_emulator.observer import RobustObserver
from tcu_emulator.observer_design import (
    ActuatorTF,
    MechanicalNominal,
    ObserverDesign,
    ObserverOptions,
    UncertaintyRanges,
    design_observer,
)
from tcu_emulator.signal_columns import KALMAN, LUENBERGER, ROBUST

RADPS_PER_RPM = 2.0 * math.pi / 60.0


def design_for_gear(cfg: TcuSideConfig, model, gear: int) -> ObserverDesign:
    oc = cfg.observer
    cal = cfg.calibration
    b1, b2, a1, a2, d = model.continuous(oc.model)
    i_v = cal.vehicle_inertia_by_gear_kgm2[gear - 1]
    mech = MechanicalNominal(cal.engine_inertia_kgm2, i_v, cal.damping_nms_per_rad, cal.clutch_gain_nm_per_bar)
    m_nom = oc.vehicle_mass_nominal_kg
    mu_lo, mu_hi = oc.friction_coefficient_range
    kc = cal.clutch_gain_nm_per_bar / oc.friction_coefficient_nominal
    ranges = UncertaintyRanges(
        damping_nms_per_rad=tuple(oc.damping_range_nms_per_rad),
        clutch_gain_nm_per_bar=(kc * mu_lo, kc * mu_hi),
        inertia_vehicle_kgm2=(i_v * (m_nom + oc.passenger_mass_range_kg[0]) / m_nom,
                              i_v * (m_nom + oc.passenger_mass_range_kg[1]) / m_nom),
        torque_error_max_nm=oc.torque_error_max_nm,
        slip_max_radps=oc.slip_max_rpm * RADPS_PER_RPM,
        pressure_max_bar=oc.pressure_max_bar,
        vehicle_torque_max_nm=oc.vehicle_torque_max_nm)
    beta = mech.beta_radps2_per_bar
    options = ObserverOptions(p11=oc.p11_scale * 10.0 / beta**2, l1_per_s=oc.l1_per_s, eps_radps=oc.eps_radps,
                              eta_margin=oc.eta_margin)
    return design_observer(ActuatorTF(b1, b2, a1, a2, d), mech, ranges, options)


def design_all_gears(cfg: TcuSideConfig, model) -> dict[int, ObserverDesign]:
    return {gear: design_for_gear(cfg, model, gear) for gear in range(1, len(cfg.calibration.vehicle_inertia_by_gear_kgm2) + 1)}


def write_designs(path: str, designs: dict[int, ObserverDesign], cfg: TcuSideConfig | None = None) -> None:
    """Observer designs per gear (and, given ``cfg``, the Kalman designs) as YAML the TCU reads without scipy."""
    data = {"gears": {g: d.to_dict() for g, d in designs.items()}}
    if cfg is not None:
        data["kalman"] = {g: dataclasses.asdict(k) for g, k in kalman_designs(cfg, designs).items()}
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(data, fh, sort_keys=False)


def read_kalman(path: str) -> dict[int, KalmanDesign]:
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    if "kalman" not in data:
        raise ConfigError(f"{path}: kalman: no Kalman designs (write the file with 'hil design-observer')")
    return {int(g): KalmanDesign(tuple(map(tuple, k["phi"])), tuple(map(tuple, k["gamma"])), tuple(k["gain"]),
                                 k["d"], k["beta"], k["dt_s"]) for g, k in data["kalman"].items()}


def read_design(path: str, gear: int) -> ObserverDesign:
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: observer design file not found") from None
    try:
        return ObserverDesign.from_dict(data["gears"][gear])
    except (KeyError, TypeError):
        raise ConfigError(f"{path}: gears.{gear}: no observer design for gear {gear}") from None


def observer_designs(cfg: TcuSideConfig, model, design_file: str | None = None) -> dict[int, ObserverDesign]:
    """One observer design per gear: read from ``design_file`` (no scipy) if given, else designed here."""
    gears = range(1, len(cfg.calibration.vehicle_inertia_by_gear_kgm2) + 1)
    if design_file:
        return {g: read_design(design_file, g) for g in gears}
    return {g: design_for_gear(cfg, model, g) for g in gears}


def build_observers(cfg: TcuSideConfig, model, design_file: str | None = None,
                    designs: dict[int, ObserverDesign] | None = None) -> list[GearScheduledObserver]:
    """The TCU's estimators, named (``signal_columns``): robust ``est``, Luenberger ``luen``, Kalman ``kf``;
    each scheduled by the CAN gear over one design per gear; the Luenberger observer is the same design with
    eta = 0. ``designs``: as :func:`observer_designs` (computed if not given); the Kalman designs come from
    ``design_file`` if given. A further estimator is one more entry here (its log column comes by itself)."""
    designs = designs or observer_designs(cfg, model, design_file)
    dt = cfg.tcu.cycle_s
    robust = GearScheduledObserver(ROBUST, {g: RobustObserver(d, dt) for g, d in designs.items()})
    luenberger = GearScheduledObserver(LUENBERGER, {g: RobustObserver(d, dt, eta_override=0.0)
                                                    for g, d in designs.items()})
    kalman = build_kalman(read_kalman(design_file) if design_file else kalman_designs(cfg, designs))
    return [robust, luenberger, kalman]


def build_monitor(cfg: TcuSideConfig, designs: dict[int, ObserverDesign]) -> ActuatorMonitor:
    """The actuator monitor: the observer designs' uncertainty bounds per gear (tcu_emulator.diagnosis)."""
    return ActuatorMonitor({g: UncertaintyBound.from_design(d) for g, d in designs.items()}, cfg.tcu.cycle_s,
                           cfg.diagnosis.confirm_s)


def kalman_designs(cfg: TcuSideConfig, observer_designs: dict[int, ObserverDesign]) -> dict[int, KalmanDesign]:
    """The disturbance-state Kalman filter on the same model and nominal values, one per gear (scipy)."""
    return {g: design_kalman(d.actuator, d.alpha_per_s, d.beta_radps2_per_bar, cfg.tcu.cycle_s)
            for g, d in observer_designs.items()}


def build_kalman(designs: dict[int, KalmanDesign]) -> GearScheduledObserver:
    return GearScheduledObserver(KALMAN, {g: DisturbanceKalman(d) for g, d in designs.items()})
