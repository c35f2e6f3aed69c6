"""A bank of identified actuator models run open loop on the TCU's duty, blended by two weights.

Point ``k`` (row ``k`` of every array): play half-width and clip range ``limits[k] = (lo, hi, u_off, h)`` (%),
Hammerstein gain ``poly[k]`` (highest power first, leading zeros pad shorter ones: Horner gives the same
bits), monic IIR ``a[k]``, ``b[k]`` (``a0`` divided out, zero-padded past ``order[k]``) in transposed direct form
II with state ``state[k, :order[k]]``, the play operator's output ``play[k]`` (%). The blend is the schedule's
rule (``oil_temperature_schedule``): point ``i`` alone where ``w == 0``, else ``(1 - w)`` of it plus ``w`` of point
``i + 1``; the blended input is each point's input ``v`` times ``gain_ratio[k]`` (1 for a single model).
"""
from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def model_input(poly, limits, k, duty_pct):
    """The linear part's input v (%) of point ``k`` for a (played) duty: phi(clipped duty) (duty - u_off)."""
    lo = limits[k, 0]
    hi = limits[k, 1]
    uc = lo if duty_pct < lo else (hi if duty_pct > hi else duty_pct)
    acc = 0.0
    for j in range(poly.shape[1]):
        acc = acc * uc + poly[k, j]
    return acc * (duty_pct - limits[k, 2])


@njit(cache=True, error_model="numpy")
def blend(values, gain_ratio, i, w, scaled):
    """The schedule's blend of ``values`` (times ``gain_ratio`` where ``scaled``)."""
    if scaled:
        if w == 0.0:
            return values[i] * gain_ratio[i]
        return (1.0 - w) * (values[i] * gain_ratio[i]) + w * (values[i + 1] * gain_ratio[i + 1])
    if w == 0.0:
        return values[i]
    return (1.0 - w) * values[i] + w * values[i + 1]


@njit(cache=True, error_model="numpy")
def static_gain(a, b, k):
    """Point ``k``'s DC gain sum(b) / sum(a) (bar per % of v), summed left to right."""
    sb = 0.0
    sa = 0.0
    for j in range(a.shape[1]):
        sb += b[k, j]
        sa += a[k, j]
    return sb / sa


@njit(cache=True, error_model="numpy")
def bank_reset(a, b, order, poly, limits, state, play, v_out, gain_ratio, i, w, pressure_bar, own_static, duty_pct):
    """Every point as if ``duty_pct`` had been applied forever with output ``pressure_bar`` (``own_static``: each
    point's own static pressure instead); the play at ``duty_pct``. Returns the blended input v (%)."""
    for k in range(a.shape[0]):
        play[k] = duty_pct
        v = model_input(poly, limits, k, duty_pct)
        v_out[k] = v
        y = static_gain(a, b, k) * v if own_static else pressure_bar
        acc = 0.0
        for j in range(order[k], 0, -1):
            acc += b[k, j] * v - a[k, j] * y
            state[k, j - 1] = acc
    return blend(v_out, gain_ratio, i, w, True)


@njit(cache=True, error_model="numpy")
def bank_step(a, b, order, poly, limits, state, play, y_out, v_out, gain_ratio, i, w, duty_pct):
    """Advance every point one sample with this cycle's duty (%); returns (blended pressure bar, blended v %)."""
    for k in range(a.shape[0]):
        h = limits[k, 3]
        z = play[k]
        if z < duty_pct - h:
            z = duty_pct - h
        elif z > duty_pct + h:
            z = duty_pct + h
        play[k] = z
        x = model_input(poly, limits, k, z)
        v_out[k] = x
        n = order[k]
        if n == 0:
            y_out[k] = b[k, 0] * x
            continue
        y = b[k, 0] * x + state[k, 0]
        for j in range(1, n):
            state[k, j - 1] = state[k, j] + b[k, j] * x - a[k, j] * y
        state[k, n - 1] = b[k, n] * x - a[k, n] * y
        y_out[k] = y
    return blend(y_out, gain_ratio, i, w, False), blend(v_out, gain_ratio, i, w, True)
