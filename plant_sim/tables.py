"""1-D lookup tables: linear interpolation, held constant outside the grid.

A plain-Python scalar version: for one value in the 1 kHz plant step it is several times cheaper than
``numpy.interp`` (which pays array conversion per call).
"""
from __future__ import annotations


def interp_clamped(xs: tuple[float, ...], ys: tuple[float, ...], x: float) -> float:
    """y(x) by linear interpolation on ascending ``xs``; ``ys[0]`` below, ``ys[-1]`` above the grid."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = 1
    while xs[i] < x:
        i += 1
    f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
    return ys[i - 1] + f * (ys[i] - ys[i - 1])
