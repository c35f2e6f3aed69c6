"""What an observer design guarantees: error bounds and the derived report (Hahn et al. 2002, Sec. 4).

With ``V = e^T P e``, ``e = x - x^``, ``Q = blockdiag(2 p11 (alpha + l1), Q22)``, ``mu = lambda_min(P^-1 Q)``
and ``V' = -e^T Q e + 2 e1 (p11 W - eta sat(e1/eps))`` (model and observer: :mod:`tcu_design.observer_design`):

* nominal (``W = 0``, any ``eta >= 0``): ``V(t) <= V(0) exp(-mu t)``;
* Luenberger (``eta = 0``): ``d sqrt(V)/dt <= -mu/2 sqrt(V) + sqrt(p11) rho`` (using ``|e1| <= sqrt(V/p11)``),
  so ``sqrt(V) -> <= 2 sqrt(p11) rho / mu``;
* robust (``eta = m p11 rho``, ``m >= 1``): outside the boundary layer the bracket is ``<= 0``; inside it
  is ``<= max_z (2 p11 rho z - 2 eta z^2/eps) = p11 rho eps / (2 m)``; so ``V -> <= p11 rho eps / (2 m mu)``.

From a level ``V`` the pressure error is ``|e2| <= sqrt(V (P^-1)_22)`` and the slip error
``|e1| <= sqrt(V / p11)``. Tighter, for the linear Luenberger observer: ``|e2| <= rho * int |h(t)| dt``
with ``h`` the impulse response of ``A - LC`` from the slip row to e2 (exact worst case; the same
number for the boundary-layer system holds for the robust observer while ``|e1| <= eps``).
Reference design (tests): rho 300 rad/s^2; Lyapunov bounds 5.25 bar (Luenberger, very conservative)
and 0.30 bar (robust); peak-to-peak 0.76 bar (Luenberger) and 0.047 bar (robust, in the layer).

All of these assume an exact actuator model and ``|W| <= rho``. They say nothing about actuator-model
error: inside the layer the robust observer's high slip-row gain keeps e1 ~ 0, so it corrects the
pressure states hardly at all and behaves like the pure predictor, while the Luenberger observer
corrects actuator-model error but lets W into the pressure estimate (DESIGN.md's trade-off; measured
in tests/test_observer.py::test_actuator_model_error_tradeoff).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from tcu_emulator.linalg import expm
from tcu_emulator.observer_records import REL_TOL, ObserverDesign, ObserverDesignError, check_residuals

__all__ = [
    "dc_trust",
    "decay_rate_per_s",
    "design_report",
    "impulse_peak_gain",
    "nominal_convergence_time_s",
    "nominal_pressure_error_bound_bar",
    "peak_pressure_gain_bar_per_radps2",
    "plain_report",
    "ultimate_bounds",
]


def decay_rate_per_s(design: ObserverDesign) -> float:
    """mu = lambda_min(P^-1 Q): V' <= -mu V for W = 0 [1/s]."""
    chol = np.linalg.cholesky(design.p_matrix)
    ci = np.linalg.inv(chol)
    return float(np.linalg.eigvalsh(ci @ design.q_matrix @ ci.T).min())


def _level_to_bounds(design: ObserverDesign, v_level: float) -> dict[str, float]:
    pinv = np.linalg.inv(design.p_matrix)
    return {
        "lyapunov_level": v_level,
        "slip_radps": math.sqrt(v_level * pinv[0, 0]),
        "pressure_bar": math.sqrt(v_level * pinv[1, 1]),
    }


def ultimate_bounds(design: ObserverDesign, eta: float | None = None) -> dict[str, float]:
    """Guaranteed ultimate error bounds for |W| <= rho and an exact actuator model (module doc).

    ``eta=None`` uses the design's eta; ``eta=0`` gives the Luenberger bound. For the full design (K != 0) W
    is matched only in the slip row; the rest, ``2 zeta23^T P22 K W <= 2 sqrt(V) c rho`` with
    ``c = sqrt(K^T P22 K)``, adds to the level: ``sqrt(V) -> <= (c rho + sqrt(c^2 rho^2 + mu b)) / mu`` with
    ``b = p11 rho eps / (2 m)`` (K = 0: ``V -> <= b / mu``).
    """
    eta = design.eta if eta is None else float(eta)
    mu, rho, p11 = decay_rate_per_s(design), design.rho_radps2, design.p11
    if eta <= 0.0:
        level = 4.0 * float(design.p_matrix[0, 0]) * rho**2 / mu**2
    else:
        m = eta / (p11 * rho) if rho > 0.0 else math.inf
        if m < 1.0 - REL_TOL:
            raise ObserverDesignError(f"eta = {eta} is below p11 * rho = {p11 * rho}: no robust bound")
        b = p11 * rho * design.eps_radps / (2.0 * m) if math.isfinite(m) else 0.0
        if design.is_block_diagonal:
            level = b / mu
        else:
            k = np.array(design.sliding_gain)
            c = math.sqrt(float(k @ np.array(design.p22) @ k))
            level = ((c * rho + math.sqrt(c * c * rho * rho + mu * b)) / mu) ** 2
    return _level_to_bounds(design, level)


def nominal_pressure_error_bound_bar(design: ObserverDesign, initial_error: Sequence[float], t_s: float) -> float:
    """Guaranteed |pressure error| at t for W = 0 and any eta >= 0: sqrt(V0 e^{-mu t} (P^-1)_22)."""
    e0 = np.asarray(initial_error, dtype=float)
    v0 = float(e0 @ design.p_matrix @ e0)
    pinv = np.linalg.inv(design.p_matrix)
    return math.sqrt(v0 * pinv[1, 1]) * math.exp(-0.5 * decay_rate_per_s(design) * t_s)


def nominal_convergence_time_s(design: ObserverDesign, initial_error: Sequence[float], tol_bar: float) -> float:
    """Time after which the nominal pressure error is guaranteed below tol_bar [s]."""
    b0 = nominal_pressure_error_bound_bar(design, initial_error, 0.0)
    if b0 <= tol_bar:
        return 0.0
    return 2.0 / decay_rate_per_s(design) * math.log(b0 / tol_bar)


def impulse_peak_gain(a: np.ndarray, row: int) -> float:
    """Peak-to-peak gain of x' = a x + e1 w to x[row]: the integral of |h(t)| dt of the impulse response.

    A fine fixed-step integration (step 0.02 / |lambda_max|, 40 time constants of the slowest mode). For a
    gain from W [rad/s^2]: [s] to the slip, [bar per rad/s^2] to the pressure.
    """
    ev = np.linalg.eigvals(a)
    if not np.all(ev.real < 0.0):
        raise ObserverDesignError(f"peak gain of a non-Hurwitz matrix (eigenvalues {np.round(ev, 6).tolist()})")
    dt = 0.02 / float(np.abs(ev).max())
    t_end = 40.0 / float(-ev.real.max())
    n = int(math.ceil(t_end / dt))
    phi = expm(a * dt)
    x = np.zeros(a.shape[0])
    x[0] = 1.0
    h = np.empty(n + 1)
    for i in range(n + 1):
        h[i] = abs(x[row])
        x = phi @ x
    return float(dt * (h.sum() - 0.5 * (h[0] + h[-1])))


def peak_pressure_gain_bar_per_radps2(design: ObserverDesign, boundary_layer: bool = False) -> float:
    """Peak-to-peak gain from W [rad/s^2] to the pressure error [bar]: integral of |h(t)| dt.

    ``h`` is the impulse response from the slip row to e2 of the linear error dynamics: A - LC
    (Luenberger; then ``rho`` times this is an exact worst-case bound), or, with
    ``boundary_layer=True``, A - (L + eta/(p11 eps) [1, -K]) C (the robust observer while |e1| <= eps).
    """
    return impulse_peak_gain(design.a_boundary_layer if boundary_layer else design.a_observer, 1)


def dc_trust(design: ObserverDesign) -> float:
    """The share of a slow slip-row residual the sliding mode reads as pressure: beta k3 / (a2 + beta k3)."""
    bk3 = design.beta_radps2_per_bar * design.sliding_gain[1]
    return bk3 / (design.actuator.a2 + bk3)


def design_report(design: ObserverDesign) -> dict[str, Any]:
    """Derived numbers for humans (the design file's ``report``; ``ObserverDesign.from_dict`` ignores it)."""
    return {
        "alpha_per_s": design.alpha_per_s,
        "beta_radps2_per_bar": design.beta_radps2_per_bar,
        "eigenvalues": [[float(e.real), float(e.imag)] for e in design.eigenvalues],
        "eigenvalues_boundary_layer": [
            [float(e.real), float(e.imag)] for e in design.eigenvalues_boundary_layer
        ],
        "decay_rate_per_s": decay_rate_per_s(design),
        "switching_gain_radps2": design.switching_gain_radps2,
        "boundary_layer_gain_per_s": design.boundary_layer_gain_per_s,
        "ultimate_bound_luenberger": ultimate_bounds(design, 0.0),
        "ultimate_bound_robust": ultimate_bounds(design) if design.eta > 0.0 else None,
        "peak_pressure_error_luenberger_bar": design.rho_radps2 * peak_pressure_gain_bar_per_radps2(design),
        "peak_pressure_error_boundary_layer_bar": design.rho_radps2
        * peak_pressure_gain_bar_per_radps2(design, boundary_layer=True),
        "checks": check_residuals(design),
        "robust_design": "blockdiag" if design.is_block_diagonal else "full",
        "switching_direction": design.switching_direction,
        "eigenvalues_sliding_pressure": [[float(e.real), float(e.imag)]
                                         for e in np.linalg.eigvals(design.a22_sliding)],
        "dc_trust": dc_trust(design),
    }


def plain_report(report: Mapping[str, Any]) -> dict[str, Any]:
    """numpy numbers and arrays in a report -> plain floats and lists (YAML- and JSON-safe)."""

    def conv(v: Any) -> Any:
        if isinstance(v, Mapping):
            return {str(k): conv(x) for k, x in v.items()}
        if isinstance(v, (list, tuple, np.ndarray)):
            return [conv(x) for x in v]
        if v is None or isinstance(v, (bool, str)):
            return v
        return float(v)

    return conv(report)
