"""1-D table lookups for the plant kernels: linear interpolation, held constant outside the grid.

Scalar loops over float arrays (numba-compiled; as plain Python under ``NUMBA_DISABLE_JIT=1``).
"""
from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def interp_clamped(xs, ys, x):
    """y(x) by linear interpolation on ascending ``xs``; ``ys[0]`` below, ``ys[-1]`` above the grid."""
    if x <= xs[0]:
        return ys[0]
    n = len(xs) - 1
    if x >= xs[n]:
        return ys[n]
    i = 1
    while xs[i] < x:
        i += 1
    f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
    return ys[i - 1] + f * (ys[i] - ys[i - 1])


@njit(cache=True, error_model="numpy")
def table_lookup(table, u):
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
