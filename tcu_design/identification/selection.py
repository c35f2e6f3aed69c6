"""Model selection on the validation data: the Hammerstein polynomial degree and the play (duty hysteresis)
half-width in front of it."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tcu_design.identification.fits import fit_hammerstein, fit_hammerstein_static, static_cv_rms
from tcu_design.identification.responses import prediction_mse, simulation_mse
from tcu_design.identification.structures import HammersteinModel

log = logging.getLogger(__name__)


def select_hammerstein(
    fit_duty: Any,
    fit_pressure: Any,
    val_duty: Any,
    val_pressure: Any,
    degrees: Iterable[int],
    u_offset_pct: float,
    dt_s: float = 0.01,
    na: int = 2,
    nb: int = 2,
    criterion: str = "sim",
    rel_tol: float = 0.01,
    method: str = "sm",
    a_init: ArrayLike | None = None,
    static_duty: Any = None,
    static_pressure: Any = None,
    play_halfwidth_pct: float = 0.0,
) -> tuple[HammersteinModel, dict[int, dict[str, float]]]:
    """Fit one Hammerstein model per candidate degree; keep the best on the validation data.

    ``play_halfwidth_pct``: the play operator every candidate gets (:func:`fit_hammerstein`); not with
    static data (a steady-state map has no hysteresis direction to fit).

    ``criterion``: ``"sim"`` (free-run simulation MSE, what the pure predictor does; default) or
    ``"pred"`` (one-step prediction MSE). Parsimony: the lowest degree whose score is within
    ``rel_tol`` (1 %) of the best is chosen. ``method``, ``a_init``: see :func:`fit_hammerstein`.
    With ``static_duty`` / ``static_pressure`` (a measured steady-state map) each candidate is the
    two-experiment model of :func:`fit_hammerstein_static` instead; ``phi`` is then a fit of static data,
    so its degree is chosen on static data too: by the leave-one-out error of the static fit
    (:func:`static_cv_rms`, score ``"static_cv_rms"`` in bar; same parsimony rule), not by ``criterion``
    (the dynamic scores are still reported).
    Returns the model and ``{degree: {"pred_mse", "sim_mse"}}`` (validation data, bar^2).
    """
    if criterion not in ("sim", "pred"):
        raise ValueError(f"select_hammerstein: criterion must be 'sim' or 'pred', got {criterion!r}")
    degs = sorted(set(int(d) for d in degrees))
    if not degs:
        raise ValueError("select_hammerstein: no candidate degree")
    vu = np.asarray(val_duty, dtype=float)
    vy = np.asarray(val_pressure, dtype=float)
    models: dict[int, HammersteinModel] = {}
    scores: dict[int, dict[str, float]] = {}
    if (static_duty is None) != (static_pressure is None):
        raise ValueError("select_hammerstein: give both static_duty and static_pressure, or neither")
    if static_duty is not None and play_halfwidth_pct != 0.0:
        raise ValueError("select_hammerstein: a play operator is not fitted together with static data")
    for d in degs:
        if static_duty is None:
            mdl = fit_hammerstein(
                fit_duty, fit_pressure, d, u_offset_pct, dt_s, na, nb, method=method, a_init=a_init,
                play_halfwidth_pct=play_halfwidth_pct,
            )
        else:
            mdl = fit_hammerstein_static(
                fit_duty, fit_pressure, static_duty, static_pressure, d, u_offset_pct, dt_s, na, nb,
                method=method, a_init=a_init,
            )
        models[d] = mdl
        scores[d] = {"pred_mse": prediction_mse(mdl, vu, vy), "sim_mse": simulation_mse(mdl, vu, vy)}
        if static_duty is not None:
            scores[d]["static_cv_rms"] = static_cv_rms(static_duty, static_pressure, d, u_offset_pct)
    key = "sim_mse" if criterion == "sim" else "pred_mse"
    if static_duty is not None:
        key = "static_cv_rms"
    finite = {d: s[key] for d, s in scores.items() if math.isfinite(s[key])}
    if not finite:
        raise ValueError("select_hammerstein: every candidate degree diverged on the validation data")
    best = min(finite.values())
    limit = best * (1.0 + rel_tol) + 1e-12 * float(np.var(vy))
    chosen = min(d for d, s in finite.items() if s <= limit)
    return models[chosen], scores


def select_play(
    fit_duty: Any,
    fit_pressure: Any,
    val_duty: Any,
    val_pressure: Any,
    halfwidths_pct: Iterable[float],
    degrees: Iterable[int],
    u_offset_pct: float,
    dt_s: float = 0.01,
    rel_tol: float = 0.01,
    **kwargs: Any,
) -> tuple[HammersteinModel, dict[int, dict[str, float]], dict[float, dict[str, float]]]:
    """Hammerstein model with a play operator in front: the half-width by validation simulation MSE.

    For each candidate half-width (%) the degree is chosen by :func:`select_hammerstein` (``kwargs``
    go there); of those models the one with the lowest free-run simulation MSE on the validation data is
    kept, but a width > 0 only if it beats the model without play (the paper's Eq. 3) by more than
    ``rel_tol``. A width for which every degree diverges is skipped. Returns the model, its degree
    scores (as :func:`select_hammerstein`) and ``{halfwidth: {"degree", "sim_mse", "pred_mse"}}``
    (validation, bar^2).
    """
    widths = sorted(set(float(h) for h in halfwidths_pct) | {0.0})
    if any(not (h >= 0.0 and math.isfinite(h)) for h in widths):
        raise ValueError(f"select_play: half-widths must be finite and >= 0, got {widths}")
    degs = list(degrees)
    candidates: dict[float, tuple[HammersteinModel, dict[int, dict[str, float]]]] = {}
    table: dict[float, dict[str, float]] = {}
    for h in widths:
        try:
            mdl, scores = select_hammerstein(
                fit_duty, fit_pressure, val_duty, val_pressure, degs, u_offset_pct, dt_s, rel_tol=rel_tol,
                play_halfwidth_pct=h, **kwargs,
            )
        except ValueError:
            if h == 0.0:
                raise
            log.info("select_play: every degree diverged with a play of %g %%; width skipped", h)
            continue
        candidates[h] = (mdl, scores)
        table[h] = {"degree": mdl.degree, **scores[mdl.degree]}
    best = min(table, key=lambda h: table[h]["sim_mse"])
    if not table[best]["sim_mse"] < table[0.0]["sim_mse"] * (1.0 - rel_tol):
        best = 0.0
    mdl, scores = candidates[best]
    return mdl, scores, table
