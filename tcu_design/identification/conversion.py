"""Discrete <-> continuous: the bilinear (Tustin) transform both ways, and the split of a 2nd-order
``G(s)`` into a strictly proper part and a feed-through (the form the observer design takes)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tcu_design.identification.structures import DiscreteModel


def _pad(p: ArrayLike, n: int) -> np.ndarray:
    """Descending-power polynomial left-padded with zeros to degree ``n``."""
    pv = np.atleast_1d(np.asarray(p, dtype=float))
    pv = np.trim_zeros(pv, "f") if np.any(pv) else np.zeros(1)
    if pv.size > n + 1:
        raise ValueError("numerator degree exceeds denominator degree")
    return np.concatenate([np.zeros(n + 1 - pv.size), pv])


def _bilinear_substitute(coef: np.ndarray, up: np.ndarray, down: np.ndarray) -> np.ndarray:
    """``sum_k coef_k X^(n-k)`` with ``X = up/down``, multiplied through by ``down^n`` (highest first)."""
    n = coef.size - 1
    out = np.zeros(n + 1)
    for k, ck in enumerate(coef):
        term = np.array([ck])
        for _ in range(n - k):
            term = np.polymul(term, up)
        for _ in range(k):
            term = np.polymul(term, down)
        out = np.polyadd(out, term)
    out = np.asarray(out, dtype=float)
    return np.concatenate([np.zeros(n + 1 - out.size), out])


def tustin_d2c(num_z: ArrayLike, den_z: ArrayLike, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete ``N(z)/D(z)`` (descending powers of z) to continuous via ``z = (1 + s T/2)/(1 - s T/2)``.

    Returns ``(num_s, den_s)`` in descending powers of s, both of the denominator's length, ``den_s``
    monic. The module's ``q^-1`` lists (``b``, ``a`` of equal length) are valid ``num_z``, ``den_z``.
    """
    den = np.trim_zeros(np.asarray(den_z, dtype=float), "f")
    n = den.size - 1
    num = _pad(num_z, n)
    t = float(dt_s)
    up, down = np.array([t, 2.0]), np.array([-t, 2.0])  # z = (2 + sT) / (2 - sT)
    ns = _bilinear_substitute(num, up, down)
    ds = _bilinear_substitute(den, up, down)
    if abs(ds[0]) < 1e-14 * np.max(np.abs(ds)):
        raise ValueError("tustin_d2c: pole at z = -1 has no continuous counterpart")
    return ns / ds[0], ds / ds[0]


def tustin_c2d(num_s: ArrayLike, den_s: ArrayLike, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``N(s)/D(s)`` to discrete via ``s = (2/T)(z - 1)/(z + 1)``; inverse of :func:`tustin_d2c`.

    Returns ``(num_z, den_z)`` in descending powers of z (equal length, = ``q^-1`` lists), monic ``den_z``.
    """
    den = np.trim_zeros(np.asarray(den_s, dtype=float), "f")
    n = den.size - 1
    num = _pad(num_s, n)
    g = 2.0 / float(dt_s)
    up, down = np.array([g, -g]), np.array([1.0, 1.0])
    nz = _bilinear_substitute(num, up, down)
    dz = _bilinear_substitute(den, up, down)
    return nz / dz[0], dz / dz[0]


def split_feedthrough(num_s: ArrayLike, den_s: ArrayLike) -> tuple[float, float, float, float, float]:
    """``(d s^2 + n1 s + n2)/(s^2 + a1 s + a2)`` -> ``(b1, b2, a1, a2, d)`` with
    ``G(s) = (b1 s + b2)/(s^2 + a1 s + a2) + d``."""
    den = np.asarray(den_s, dtype=float)
    if den.size != 3:
        raise ValueError("split_feedthrough: need a 2nd-order denominator")
    den = den / den[0]
    num = _pad(num_s, 2) / float(np.asarray(den_s, dtype=float)[0])
    d = num[0]
    return (float(num[1] - d * den[1]), float(num[2] - d * den[2]), float(den[1]), float(den[2]), float(d))


def continuous_second_order(model: DiscreteModel) -> tuple[float, float, float, float, float]:
    """Tustin transform of a 2nd-order discrete model, split as in :func:`split_feedthrough`."""
    n = max(len(model.a), len(model.b))
    b = np.concatenate([np.asarray(model.b, dtype=float), np.zeros(n - len(model.b))])  # q^-1 lists:
    a = np.concatenate([np.asarray(model.a, dtype=float), np.zeros(n - len(model.a))])  # pad at the end
    num_s, den_s = tustin_d2c(b, a, model.dt_s)
    return split_feedthrough(num_s, den_s)
