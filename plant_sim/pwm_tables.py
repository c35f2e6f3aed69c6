"""PWM-period averages of the switching solenoid valve: the tables of the averaged actuator model.

``build_pwm_tables`` simulates the switching coil, armature and solenoid chamber over carrier periods
(about 0.4 s of numpy work per parameter set); ``pwm_tables`` returns them from the on-disk cache
(``plant_sim.table_cache``) when it holds them for the same inputs and this module's source, else builds
and stores them. Tables as float arrays: mean stroke versus duty (401 points, uniform 0..1 of duty),
effective inlet / exhaust opening versus mean stroke (401, uniform 0..1), and the switching model's mean
solenoid pressure [bar] at 201 duties (0..100 %).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from . import table_cache

__all__ = ["PWM_TABLE_NAMES", "build_pwm_tables", "pwm_tables"]

PWM_TABLE_NAMES = ("a_of_duty", "in_of_a", "ex_of_a", "ps_switching")
_TABLE_LENGTHS = (401, 401, 401, 201)
FORMAT_VERSION = 1  # raise when the meaning of the stored arrays changes (the source is hashed too)


@functools.lru_cache(maxsize=16)
def pwm_tables(carrier_hz, v_supply, r_ohm, l_h, i_pull, i_drop, travel_s, ov_in, ov_ex,
               k_in, k_ex, c_sol, p_mod_bar, t2) -> tuple[np.ndarray, ...]:
    """``build_pwm_tables`` of these arguments, from the disk cache where it has them (read-only arrays)."""
    args = (carrier_hz, v_supply, r_ohm, l_h, i_pull, i_drop, travel_s, ov_in, ov_ex, k_in, k_ex, c_sol,
            p_mod_bar, t2)
    key = table_cache.key("pwm_tables", FORMAT_VERSION, __file__, args)
    tables = table_cache.load("pwm_tables", key, PWM_TABLE_NAMES, _TABLE_LENGTHS)
    if tables is None:
        tables = build_pwm_tables(*args)
        table_cache.store("pwm_tables", key, dict(zip(PWM_TABLE_NAMES, tables)))
    for table in tables:
        table.flags.writeable = False
    return tables


def build_pwm_tables(carrier_hz, v_supply, r_ohm, l_h, i_pull, i_drop, travel_s, ov_in, ov_ex,
                     k_in, k_ex, c_sol, p_mod_bar, t2):
    """Averaged solenoid valve: period means versus duty from the switching model.

    Simulates, for 201 duties at once, the coil (exact per sample), the rate-limited latching armature
    and the solenoid chamber (supply held at ``p_mod_bar``, spool still) over 8 carrier periods and
    averages the last one.  Returns float arrays: mean stroke versus duty (uniform 0..1), the effective
    inlet / exhaust opening fractions versus mean stroke (uniform 0..1), and the switching model's mean
    solenoid pressure at the 201 duties.  "Effective" means: with the
    chamber at its mean pressure, the orifices at these openings pass the true period-mean flows, so the
    averaged model has the switching model's mean solenoid pressure and through-flow (the pressure
    swings strongly within a 50 Hz period, so plain mean openings would be biased).
    """
    duty = np.linspace(0.0, 100.0, 201)
    period = 1.0 / carrier_hz
    n = 1000
    dt = period / n
    tau = l_h / r_ohm
    i_full = v_supply / r_ohm
    e1 = math.exp(-dt / tau)
    on_s = duty / 100.0 * period
    i = np.zeros_like(duty)
    a = np.zeros_like(duty)
    ps = np.zeros_like(duty)
    acc = {key: np.zeros_like(duty) for key in ("a", "in", "ex", "ps", "qin", "qex")}
    rate = dt / travel_s
    n_periods = 8

    def sq(x):
        return x / np.sqrt(np.sqrt(x * x + t2))

    def dsq(x):
        r = x * x + t2
        return (1.0 - 0.5 * x * x / r) / np.sqrt(np.sqrt(r))

    for k in range(n_periods * n):
        t0 = (k % n) * dt
        frac = np.clip((on_s - t0) / dt, 0.0, 1.0)  # switched on for the first `frac` of the sample
        i = i * e1 + i_full * (1.0 - np.exp(-frac * dt / tau)) * np.exp(-(1.0 - frac) * dt / tau)
        up = i > i_pull + (i_drop - i_pull) * a
        a = np.clip(a + np.where(up, rate, -rate), 0.0, 1.0)
        f_in = np.clip((a - ov_in) / (1.0 - ov_in), 0.0, 1.0)
        f_ex = np.clip((1.0 - ov_ex - a) / (1.0 - ov_ex), 0.0, 1.0)
        q_in = k_in * f_in * sq(p_mod_bar - ps)
        q_ex = k_ex * f_ex * sq(ps)
        fp = -k_in * f_in * dsq(p_mod_bar - ps) - k_ex * f_ex * dsq(ps)
        ps = ps + dt * (q_in - q_ex) / (c_sol - dt * fp)
        if k >= (n_periods - 1) * n:
            acc["a"] += a
            acc["in"] += f_in
            acc["ex"] += f_ex
            acc["ps"] += ps
            acc["qin"] += q_in
            acc["qex"] += q_ex
    m = {key: v / n for key, v in acc.items()}
    # effective openings: orifice law at the mean pressure reproduces the mean flows
    s_in = k_in * sq(p_mod_bar - m["ps"])
    s_ex = k_ex * sq(m["ps"])
    q = 0.5 * (m["qin"] + m["qex"])  # equal at the periodic steady state
    eff_in = np.where(s_in > 1e-9 * k_in, q / np.maximum(s_in, 1e-30), m["in"])
    eff_ex = np.where(s_ex > 1e-9 * k_ex, q / np.maximum(s_ex, 1e-30), m["ex"])
    eff_in = np.where(m["in"] < 1e-6, 0.0, np.where(m["ex"] < 1e-6, 1.0, eff_in))
    eff_ex = np.where(m["ex"] < 1e-6, 0.0, np.where(m["in"] < 1e-6, 1.0, eff_ex))
    # on a uniform grid of the mean stroke (monotone in duty)
    a_grid = np.linspace(0.0, 1.0, 401)
    xa, keep = np.unique(m["a"], return_index=True)
    if len(xa) < 2:
        raise ValueError("PWM solenoid never switches: check currents, travel and carrier")
    in_of_a = np.interp(a_grid, xa, eff_in[keep])
    ex_of_a = np.interp(a_grid, xa, eff_ex[keep])
    a_of_duty = np.interp(np.linspace(0.0, 100.0, 401), duty, m["a"])
    return (a_of_duty, in_of_a, ex_of_a, m["ps"])

