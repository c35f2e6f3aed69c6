"""Identified discrete models run open loop side by side on one duty: the state behind the TCU's predictors.

``actuator_model.Predictor`` is a bank of one model; ``oil_temperature_schedule.ScheduledPredictor`` a bank of one
model per oil temperature, blended. The arithmetic is ``tcu_emulator.kernels.predictor`` (one source, compiled);
this class packs the models' coefficients into its arrays once and keeps the blend weights.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tcu_emulator.kernels.predictor import bank_reset, bank_step


class ModelPoint:
    """One discrete model as the bank runs it: ``a``, ``b`` (powers of q^-1, ``a[0]`` != 0), the Hammerstein gain
    ``poly`` (highest power first), its duty clip range ``lo``, ``hi`` (%), the input offset ``u_off`` (%) and the
    play operator's half-width ``play_halfwidth_pct``."""

    __slots__ = ("a", "b", "poly", "lo", "hi", "u_off", "play_halfwidth_pct")

    def __init__(self, a: Sequence[float], b: Sequence[float], poly: Sequence[float], lo: float, hi: float,
                 u_off: float, play_halfwidth_pct: float) -> None:
        self.a, self.b, self.poly = tuple(a), tuple(b), tuple(poly)
        self.lo, self.hi, self.u_off, self.play_halfwidth_pct = lo, hi, u_off, play_halfwidth_pct


class PredictorBank:
    """``reset(pressure_bar | None, duty_pct)``, ``step(duty_pct) -> pressure bar`` (blended); ``input_v`` (%, the
    blended input of the last call); ``set_weights(i, w)``; ``gain_ratio[k]`` scales point k's input in the blend."""

    def __init__(self, points: Sequence[ModelPoint], gain_ratio: Sequence[float] | None = None) -> None:
        if not points:
            raise ValueError("a predictor bank needs at least one model")
        k = len(points)
        orders = [max(len(p.a), len(p.b)) - 1 for p in points]
        width = max(orders) + 1
        degree = max(len(p.poly) for p in points)
        self._a = np.zeros((k, width))
        self._b = np.zeros((k, width))
        self._poly = np.zeros((k, degree))
        self._limits = np.zeros((k, 4))
        for row, p in enumerate(points):
            a0 = float(p.a[0])
            self._a[row, : len(p.a)] = [float(x) / a0 for x in p.a]
            self._b[row, : len(p.b)] = [float(x) / a0 for x in p.b]
            self._poly[row, degree - len(p.poly):] = p.poly  # leading zeros: Horner's result unchanged
            self._limits[row] = (p.lo, p.hi, p.u_off, p.play_halfwidth_pct)
        self._order = np.array(orders, dtype=np.int64)
        self._state = np.zeros((k, max(1, width - 1)))
        self._play = np.full(k, 60.0)
        self._y = np.zeros(k)
        self._v = np.zeros(k)
        self._gain_ratio = np.ones(k) if gain_ratio is None else np.array(gain_ratio, dtype=float)
        self._i, self._w = 0, 0.0
        self.input_v = 0.0
        # compiles the kernels (or loads them from numba's cache) now, not in the first cycle; on scratch states
        bank_reset(self._a, self._b, self._order, self._poly, self._limits, self._state.copy(), self._play.copy(),
                   self._v.copy(), self._gain_ratio, 0, 0.0, 0.0, False, 60.0)
        bank_step(self._a, self._b, self._order, self._poly, self._limits, self._state.copy(), self._play.copy(),
                  self._y.copy(), self._v.copy(), self._gain_ratio, 0, 0.0, 60.0)

    @property
    def kernel_arrays(self) -> tuple:
        """(a, b, order, poly, limits, gain ratio) as ``bank_step`` / ``bank_reset`` take them (read-only)."""
        return (self._a, self._b, self._order, self._poly, self._limits, self._gain_ratio)

    @property
    def kernel_state(self) -> tuple:
        """(IIR states, play outputs, last outputs, last inputs): the arrays the kernels update in place."""
        return (self._state, self._play, self._y, self._v)

    @property
    def weights(self) -> tuple[int, float]:
        """``(i, w)``: the blend of point ``i`` and ``i + 1`` in force."""
        return self._i, self._w

    def set_weights(self, i: int, w: float) -> None:
        """Blend ``(1 - w)`` of point ``i`` with ``w`` of point ``i + 1`` (``w == 0``: point ``i`` alone)."""
        self._i, self._w = int(i), float(w)

    def reset(self, pressure_bar: float | None = 0.0, duty_pct: float = 60.0) -> None:
        """Every point as if ``duty_pct`` had been applied forever with output ``pressure_bar`` (None: each point's
        own static pressure); the play operators at ``duty_pct``."""
        own = pressure_bar is None
        start_bar = 0.0 if pressure_bar is None else float(pressure_bar)
        self.input_v = bank_reset(self._a, self._b, self._order, self._poly, self._limits, self._state, self._play,
                                  self._v, self._gain_ratio, self._i, self._w, start_bar, own, float(duty_pct))

    def step(self, duty_pct: float) -> float:
        """Advance every point one sample with this cycle's duty (%); the blended prediction (bar)."""
        y, v = bank_step(self._a, self._b, self._order, self._poly, self._limits, self._state, self._play, self._y,
                         self._v, self._gain_ratio, self._i, self._w, float(duty_pct))
        self.input_v = v
        return y

    def outputs_bar(self) -> list[float]:
        """Each point's prediction of the last step (bar)."""
        return [float(y) for y in self._y]


class BankPredictor:
    """A pure predictor over a :class:`PredictorBank`: ``reset``, ``step``, ``input_v``, ``bank`` and ``dt_s`` (s), the
    interface the TCU node runs (``actuator_model.Predictor``: one model; ``oil_temperature_schedule.
    ScheduledPredictor``: one per oil temperature, blended)."""

    __slots__ = ("_bank", "dt_s")

    def __init__(self, bank: PredictorBank, dt_s: float) -> None:
        self._bank = bank
        self.dt_s = dt_s

    @property
    def input_v(self) -> float:
        """The linear part's input of the last ``step`` or ``reset`` (%)."""
        return self._bank.input_v

    @property
    def bank(self) -> PredictorBank:
        """The bank of models behind it."""
        return self._bank

    def reset(self, pressure_bar: float | None = 0.0, duty_pct: float = 60.0) -> None:
        """Set the state as if ``duty_pct`` had been applied forever and the output were ``pressure_bar``.

        Past inputs are ``v(duty_pct)`` and past outputs ``pressure_bar``. That is an exact equilibrium
        when ``pressure_bar`` equals the model's static pressure for ``duty_pct`` (true for the default
        0 bar at 60 % when ``u_off = 60``); otherwise the prediction relaxes to the static pressure with
        the model's dynamics. ``pressure_bar=None`` uses each model's static pressure. The play operator
        starts at ``duty_pct`` (the centre of its band).
        """
        self._bank.reset(pressure_bar, duty_pct)

    def step(self, duty_pct: float) -> float:
        """Advance one sample with this cycle's duty (%); returns the (blended) predicted pressure (bar)."""
        return self._bank.step(duty_pct)
