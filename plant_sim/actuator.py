"""Truth model of the TCC hydraulic actuator (plant side, DESIGN.md section 3).

Signal chain (Hahn et al. 2002, Fig. 2; the physical equations are our reconstruction)::

    TCU duty --> PWM coil --> armature of a 3-way on/off solenoid valve (#11 <- #9 or -> exhaust)
    line 10 bar --> pressure modulator valve (#9, regulated ~4.0 bar) --> solenoid valve
    solenoid pressure p_s (#11, 0..4 bar) --> pressure control valve spool (4-way, overlapped,
    Coulomb friction, dashpot, differential pressure feedback) --> engage / disengage chambers
    output  P_c = P_engage - P_disengage  [bar], positive engages the clutch.

States (``STATE_NAMES``, units in the names)::

    0 coil_current_A         L di/dt = V u - R i        (u = duty/100, or the on/off PWM level)
    1 armature_pos           armature stroke 0 (exhaust open) .. 1 (inlet open); with the averaged
                             model: the PWM-period mean of the stroke
    2 modulator_pressure_bar C_m dp_m/dt = Q_mod(p_m) - Q_sol_in - G_cons p_m
    3 solenoid_pressure_bar  C_s dp_s/dt = Q_sol_in - Q_sol_ex - A_s v
    4 spool_position_mm      dx/dt = v        (x > 0: towards engage)
    5 spool_velocity_mm_s    m dv/dt = A_s p_s - F_0 - k x - k2 (x - x2)+ - A_fb (P_e - P_d) - c v
                                       - F_fric + F_flow + F_stop
    6 friction_state_um      Dahl friction: dz/dt = v - |v| z / z_max,  F_fric = F_coulomb z / z_max
    7 engage_pressure_bar    C_e dP_e/dt = Q_e_feed - Q_e_exh - G_conv (P_e - P_d) - G_e P_e
    8 disengage_pressure_bar C_d dP_d/dt = Q_d_feed - Q_d_exh + G_conv (P_e - P_d) - G_d P_d

Orifices are turbulent, ``Q = Cd A sqrt(2 dp / rho)``, with a laminar core below
``laminar_transition_bar`` so the flow law is smooth at dp = 0.  Leaks and the spool dashpot are
laminar and scale with the oil viscosity (``oil_temp_degC``; Walther/ASTM D341 fit through the 40 and
100 degC viscosities), which is how temperature changes gain and time constants.

Where the measured features come from (numbers: ``hil.studies.actuator_check.characterise``):

* 0 bar near 60 % duty: the control-valve spring preload balances the solenoid pressure at 60 %;
* a dead band at 0 bar, then a steep, nearly discontinuous rise (about 61-65 % rising): the spool must
  cross the overlap of the feed edges before either chamber is fed;
* hysteresis of a few % duty around 60 %: Dahl friction on the spool (smooth, rate independent, holds
  its force at rest); in duty it is widest where the solenoid pressure is flattest in duty, i.e. there;
* slope break near 75 %: the regulating spool opens further as the chamber leak flow grows with the
  pressure; at ~1.7 bar a caged inner spring takes load and the droop (slope) changes;
* near-discontinuity and slope break at ~90 %: the PWM off-time (2 ms at 90 %, 50 Hz) falls below the
  armature drop-out delay, the armature stays latched on the inlet seat and the solenoid pressure jumps
  to the modulator pressure; above it the map is saturated (flat);
* below ~20 % duty the on-time is shorter than the pull-in delay: the solenoid valve never opens;
* ~5 Hz step response: the dashpot-damped spool (a lag) in the pressure feedback loop with the
  compliant converter chambers (an integrator).

With ``pwm_ripple=False`` (default) the solenoid valve is the PWM-period average of the switching
model: the coil, the rate-limited latching armature and the solenoid chamber are simulated once per
parameter set over carrier periods (``plant_sim.pwm_tables``, cached on disk), giving the mean stroke versus duty and effective
opening fractions that reproduce the switching model's mean solenoid pressure and flow (so
``pwm_carrier_hz`` shapes the map).  With ``pwm_ripple=True`` the coil sees the on/off PWM and the
armature moves in time, which gives the pressure ripple (~0.16 bar peak to peak at 70 %).  Its mean
agrees with the averaged model to a few 0.01 bar, but the 50 Hz dither of the spool removes the friction
hysteresis (as PWM dither does on real valves).

Units: pressures bar (gauge), spool position mm, time s, flows m^3/s inside.  No scipy here: this
module runs in the real-time plant process.

The derivatives, the orifice law and the table lookups are numba kernels over a packed constants array
(``plant_sim.kernels.actuator_physics``; ``DerivedConstants.array`` and ``.tables``); ``actuator_rhs`` calls
them. The fixed-step integrator the plant runs (``ActuatorStepper``) and the settled state
(``actuator_initial_state``) are in ``plant_sim.actuator_stepper``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .kernels.actuator_physics import ACTUATOR_CONSTANTS, internal_derivatives
from .pwm_tables import pwm_tables

__all__ = [
    "IDX_DISENGAGE",
    "IDX_ENGAGE",
    "IDX_SOLENOID",
    "N_STATES",
    "STATE_NAMES",
    "ActuatorParams",
    "actuator_output_bar",
    "actuator_rhs",
    "oil_viscosity_cSt",
    "solenoid_pressure_bar",
]

N_STATES = 9
STATE_NAMES: tuple[str, ...] = (
    "coil_current_A",
    "armature_pos",
    "modulator_pressure_bar",
    "solenoid_pressure_bar",
    "spool_position_mm",
    "spool_velocity_mm_s",
    "friction_state_um",
    "engage_pressure_bar",
    "disengage_pressure_bar",
)
IDX_SOLENOID = 3
IDX_ENGAGE = 7
IDX_DISENGAGE = 8


def _r(default, lo, hi, doc=""):
    """A ranged parameter field: ``metadata`` carries the bounds for the YAML loader."""
    return field(default=default, metadata={"min": lo, "max": hi, "doc": doc})


@dataclass(frozen=True)
class ActuatorParams:
    """Nominal parameters of the truth actuator; every value is a guess unless a source is named.

    "tuned so that ..." names the measured property (``hil.studies.actuator_check``) the value was set for.
    """

    # --- coil and PWM driver -------------------------------------------------------------------
    supply_voltage_V: float = _r(12.0, 6.0, 18.0, "vehicle supply, low side driver")
    coil_resistance_ohm: float = _r(12.0, 2.0, 50.0, "guess: 1 A full-on coil current at 12 V")
    coil_inductance_mH: float = _r(30.0, 1.0, 300.0, "guess: L/R = 2.5 ms, typical PWM solenoid")
    pull_in_current_A: float = _r(0.8, 0.05, 2.0, "guess: open-gap pull-in; 4 ms delay, none below 20 %")
    drop_out_current_A: float = _r(0.45, 0.02, 2.0, "guess, tuned: 2 ms drop-out delay = 90 % at 50 Hz")
    armature_travel_ms: float = _r(1.5, 0.2, 20.0, "guess: faster than the current rise: release snaps")
    pwm_carrier_hz: float = _r(50.0, 10.0, 1000.0, "guess: 50 Hz carrier (older TCC solenoids: 30-60 Hz)")
    pwm_ripple: bool = False
    # --- 3-way solenoid valve (channel #9 -> #11 -> exhaust) ------------------------------------
    sol_inlet_area_mm2: float = _r(0.8, 0.05, 5.0, "guess: ~1.0 mm inlet seat")
    sol_exhaust_area_mm2: float = _r(1.6, 0.05, 5.0, "guess, tuned: p_s(60 %) ~1.1 bar, rising to 90 %")
    sol_inlet_overlap_frac: float = _r(0.15, 0.0, 0.45, "guess: stroke fraction before the inlet opens")
    sol_exhaust_overlap_frac: float = _r(0.15, 0.0, 0.45, "guess: stroke fraction before the exhaust opens")
    sol_volume_cm3: float = _r(2.0, 0.1, 50.0, "guess: line #11 plus spool end chamber")
    sol_accumulator_mm3_per_bar: float = _r(50.0, 0.0, 1000.0, "guess, tuned: ripple ~0.16 bar, pilot ~10 ms")
    # --- pressure modulator valve (#7 line -> #9) -----------------------------------------------
    line_pressure_bar: float = _r(10.0, 5.0, 25.0, "DESIGN.md: e.g. 10 bar line")
    modulator_setpoint_bar: float = _r(4.15, 2.0, 8.0, "guess: no-flow setpoint, ~4.0 bar flowing (paper)")
    modulator_band_bar: float = _r(0.3, 0.02, 2.0, "guess: proportional band (spring rate / feedback area)")
    modulator_feed_area_mm2: float = _r(2.0, 0.1, 10.0, "guess: fully open metering edge")
    modulator_relief_area_mm2: float = _r(1.0, 0.05, 10.0, "guess: exhaust edge of the reducing valve")
    modulator_volume_cm3: float = _r(15.0, 0.5, 200.0, "guess: channel #9 and the other solenoid feeds")
    modulator_consumer_lpm_per_bar: float = _r(0.2, 0.0, 5.0, "guess: other consumers of #9 (laminar)")
    # --- pressure control valve (4-way spool) ---------------------------------------------------
    cv_signal_area_mm2: float = _r(78.5, 5.0, 500.0, "guess: 10 mm spool end under p_s")
    cv_feedback_area_mm2: float = _r(40.0, 5.0, 500.0, "guess, tuned so that P_c > 3.5 bar above 91 %")
    cv_spring_rate_N_per_mm: float = _r(5.0, 0.1, 100.0, "guess: outer return spring")
    cv_spring2_rate_N_per_mm: float = _r(120.0, 0.0, 500.0, "guess: caged inner spring, sets the 75 % break")
    cv_spring2_free_mm: float = _r(0.115, 0.0, 5.0, "guess, tuned: inner spring takes load at ~75 %")
    cv_spring_preload_N: float = _r(8.78, 0.0, 200.0, "tuned so that P_c = 0 at 60 % duty")
    cv_overlap_mm: float = _r(0.08, 0.0, 0.5, "guess: feed-edge overlap, the dead band at 60 %")
    cv_port_width_mm: float = _r(15.0, 0.1, 40.0, "guess, tuned with the dashpot for f_n ~ 5 Hz")
    cv_exhaust_underlap_mm: float = _r(0.03, 0.0, 0.5, "guess: exhaust edges open at centre (both vented)")
    cv_exhaust_width_mm: float = _r(8.0, 0.1, 40.0, "guess: exhaust port width")
    cv_stroke_mm: float = _r(1.2, 0.2, 5.0, "guess: travel to the end stops")
    cv_spool_mass_g: float = _r(8.0, 0.5, 100.0, "guess: steel spool 10 mm x 20 mm")
    cv_dashpot_N_s_per_m: float = _r(360.0, 1.0, 1e5, "at 80 degC; guess, tuned so that f_n ~ 5 Hz")
    cv_coulomb_friction_N: float = _r(0.62, 0.0, 20.0, "guess, tuned: hysteresis ~2.9 % duty at 60 %")
    cv_presliding_um: float = _r(2.0, 0.5, 200.0, "guess: Dahl pre-sliding displacement z_max")
    cv_flow_force_coeff: float = _r(0.43, 0.0, 1.0, "2 Cd cos(69 deg) (Merritt 1967, jet at 69 deg)")
    cv_stop_stiffness_N_per_mm: float = _r(200.0, 1.0, 1e4, "guess: compliant end stop")
    discharge_coeff: float = _r(0.65, 0.3, 0.9, "sharp-edged orifice, textbook")
    laminar_transition_bar: float = _r(0.02, 1e-4, 1.0, "numerical: laminar core of the orifice law")
    # --- engage / disengage chambers (converter apply side / release side) ----------------------
    engage_volume_cm3: float = _r(700.0, 10.0, 5000.0, "guess: apply side incl. torus; tuned for f_n")
    disengage_volume_cm3: float = _r(300.0, 10.0, 5000.0, "guess: release chamber piston-cover")
    chamber_bulk_modulus_bar: float = _r(1000.0, 50.0, 20000.0, "guess: aerated converter oil + housing")
    oil_bulk_modulus_bar: float = _r(12000.0, 1000.0, 20000.0, "ATF with little air, textbook ~1.2-1.5 GPa")
    converter_leak_lpm_per_bar: float = _r(0.15, 0.0, 10.0, "at 80 degC; guess: flow past the clutch")
    engage_drain_lpm_per_bar: float = _r(0.35, 0.0, 10.0, "at 80 degC; guess: cooler / sump leak")
    disengage_drain_lpm_per_bar: float = _r(0.1, 0.0, 10.0, "at 80 degC; guess: sump leak")
    # --- oil ------------------------------------------------------------------------------------
    oil_temp_degC: float = _r(80.0, -30.0, 150.0, "sump temperature; 80 degC is the reference")
    oil_density_kg_m3: float = _r(850.0, 700.0, 1000.0, "ATF datasheet ~850")
    oil_visc_40C_cSt: float = _r(35.0, 5.0, 200.0, "Dexron-III class ATF datasheet ~35 cSt")
    oil_visc_100C_cSt: float = _r(7.5, 1.0, 50.0, "Dexron-III class ATF datasheet ~7.5 cSt")

    def __post_init__(self) -> None:
        if self.drop_out_current_A >= self.pull_in_current_A:
            raise ValueError("drop_out_current_A must be below pull_in_current_A (magnetic latch)")
        if self.pull_in_current_A >= self.supply_voltage_V / self.coil_resistance_ohm:
            raise ValueError("pull_in_current_A must be below the full-on current V/R")
        if self.oil_visc_100C_cSt >= self.oil_visc_40C_cSt:
            raise ValueError("oil_visc_100C_cSt must be below oil_visc_40C_cSt")


REFERENCE_TEMP_DEGC = 80.0


def oil_viscosity_cSt(temp_degC: float, nu40_cSt: float, nu100_cSt: float) -> float:
    """Kinematic viscosity [cSt] by the Walther equation (ASTM D341) through the 40/100 degC points."""
    t1, t2 = math.log10(313.15), math.log10(373.15)
    y1 = math.log10(math.log10(nu40_cSt + 0.7))
    y2 = math.log10(math.log10(nu100_cSt + 0.7))
    b = (y1 - y2) / (t2 - t1)
    a = y1 + b * t1
    return 10.0 ** (10.0 ** (a - b * math.log10(temp_degC + 273.15))) - 0.7


# ----------------------------------------------------------------------------------------------
# derived constants (SI inside; pressures in bar)


class DerivedConstants:
    """Derived constants of one parameter set, computed once: as attributes (SI floats) and packed for the
    kernels, ``array`` (float64, layout ``ACTUATOR_CONSTANTS``; ``ripple`` as 1.0 / 0.0) and ``tables``
    (3 x 401: mean stroke of duty, effective inlet and exhaust opening of stroke; read-only)."""

    def __init__(self, p: ActuatorParams) -> None:
        mu_ratio = (oil_viscosity_cSt(p.oil_temp_degC, p.oil_visc_40C_cSt, p.oil_visc_100C_cSt)
                    / oil_viscosity_cSt(REFERENCE_TEMP_DEGC, p.oil_visc_40C_cSt, p.oil_visc_100C_cSt))
        self.mu_ratio = mu_ratio
        lpm = 1e-3 / 60.0
        # orifice: Q [m^3/s] = korif * A[m^2] * sqrtr(dp_bar)
        self.korif = p.discharge_coeff * math.sqrt(2.0e5 / p.oil_density_kg_m3)
        self.t2 = p.laminar_transition_bar ** 2
        self.v_supply = p.supply_voltage_V
        self.r_ohm = p.coil_resistance_ohm
        self.l_h = p.coil_inductance_mH * 1e-3
        self.tau_coil = self.l_h / self.r_ohm
        self.i_full = p.supply_voltage_V / p.coil_resistance_ohm
        self.i_pull = p.pull_in_current_A
        self.i_drop = p.drop_out_current_A
        self.travel_s = p.armature_travel_ms * 1e-3
        self.arm_rate = 1.0 / self.travel_s
        self.tau_arm = 0.5 * self.travel_s  # averaged model: lag of the mean stroke
        self.ov_in = p.sol_inlet_overlap_frac
        self.ov_ex = p.sol_exhaust_overlap_frac
        self.carrier_hz = p.pwm_carrier_hz
        self.ripple = bool(p.pwm_ripple)
        self.a_in = p.sol_inlet_area_mm2 * 1e-6
        self.a_ex = p.sol_exhaust_area_mm2 * 1e-6
        self.c_sol = p.sol_volume_cm3 * 1e-6 / p.oil_bulk_modulus_bar + p.sol_accumulator_mm3_per_bar * 1e-9
        self.p_line = p.line_pressure_bar
        self.p_set = p.modulator_setpoint_bar
        self.band = p.modulator_band_bar
        self.a_mfeed = p.modulator_feed_area_mm2 * 1e-6
        self.a_mrel = p.modulator_relief_area_mm2 * 1e-6
        self.c_mod = p.modulator_volume_cm3 * 1e-6 / p.oil_bulk_modulus_bar
        self.g_cons = p.modulator_consumer_lpm_per_bar * lpm / mu_ratio
        self.a_sig = p.cv_signal_area_mm2 * 1e-6
        self.a_fb = p.cv_feedback_area_mm2 * 1e-6
        self.k_spring = p.cv_spring_rate_N_per_mm * 1e3
        self.k_spring2 = p.cv_spring2_rate_N_per_mm * 1e3
        self.x_spring2 = p.cv_spring2_free_mm * 1e-3
        self.f0 = p.cv_spring_preload_N
        self.overlap = p.cv_overlap_mm * 1e-3
        self.width = p.cv_port_width_mm * 1e-3
        self.underlap = p.cv_exhaust_underlap_mm * 1e-3
        self.width_ex = p.cv_exhaust_width_mm * 1e-3
        self.stroke = p.cv_stroke_mm * 1e-3
        self.mass = p.cv_spool_mass_g * 1e-3
        self.c_dash = p.cv_dashpot_N_s_per_m * mu_ratio
        self.f_coul = p.cv_coulomb_friction_N
        self.z_max = p.cv_presliding_um * 1e-6
        self.sigma0 = self.f_coul / self.z_max
        self.k_ff = p.cv_flow_force_coeff * 1e5  # N per (m^2 * bar)
        self.k_stop = p.cv_stop_stiffness_N_per_mm * 1e3
        self.c_eng = p.engage_volume_cm3 * 1e-6 / p.chamber_bulk_modulus_bar
        self.c_dis = p.disengage_volume_cm3 * 1e-6 / p.chamber_bulk_modulus_bar
        self.g_conv = p.converter_leak_lpm_per_bar * lpm / mu_ratio
        self.g_eng = p.engage_drain_lpm_per_bar * lpm / mu_ratio
        self.g_dis = p.disengage_drain_lpm_per_bar * lpm / mu_ratio
        # supply pressure for the PWM-average tables: setpoint minus the typical droop (the modulator
        # settles at 4.02-4.04 bar with the nominal demand)
        self.p_mod_nominal = p.modulator_setpoint_bar - 0.4 * p.modulator_band_bar
        # what the PWM-average tables depend on (``plant_sim.pwm_tables``; their disk-cache key)
        self.pwm_table_inputs = (p.pwm_carrier_hz, p.supply_voltage_V, p.coil_resistance_ohm, self.l_h,
                                 p.pull_in_current_A, p.drop_out_current_A, self.travel_s, self.ov_in, self.ov_ex,
                                 self.korif * p.sol_inlet_area_mm2 * 1e-6,
                                 self.korif * p.sol_exhaust_area_mm2 * 1e-6,
                                 self.c_sol, self.p_mod_nominal, self.t2)
        tabs = pwm_tables(*self.pwm_table_inputs)
        self.tab_a_of_duty, self.tab_in_of_a, self.tab_ex_of_a, self.tab_ps_switching = tabs
        self.array = np.array([float(getattr(self, name)) for name in ACTUATOR_CONSTANTS], dtype=np.float64)
        self.array.flags.writeable = False
        self.tables = np.array(tabs[:3], dtype=np.float64)
        self.tables.flags.writeable = False


@functools.lru_cache(maxsize=32)
def derived_constants(p: ActuatorParams) -> DerivedConstants:
    return DerivedConstants(p)


def solenoid_pressure_bar(x: np.ndarray) -> float:
    """Solenoid (signal) pressure, channel #11, of a state vector [bar]."""
    return float(x[IDX_SOLENOID])


# ----------------------------------------------------------------------------------------------
# continuous-time model


def actuator_rhs(t_s: float, x: np.ndarray, duty_pct: float, p: ActuatorParams) -> np.ndarray:
    """Time derivative of the actuator state (units of ``STATE_NAMES`` per second).

    ``duty_pct`` is the commanded PWM duty, 0..100 % (clipped).  Pure function, usable by
    ``scipy.integrate.solve_ivp(lambda t, x: actuator_rhs(t, x, duty, p), ...)``.  With
    ``p.pwm_ripple`` the right-hand side switches with the PWM (discontinuous in t).
    """
    c = derived_constants(p)
    i_a, a, pm, ps, x_mm, v_mm, z_um, pe, pd = (float(v) for v in x)
    d = min(max(float(duty_pct), 0.0), 100.0)
    r = internal_derivatives(c.array, c.tables, float(t_s), d, i_a, a, pm, ps, x_mm * 1e-3, v_mm * 1e-3,
                             z_um * 1e-6, pe, pd)
    return np.array([r[0], r[1], r[2], r[3], r[4] * 1e3, r[5] * 1e3, r[6] * 1e6, r[7], r[8]])


def actuator_output_bar(x: np.ndarray, p: ActuatorParams) -> float:
    """Differential clutch pressure P_c = P_engage - P_disengage [bar] (positive engages)."""
    return float(x[IDX_ENGAGE] - x[IDX_DISENGAGE])
