"""Bench measurements of the truth actuator (``plant_sim.actuator``), the way a test engineer would.

A study of the plant, not part of it: the plant process never loads this (nor scipy).

Everything runs on simulated time through :class:`~plant_sim.actuator_stepper.ActuatorStepper` at the
plant step (1 ms), so the numbers are those of the model the plant actually integrates.  Pure functions:
no CLI, no files except the PNG of :func:`plot_characterisation`.

Methods (also in each docstring):

* steady-state map: duty levels approached by slow ramps (no overshoot, so each point sits on the rising
  or the falling branch), each settled; the value is the mean of the last 100 ms (averages the PWM
  ripple when it is switched on);
* hysteresis: a slow triangle sweep; the width is the duty gap between the rising and the falling branch
  at the same pressure, averaged over pressure levels 0.1 .. 0.5 bar;
* natural frequency and damping: least-squares fit of the unit-step response of
  ``w^2 / (s^2 + 2 zeta w s + w^2)`` to the normalised step response (no dead time: the pilot-stage lags
  of a few ms are absorbed in the fit, as an identified 2nd-order model would absorb them); the
  estimate from overshoot and peak time is reported beside it by :func:`characterise`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares

from plant_sim.actuator import (
    IDX_DISENGAGE,
    IDX_ENGAGE,
    IDX_SOLENOID,
    ActuatorParams,
)
from plant_sim.actuator_stepper import ActuatorStepper, actuator_initial_state

__all__ = [
    "characterise",
    "fit_second_order",
    "hysteresis_sweep",
    "hysteresis_width_pct",
    "overshoot_estimate",
    "plot_characterisation",
    "slope_breaks_pct",
    "step_response",
    "steady_state_map",
    "zero_pressure_duty_pct",
]

_DT_S = 1e-3


def _ramp_hold(st: ActuatorStepper, t_s: float, d_from: float, d_to: float, n_ramp: int, n_hold: int,
               n_avg: int) -> tuple[float, float, float]:
    """Ramp the duty linearly over n_ramp steps, hold n_hold steps; return (t_end, mean P_c and mean
    solenoid pressure over the last n_avg steps)."""
    for k in range(1, n_ramp + 1):
        st.step(t_s, d_from + (d_to - d_from) * k / n_ramp)
        t_s += st.dt_s
    acc = 0.0
    acc_s = 0.0
    start_avg = n_hold - n_avg
    for k in range(n_hold):
        pc = st.step(t_s, d_to)
        t_s += st.dt_s
        if k >= start_avg:
            acc += pc
            acc_s += st.x[IDX_SOLENOID]
    return t_s, acc / n_avg, acc_s / n_avg


def steady_state_map(p: ActuatorParams, duties_pct: Sequence[float] | np.ndarray, settle_s: float = 0.5,
                     from_above: bool = False, return_solenoid: bool = False):
    """Steady-state P_c [bar] at each duty [%], every point approached from below (``from_above``: above).

    The duties are visited in ascending order (descending with ``from_above``), starting from the
    settled state 3 % beyond the first one.  Each point is reached by a linear duty ramp over the first
    half of ``settle_s`` (a ramp, not a jump: a step would overshoot and reverse the spool friction, so
    the point would not sit on the rising / falling branch) and held for the second half; the value is
    the mean of the last 100 ms.  Returned in the order of ``duties_pct``; with ``return_solenoid`` the
    solenoid pressure [bar] comes as a second array.
    """
    duties = np.asarray(duties_pct, dtype=float)
    order = np.argsort(-duties if from_above else duties, kind="stable")
    first = float(duties[order[0]])
    d_prev = min(first + 3.0, 100.0) if from_above else max(first - 3.0, 0.0)
    st = ActuatorStepper(p, _DT_S, x0=actuator_initial_state(p, d_prev))
    n = max(int(round(settle_s / _DT_S)), 2)
    n_ramp = n // 2
    n_hold = n - n_ramp
    n_avg = min(100, n_hold)
    out = np.empty(len(duties))
    out_s = np.empty(len(duties))
    t = 0.0
    for k in order:
        d = float(duties[k])
        t, out[k], out_s[k] = _ramp_hold(st, t, d_prev, d, n_ramp, n_hold, n_avg)
        d_prev = d
    return (out, out_s) if return_solenoid else out


def hysteresis_sweep(p: ActuatorParams, lo_pct: float, hi_pct: float, rate_pct_per_s: float,
                     decimate: int = 10):
    """Slow triangle sweep lo -> hi -> lo at ``rate_pct_per_s`` (%/s), settled at ``lo_pct`` first.

    Returns ``(duty_up, p_up, duty_down, p_down)`` (numpy arrays, every ``decimate`` steps): the rising
    and the falling branch, duty in %, P_c in bar.
    """
    if hi_pct <= lo_pct or rate_pct_per_s <= 0.0:
        raise ValueError("need lo_pct < hi_pct and a positive rate")
    st = ActuatorStepper(p, _DT_S, x0=actuator_initial_state(p, lo_pct))
    n = int(round((hi_pct - lo_pct) / rate_pct_per_s / _DT_S))
    du, pu, dd, pdn = [], [], [], []
    t = 0.0
    for k in range(n + 1):
        d = lo_pct + (hi_pct - lo_pct) * k / n
        pc = st.step(t, d)
        t += _DT_S
        if k % decimate == 0:
            du.append(d)
            pu.append(pc)
    for k in range(n + 1):
        d = hi_pct - (hi_pct - lo_pct) * k / n
        pc = st.step(t, d)
        t += _DT_S
        if k % decimate == 0:
            dd.append(d)
            pdn.append(pc)
    return np.array(du), np.array(pu), np.array(dd), np.array(pdn)


def _first_crossing(duty: np.ndarray, pres: np.ndarray, level: float, rising: bool) -> float:
    """Duty where the branch first crosses ``level`` (upwards if ``rising``), linear interpolation."""
    s = pres - level if rising else level - pres
    idx = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    if len(idx) == 0:
        return math.nan
    k = int(idx[0])
    f = -s[k] / (s[k + 1] - s[k])
    return float(duty[k] + f * (duty[k + 1] - duty[k]))


def hysteresis_width_pct(duty_up, p_up, duty_down, p_down,
                         levels_bar: Sequence[float] | np.ndarray | None = None) -> float:
    """Mean duty gap [%] between rising and falling branch at the same pressure.

    For each level (default 0.1, 0.15, ... 0.5 bar) the rising branch's first upward crossing and the
    falling branch's first downward crossing are found by linear interpolation; the width is the mean
    of ``duty_up - duty_down`` over the levels both branches cross.
    """
    if levels_bar is None:
        levels_bar = np.linspace(0.1, 0.5, 9)
    gaps = []
    for lev in levels_bar:
        du = _first_crossing(np.asarray(duty_up), np.asarray(p_up), lev, rising=True)
        dd = _first_crossing(np.asarray(duty_down), np.asarray(p_down), lev, rising=False)
        if not (math.isnan(du) or math.isnan(dd)):
            gaps.append(du - dd)
    return float(np.mean(gaps)) if gaps else math.nan


def step_response(p: ActuatorParams, duty_from_pct: float, duty_to_pct: float, duration_s: float,
                  dt_s: float = _DT_S):
    """P_c [bar] after a duty step at t = 0 from the settled state at ``duty_from_pct``.

    Returns ``(t, p)``: t from 0 (the state before the step) to ``duration_s`` in steps of ``dt_s``.
    """
    x0 = actuator_initial_state(p, duty_from_pct)
    st = ActuatorStepper(p, dt_s, x0=x0)
    n = int(round(duration_s / dt_s))
    t = np.arange(n + 1) * dt_s
    out = np.empty(n + 1)
    out[0] = float(x0[IDX_ENGAGE] - x0[IDX_DISENGAGE])
    for k in range(n):
        out[k + 1] = st.step(t[k], duty_to_pct)
    return t, out


def _normalise(t, p):
    t = np.asarray(t, dtype=float)
    p = np.asarray(p, dtype=float)
    n_tail = max(len(p) // 10, 1)
    final = float(np.mean(p[-n_tail:]))
    span = final - float(p[0])
    if abs(span) < 1e-9:
        raise ValueError("no step in the response")
    return t - t[0], (p - p[0]) / span


def _step2(t, wn, zeta):
    """Unit-step response of wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    if zeta < 1.0 - 1e-6:
        wd = wn * math.sqrt(1.0 - zeta * zeta)
        return 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    if zeta > 1.0 + 1e-6:
        r = math.sqrt(zeta * zeta - 1.0)
        s1, s2 = -wn * (zeta - r), -wn * (zeta + r)
        return 1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)
    return 1.0 - np.exp(-wn * t) * (1.0 + wn * t)


def fit_second_order(t, p) -> tuple[float, float]:
    """(natural frequency [Hz], damping ratio) of a 2nd-order fit to a step response.

    Method: normalise the response to 0 at t[0] and 1 at its final value (mean of the last 10 %), then
    least-squares fit (``scipy.optimize.least_squares``) the unit-step response of
    ``w^2 / (s^2 + 2 zeta w s + w^2)`` over (w, zeta), started from the overshoot / peak-time estimate.
    """
    tt, y = _normalise(t, p)
    f0, z0 = overshoot_estimate(t, p)
    if not math.isfinite(f0):
        f0, z0 = 5.0, 0.9
    res = least_squares(lambda q: _step2(tt, q[0], q[1]) - y, x0=[2 * math.pi * f0, min(max(z0, 0.05), 2.0)],
                        bounds=([0.1, 0.01], [1000.0, 5.0]))
    wn, zeta = res.x
    return float(wn / (2 * math.pi)), float(zeta)


def overshoot_estimate(t, p) -> tuple[float, float]:
    """(natural frequency [Hz], damping ratio) from overshoot and peak time of the normalised step.

    zeta = -ln(OS) / sqrt(pi^2 + ln(OS)^2), w_n = pi / (t_peak sqrt(1 - zeta^2)); NaN if no overshoot.
    """
    tt, y = _normalise(t, p)
    k = int(np.argmax(y))
    os_ = float(y[k]) - 1.0
    if os_ <= 1e-4 or k == len(y) - 1:
        return math.nan, math.nan
    lo = math.log(os_)
    zeta = -lo / math.sqrt(math.pi ** 2 + lo * lo)
    wn = math.pi / (tt[k] * math.sqrt(1.0 - zeta * zeta))
    return wn / (2 * math.pi), zeta


def zero_pressure_duty_pct(duty_pct, p_up, p_down, band_bar: float = 0.05) -> float:
    """Duty [%] of 0 bar on the mean of the rising and falling maps: the midpoint of the duties where the
    mean map crosses -band_bar and +band_bar (the overlap dead band makes 0 bar itself a plateau)."""
    d = np.asarray(duty_pct, dtype=float)
    m = 0.5 * (np.asarray(p_up, dtype=float) + np.asarray(p_down, dtype=float))
    lo = _first_crossing(d, m, -band_bar, rising=True)
    hi = _first_crossing(d, m, band_bar, rising=True)
    return 0.5 * (lo + hi)


def slope_breaks_pct(duty_pct, pressure_bar, lo_pct: float = 61.0, hi_pct: float = 97.0, n: int = 3,
                     min_sep_pct: float = 5.0) -> list[float]:
    """Duties [%] of the ``n`` largest slope changes of a map inside [lo, hi] (1 % grid expected).

    The slope change at duty d is ``|slope(d..d+2) - slope(d-2..d)|`` (two-point slopes over 2 % either
    side, so a single jump shows as one break); peaks closer than ``min_sep_pct`` are merged.  On the
    nominal map the three are: the exit from the overlap dead band (~65 %), the inner spring (~75 %)
    and the latching solenoid (~90 %).
    """
    d = np.asarray(duty_pct, dtype=float)
    y = np.asarray(pressure_bar, dtype=float)
    step = float(np.median(np.diff(d)))
    w = max(int(round(2.0 / step)), 1)
    score = np.full(len(d), -1.0)
    for k in range(w, len(d) - w):
        if lo_pct <= d[k] <= hi_pct:
            s_right = (y[k + w] - y[k]) / (d[k + w] - d[k])
            s_left = (y[k] - y[k - w]) / (d[k] - d[k - w])
            score[k] = abs(s_right - s_left)
    found: list[float] = []
    for k in np.argsort(-score):
        if score[k] < 0.0 or len(found) >= n:
            break
        if all(abs(d[k] - f) >= min_sep_pct for f in found):
            found.append(float(d[k]))
    return sorted(found)


def characterise(p: ActuatorParams, settle_s: float = 0.5, step_from_pct: float = 65.0,
                 step_to_pct: float = 72.0) -> dict:
    """Measure the actuator: maps, zero-pressure duty, hysteresis, step response, ripple-free max pressure.

    Keys: ``zero_pressure_duty_pct, hysteresis_width_pct, natural_frequency_hz, damping_ratio,
    max_pressure_bar, map_duty_pct, map_pressure_up_bar, map_pressure_down_bar`` plus
    ``slope_break_duties_pct, solenoid_pressure_min_bar, solenoid_pressure_max_bar, map_solenoid_up_bar,
    overshoot_natural_frequency_hz, overshoot_damping_ratio, step_duty_pct, step_t_s, step_pressure_bar,
    hysteresis_sweep`` (the sweep as lists), all plain floats / lists (JSON ready).
    """
    duties = np.arange(0.0, 101.0, 1.0)
    up, ps_up = steady_state_map(p, duties, settle_s=settle_s, return_solenoid=True)
    down = steady_state_map(p, duties, settle_s=settle_s, from_above=True)
    du, pu, dd, pdn = hysteresis_sweep(p, 54.0, 70.0, 1.0)
    width = hysteresis_width_pct(du, pu, dd, pdn)
    t, y = step_response(p, step_from_pct, step_to_pct, 1.5)
    fn, zeta = fit_second_order(t, y)
    fo, zo = overshoot_estimate(t, y)
    keep = slice(None, None, 5)
    return {
        "zero_pressure_duty_pct": zero_pressure_duty_pct(duties, up, down),
        "hysteresis_width_pct": width,
        "natural_frequency_hz": fn,
        "damping_ratio": zeta,
        "max_pressure_bar": float(np.max(up)),
        "map_duty_pct": duties.tolist(),
        "map_pressure_up_bar": up.tolist(),
        "map_pressure_down_bar": down.tolist(),
        "map_solenoid_up_bar": ps_up.tolist(),
        "slope_break_duties_pct": slope_breaks_pct(duties, up),
        "solenoid_pressure_min_bar": float(np.min(ps_up)),
        "solenoid_pressure_max_bar": float(np.max(ps_up)),
        "overshoot_natural_frequency_hz": fo,
        "overshoot_damping_ratio": zo,
        "step_duty_pct": [step_from_pct, step_to_pct],
        "step_t_s": t[keep].tolist(),
        "step_pressure_bar": y[keep].tolist(),
        "hysteresis_sweep": {"duty_up_pct": du.tolist(), "p_up_bar": pu.tolist(),
                             "duty_down_pct": dd.tolist(), "p_down_bar": pdn.tolist()},
    }


def plot_characterisation(result: dict, path_png: str) -> None:
    """PNG with the up/down steady-state map (and the hysteresis sweep) and the step response."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    d = result["map_duty_pct"]
    ax1.plot(d, result["map_pressure_up_bar"], ".-", ms=3, label="map, rising")
    ax1.plot(d, result["map_pressure_down_bar"], ".-", ms=3, label="map, falling")
    hs = result.get("hysteresis_sweep")
    if hs:
        ax1.plot(hs["duty_up_pct"], hs["p_up_bar"], "-", lw=0.8, label="slow sweep up")
        ax1.plot(hs["duty_down_pct"], hs["p_down_bar"], "-", lw=0.8, label="slow sweep down")
    for b in result.get("slope_break_duties_pct", []):
        ax1.axvline(b, color="0.7", lw=0.8, ls="--")
    ax1.axhline(0.0, color="0.5", lw=0.5)
    ax1.set_xlabel("duty [%]")
    ax1.set_ylabel("P_c = P_engage - P_disengage [bar]")
    ax1.set_title(f"zero at {result['zero_pressure_duty_pct']:.1f} %, "
                  f"hysteresis {result['hysteresis_width_pct']:.2f} %")
    ax1.legend(fontsize=8)
    ax1.grid(True, lw=0.3)
    ax2.plot(result["step_t_s"], result["step_pressure_bar"])
    a, b = result["step_duty_pct"]
    ax2.set_title(f"step {a:g} -> {b:g} %: f_n {result['natural_frequency_hz']:.2f} Hz, "
                  f"zeta {result['damping_ratio']:.2f}")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("P_c [bar]")
    ax2.grid(True, lw=0.3)
    fig.tight_layout()
    fig.savefig(path_png, dpi=110)
    plt.close(fig)
