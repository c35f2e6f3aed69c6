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
    5 spool_velocity_mm_s    m dv/dt = A_s p_s - F_0 - k x - A_fb (P_e - P_d) - c v - F_fric + F_flow + F_stop
    6 friction_state_um      Dahl friction: dz/dt = v - |v| z / z_max,  F_fric = F_coulomb z / z_max
    7 engage_pressure_bar    C_e dP_e/dt = Q_e_feed - Q_e_exh - G_conv (P_e - P_d) - G_e P_e
    8 disengage_pressure_bar C_d dP_d/dt = Q_d_feed - Q_d_exh + G_conv (P_e - P_d) - G_d P_d

Orifices are turbulent, ``Q = Cd A sqrt(2 dp / rho)``, with a laminar core below
``laminar_transition_bar`` so the flow law is smooth at dp = 0.  Leaks and the spool dashpot are
laminar and scale with the oil viscosity (``oil_temp_degC``; Walther/ASTM D341 fit through the 40 and
100 degC viscosities), which is how temperature changes gain and time constants.

Where the measured features come from (see ``plant_sim.actuator_check`` for the numbers):

* zero output near 60 % duty: spring preload balances the solenoid pressure at 60 %;
* dead band and the steep, nearly discontinuous passage through 0 bar: the 4-way spool overlap;
* hysteresis around 60 %: Dahl (smooth, rate independent) Coulomb friction on the spool;
* slope break near 75 %: the PWM off-time becomes shorter than drop-out delay + armature travel, so
  the armature stops reaching the exhaust seat (partial strokes; a kink of the mean opening);
* saturation near 90 %: the off-time becomes shorter than the drop-out delay: the armature stays on the
  inlet seat, the solenoid pressure is the modulator pressure;
* ~5 Hz, underdamped step response: the dashpot-damped spool (a lag) in the pressure-feedback loop
  with the compliant converter chambers (an integrator).

With ``pwm_ripple=False`` (default) the solenoid valve is the PWM-period average of the switching
model: the mean opening fractions versus duty are computed once per parameter set by simulating the
coil and the rate-limited armature over periods of the carrier (``pwm_carrier_hz`` therefore shapes the
map). With ``pwm_ripple=True`` the coil sees the on/off PWM and the armature moves in time, which gives
the pressure ripple.

Units: pressures bar (gauge), spool position mm, time s, flows m^3/s inside.  No scipy here: this
module runs in the real-time plant process.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "N_STATES",
    "STATE_NAMES",
    "ActuatorParams",
    "ActuatorStepper",
    "actuator_initial_state",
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

    "tuned so that ..." names the measured property (``plant_sim.actuator_check``) the value was set for.
    """

    # --- coil and PWM driver -------------------------------------------------------------------
    supply_voltage_V: float = _r(12.0, 6.0, 18.0, "vehicle supply, low side driver")
    coil_resistance_ohm: float = _r(12.0, 2.0, 50.0, "guess: 1 A full-on coil current at 12 V")
    coil_inductance_mH: float = _r(30.0, 1.0, 300.0, "guess: L/R = 2.5 ms, typical PWM solenoid")
    pull_in_current_A: float = _r(0.8, 0.05, 2.0, "guess: pull-in at the open gap (4 ms delay from 0 A)")
    drop_out_current_A: float = _r(0.45, 0.02, 2.0, "guess: hold current at the closed gap, tuned so that the valve stays latched above 90 % duty (off-time < 2 ms)")
    armature_travel_ms: float = _r(1.5, 0.2, 20.0, "guess: seat-to-seat travel; faster than the current rise, so release snaps")
    pwm_carrier_hz: float = _r(50.0, 10.0, 1000.0, "guess: 50 Hz carrier (older TCC solenoids: 30-60 Hz)")
    pwm_ripple: bool = False
    # --- 3-way solenoid valve (channel #9 -> #11 -> exhaust) ------------------------------------
    sol_inlet_area_mm2: float = _r(0.8, 0.05, 5.0, "guess: ~1.0 mm inlet seat")
    sol_exhaust_area_mm2: float = _r(1.6, 0.05, 5.0, "guess, tuned so that p_s is ~linear in 60-90 % duty")
    sol_inlet_overlap_frac: float = _r(0.15, 0.0, 0.45, "guess: stroke fraction before the inlet opens")
    sol_exhaust_overlap_frac: float = _r(0.15, 0.0, 0.45, "guess: stroke fraction before the exhaust opens")
    sol_volume_cm3: float = _r(2.0, 0.1, 50.0, "guess: line #11 plus spool end chamber")
    sol_accumulator_mm3_per_bar: float = _r(20.0, 0.0, 1000.0, "guess: damper on #11, tuned for the ripple")
    # --- pressure modulator valve (#7 line -> #9) -----------------------------------------------
    line_pressure_bar: float = _r(10.0, 5.0, 25.0, "DESIGN.md: e.g. 10 bar line")
    modulator_setpoint_bar: float = _r(4.15, 2.0, 8.0, "guess: no-flow setpoint, ~4.0 bar when flowing (paper)")
    modulator_band_bar: float = _r(0.3, 0.02, 2.0, "guess: proportional band (spring rate / feedback area)")
    modulator_feed_area_mm2: float = _r(2.0, 0.1, 10.0, "guess: fully open metering edge")
    modulator_relief_area_mm2: float = _r(1.0, 0.05, 10.0, "guess: exhaust edge of the reducing valve")
    modulator_volume_cm3: float = _r(15.0, 0.5, 200.0, "guess: channel #9 and the other solenoid feeds")
    modulator_consumer_lpm_per_bar: float = _r(0.2, 0.0, 5.0, "guess: other consumers of #9 (laminar)")
    # --- pressure control valve (4-way spool) ---------------------------------------------------
    cv_signal_area_mm2: float = _r(78.5, 5.0, 500.0, "guess: 10 mm spool end under p_s")
    cv_feedback_area_mm2: float = _r(52.0, 5.0, 500.0, "guess, tuned so that P_c(100 %) > 3.5 bar")
    cv_spring_rate_N_per_mm: float = _r(5.0, 0.1, 100.0, "guess, tuned for the damping ratio")
    cv_spring2_rate_N_per_mm: float = _r(15.0, 0.0, 500.0, "guess: caged inner spring, tuned for the 75 % break")
    cv_spring2_free_mm: float = _r(0.35, 0.0, 5.0, "guess: free travel before the inner spring takes load")
    cv_spring_preload_N: float = _r(6.0, 0.0, 200.0, "tuned so that P_c = 0 at 60 % duty")
    cv_overlap_mm: float = _r(0.08, 0.0, 0.5, "guess: overlap of the feed edges (dead band at 60 %)")
    cv_port_width_mm: float = _r(6.0, 0.1, 40.0, "guess: feed metering notch width")
    cv_exhaust_underlap_mm: float = _r(0.03, 0.0, 0.5, "guess: exhaust edges open at centre (both vented)")
    cv_exhaust_width_mm: float = _r(8.0, 0.1, 40.0, "guess: exhaust port width")
    cv_stroke_mm: float = _r(1.2, 0.2, 5.0, "guess: travel to the end stops")
    cv_spool_mass_g: float = _r(8.0, 0.5, 100.0, "guess: steel spool 10 mm x 20 mm")
    cv_dashpot_N_s_per_m: float = _r(270.0, 1.0, 1e5, "at 80 degC; guess, tuned so that f_n ~ 5 Hz")
    cv_coulomb_friction_N: float = _r(1.0, 0.0, 20.0, "guess, tuned so that hysteresis is 2-4 % duty")
    cv_presliding_um: float = _r(15.0, 0.5, 200.0, "guess: Dahl pre-sliding displacement z_max")
    cv_flow_force_coeff: float = _r(0.43, 0.0, 1.0, "2 Cd cos(69 deg) (Merritt 1967, jet at 69 deg)")
    cv_stop_stiffness_N_per_mm: float = _r(200.0, 1.0, 1e4, "guess: compliant end stop")
    discharge_coeff: float = _r(0.65, 0.3, 0.9, "sharp-edged orifice, textbook")
    laminar_transition_bar: float = _r(0.02, 1e-4, 1.0, "numerical: laminar core of the orifice law")
    # --- engage / disengage chambers (converter apply side / release side) ----------------------
    engage_volume_cm3: float = _r(1000.0, 10.0, 5000.0, "guess: apply side incl. converter torus")
    disengage_volume_cm3: float = _r(400.0, 10.0, 5000.0, "guess: release chamber piston-cover")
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
# PWM-period averages of the switching solenoid valve


def _armature_rate(i_A: float, a: float, i_pull: float, i_drop: float, rate: float) -> float:
    """Armature speed [stroke/s]: moves towards the inlet seat while the current exceeds the gap-dependent
    threshold (pull-in at a = 0, drop-out at a = 1: the magnetic latch), else back; 0 at the seats."""
    if i_A > i_pull + (i_drop - i_pull) * a:
        return rate if a < 1.0 else 0.0
    return -rate if a > 0.0 else 0.0


def _open_fractions(a: float, ov_in: float, ov_ex: float) -> tuple[float, float]:
    """Inlet and exhaust opening, fraction of the full seat area, at armature stroke ``a``."""
    f_in = (a - ov_in) / (1.0 - ov_in)
    f_ex = (1.0 - ov_ex - a) / (1.0 - ov_ex)
    return (min(max(f_in, 0.0), 1.0), min(max(f_ex, 0.0), 1.0))


@functools.lru_cache(maxsize=16)
def _pwm_tables(carrier_hz, v_supply, r_ohm, l_h, i_pull, i_drop, travel_s, ov_in, ov_ex):
    """Period means of armature stroke and opening fractions versus duty (0..100 %, 401 points).

    Simulates the coil (exact per sample) and the rate-limited latching armature over 6 carrier periods
    for all duties at once and averages the last one.
    """
    duty = np.linspace(0.0, 100.0, 401)
    period = 1.0 / carrier_hz
    n = 2000
    dt = period / n
    tau = l_h / r_ohm
    i_full = v_supply / r_ohm
    e1 = math.exp(-dt / tau)
    on_s = duty / 100.0 * period
    i = np.zeros_like(duty)
    a = np.zeros_like(duty)
    sum_a = np.zeros_like(duty)
    sum_in = np.zeros_like(duty)
    sum_ex = np.zeros_like(duty)
    rate = dt / travel_s
    n_periods = 6
    for k in range(n_periods * n):
        t0 = (k % n) * dt
        frac = np.clip((on_s - t0) / dt, 0.0, 1.0)  # on for the first `frac` of the sample
        # exact: on for frac*dt then off for (1-frac)*dt
        i = i * e1 + i_full * (1.0 - np.exp(-frac * dt / tau)) * np.exp(-(1.0 - frac) * dt / tau)
        up = i > i_pull + (i_drop - i_pull) * a
        a = np.clip(a + np.where(up, rate, -rate), 0.0, 1.0)
        if k >= (n_periods - 1) * n:
            sum_a += a
            sum_in += np.clip((a - ov_in) / (1.0 - ov_in), 0.0, 1.0)
            sum_ex += np.clip((1.0 - ov_ex - a) / (1.0 - ov_ex), 0.0, 1.0)
    mean_a, mean_in, mean_ex = sum_a / n, sum_in / n, sum_ex / n
    # inverse tables on a uniform grid of the mean stroke (mean stroke is monotone in duty)
    a_grid = np.linspace(0.0, 1.0, 401)
    order = np.argsort(mean_a, kind="stable")
    xa, keep = np.unique(mean_a[order], return_index=True)
    if len(xa) < 2:
        raise ValueError("PWM solenoid never switches: check currents, travel and carrier")
    in_of_a = np.interp(a_grid, xa, mean_in[order][keep])
    ex_of_a = np.interp(a_grid, xa, mean_ex[order][keep])
    return (tuple(mean_a.tolist()), tuple(in_of_a.tolist()), tuple(ex_of_a.tolist()),
            tuple(mean_in.tolist()), tuple(mean_ex.tolist()))


def _lookup(table, u: float) -> float:
    """Linear interpolation in a table sampled uniformly on u in [0, 1]."""
    n = len(table) - 1
    if u <= 0.0:
        return table[0]
    if u >= 1.0:
        return table[n]
    s = u * n
    k = int(s)
    f = s - k
    return table[k] + f * (table[k + 1] - table[k])


# ----------------------------------------------------------------------------------------------
# derived constants (SI inside; pressures in bar)


class _Consts:
    """Derived constants of one parameter set, computed once (plain floats for the inner loops)."""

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
        tabs = _pwm_tables(p.pwm_carrier_hz, p.supply_voltage_V, p.coil_resistance_ohm, self.l_h,
                           p.pull_in_current_A, p.drop_out_current_A, self.travel_s, self.ov_in, self.ov_ex)
        self.tab_a_of_duty, self.tab_in_of_a, self.tab_ex_of_a, self.tab_in_of_duty, self.tab_ex_of_duty = tabs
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


@functools.lru_cache(maxsize=32)
def _consts(p: ActuatorParams) -> _Consts:
    return _Consts(p)


def _sqrtr(dp: float, t2: float) -> float:
    """Signed, regularised square root: sign(dp) sqrt|dp| outside a laminar core of width sqrt(t2)."""
    return dp / math.sqrt(math.sqrt(dp * dp + t2))


def _dsqrtr(dp: float, t2: float) -> float:
    """d/d(dp) of ``_sqrtr``."""
    r = dp * dp + t2
    return (1.0 - 0.5 * dp * dp / r) / math.sqrt(math.sqrt(r))


def _pwm_level(t_s: float, duty_pct: float, carrier_hz: float) -> float:
    """On/off PWM level at time t (period starts switched on)."""
    ph = t_s * carrier_hz
    ph -= math.floor(ph)
    return 1.0 if ph < duty_pct * 0.01 else 0.0


def solenoid_pressure_bar(x: np.ndarray) -> float:
    """Solenoid (signal) pressure, channel #11, of a state vector [bar]."""
    return float(x[IDX_SOLENOID])


# ----------------------------------------------------------------------------------------------
# continuous-time model


def actuator_rhs(t_s: float, x: np.ndarray, duty_pct: float, p: ActuatorParams) -> np.ndarray:
    """Time derivative of the actuator state (units of ``STATE_NAMES`` per second).

    ``duty_pct`` is the commanded PWM duty, 0..100 % (clipped).  Pure function, usable by
    ``scipy.integrate.solve_ivp(lambda t, x: actuator_rhs(t, x, duty, p), ...)``.
    """
    c = _consts(p)
    i_a, a, pm, ps, x_mm, v_mm, z_um, pe, pd = (float(v) for v in x)
    d = min(max(duty_pct, 0.0), 100.0)
    t2 = c.t2
    k = c.korif
    # coil and armature
    if c.ripple:
        u = _pwm_level(t_s, d, c.carrier_hz)
        di = (c.v_supply * u - c.r_ohm * i_a) / c.l_h
        da = _armature_rate(i_a, a, c.i_pull, c.i_drop, c.arm_rate)
        f_in, f_ex = _open_fractions(min(max(a, 0.0), 1.0), c.ov_in, c.ov_ex)
    else:
        di = (c.v_supply * d * 0.01 - c.r_ohm * i_a) / c.l_h
        d_coil = i_a * c.r_ohm / c.v_supply
        da = (_lookup(c.tab_a_of_duty, d_coil) - a) / c.tau_arm
        f_in = _lookup(c.tab_in_of_a, a)
        f_ex = _lookup(c.tab_ex_of_a, a)
    # modulator valve (quasi-static reducing/relieving spool) and solenoid chamber
    s = (c.p_set - pm) / c.band
    q_mod = k * (c.a_mfeed * min(max(s, 0.0), 1.0) * _sqrtr(c.p_line - pm, t2)
                 - c.a_mrel * min(max(-s, 0.0), 1.0) * _sqrtr(pm, t2)) - c.g_cons * pm
    q_sin = k * c.a_in * f_in * _sqrtr(pm - ps, t2)
    q_sex = k * c.a_ex * f_ex * _sqrtr(ps, t2)
    xs = x_mm * 1e-3
    vs = v_mm * 1e-3
    dpm = (q_mod - q_sin) / c.c_mod
    dps = (q_sin - q_sex - c.a_sig * vs) / c.c_sol
    # control valve metering: feed edges overlapped, exhaust edges underlapped
    op = xs - c.overlap
    op = op if op > 0.0 else 0.0
    on = -xs - c.overlap
    on = on if on > 0.0 else 0.0
    xe = c.underlap - xs  # engage exhaust opening
    xe = xe if xe > 0.0 else 0.0
    xd = c.underlap + xs  # disengage exhaust opening
    xd = xd if xd > 0.0 else 0.0
    kw = k * c.width
    kx = k * c.width_ex
    q_ef = kw * op * _sqrtr(c.p_line - pe, t2)
    q_df = kw * on * _sqrtr(c.p_line - pd, t2)
    q_ex = kx * xe * _sqrtr(pe, t2)
    q_dx = kx * xd * _sqrtr(pd, t2)
    q_conv = c.g_conv * (pe - pd)
    dpe = (q_ef - q_ex - q_conv - c.g_eng * pe) / c.c_eng
    dpd = (q_df - q_dx + q_conv - c.g_dis * pd) / c.c_dis
    # spool forces; steady flow forces close each open edge
    f_flow = c.k_ff * (c.width * (on * abs(c.p_line - pd) - op * abs(c.p_line - pe))
                       + c.width_ex * (xe * abs(pe) - xd * abs(pd)))
    if xs > c.stroke:
        f_stop = -c.k_stop * (xs - c.stroke)
    elif xs < -c.stroke:
        f_stop = -c.k_stop * (xs + c.stroke)
    else:
        f_stop = 0.0
    if xs > c.x_spring2:
        f_stop -= c.k_spring2 * (xs - c.x_spring2)
    z = z_um * 1e-6
    force = (c.a_sig * ps * 1e5 - c.f0 - c.k_spring * xs - c.a_fb * (pe - pd) * 1e5 - c.c_dash * vs
             - c.sigma0 * z + f_flow + f_stop)
    dv = force / c.mass
    dz = vs - abs(vs) * z / c.z_max
    return np.array([di, da, dpm, dps, v_mm, dv * 1e3, dz * 1e6, dpe, dpd])


def actuator_output_bar(x: np.ndarray, p: ActuatorParams) -> float:
    """Differential clutch pressure P_c = P_engage - P_disengage [bar] (positive engages)."""
    return float(x[IDX_ENGAGE] - x[IDX_DISENGAGE])


# ----------------------------------------------------------------------------------------------
# fixed-step integrator


class ActuatorStepper:
    """Fixed-step integrator for the plant loop (``dt_s`` = 1 ms nominal).

    Each step is split into ``n_sub`` sub-steps of a semi-implicit Euler scheme: the coil and the
    averaged armature are advanced exactly (linear, first order), each pressure is advanced linearly
    implicitly in its own flow derivative (the modulator and solenoid chambers are very stiff), and the
    spool (position, velocity, Dahl friction state) is one linearly implicit block in the spring,
    dashpot, end stop and friction stiffness.  Equilibria of ``actuator_rhs`` are fixed points.
    The duty is held constant over a step (zero-order hold).
    """

    def __init__(self, p: ActuatorParams, dt_s: float, x0: np.ndarray | None = None,
                 duty_pct: float = 60.0, n_sub: int | None = None) -> None:
        if dt_s <= 0.0:
            raise ValueError("dt_s must be positive")
        self.p = p
        self.dt_s = float(dt_s)
        self._c = _consts(p)
        if n_sub is None:
            n_sub = max(1, int(math.ceil(self.dt_s / 2.5e-4 - 1e-9)))
        self.n_sub = n_sub
        self._h = self.dt_s / n_sub
        c = self._c
        self._e_coil = math.exp(-self._h / c.tau_coil)
        self._e_arm = math.exp(-self._h / c.tau_arm)
        self.x = np.array(x0, dtype=float) if x0 is not None else actuator_initial_state(p, duty_pct)
        if self.x.shape != (N_STATES,):
            raise ValueError(f"x0 must have {N_STATES} elements")
        self.t_s = 0.0

    def reset(self, duty_pct: float) -> None:
        """Back to the settled state at ``duty_pct``."""
        self.x = actuator_initial_state(self.p, duty_pct)

    def step(self, t_s: float, duty_pct: float) -> float:
        """Advance ``self.x`` from ``t_s`` by ``dt_s`` at constant duty; return P_c [bar]."""
        c = self._c
        h = self._h
        t2 = c.t2
        k = c.korif
        d = duty_pct if duty_pct > 0.0 else 0.0
        d = d if d < 100.0 else 100.0
        i_a, a, pm, ps, x_mm, v_mm, z_um, pe, pd = self.x.tolist()
        xs = x_mm * 1e-3
        vs = v_mm * 1e-3
        z = z_um * 1e-6
        ripple = c.ripple
        p_line = c.p_line
        kw = k * c.width
        kx = k * c.width_ex
        a_in_k = k * c.a_in
        a_ex_k = k * c.a_ex
        mass = c.mass
        zmax = c.z_max
        sigma0 = c.sigma0
        e_coil = self._e_coil
        e_arm = self._e_arm
        i_ss = c.i_full * d * 0.01
        t = t_s
        for _ in range(self.n_sub):
            # --- coil and armature
            if ripple:
                i_a = _coil_pwm_exact(i_a, t, h, d, c)
                a += h * _armature_rate(i_a, a, c.i_pull, c.i_drop, c.arm_rate)
                a = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
                f_in, f_ex = _open_fractions(a, c.ov_in, c.ov_ex)
            else:
                i_a = i_ss + (i_a - i_ss) * e_coil
                a_t = _lookup(c.tab_a_of_duty, i_a / c.i_full)
                a = a_t + (a - a_t) * e_arm
                f_in = _lookup(c.tab_in_of_a, a)
                f_ex = _lookup(c.tab_ex_of_a, a)
            t += h
            # --- modulator pressure (linearly implicit)
            s = (c.p_set - pm) / c.band
            dpl = p_line - pm
            if s <= 0.0:
                af, daf = 0.0, 0.0
            elif s >= 1.0:
                af, daf = c.a_mfeed, 0.0
            else:
                af, daf = c.a_mfeed * s, -c.a_mfeed / c.band
            if s >= 0.0:
                ar, dar = 0.0, 0.0
            elif s <= -1.0:
                ar, dar = c.a_mrel, 0.0
            else:
                ar, dar = -c.a_mrel * s, c.a_mrel / c.band
            dps_in = pm - ps
            q_sin = a_in_k * f_in * _sqrtr(dps_in, t2)
            dq_sin = a_in_k * f_in * _dsqrtr(dps_in, t2)
            f = k * (af * _sqrtr(dpl, t2) - ar * _sqrtr(pm, t2)) - c.g_cons * pm - q_sin
            fp = (k * (daf * _sqrtr(dpl, t2) - af * _dsqrtr(dpl, t2) - dar * _sqrtr(pm, t2)
                       - ar * _dsqrtr(pm, t2)) - c.g_cons - dq_sin)
            pm += h * f / (c.c_mod - h * fp)
            # --- solenoid pressure (linearly implicit)
            dps_in = pm - ps
            q_sin = a_in_k * f_in * _sqrtr(dps_in, t2)
            f = q_sin - a_ex_k * f_ex * _sqrtr(ps, t2) - c.a_sig * vs
            fp = -a_in_k * f_in * _dsqrtr(dps_in, t2) - a_ex_k * f_ex * _dsqrtr(ps, t2)
            ps += h * f / (c.c_sol - h * fp)
            # --- spool block (x, v, z) linearly implicit in spring/stop, dashpot and friction stiffness
            op = xs - c.overlap
            op = op if op > 0.0 else 0.0
            on = -xs - c.overlap
            on = on if on > 0.0 else 0.0
            xe = c.underlap - xs
            xe = xe if xe > 0.0 else 0.0
            xd = c.underlap + xs
            xd = xd if xd > 0.0 else 0.0
            f_flow = c.k_ff * (c.width * (on * abs(p_line - pd) - op * abs(p_line - pe))
                               + c.width_ex * (xe * abs(pe) - xd * abs(pd)))
            f_const = c.a_sig * ps * 1e5 - c.f0 - c.a_fb * (pe - pd) * 1e5 + f_flow
            k_eff = c.k_spring
            if xs > c.stroke:
                k_eff += c.k_stop
                f_const += c.k_stop * c.stroke
            elif xs < -c.stroke:
                k_eff += c.k_stop
                f_const -= c.k_stop * c.stroke
            if xs > c.x_spring2:
                k_eff += c.k_spring2
                f_const += c.k_spring2 * c.x_spring2
            alpha = 1.0 / (1.0 + h * abs(vs) / zmax)
            hm = h / mass
            vs = ((vs + hm * (f_const - k_eff * xs - sigma0 * alpha * z))
                  / (1.0 + hm * (c.c_dash + h * k_eff + h * sigma0 * alpha)))
            xs += h * vs
            z = alpha * (z + h * vs)
            if z > zmax:
                z = zmax
            elif z < -zmax:
                z = -zmax
            # --- chamber pressures (linearly implicit, Gauss-Seidel)
            op = xs - c.overlap
            op = op if op > 0.0 else 0.0
            on = -xs - c.overlap
            on = on if on > 0.0 else 0.0
            xe = c.underlap - xs
            xe = xe if xe > 0.0 else 0.0
            xd = c.underlap + xs
            xd = xd if xd > 0.0 else 0.0
            de = p_line - pe
            f = kw * op * _sqrtr(de, t2) - kx * xe * _sqrtr(pe, t2) - c.g_conv * (pe - pd) - c.g_eng * pe
            fp = -kw * op * _dsqrtr(de, t2) - kx * xe * _dsqrtr(pe, t2) - c.g_conv - c.g_eng
            pe += h * f / (c.c_eng - h * fp)
            dd = p_line - pd
            f = kw * on * _sqrtr(dd, t2) - kx * xd * _sqrtr(pd, t2) + c.g_conv * (pe - pd) - c.g_dis * pd
            fp = -kw * on * _dsqrtr(dd, t2) - kx * xd * _dsqrtr(pd, t2) - c.g_conv - c.g_dis
            pd += h * f / (c.c_dis - h * fp)
        self.x[:] = (i_a, a, pm, ps, xs * 1e3, vs * 1e3, z * 1e6, pe, pd)
        self.t_s = t_s + self.dt_s
        return pe - pd


def _coil_pwm_exact(i_a: float, t0: float, h: float, duty_pct: float, c: _Consts) -> float:
    """Coil current after [t0, t0+h] under the on/off PWM, exact across switching instants."""
    period = 1.0 / c.carrier_hz
    on_s = duty_pct * 0.01 * period
    tau = c.tau_coil
    t = t0
    t_end = t0 + h
    while t < t_end - 1e-15:
        ph = t - math.floor(t / period) * period
        if ph < on_s:
            seg = min(on_s - ph, t_end - t)
            target = c.i_full
        else:
            seg = min(period - ph, t_end - t)
            target = 0.0
        if seg <= 0.0:
            seg = min(1e-12, t_end - t)
        i_a = target + (i_a - target) * math.exp(-seg / tau)
        t += seg
    return i_a


# ----------------------------------------------------------------------------------------------
# settled state


def _guess_state(p: ActuatorParams, duty_pct: float) -> np.ndarray:
    c = _consts(p)
    d = min(max(duty_pct, 0.0), 100.0)
    i_a = c.i_full * d * 0.01
    a = _lookup(c.tab_a_of_duty, d * 0.01)
    pm = c.p_set - 0.1
    f_in = _lookup(c.tab_in_of_a, a)
    f_ex = _lookup(c.tab_ex_of_a, a)
    num = (c.a_in * f_in) ** 2
    den = num + (c.a_ex * f_ex) ** 2
    ps = pm * num / den if den > 0.0 else 0.0
    return np.array([i_a, a, pm, ps, 0.0, 0.0, 0.0, 0.0, 0.0])


@functools.lru_cache(maxsize=64)
def _settled(p: ActuatorParams, duty_pct: float) -> tuple[float, ...]:
    st = ActuatorStepper(p, 1e-3, x0=_guess_state(p, max(duty_pct - 3.0, 0.0)))
    t = 0.0
    for _ in range(1000):  # approach from below: the friction state sits on the rising branch
        st.step(t, max(duty_pct - 3.0, 0.0))
        t += 1e-3
    for _ in range(3000):
        st.step(t, duty_pct)
        t += 1e-3
    return tuple(st.x.tolist())


def actuator_initial_state(p: ActuatorParams, duty_pct: float) -> np.ndarray:
    """A settled state at ``duty_pct`` (approached from 3 % below, 3 s of simulated time), a new array."""
    return np.array(_settled(p, float(duty_pct)))
