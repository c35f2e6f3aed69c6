"""Paper Sec. 3 end to end (:func:`identify`), its result, and the model file the TCU loads.

:func:`write_model_yaml` writes what :func:`tcu_emulator.actuator_model.load_actuator_model` reads (the
mapping is checked by the loader's own checks first); :func:`actuator_from_result` gives the same record
without a file.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tcu_design.identification.conversion import continuous_second_order
from tcu_design.identification.fits import check_series, fit_arx
from tcu_design.identification.reduction import ReducedModel, reduce_arx, second_order_characteristics
from tcu_design.identification.responses import prediction_mse, simulation_mse, static_prediction
from tcu_design.identification.selection import select_hammerstein, select_play
from tcu_design.identification.structures import ArxModel, DiscreteModel, HammersteinModel, is_stable
from tcu_emulator.actuator_model import (
    CONVENTIONS,
    EXCITATION_KEYS,
    IdentifiedActuator,
    actuator_from_dict,
)
from tcu_emulator.oil_temperature_schedule import SCHEDULE_KEY, schedule_from_dict


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """All identified models and their metrics (bar^2 for the MSEs).

    ``metrics = {"fit": {...}, "validation": {...}}``, each with ``mse_arx10, mse_reduced,
    mse_hammerstein`` (one-step prediction residual MSE, the paper's number), ``sim_mse_arx10,
    sim_mse_reduced, sim_mse_hammerstein`` (free-run simulation) and ``n_samples``.
    ``static_experiment``: ``None`` (``phi`` from the excitation data, paper Eq. 3 in one fit) or, for the
    two-experiment model of :func:`fit_hammerstein_static`, ``{"duty_pct", "pressure_bar"}`` (the
    measured steady-state points) and ``"rms_residual_bar"`` (of the model's static curve at them).
    """

    arx: ArxModel
    reduced: ReducedModel
    hammerstein: HammersteinModel
    reduced_continuous: tuple[float, float, float, float, float]
    hammerstein_continuous: tuple[float, float, float, float, float]
    hammerstein_natural_frequency_hz: float
    hammerstein_damping: float
    hammerstein_scores: dict[int, dict[str, float]]
    hammerstein_criterion: str
    hammerstein_method: str
    metrics: dict[str, dict[str, float]]
    sample_time_s: float
    notes: tuple[str, ...] = field(default=())
    static_experiment: dict[str, Any] | None = None
    play_scores: dict[float, dict[str, float]] | None = None


def _metrics(models: Mapping[str, DiscreteModel], u: np.ndarray, y: np.ndarray) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, mdl in models.items():
        out[f"mse_{name}"] = prediction_mse(mdl, u, y)
    for name, mdl in models.items():
        out[f"sim_mse_{name}"] = simulation_mse(mdl, u, y)
    out["n_samples"] = int(u.size)
    return out


def metrics_on(result: IdentificationResult, duty_pct: Any, pressure_bar: Any) -> dict[str, float]:
    """The three models' figures of ``result.metrics`` on other data of the same experiment (bar^2): e.g. the
    true pressure where the models were fitted to a sensor's reading of it."""
    models: dict[str, DiscreteModel] = {"arx10": result.arx, "reduced": result.reduced.model,
                                        "hammerstein": result.hammerstein}
    return _metrics(models, np.asarray(duty_pct, dtype=float), np.asarray(pressure_bar, dtype=float))


def identify(
    fit_duty: Any,
    fit_pressure: Any,
    val_duty: Any,
    val_pressure: Any,
    dt_s: float,
    na: int = 10,
    nb: int = 10,
    u_offset_pct: float = 60.0,
    poly_degrees: Iterable[int] = range(0, 5),
    *,
    band_hz: float | None = 10.0,
    check_hz: float = 6.0,
    degree_criterion: str = "sim",
    hammerstein_method: str = "sm",
    static_duty: Any = None,
    static_pressure: Any = None,
    play_halfwidths_pct: Iterable[float] = (0.0,),
) -> IdentificationResult:
    """Paper Sec. 3 end to end: ARX(na, nb), its 2nd-order reduction, the 2nd-order Hammerstein model.

    Fits on ``fit_*``, scores on both sets, picks the Hammerstein degree from ``poly_degrees`` on the
    validation set (:func:`select_hammerstein`, ``degree_criterion``), converts both 2nd-order models
    with Tustin (``T = dt_s``). ``band_hz``: the excited band the reduction keeps (:func:`reduce_arx`).
    ``hammerstein_method``: ``"sm"`` (default; Steiglitz-McBride, first prefilter = the reduced model's
    ``A``) or ``"ls"`` (the paper's plain equation-error least squares), see :func:`fit_hammerstein`.
    ``static_duty``, ``static_pressure``: measured steady-state points (a staircase); when given, the
    Hammerstein model takes ``phi`` from them and only its dynamics from ``fit_*``
    (:func:`fit_hammerstein_static`); ARX and reduced models are unaffected.
    ``play_halfwidths_pct``: candidate half-widths (%) of a play operator in front of the Hammerstein
    model, chosen on the validation set (:func:`select_play`); ``(0,)`` (default) is the paper's Eq. 3.
    Not with static data.
    """
    fu, fy = check_series(fit_duty, fit_pressure, 2 * (na + nb) + max(na, nb), "identify (fit data)")
    vu, vy = check_series(val_duty, val_pressure, 2 * (na + nb) + max(na, nb), "identify (validation data)")
    arx = fit_arx(fu, fy, na, nb, u_offset_pct, dt_s)
    reduced = reduce_arx(arx, 2, band_hz, check_hz)
    widths = [float(h) for h in play_halfwidths_pct]
    play_scores = None
    if static_duty is not None or widths in ([], [0.0]):
        if any(h != 0.0 for h in widths):
            raise ValueError("identify: a play operator is not fitted together with a static staircase")
        ham, scores = select_hammerstein(
            fu, fy, vu, vy, poly_degrees, u_offset_pct, dt_s,
            criterion=degree_criterion, method=hammerstein_method, a_init=reduced.model.a,
            static_duty=static_duty, static_pressure=static_pressure,
        )
    else:
        ham, scores, play_scores = select_play(
            fu, fy, vu, vy, widths, poly_degrees, u_offset_pct, dt_s,
            criterion=degree_criterion, method=hammerstein_method, a_init=reduced.model.a,
        )
    static = None
    if static_duty is not None:
        su = np.asarray(static_duty, dtype=float).ravel()
        sp = np.asarray(static_pressure, dtype=float).ravel()
        rms = float(np.sqrt(np.mean((static_prediction(ham, su) - sp) ** 2)))
        static = {"duty_pct": su, "pressure_bar": sp, "rms_residual_bar": rms}
    models: dict[str, DiscreteModel] = {"arx10": arx, "reduced": reduced.model, "hammerstein": ham}
    notes = list(reduced.notes)
    for name, mdl in models.items():
        if not is_stable(mdl.a):
            notes.append(f"{name} model is unstable (poles {np.round(np.roots(mdl.a), 4).tolist()})")
    h_wn, h_zeta = second_order_characteristics(ham.a, dt_s)
    return IdentificationResult(
        arx=arx,
        reduced=reduced,
        hammerstein=ham,
        reduced_continuous=continuous_second_order(reduced.model),
        hammerstein_continuous=continuous_second_order(ham),
        hammerstein_natural_frequency_hz=h_wn,
        hammerstein_damping=h_zeta,
        hammerstein_scores=scores,
        hammerstein_criterion=degree_criterion,
        hammerstein_method=hammerstein_method,
        metrics={"fit": _metrics(models, fu, fy), "validation": _metrics(models, vu, vy)},
        sample_time_s=float(dt_s),
        notes=tuple(notes),
        static_experiment=static,
        play_scores=play_scores,
    )


def steady_state_comparison(
    result: IdentificationResult, map_duty_pct: Any, map_pressure_bar: Any
) -> dict[str, Any]:
    """Each model's static prediction at the measured steady-state map points (paper Fig. 5).

    Returns ``{"duty_pct", "measured_bar", "arx10", "reduced", "hammerstein"}`` (arrays, bar) plus
    ``"mse": {model: mean square deviation from the map, bar^2}``.
    """
    u = np.asarray(map_duty_pct, dtype=float)
    p = np.asarray(map_pressure_bar, dtype=float)
    if u.shape != p.shape:
        raise ValueError("steady_state_comparison: map duty and pressure differ in length")
    out: dict[str, Any] = {"duty_pct": u, "measured_bar": p}
    mse = {}
    for name, mdl in (
        ("arx10", result.arx),
        ("reduced", result.reduced.model),
        ("hammerstein", result.hammerstein),
    ):
        pred = static_prediction(mdl, u)
        out[name] = pred
        mse[name] = float(np.mean((pred - p) ** 2))
    out["mse"] = mse
    return out


def _floats(x: Any) -> list[float]:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def _continuous_dict(c: tuple[float, float, float, float, float]) -> dict[str, Any]:
    b1, b2, a1, a2, d = c
    return {"num": [b1, b2], "den": [1.0, a1, a2], "feedthrough": d}


def result_to_dict(result: IdentificationResult, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The model-file mapping (see :mod:`tcu_emulator.actuator_model` for keys and conventions).

    ``extra`` adds top-level keys (provenance; ``excitation`` belongs here: ``seed, n_samples, n_sines,
    band_hz, offset_pct, amplitude_pct``, missing entries written as null). An ``extra`` key that
    collides with a model key is a ``ValueError``.
    """
    r = result
    red = r.reduced
    ham = r.hammerstein
    data: dict[str, Any] = {
        "format": "tcc-hil actuator model",
        "version": 1,
        "conventions": dict(CONVENTIONS),
        "sample_time_s": r.sample_time_s,
        "arx": {
            "na": r.arx.na,
            "nb": r.arx.nb,
            "u_offset_pct": r.arx.u_offset_pct,
            "a": _floats(r.arx.a),
            "b": _floats(r.arx.b),
        },
        "reduced": {
            "a": _floats(red.model.a),
            "b": _floats(red.model.b),
            "natural_frequency_hz": float(red.natural_frequency_hz),
            "damping": float(red.damping),
            "hankel_singular_values": _floats(red.hankel_singular_values),
            "band_singular_values": _floats(red.band_singular_values),
            "band_hz": float(red.band_hz),
            "method": red.method,
            "in_band_max_rel_error": float(red.in_band_max_rel_error),
            "check_hz": float(red.check_hz),
            "continuous": _continuous_dict(r.reduced_continuous),
        },
        "hammerstein": {
            "degree": ham.degree,
            "poly": _floats(ham.poly),
            "duty_range_pct": [float(ham.duty_range_pct[0]), float(ham.duty_range_pct[1])],
            "play_halfwidth_pct": float(ham.play_halfwidth_pct),
            "normalisation": "mean of phi over the fitting data = 1",
            "method": _hammerstein_method_text(r),
            "phi_source": "multisine" if r.static_experiment is None else "staircase",
            "a": _floats(ham.a),
            "b": _floats(ham.b),
            "natural_frequency_hz": float(r.hammerstein_natural_frequency_hz),
            "damping": float(r.hammerstein_damping),
            "continuous": _continuous_dict(r.hammerstein_continuous),
            "degree_selection": {
                "criterion": "validation simulation MSE"
                if r.hammerstein_criterion == "sim"
                else "validation prediction MSE",
                "scores": {
                    int(d): {k: float(v) for k, v in s.items()} for d, s in r.hammerstein_scores.items()
                },
            },
        },
        "metrics": {
            part: {k: (int(v) if k == "n_samples" else float(v)) for k, v in m.items()}
            for part, m in r.metrics.items()
        },
        "notes": list(r.notes),
    }
    if r.play_scores is not None:
        data["hammerstein"]["play_selection"] = {
            "criterion": "validation simulation MSE (degree chosen per width)",
            "scores": {float(h): {k: (int(v) if k == "degree" else float(v)) for k, v in s.items()}
                       for h, s in r.play_scores.items()},
        }
    if r.static_experiment is not None:
        se = r.static_experiment
        data["hammerstein"]["static_experiment"] = {
            "duty_pct": _floats(se["duty_pct"]),
            "pressure_bar": [round(x, 5) for x in _floats(se["pressure_bar"])],
            "rms_residual_bar": float(se["rms_residual_bar"]),
        }
    extra = dict(extra or {})
    exc = dict(extra.pop("excitation", None) or {})
    data["excitation"] = {k: exc.get(k) for k in EXCITATION_KEYS} | {
        k: v for k, v in exc.items() if k not in EXCITATION_KEYS
    }
    for k, v in extra.items():
        if k in data:
            raise ValueError(f"write_model_yaml: extra key '{k}' collides with a model key")
        data[k] = v
    return _plain(data)


def _hammerstein_method_text(r: IdentificationResult) -> str:
    lin = {"sm": "Steiglitz-McBride prefiltered LS", "ls": "equation-error LS"}[r.hammerstein_method]
    if r.static_experiment is None:
        return lin
    return f"phi: LS fit of the steady-state staircase; linear part: {lin} on the multisine, unit static gain"


def _plain(x: Any) -> Any:
    """numpy scalars / arrays / tuples -> plain Python for yaml.safe_dump."""
    if isinstance(x, Mapping):
        return {(k if isinstance(k, (str, int)) else str(k)): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


class _ModelDumper(yaml.SafeDumper):
    """Block style for mappings, flow style for lists of numbers (one line per coefficient vector)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(x is None or isinstance(x, (int, float)) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_ModelDumper.add_representer(list, _represent_list)


def write_model_yaml(
    result: IdentificationResult, path: str | Path, extra: Mapping[str, Any] | None = None
) -> Path:
    """Write the model file the TCU loads with :func:`tcu_emulator.actuator_model.load_actuator_model`.

    The mapping is validated by the loader's own checks before it is written.
    """
    data = result_to_dict(result, extra)
    p = Path(path)
    actuator_from_dict(data, source=str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.dump(data, Dumper=_ModelDumper, sort_keys=False, default_flow_style=False, width=110)
    p.write_text(text, encoding="utf-8")
    return p


def write_scheduled_model_yaml(
    points: Sequence[tuple[float, Mapping[str, Any]]], reference_oil_temp_degC: float, path: str | Path
) -> Path:
    """One model file scheduled by oil temperature (``tcu_emulator.oil_temperature_schedule``): ``points`` are
    ``(oil_temp_degC, model mapping)`` (a model file's content each, residuals in ``metrics``), increasing; the
    top level is the point at ``reference_oil_temp_degC`` (one of them), so the file also loads as that model.
    Validated by the loaders before it is written."""
    by_temp = {float(t): dict(m) for t, m in points}
    if float(reference_oil_temp_degC) not in by_temp:
        raise ValueError(f"the reference oil temperature {reference_oil_temp_degC:g} degC is not one of the "
                         f"identified ones ({', '.join(f'{t:g}' for t in by_temp)})")
    data = dict(by_temp[float(reference_oil_temp_degC)])
    data[SCHEDULE_KEY] = {
        "reference_oil_temp_degC": float(reference_oil_temp_degC),
        "rule": "every point's predictor runs on the duty; the prediction is their outputs interpolated linearly "
                "in oil temperature between the neighbouring points, clamped at the ends",
        "points": [{"oil_temp_degC": t, **{k: v for k, v in m.items() if k != "conventions"}}
                   for t, m in sorted(by_temp.items())]}
    p = Path(path)
    actuator_from_dict(data, source=str(p))
    schedule_from_dict(data, source=str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.dump(data, Dumper=_ModelDumper, sort_keys=False, default_flow_style=False, width=110),
                 encoding="utf-8")
    return p


def actuator_from_result(
    result: IdentificationResult, extra: Mapping[str, Any] | None = None
) -> IdentifiedActuator:
    """The :class:`IdentifiedActuator` the model file would load to, without a file."""
    return actuator_from_dict(result_to_dict(result, extra), source="<memory>")
