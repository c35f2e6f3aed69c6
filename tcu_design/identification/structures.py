"""The discrete model structures of the identification: ARX (paper Eq. 2) and Hammerstein (paper Eq. 3).

Units: duty ``u`` in %, pressure ``P`` in bar (differential, positive engages), time in s.
Polynomial convention (all models): ``a = [1, a1, ..., a_na]``, ``b = [b0, b1, ..., b_nb]``, the
coefficients of ``q^0, q^-1, ...``; ``A(q) P(k) = B(q) v(k)``; ``b0 = 0`` for Eq. 2 (one-sample delay).
Written that way they are also the coefficients of ``z`` in descending powers (same length), and are
ready for ``scipy.signal.lfilter(b, a, v)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from tcu_emulator.actuator_model import play_array


class DiscreteModel(Protocol):
    """What prediction / simulation need: polynomials, sample time and the input map ``v(u)``."""

    @property
    def a(self) -> np.ndarray: ...

    @property
    def b(self) -> np.ndarray: ...

    @property
    def dt_s(self) -> float: ...

    def input_signal(self, duty_pct: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class ArxModel:
    """Linear model ``A(q) P(k) = B(q) (u(k) - u_offset_pct)`` (paper Eq. 2; module conventions).

    ``a = [1, a1, ..., a_na]``, ``b = [b0, b1, ..., b_nb]`` (``b0 = 0`` from :func:`fit_arx`, possibly
    nonzero for a reduced model); pressure in bar, duty in %, ``dt_s`` the sample time in s.
    """

    a: np.ndarray
    b: np.ndarray
    u_offset_pct: float
    dt_s: float

    @property
    def na(self) -> int:
        return len(self.a) - 1

    @property
    def nb(self) -> int:
        return len(self.b) - 1

    def input_signal(self, duty_pct: np.ndarray) -> np.ndarray:
        """``v = u - u_off`` in %."""
        return np.asarray(duty_pct, dtype=float) - self.u_offset_pct

    def poles(self) -> np.ndarray:
        return np.roots(self.a)


@dataclass(frozen=True, eq=False)
class HammersteinModel:
    """``A(q) P(k) = B(q) v(k)``, ``v = phi(u) (u - u_off)`` (paper Eq. 3; module conventions).

    ``poly``: ``phi`` in powers of duty %, highest first (``numpy.polyval``), evaluated with the duty
    clipped to ``duty_range_pct`` (the fitted range). Normalised so that the mean of ``phi`` over the
    fitting data is 1 (so ``B`` carries the average small-signal gain; ``phi = 1`` is the linear model).
    ``play_halfwidth_pct``: a play operator in front (:class:`~tcu_emulator.actuator_model.DutyPlay`,
    started at the first sample of a sequence); 0 is the paper's Eq. 3.
    """

    a: np.ndarray
    b: np.ndarray
    poly: np.ndarray
    u_offset_pct: float
    dt_s: float
    duty_range_pct: tuple[float, float] = (0.0, 100.0)
    play_halfwidth_pct: float = 0.0

    @property
    def degree(self) -> int:
        return len(self.poly) - 1

    def phi(self, duty_pct: np.ndarray) -> np.ndarray:
        lo, hi = self.duty_range_pct
        return np.polyval(self.poly, np.clip(np.asarray(duty_pct, dtype=float), lo, hi))

    def static_input(self, duty_pct: np.ndarray) -> np.ndarray:
        """``phi(u) (u - u_off)`` without the play: the input for a duty held constant (%)."""
        u = np.asarray(duty_pct, dtype=float)
        return self.phi(u) * (u - self.u_offset_pct)

    def input_signal(self, duty_pct: np.ndarray) -> np.ndarray:
        """Input of the linear part for a duty sequence (%): the play operator, then ``phi``."""
        return self.static_input(play_array(duty_pct, self.play_halfwidth_pct))

    def poles(self) -> np.ndarray:
        return np.roots(self.a)


def is_stable(a: ArrayLike) -> bool:
    return bool(np.all(np.abs(np.roots(np.asarray(a, dtype=float))) < 1.0))
