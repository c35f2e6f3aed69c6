"""Least-squares fits of the model structures: ARX (paper Eq. 2), Hammerstein (paper Eq. 3) in one
experiment, and the two-experiment Hammerstein model (``phi`` from a steady-state staircase), with
Steiglitz-McBride iterations towards the output-error fit. Module conventions: :mod:`.structures`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike

from tcu_design.identification.structures import ArxModel, HammersteinModel, is_stable
from tcu_emulator.actuator_model import play_array


def _lag_matrix(x: np.ndarray, lags: Iterable[int], start: int) -> np.ndarray:
    """Columns ``x(k - i)`` for ``i`` in ``lags``, rows ``k = start .. N-1``."""
    n = x.size
    return np.column_stack([x[start - i : n - i] for i in lags])


def _lstsq(phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares with column scaling (the regressors mix bar and % of very different sizes)."""
    scale = np.linalg.norm(phi, axis=0)
    scale[scale == 0.0] = 1.0
    theta, *_ = np.linalg.lstsq(phi / scale, y, rcond=None)
    return theta / scale


def check_series(duty_pct: Any, pressure_bar: Any, n_min: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    u = np.asarray(duty_pct, dtype=float).ravel()
    y = np.asarray(pressure_bar, dtype=float).ravel()
    if u.shape != y.shape:
        raise ValueError(f"{what}: duty and pressure differ in length ({u.size} vs {y.size})")
    if u.size < n_min:
        raise ValueError(f"{what}: need at least {n_min} samples, got {u.size}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError(f"{what}: data contain NaN or infinite values")
    return u, y


def _fit_linear(v: np.ndarray, y: np.ndarray, na: int, nb: int) -> tuple[np.ndarray, np.ndarray]:
    n0 = max(na, nb)
    phi = np.hstack([-_lag_matrix(y, range(1, na + 1), n0), _lag_matrix(v, range(1, nb + 1), n0)])
    theta = _lstsq(phi, y[n0:])
    return np.concatenate([[1.0], theta[:na]]), np.concatenate([[0.0], theta[na:]])


def fit_arx(
    duty_pct: Any, pressure_bar: Any, na: int, nb: int, u_offset_pct: float, dt_s: float = 0.01
) -> ArxModel:
    """Least-squares ARX with input offset (paper Eq. 2), one-sample delay (no ``b0``).

    Minimises ``sum_k e(k)^2`` over ``k = max(na, nb) .. N-1`` with
    ``e(k) = A(q) P(k) - B(q) (u(k) - u_off)``; pressure in bar, duty in %.
    """
    if na < 1 or nb < 1:
        raise ValueError("fit_arx: na and nb must be >= 1")
    u, y = check_series(duty_pct, pressure_bar, 2 * (na + nb) + max(na, nb), "fit_arx")
    a, b = _fit_linear(u - u_offset_pct, y, na, nb)
    return ArxModel(a=a, b=b, u_offset_pct=float(u_offset_pct), dt_s=float(dt_s))


def _hammerstein_ls(
    y: np.ndarray, w: np.ndarray, na: int, nb: int, n_iter: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Equation-error Hammerstein LS on (possibly prefiltered) ``y`` and basis inputs ``w`` (m, N).

    Returns ``(a[1:], b[1:], c, cost)``: over-parameterised LS, rank-1 separation, alternating LS.
    """
    m = w.shape[0]
    n0 = max(na, nb)
    ylags = -_lag_matrix(y, range(1, na + 1), n0)
    wlags = np.stack([_lag_matrix(w[j], range(1, nb + 1), n0) for j in range(m)], axis=2)  # (rows, nb, m)
    target = y[n0:]
    theta = _lstsq(np.hstack([ylags, wlags.reshape(wlags.shape[0], nb * m)]), target)
    uu, ss, vvt = np.linalg.svd(theta[na:].reshape(nb, m))
    c = vvt[0].copy()
    a = theta[:na]
    b = uu[:, 0] * ss[0]
    best = math.inf
    for _ in range(max(1, n_iter)):
        th = _lstsq(np.hstack([ylags, wlags @ c]), target)
        a, b = th[:na], th[na:]
        th = _lstsq(np.hstack([ylags, np.einsum("rij,i->rj", wlags, b)]), target)
        a, c = th[:na], th[na:]
        pred = ylags @ a + np.einsum("rij,i,j->r", wlags, b, c)
        j = float(np.mean((target - pred) ** 2))
        done = best - j <= 1e-12 * max(best, 1e-300)
        best = min(best, j)
        if done:
            break
    return a, b, c, best


def fit_hammerstein(
    duty_pct: Any,
    pressure_bar: Any,
    degree: int,
    u_offset_pct: float,
    dt_s: float = 0.01,
    na: int = 2,
    nb: int = 2,
    method: str = "sm",
    n_iter: int = 20,
    n_sm_iter: int = 30,
    a_init: ArrayLike | None = None,
    play_halfwidth_pct: float = 0.0,
) -> HammersteinModel:
    """Hammerstein model (paper Eq. 3): ``A(q) P = B(q) phi(u) (u - u_off)``, ``phi`` of ``degree``.

    With ``play_halfwidth_pct > 0`` the duty first passes the play operator of that half-width and
    ``u`` below is the played duty (the width itself is chosen by :func:`select_play`).

    1. Over-parameterised least squares: with ``x = (u - u_off) / s`` (``s = max |u - u_off|``) the
       regressors ``x(k-i)^j (u(k-i) - u_off)``, ``i = 1..nb``, ``j = 0..degree``, make the model linear
       in ``a`` and ``theta_ij = b_i c_j``.
    2. Rank-1 separation: the leading singular pair of ``[theta_ij]`` gives ``b`` and ``c``.
    3. Alternating least squares, ``(a, b)`` with ``c`` fixed, then ``(a, c)`` with ``b`` fixed; each
       step lowers the same criterion (at most ``n_iter`` rounds).
    4. Normalisation: mean of ``phi`` over the fitting data = 1; ``phi`` is stored in powers of duty.

    ``method="ls"`` stops there: the equation-error fit of the paper, which minimises the one-step
    prediction residual but is biased by measurement noise on ``P`` for a low order (a 5 Hz system
    read with 0.05 bar noise came out near 13 Hz in our tests). ``method="sm"`` (default) repeats
    steps 1-3 on data prefiltered by ``1/A`` of the previous estimate (Steiglitz-McBride iterations,
    at most ``n_sm_iter``; the first prefilter is ``a_init`` if given, else ``1``), which approaches the
    output-error (simulation) fit the pure predictor needs. An unstable estimate ends the iterations;
    of the plain LS fit and the iterates, the one with the lowest free-run simulation MSE on the fitting
    data is returned, so ``"sm"`` never simulates the fitting data worse than ``"ls"``.
    """
    if degree < 0 or na < 1 or nb < 1:
        raise ValueError("fit_hammerstein: need degree >= 0, na >= 1, nb >= 1")
    if method not in ("ls", "sm"):
        raise ValueError(f"fit_hammerstein: method must be 'ls' or 'sm', got {method!r}")
    m = degree + 1
    u, y = check_series(duty_pct, pressure_bar, 2 * (na + nb * m) + max(na, nb), "fit_hammerstein")
    if not (play_halfwidth_pct >= 0.0 and math.isfinite(play_halfwidth_pct)):
        raise ValueError(f"fit_hammerstein: play_halfwidth_pct must be finite and >= 0, got {play_halfwidth_pct!r}")
    u = play_array(u, play_halfwidth_pct)
    du = u - u_offset_pct
    scale = float(np.max(np.abs(du))) or 1.0
    x = du / scale
    w = np.stack([x**j * du for j in range(m)])  # (m, N): basis inputs w_j = x^j (u - u_off)

    def sim_cost(a_: np.ndarray, b_: np.ndarray, c_: np.ndarray) -> float:
        """Free-run simulation MSE on the fitting data (measured initial conditions)."""
        return _free_run_mse(np.concatenate([[1.0], a_]), np.concatenate([[0.0], b_]), c_ @ w, y)

    def ls_fit(y_: np.ndarray, w_: np.ndarray) -> tuple[np.ndarray, tuple]:
        a_, b_, c_, _ = _hammerstein_ls(y_, w_, na, nb, n_iter)
        return np.concatenate([[1.0], a_]), (a_, b_, c_)

    first = ls_fit(y, w)
    a, b, c = first[1]
    if method == "sm":
        a, b, c = _steiglitz_mcbride(ls_fit, lambda params: sim_cost(*params), y, w, first, a_init, n_sm_iter)
    mean_phi = float(np.mean(np.polynomial.polynomial.polyval(x, c)))
    if abs(mean_phi) < 1e-12 * float(np.max(np.abs(c))):
        mean_phi = float(c[np.argmax(np.abs(c))])
    c = c / mean_phi
    b = b * mean_phi
    # phi(u) = sum_j c_j ((u - u_off) / s)^j  ->  powers of u, highest first
    shift = np.polynomial.Polynomial([-u_offset_pct / scale, 1.0 / scale])
    poly_u = np.polynomial.Polynomial(c)(shift).coef[::-1]
    if poly_u.size < m:
        poly_u = np.concatenate([np.zeros(m - poly_u.size), poly_u])
    return HammersteinModel(
        a=np.concatenate([[1.0], a]),
        b=np.concatenate([[0.0], b]),
        poly=poly_u,
        u_offset_pct=float(u_offset_pct),
        dt_s=float(dt_s),
        duty_range_pct=(float(np.min(u)), float(np.max(u))),
        play_halfwidth_pct=float(play_halfwidth_pct),
    )


def _phi_basis(duty_pct: np.ndarray, u_offset_pct: float, scale: float, degree: int) -> np.ndarray:
    du = duty_pct - u_offset_pct
    x = du / scale
    return np.stack([x**j * du for j in range(degree + 1)], axis=1)  # (N, degree + 1)


def _poly_in_duty(c: np.ndarray, u_offset_pct: float, scale: float) -> np.ndarray:
    """``sum_j c_j ((u - u_off) / s)^j`` in powers of ``u``, highest first, length ``len(c)``."""
    shift = np.polynomial.Polynomial([-u_offset_pct / scale, 1.0 / scale])
    poly_u = np.polynomial.Polynomial(c)(shift).coef[::-1]
    if poly_u.size < c.size:
        poly_u = np.concatenate([np.zeros(c.size - poly_u.size), poly_u])
    return poly_u


def fit_static_nonlinearity(
    duty_pct: Any, pressure_bar: Any, degree: int, u_offset_pct: float
) -> np.ndarray:
    """Least squares ``P_ss(u) ~ phi(u) (u - u_off)`` for measured steady-state points (bar, %).

    ``phi`` of ``degree`` in powers of duty, highest first (``numpy.polyval``); the fit is in the
    scaled basis ``x^j (u - u_off)``, ``x = (u - u_off) / max |u - u_off|``. The residual is the
    pressure error, so points near ``u_off`` (where ``phi`` hardly matters) get no extra weight.
    """
    u, p = check_series(duty_pct, pressure_bar, degree + 2, "fit_static_nonlinearity")
    if degree < 0:
        raise ValueError("fit_static_nonlinearity: degree must be >= 0")
    scale = float(np.max(np.abs(u - u_offset_pct))) or 1.0
    c = _lstsq(_phi_basis(u, u_offset_pct, scale, degree), p)
    return _poly_in_duty(c, u_offset_pct, scale)


def static_cv_rms(duty_pct: Any, pressure_bar: Any, degree: int, u_offset_pct: float) -> float:
    """Leave-one-out RMS error in bar of :func:`fit_static_nonlinearity` (PRESS, via the hat matrix)."""
    u, p = check_series(duty_pct, pressure_bar, degree + 2, "static_cv_rms")
    scale = float(np.max(np.abs(u - u_offset_pct))) or 1.0
    x = _phi_basis(u, u_offset_pct, scale, degree)
    q, _ = np.linalg.qr(x / np.linalg.norm(x, axis=0))
    resid = p - q @ (q.T @ p)
    lev = np.sum(q * q, axis=1)
    if np.any(lev > 1.0 - 1e-9):
        return math.inf
    return float(np.sqrt(np.mean((resid / (1.0 - lev)) ** 2)))


def _dc_constrained_ls(v: np.ndarray, y: np.ndarray, na: int, nb: int, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Equation-error LS of ``A(q) y = B(q) v`` subject to ``B(1) = gain A(1)`` (static gain ``gain``).

    ``b_nb`` is eliminated: ``y(k) - g v(k-nb) = sum a_i (g v(k-nb) - y(k-i)) + sum_{i<nb} b_i (v(k-i) - v(k-nb))``.
    Returns the monic ``a`` and ``b`` (``b0 = 0``) lists.
    """
    n0 = max(na, nb)
    target = y[n0:]
    ylags = _lag_matrix(y, range(1, na + 1), n0)
    vlast = v[n0 - nb : v.size - nb]
    cols = [gain * vlast[:, None] - ylags]
    if nb > 1:
        cols.append(_lag_matrix(v, range(1, nb), n0) - vlast[:, None])
    theta = _lstsq(np.hstack(cols), target - gain * vlast)
    a = theta[:na]
    b_head = theta[na:]
    b_last = gain * (1.0 + float(np.sum(a))) - float(np.sum(b_head))
    return np.concatenate([[1.0], a]), np.concatenate([[0.0], b_head, [b_last]])


def _free_run_mse(a: np.ndarray, b: np.ndarray, v: np.ndarray, y: np.ndarray) -> float:
    """Free-run simulation MSE of ``A y = B v`` started from the measured first ``len(a) - 1`` samples."""
    n0 = max(len(a), len(b)) - 1
    zi = scipy.signal.lfiltic(b, a, y[n0 - 1 :: -1], v[n0 - 1 :: -1])
    with np.errstate(over="ignore", invalid="ignore"):
        out, _ = scipy.signal.lfilter(b, a, v[n0:], zi=zi)
        err = float(np.mean((y[n0:] - out) ** 2))
    return err if math.isfinite(err) else math.inf


def _steiglitz_mcbride(ls_fit, cost, y: np.ndarray, u: np.ndarray, first: tuple, a_init: ArrayLike | None,
                       n_iter: int) -> tuple:
    """Steiglitz-McBride iterations around a least-squares fit ``ls_fit(y, u) -> (A, params)``.

    Each round refits on ``y`` and ``u`` (along their last axis) prefiltered by ``1/A`` of the previous
    estimate; the first prefilter is ``a_init`` if stable, else ``first``'s ``A``, else 1. Stops at an
    unstable estimate or when ``A`` stops changing (at most ``n_iter`` rounds). Returns the ``params`` of
    lowest ``cost(params)`` among ``first`` and the iterates.
    """
    a_first, params_first = first
    best = (cost(params_first), params_first)
    filt = np.asarray(a_init, dtype=float) if a_init is not None else a_first
    if not is_stable(filt):
        filt = a_first if is_stable(a_first) else np.ones(1)
    for _ in range(max(1, n_iter)):
        a_new, params = ls_fit(scipy.signal.lfilter([1.0], filt, y), scipy.signal.lfilter([1.0], filt, u))
        if not is_stable(a_new):
            break
        c = cost(params)
        if c < best[0]:
            best = (c, params)
        step = float(np.max(np.abs(a_new - filt))) if filt.size == a_new.size else math.inf
        filt = a_new
        if step < 1e-10:
            break
    return best[1]


def fit_hammerstein_static(
    fit_duty: Any,
    fit_pressure: Any,
    static_duty: Any,
    static_pressure: Any,
    degree: int,
    u_offset_pct: float,
    dt_s: float = 0.01,
    na: int = 2,
    nb: int = 2,
    method: str = "sm",
    n_sm_iter: int = 30,
    a_init: ArrayLike | None = None,
) -> HammersteinModel:
    """Two-experiment Hammerstein model (paper Eq. 3): ``phi`` from steady state, dynamics from excitation.

    1. ``phi`` (``degree``) from the measured steady-state points ``static_duty`` / ``static_pressure``
       (e.g. the up-and-down :func:`staircase`) by :func:`fit_static_nonlinearity`, so that
       ``phi(u) (u - u_off)`` is the steady-state pressure in bar.
    2. With ``v = phi(u) (u - u_off)`` fixed (duty clipped to the staircase range for ``phi``), the linear
       part ``A(q) P = B(q) v`` from the excitation data ``fit_*`` under ``B(1) = A(1)`` (unit static
       gain: the static curve is the measured one, the excitation only sets the dynamics), by
       equation-error LS (``method="ls"``) or, default ``"sm"``, Steiglitz-McBride iterations with the
       same constraint (first prefilter ``a_init`` if stable), keeping of LS and iterates the one with
       the lowest free-run simulation MSE on the fitting data.
    3. Normalisation as :func:`fit_hammerstein`: mean ``phi`` over the fitting data = 1 (``b`` scaled
       by the inverse, so the static curve is unchanged); ``duty_range_pct`` = the staircase range.
    """
    if degree < 0 or na < 1 or nb < 1:
        raise ValueError("fit_hammerstein_static: need degree >= 0, na >= 1, nb >= 1")
    if method not in ("ls", "sm"):
        raise ValueError(f"fit_hammerstein_static: method must be 'ls' or 'sm', got {method!r}")
    u, y = check_series(fit_duty, fit_pressure, 2 * (na + nb) + max(na, nb), "fit_hammerstein_static")
    su, sp = check_series(static_duty, static_pressure, degree + 2, "fit_hammerstein_static (static data)")
    poly = fit_static_nonlinearity(su, sp, degree, u_offset_pct)
    rng = (float(np.min(su)), float(np.max(su)))
    v = np.polyval(poly, np.clip(u, *rng)) * (u - u_offset_pct)
    def ls_fit(y_: np.ndarray, v_: np.ndarray) -> tuple[np.ndarray, tuple]:
        a_, b_ = _dc_constrained_ls(v_, y_, na, nb, 1.0)
        return a_, (a_, b_)

    first = ls_fit(y, v)
    a, b = first[1]
    if method == "sm":
        a, b = _steiglitz_mcbride(ls_fit, lambda params: _free_run_mse(params[0], params[1], v, y), y, v, first, a_init,
                                  n_sm_iter)
    mean_phi = float(np.mean(np.polyval(poly, np.clip(u, *rng))))
    if abs(mean_phi) < 1e-12 * float(np.max(np.abs(poly))):
        mean_phi = 1.0
    return HammersteinModel(
        a=a,
        b=b * mean_phi,
        poly=poly / mean_phi,
        u_offset_pct=float(u_offset_pct),
        dt_s=float(dt_s),
        duty_range_pct=rng,
    )
