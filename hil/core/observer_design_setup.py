"""Designing the TCU's observers and Kalman filters from the identified model and the configured ranges (DESIGN.md §4).

The design half of the observer setup (``tcu_design``, scipy). It runs before any 100 Hz loop: in ``hil
design-observer``, in the parent process of ``hil run`` (which hands the TCU process the file written here)
and in the bench's own processes (lockstep, replay, studies; :mod:`hil.core.tcu_assembly_with_design`),
never in the ``hil tcu`` process, which reads the file (:mod:`hil.core.observer_setup`).
Inertia range: the vehicle inertia at the turbine scales with vehicle mass, so the passenger-mass range
maps to ``I_v,nom * (m_nom + m_pass) / m_nom`` (the wheels' and turbine's share is small and ignored
for the range only). Clutch gain range: ``k_c,nom * mu / mu_nom``.
"""
from __future__ import annotations

import dataclasses
import math

import yaml

from hil.core.observer_setup import EstimatorDesigns, gears
from hil.core.tcu_config import TcuSideConfig
from tcu_design.adaptive_design import AdaptiveOptions, design_adaptive
from tcu_design.kalman_design import design_kalman
from tcu_design.observer_design import design_observer, design_to_dict
from tcu_emulator.adaptive_estimator import AdaptiveDesign
from tcu_emulator.disturbance_kalman import KalmanDesign
from tcu_emulator.observer_records import (
    ActuatorTF,
    MechanicalNominal,
    ObserverDesign,
    ObserverOptions,
    UncertaintyRanges,
)

RADPS_PER_RPM = 2.0 * math.pi / 60.0


def design_for_gear(cfg: TcuSideConfig, model, gear: int, robust_design: str | None = None) -> ObserverDesign:
    """One gear's robust observer: the model's continuous form (``observer.model``) and the configured ranges;
    ``robust_design`` overrides ``observer.robust_design`` (the Luenberger observer keeps ``blockdiag``)."""
    oc = cfg.observer
    if robust_design is not None:
        oc = dataclasses.replace(oc, robust_design=robust_design)
    cal = cfg.calibration
    b1, b2, a1, a2, d = model.continuous(oc.model)
    i_v = cal.vehicle_inertia_by_gear_kgm2[gear - 1]
    mech = MechanicalNominal(cal.engine_inertia_kgm2, i_v, cal.damping_nms_per_rad, cal.clutch_gain_nm_per_bar)
    m_nom = oc.vehicle_mass_nominal_kg
    c_lo, c_hi = oc.damping_range_nms_per_rad
    mu_lo, mu_hi = oc.friction_coefficient_range
    kc = cal.clutch_gain_nm_per_bar / oc.friction_coefficient_nominal
    ranges = UncertaintyRanges(
        damping_nms_per_rad=(c_lo, c_hi),
        clutch_gain_nm_per_bar=(kc * mu_lo, kc * mu_hi),
        inertia_vehicle_kgm2=(i_v * (m_nom + oc.passenger_mass_range_kg[0]) / m_nom,
                              i_v * (m_nom + oc.passenger_mass_range_kg[1]) / m_nom),
        torque_error_max_nm=oc.torque_error_max_nm,
        slip_max_radps=oc.slip_max_rpm * RADPS_PER_RPM,
        pressure_max_bar=oc.pressure_max_bar,
        vehicle_torque_max_nm=oc.vehicle_torque_max_nm)
    beta = mech.beta_radps2_per_bar
    full = oc.robust_design == "full"
    options = ObserverOptions(p11=oc.p11_scale * 10.0 / beta**2, l1_per_s=oc.l1_per_s, eps_radps=oc.eps_radps,
                              eta_margin=oc.eta_margin, robust_design=oc.robust_design,
                              dc_trust=oc.dc_trust if full else 0.0,
                              band_gain_per_s=oc.band_gain_per_s if full else 0.0,
                              boundary_layer=oc.boundary_layer,
                              slip_resolution_radps=oc.slip_resolution_rpm * RADPS_PER_RPM)
    return design_observer(ActuatorTF(b1, b2, a1, a2, d), mech, ranges, options)


def design_all_gears(cfg: TcuSideConfig, model, robust_design: str | None = None) -> dict[int, ObserverDesign]:
    return {gear: design_for_gear(cfg, model, gear, robust_design) for gear in gears(cfg)}


def luenberger_designs(cfg: TcuSideConfig, model) -> dict[int, ObserverDesign]:
    """The Luenberger observer's own designs (the paper's block-diagonal one, run with eta = 0) where the robust
    observer's differ (``observer.robust_design`` other than blockdiag); else none (it shares the robust one's)."""
    return {} if cfg.observer.robust_design == "blockdiag" else design_all_gears(cfg, model, "blockdiag")


def kalman_designs(cfg: TcuSideConfig, observer_designs: dict[int, ObserverDesign]) -> dict[int, KalmanDesign]:
    """The disturbance-state Kalman filter on the same model and nominal values, one per gear."""
    return {g: design_kalman(d.actuator, d.alpha_per_s, d.beta_radps2_per_bar, cfg.tcu.cycle_s)
            for g, d in observer_designs.items()}


def adaptive_designs(cfg: TcuSideConfig, observer_designs: dict[int, ObserverDesign]) -> dict[int, AdaptiveDesign]:
    """The adaptive estimator on the same model and nominal values, one per gear (``adaptive:`` options, the mu
    range of ``observer:``, the damping fade of the calibration)."""
    ac, oc = cfg.adaptive, cfg.observer
    mu_lo, mu_hi = oc.friction_coefficient_range
    options = AdaptiveOptions(
        engine_inertia_kgm2=cfg.calibration.engine_inertia_kgm2, torque_error_max_nm=oc.torque_error_max_nm,
        friction_coefficient_ratio_range=(mu_lo / oc.friction_coefficient_nominal,
                                          mu_hi / oc.friction_coefficient_nominal),
        damping_fade_bar=cfg.calibration.damping_fade_bar,
        pressure_error_noise_bar_per_sqrt_s=ac.pressure_error_noise_bar_per_sqrt_s,
        actuator_gain_tolerance=ac.actuator_gain_tolerance, filter_rate_per_s=ac.filter_rate_per_s,
        window_s=ac.window_s, excitation_window_s=ac.excitation_window_s, excitation_min_bar=ac.excitation_min_bar,
        slip_min_radps=ac.slip_min_rpm * RADPS_PER_RPM, gain_error_threshold=ac.gain_error_threshold)
    return {g: design_adaptive(d, cfg.tcu.cycle_s, options) for g, d in observer_designs.items()}


def design_estimators(cfg: TcuSideConfig, model) -> EstimatorDesigns:
    """Observer, Kalman and adaptive designs for every gear, as the design file would hold them."""
    observers = design_all_gears(cfg, model)
    return EstimatorDesigns(observers, kalman_designs(cfg, observers), adaptive_designs(cfg, observers),
                            luenberger=luenberger_designs(cfg, model))


def write_designs(path: str, designs: dict[int, ObserverDesign], cfg: TcuSideConfig | None = None,
                  luenberger: dict[int, ObserverDesign] | None = None) -> None:
    """Observer designs per gear (and, given ``cfg``, the Kalman and adaptive designs; given ``luenberger``, the
    Luenberger observer's own designs) as YAML the TCU reads without scipy."""
    data = {"gears": {g: design_to_dict(d) for g, d in designs.items()}}
    if luenberger:
        data["luenberger"] = {g: design_to_dict(d) for g, d in luenberger.items()}
    if cfg is not None:
        data["kalman"] = {g: dataclasses.asdict(k) for g, k in kalman_designs(cfg, designs).items()}
        data["adaptive"] = {g: a.to_dict() for g, a in adaptive_designs(cfg, designs).items()}
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(data, fh, sort_keys=False)
