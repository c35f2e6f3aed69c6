"""What a model does with a duty sequence: one-step prediction, free-run simulation, frequency response,
static gain and steady-state prediction (bar; duty in %). Module conventions: :mod:`.structures`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.signal

from tcu_design.identification.structures import DiscreteModel


def _start(model: DiscreteModel) -> int:
    return max(len(model.a), len(model.b)) - 1


def one_step_prediction(model: DiscreteModel, duty_pct: Any, pressure_bar: Any) -> np.ndarray:
    """One-step-ahead prediction ``P^(k) = B(q) v(k) + (1 - A(q)) P(k)`` from measured past data, bar.

    The first ``max(na, nb)`` entries (no full past) are NaN.
    """
    u = np.asarray(duty_pct, dtype=float)
    y = np.asarray(pressure_bar, dtype=float)
    v = model.input_signal(u)
    pred = scipy.signal.lfilter(model.b, [1.0], v) + y - scipy.signal.lfilter(model.a, [1.0], y)
    pred[: _start(model)] = np.nan
    return pred


def prediction_mse(model: DiscreteModel, duty_pct: Any, pressure_bar: Any) -> float:
    """Mean square one-step prediction residual, bar^2 (the paper's 0.2376 / 0.1308 figure)."""
    y = np.asarray(pressure_bar, dtype=float)
    n0 = _start(model)
    return float(np.mean((y[n0:] - one_step_prediction(model, duty_pct, y)[n0:]) ** 2))


def simulate(model: DiscreteModel, duty_pct: Any, pressure_bar: Any = None) -> np.ndarray:
    """Free-run (open-loop) simulation in bar: the model fed with duty only.

    With ``pressure_bar`` given, the first ``max(na, nb)`` samples are the measured ones and set the
    initial conditions; without it the model starts at rest (``v = 0``, ``P = 0``: 0 bar at ``u_off``).
    """
    u = np.asarray(duty_pct, dtype=float)
    v = model.input_signal(u)
    if pressure_bar is None:
        return scipy.signal.lfilter(model.b, model.a, v)
    y = np.asarray(pressure_bar, dtype=float)
    n0 = _start(model)
    out = np.empty_like(v)
    out[:n0] = y[:n0]
    if n0 == 0:
        return scipy.signal.lfilter(model.b, model.a, v)
    zi = scipy.signal.lfiltic(model.b, model.a, y[n0 - 1 :: -1], v[n0 - 1 :: -1])
    out[n0:], _ = scipy.signal.lfilter(model.b, model.a, v[n0:], zi=zi)
    return out


def simulation_mse(model: DiscreteModel, duty_pct: Any, pressure_bar: Any) -> float:
    """Mean square free-run simulation error in bar^2 (measured initial conditions, see :func:`simulate`)."""
    y = np.asarray(pressure_bar, dtype=float)
    n0 = _start(model)
    with np.errstate(over="ignore", invalid="ignore"):
        err = float(np.mean((y[n0:] - simulate(model, duty_pct, y)[n0:]) ** 2))
    return err if math.isfinite(err) else math.inf


def frequency_response(model: DiscreteModel, freqs_hz: Any) -> np.ndarray:
    """``B(e^{-jwT}) / A(e^{-jwT})`` of the linear part, bar per % of ``v``, at ``freqs_hz``."""
    w = np.exp(-2j * math.pi * np.asarray(freqs_hz, dtype=float) * model.dt_s)
    return np.polyval(np.asarray(model.b)[::-1], w) / np.polyval(np.asarray(model.a)[::-1], w)


def max_relative_response_error(
    full: DiscreteModel, reduced: DiscreteModel, f_max_hz: float, n_points: int = 400
) -> float:
    """``max |G_r(f) - G(f)| / max |G(f)|`` over ``0 <= f <= f_max_hz``."""
    f = np.linspace(0.0, f_max_hz, n_points)
    g = frequency_response(full, f)
    gr = frequency_response(reduced, f)
    return float(np.max(np.abs(gr - g)) / np.max(np.abs(g)))


def static_gain(model: DiscreteModel) -> float:
    """``B(1) / A(1)``: steady-state bar per % of ``v``."""
    return float(np.sum(model.b) / np.sum(model.a))


def static_prediction(model: DiscreteModel, duty_pct: Any) -> np.ndarray:
    """Steady-state pressure in bar the model predicts for each constant duty in % (the centre of a play
    operator's band: each duty held on its own, not a sequence)."""
    u = np.asarray(duty_pct, dtype=float)
    static_input = getattr(model, "static_input", None)
    return static_gain(model) * (static_input(u) if static_input is not None else model.input_signal(u))
