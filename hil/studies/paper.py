"""``hil study paper`` and ``hil study montecarlo``: the paper's HIL study (Sec. 5) reproduced in lockstep.

Per scenario the estimators' errors against the bench truth, over the estimation window of
``hil.core.metrics`` (valid inputs and a finite true pressure, from 1 s after the estimation starts): MSE of
the robust observer, the Luenberger observer (eta = 0), the pure predictor and the Kalman filter, their
ratio to the predictor's, the share of samples within 0.1 bar, and the convergence time (first time after
which the robust observer's |error| stays <= 0.1 bar for 0.5 s); ``estimators.<name>`` holds every
estimator's figures. They are the figures of the scenario's ``summary.json`` (``pressure_error_bar.
estimators``), which ``hil report`` recomputes from ``signals.csv``. Each scenario also runs with the
cascade slip controller (inner loop on the estimated pressure) to compare slip tracking
(``slip_rms_rpm`` vs ``slip_rms_rpm_cascade``: ``summary.json`` → ``slip_error_rpm.rms``).
"""
from __future__ import annotations

import dataclasses
import os
import sys
from collections import Counter

import numpy as np

from hil.core import metrics, recorder
from hil.core.config import ConfigError, load_bench_config
from hil.core.extras import available, plot_skipped
from hil.core.progress import Progress
from hil.core.scenario import load_scenario
from hil.engines.batch import BATCH_ENGINE, LOCKSTEP_ENGINE, batch_problem, vehicle_chunks
from hil.engines.fleet import FleetEngine
from hil.engines.lockstep import run_lockstep
from hil.engines.pool import map_runs
from hil.studies.montecarlo_plot import montecarlo_plot_data, plot_montecarlo
from hil.studies.study_plot import plot_study, study_plot_data
from hil.studies.tradeoff_plot import plot_tradeoff, tradeoff_plot_data

PAPER_SCENARIOS = ("paper-constant", "paper-torque-error", "paper-combined", "passenger-load", "initial-error",
                   "paper-hils", "actuator-hot-oil", "actuator-cold-oil", "actuator-unit-spread")
SETTLE_S = metrics.SETTLE_S
REFERENCE_ESTIMATOR = "pred"  # the pure predictor: every ratio_to_reference is against its MSE
# beside a predictor scheduled by oil temperature the TCU runs the fixed reference model as "ref"
# (pressure_ref_bar): then the ratios are against that one, so a better model never moves the denominator
SCHEDULED_REFERENCE_ESTIMATOR = "ref"
# study.json's per-scenario keys of the first estimators (kept as they were): name -> key suffix
STUDY_NAMES = (("est", "observer"), ("luen", "luenberger"), ("pred", "predictor"), ("kf", "kalman"))


def estimator_metrics(summary: dict) -> dict:
    """A run's study figures from its summary (``pressure_error_bar.estimators``, see ``hil.core.metrics``)."""
    figures = summary["pressure_error_bar"]["estimators"]

    def fig(name: str, key: str):
        return (figures.get(name) or {}).get(key)

    reference = SCHEDULED_REFERENCE_ESTIMATOR if SCHEDULED_REFERENCE_ESTIMATOR in figures else REFERENCE_ESTIMATOR
    reference_mse = fig(reference, "mse_bar2")
    estimators = {name: {"mse_bar2": f["mse_bar2"], "rms_bar": f["rms_bar"], "within_0p1": f["within_0p1"],
                         "ratio_to_reference": metrics.ratio(f["mse_bar2"], reference_mse),
                         "max_abs_bar": f["max_abs_bar"], "convergence_s": f["convergence_s"],
                         "samples": f["samples"], "diverged": f["diverged"]}
                  for name, f in figures.items()}
    out = {f"mse_{key}": fig(name, "mse_bar2") for name, key in STUDY_NAMES}
    out.update({
        "ratio_observer_predictor": metrics.ratio(fig("est", "mse_bar2"), reference_mse),
        "ratio_luenberger_predictor": metrics.ratio(fig("luen", "mse_bar2"), reference_mse),
        "frac_within_0p1_bar": fig("est", "within_0p1"),
        "frac_within_0p1_bar_luenberger": fig("luen", "within_0p1"),
        "frac_within_0p1_bar_predictor": fig("pred", "within_0p1"),
        "max_abs_observer_bar": fig("est", "max_abs_bar"),
        "convergence_s": fig("est", "convergence_s"),
        "diverged": any(f["diverged"] for f in figures.values()),
        "samples": summary["pressure_error_bar"]["samples"],
        "estimators": estimators,
    })
    return out


def run_paper(args) -> int:
    cfg = load_bench_config(args.config)
    os.makedirs(args.out, exist_ok=True)
    results, traces = {}, {}
    names = args.scenarios or PAPER_SCENARIOS
    progress = Progress(len(names), "study paper (scenarios)", delay_s=2.0)
    for name in names:
        scenario = load_scenario(name)
        result = run_lockstep(cfg, scenario, os.path.join(args.out, scenario.name))
        m = estimator_metrics(result.summary)
        m["slip_rms_rpm"] = result.summary["slip_error_rpm"]["rms"]
        cascade_cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, cascade=True))
        cascade = run_lockstep(cascade_cfg, scenario, None).summary
        m["slip_rms_rpm_cascade"] = cascade["slip_error_rpm"]["rms"]
        m["mse_observer_cascade"] = estimator_metrics(cascade)["mse_observer"]
        results[scenario.name] = m
        traces[scenario.name] = result.signals
        progress.advance()
    progress.close()
    study: dict = {"scenarios": results, "settle_s": SETTLE_S,
             "window": "samples with valid inputs and a finite true pressure, from settle_s after the estimation "
                       "starts (its first such sample); convergence from the estimation start (hil.core.metrics)",
             "reference_predictor": _reference_record(results, cfg),
             "paper": {"ratio_observer_predictor_combined": 0.63,
                       "note": "observer MSE about 37 % below the predictor's with combined uncertainties; "
                               "error within a fraction of the ~0.2 bar fluctuation except at isolated points"},
             "acceptance": _acceptance(results)}
    recorder.write_json(os.path.join(args.out, "study.json"), study)
    _print_table(results, study["acceptance"])
    plot_path = os.path.join(args.out, "study.png")
    if available("matplotlib"):
        plot_study(study_plot_data(traces), plot_path)
    else:
        print(plot_skipped(plot_path))
    missed = [name for name, met in study["acceptance"].items() if not met]
    if missed:  # 1: the study ran but missed targets; say which, so an exit 1 explains itself
        print(f"study paper: exit 1: {len(missed)} of {len(study['acceptance'])} acceptance targets missed "
              f"({', '.join(missed)}); the figures are in {os.path.join(args.out, 'study.json')}", file=sys.stderr)
    return 0 if not missed else 1


def _reference_estimator(results: dict) -> str:
    """The estimator the study's ratios are against: ``ref`` where the TCU's predictor is scheduled, else ``pred``."""
    scheduled = any(SCHEDULED_REFERENCE_ESTIMATOR in m.get("estimators", {}) for m in results.values())
    return SCHEDULED_REFERENCE_ESTIMATOR if scheduled else REFERENCE_ESTIMATOR


def _reference_record(results: dict, cfg) -> dict:
    """``study.json`` → ``reference_predictor``: which estimator and model the ratios are against. Beside a
    scheduled predictor it is the model file's top level (the reference temperature's model) run unscheduled."""
    name = _reference_estimator(results)
    scheduled = name == SCHEDULED_REFERENCE_ESTIMATOR
    return {"estimator": name, "column": f"pressure_{name}_bar",
            "model_file": os.path.basename(cfg.actuator_model_file), "model": cfg.observer.model,
            "scheduled_predictor_beside": scheduled,
            "model_in_file": ("top level (the reference temperature's model), not scheduled" if scheduled
                              else "the file's model")}


def _shipped_estimators(results: dict) -> tuple[str, ...]:
    """What the TCU ships beside the reference: the observers, and the predictor itself when it is not the
    reference (a scheduled predictor: ``TCU_Observer`` → ``PressurePred``)."""
    if _reference_estimator(results) == SCHEDULED_REFERENCE_ESTIMATOR:
        return SHIPPED_ESTIMATORS + (REFERENCE_ESTIMATOR,)
    return SHIPPED_ESTIMATORS


DEFAULT_ESTIMATOR = "est"  # what TCU_Observer's PressureEst carries (the paper's robust observer)
SHIPPED_ESTIMATORS = ("est", "luen", "kf", "adaptive")  # what the TCU runs beside the reference predictor
ACTUATOR_MISMATCH_SCENARIOS = ("actuator-hot-oil", "actuator-cold-oil", "actuator-unit-spread")


def _figure(results: dict, scenario: str, estimator: str, key: str):
    return ((results.get(scenario) or {}).get("estimators", {}).get(estimator) or {}).get(key)


def _at_most(x, limit: float) -> bool:
    return x is not None and x <= limit


def _at_least(x, limit: float) -> bool:
    return x is not None and x >= limit


def _acceptance(results: dict) -> dict:
    """Each target of the paper study as a named check (issue 5's three, then issue 10's); a check whose
    scenario was not run is absent. "default" is the estimator PressureEst carries; ratios are MSE over the
    reference predictor's."""
    out = {}
    c = results.get("paper-combined")
    if c:
        out["combined_ratio_le_0p5"] = bool(c["ratio_observer_predictor"] is not None and c["ratio_observer_predictor"] <= 0.5)
        out["combined_within_0p1_ge_0p99"] = bool(c["frac_within_0p1_bar"] is not None
                                                  and c["frac_within_0p1_bar"] >= 0.99)
    i = results.get("initial-error")
    if i:
        out["initial_error_converges_within_0p3_s"] = bool(i["convergence_s"] is not None and i["convergence_s"] <= 0.3)
    d = DEFAULT_ESTIMATOR
    if "paper-hils" in results:
        out["paper_hils_robust_ratio_le_0p5"] = _at_most(_figure(results, "paper-hils", "est", "ratio_to_reference"), 0.5)
    for name in ACTUATOR_MISMATCH_SCENARIOS:
        if name in results:
            key = name.replace("-", "_")
            out[f"{key}_default_ratio_le_0p3"] = _at_most(_figure(results, name, d, "ratio_to_reference"), 0.3)
            out[f"{key}_default_rms_le_0p05_bar"] = _at_most(_figure(results, name, d, "rms_bar"), 0.05)
            out[f"{key}_default_within_0p1_ge_0p95"] = _at_least(_figure(results, name, d, "within_0p1"), 0.95)
    if i:  # the nominal car without white torque noise
        out["nominal_default_rms_le_0p02_bar"] = _at_most(_figure(results, "initial-error", d, "rms_bar"), 0.02)
        out["nominal_default_within_0p1_ge_0p995"] = _at_least(_figure(results, "initial-error", d, "within_0p1"), 0.995)
    if "paper-torque-error" in results:  # the nominal car with the +-10 N m torque-estimate noise
        out["torque_noise_default_rms_le_0p06_bar"] = _at_most(_figure(results, "paper-torque-error", d, "rms_bar"), 0.06)
        out["torque_noise_default_within_0p1_ge_0p90"] = _at_least(
            _figure(results, "paper-torque-error", d, "within_0p1"), 0.90)
    if c:
        ratios = [_figure(results, "paper-combined", e, "ratio_to_reference") for e in _shipped_estimators(results)
                  if e in c.get("estimators", {})]
        out["combined_no_shipped_estimator_worse_than_reference"] = all(_at_most(r, 1.0) for r in ratios)
        out["combined_default_rms_le_0p06_bar"] = _at_most(_figure(results, "paper-combined", d, "rms_bar"), 0.06)
        out["combined_default_within_0p1_ge_0p90"] = _at_least(_figure(results, "paper-combined", d, "within_0p1"), 0.90)
    if i:
        out["convergence_from_1_bar_le_0p3_s"] = _at_most(_figure(results, "initial-error", d, "convergence_s"), 0.3)
    return out


def _fmt(x, spec):
    return "n/a" if x is None else format(x, spec)


def _print_table(results: dict, acceptance: dict) -> None:
    print(f"{'scenario':<20} {'MSE obs':>9} {'MSE luen':>9} {'MSE pred':>9} {'obs/ref':>9} "
          f"{'<=0.1bar':>9} {'conv s':>7} {'slip rms':>9} {'cascade':>8} {'MSE KF':>9}")
    for name, m in results.items():
        print(f"{name:<20} {_fmt(m['mse_observer'], '9.5f')} {_fmt(m['mse_luenberger'], '9.5f')} "
              f"{_fmt(m['mse_predictor'], '9.5f')} {_fmt(m['ratio_observer_predictor'], '9.3f')} "
              f"{_fmt(m['frac_within_0p1_bar'], '9.3f')} {_fmt(m['convergence_s'], '7.2f')} "
              f"{_fmt(m['slip_rms_rpm'], '9.2f')} {_fmt(m['slip_rms_rpm_cascade'], '8.2f')} "
              f"{_fmt(m['mse_kalman'], '9.5f')}")
    reference = _reference_estimator(results)
    names = sorted({e for m in results.values() for e in m.get("estimators", {})} - {reference}) + [reference]
    print("every estimator: MSE ratio to the reference predictor / RMS bar / share within 0.1 bar")
    print(f"{'scenario':<22}" + "".join(f"{n if n != reference else n + ' (reference)':>22}" for n in names))
    for name, m in results.items():
        cells = []
        for n in names:
            f = m.get("estimators", {}).get(n) or {}
            cells.append(f"{_fmt(f.get('ratio_to_reference'), '.2f')} / {_fmt(f.get('rms_bar'), '.3f')} / "
                         f"{_fmt(f.get('within_0p1'), '.2f')}")
        print(f"{name:<22}" + "".join(f"{c:>22}" for c in cells))
    print("paper (combined): observer/predictor MSE ~0.63; acceptance:")
    for k, v in acceptance.items():
        print(f"  {'yes' if v else 'NO ':<4} {k}")


# -- Monte Carlo -------------------------------------------------------------------------------------
# --actuator-spread: the car's actuator is one of these units (configs/default.yaml variations; None: the
# identified one) at an oil temperature drawn in this range (degC; the plant's reference is 80)
ACTUATOR_UNITS = (None, "actuator_unit_b", "actuator_unit_c")
OIL_TEMP_RANGE_DEGC = (20.0, 120.0)


def _draw(rng: np.random.Generator, cfg, spread_rng: np.random.Generator | None = None) -> dict:
    """One car: mechanics drawn in the design ranges from ``rng``; given ``spread_rng`` also its actuator unit
    and oil temperature, from that generator of their own, so draw k's mechanics are the same either way."""
    oc = cfg.observer
    draw: dict = {
        "friction_coefficient": float(rng.uniform(*oc.friction_coefficient_range)),
        "damping_nms_per_rad": float(rng.uniform(*oc.damping_range_nms_per_rad)),
        "passengers_kg": float(rng.uniform(*oc.passenger_mass_range_kg)),
        "estimate_random_nm": float(rng.uniform(0.0, oc.torque_error_max_nm)),
        "estimate_seed": int(rng.integers(0, 2**31 - 1)),
    }
    if spread_rng is not None:
        draw["actuator_unit"] = ACTUATOR_UNITS[int(spread_rng.integers(0, len(ACTUATOR_UNITS)))]
        draw["oil_temp_degC"] = float(spread_rng.uniform(*OIL_TEMP_RANGE_DEGC))
    return draw


def montecarlo_jobs(cfg, config_path: str | None, scenario_name: str, duration_s: float, draws: int, seed: int,
                    actuator_spread: bool = False) -> list[tuple]:
    """The Monte Carlo study's runs, one per car (``run_draw``'s argument), drawn from ``seed`` in order."""
    rng = np.random.default_rng(seed)
    spread_rng = np.random.default_rng([seed, 1]) if actuator_spread else None  # its own stream (see _draw)
    return [(config_path, scenario_name, duration_s, _draw(rng, cfg, spread_rng)) for _ in range(draws)]


def draw_scenario(base, draw: dict, duration_s: float):
    """The scenario of one car: ``base`` for ``duration_s`` (s) with the draw's plant (and actuator unit)."""
    plant = {"clutch": {"friction_coefficient": draw["friction_coefficient"],
                        "damping_nms_per_rad": draw["damping_nms_per_rad"]},
             "vehicle": {"passengers_kg": draw["passengers_kg"]},
             "engine": {"estimate_random_nm": draw["estimate_random_nm"], "estimate_seed": draw["estimate_seed"]}}
    variations: tuple[str, ...] = ()
    if "oil_temp_degC" in draw:
        plant["actuator"] = {"oil_temp_degC": draw["oil_temp_degC"]}
        variations = (draw["actuator_unit"],) if draw["actuator_unit"] else ()
    return dataclasses.replace(base, duration_s=duration_s, variations=variations, plant=plant)


def draw_figures(draw: dict, summary: dict) -> dict:
    """A car's record in montecarlo.json: its draw and its estimators' RMS (bar), from its run's summary."""
    m = estimator_metrics(summary)
    reference = SCHEDULED_REFERENCE_ESTIMATOR if SCHEDULED_REFERENCE_ESTIMATOR in m["estimators"] else REFERENCE_ESTIMATOR
    return {**draw, **{f"rms_{key}": (m["estimators"].get(name) or {}).get("rms_bar") for name, key in STUDY_NAMES},
            "rms_reference": m["estimators"][reference]["rms_bar"], "diverged": m["diverged"]}


def run_draw(job) -> dict:
    """One car of the Monte Carlo study in lockstep (``--engine lockstep``; top level: it is pickled)."""
    config_path, scenario_name, duration_s, draw = job
    scenario = draw_scenario(load_scenario(scenario_name), draw, duration_s)
    return draw_figures(draw, run_lockstep(load_bench_config(config_path), scenario, None).summary)


def run_draws_batch(chunk: list) -> list[dict]:
    """A chunk of cars on the batch engine (``hil.engines.batch``; compiled where ``hil.engines.fleet`` takes the
    run), one after the other in this process, the config and scenario read once (top level: it is pickled)."""
    engine, configs, bases, out = FleetEngine(), {}, {}, []
    for config_path, scenario_name, duration_s, draw in chunk:
        if config_path not in configs:
            configs[config_path] = load_bench_config(config_path)
        if scenario_name not in bases:
            bases[scenario_name] = load_scenario(scenario_name)
        scenario = draw_scenario(bases[scenario_name], draw, duration_s)
        result = engine.run(configs[config_path], scenario)
        out.append({**draw_figures(draw, result.summary), "engine_used": result.engine_used})
    return out


def montecarlo_draws(jobs: list, engine: str, max_workers: int | None, scheduler: str | None = None,
                     progress: bool = True) -> tuple[list[dict], int]:
    """Every car's record, in the order of ``jobs``, on ``engine`` (``batch`` or ``lockstep``), and the workers."""
    if engine == LOCKSTEP_ENGINE:
        return map_runs(run_draw, jobs, max_workers, scheduler=scheduler,
                        progress_label="study montecarlo (draws)" if progress else None)
    chunks, workers = map_runs(run_draws_batch, vehicle_chunks(jobs, max_workers), max_workers, scheduler=scheduler,
                               progress_label="study montecarlo (chunks of draws)" if progress else None)
    return [d for chunk in chunks for d in chunk], workers


def run_montecarlo(args) -> int:
    cfg = load_bench_config(args.config)
    spread = bool(getattr(args, "actuator_spread", False))
    engine = getattr(args, "engine", BATCH_ENGINE)
    problem = batch_problem(load_scenario(args.scenario)) if engine == BATCH_ENGINE else None
    if problem:
        raise ConfigError(problem)
    jobs = montecarlo_jobs(cfg, args.config, args.scenario, args.duration, args.draws, args.seed, spread)
    draws, _ = montecarlo_draws(jobs, engine, args.jobs, getattr(args, "scheduler", None))
    # which engine ran each car: the batch engine's compiled path, its Python nodes, or lockstep
    engines_used = dict(Counter(d.pop("engine_used", engine) for d in draws))
    summary = {}
    # rms_predictor: the TCU's predictor (scheduled by oil temperature where its model is); rms_reference: the
    # fixed reference predictor (``ref`` beside a scheduled one, else the predictor itself)
    for key in ("rms_observer", "rms_luenberger", "rms_predictor", "rms_kalman", "rms_reference"):
        x = np.asarray([d[key] for d in draws if d[key] is not None], dtype=float)
        summary[key] = ({"p50": float(np.percentile(x, 50)), "p95": float(np.percentile(x, 95)),
                         "max": float(np.max(x))} if x.size else {"p50": None, "p95": None, "max": None})
    diverged = int(sum(d["diverged"] for d in draws))
    p95_default = summary["rms_observer"]["p95"]
    result = {"scenario": args.scenario, "duration_s": args.duration, "draws": args.draws, "seed": args.seed,
              "actuator_spread": spread, "engine": engine, "engines_used": engines_used, "diverged": diverged,
              "summary": summary,
              # issue 10's Monte Carlo targets (meant with --actuator-spread --draws 1000)
              "acceptance": {"no_draw_diverged": diverged == 0,
                             "p95_rms_default_le_0p1_bar": p95_default is not None and p95_default <= 0.1},
              "runs": draws}
    os.makedirs(args.out, exist_ok=True)
    recorder.write_json(os.path.join(args.out, "montecarlo.json"), result)
    print(f"{args.draws} draws of mu, c, passengers, torque-error bound in the design ranges"
          f"{' and of the actuator unit and oil temperature' if spread else ''} "
          f"({args.scenario}, {args.duration} s each); diverged: {result['diverged']}")
    for key, s in summary.items():
        print(f"  {key:<16} p50 {_fmt(s['p50'], '.4f')}  p95 {_fmt(s['p95'], '.4f')}  max {_fmt(s['max'], '.4f')} bar")
    plot_path = os.path.join(args.out, "montecarlo.png")
    if available("matplotlib"):
        plot_montecarlo(montecarlo_plot_data(result), plot_path,
                        f"{args.draws} draws of {args.scenario}, {args.duration:g} s each"
                        f"{', actuator spread' if spread else ''}: RMS error per draw")
    else:
        print(plot_skipped(plot_path))
    return 1 if result["diverged"] else 0


# -- design trade-off --------------------------------------------------------------------------------
def run_tradeoff(args) -> int:
    """Sweep the paper's observer design (block-diagonal P; p11 scale x boundary layer eps) over scenarios:
    rejecting W vs correcting the actuator-model error (README "The observer")."""

    cfg = load_bench_config(args.config)
    scenarios = [load_scenario(name) for name in args.scenarios]
    grid = []
    for p11_scale in args.p11_scales:
        for eps in args.eps:
            # the paper's structure (block-diagonal P, the boundary layer as given): the sweep is of its two knobs
            oc = dataclasses.replace(cfg.observer, p11_scale=p11_scale, eps_radps=eps, robust_design="blockdiag",
                                     boundary_layer="fixed")
            point_cfg = dataclasses.replace(cfg, observer=oc)
            per = {}
            for scenario in scenarios:
                m = estimator_metrics(run_lockstep(point_cfg, scenario, None).summary)
                per[scenario.name] = {k: m[k] for k in ("mse_observer", "mse_luenberger", "mse_predictor",
                                                         "mse_kalman", "ratio_observer_predictor",
                                                         "ratio_luenberger_predictor")}
            grid.append({"p11_scale": p11_scale, "eps_radps": eps, "scenarios": per})
    os.makedirs(args.out, exist_ok=True)
    recorder.write_json(os.path.join(args.out, "tradeoff.json"), {"grid": grid})
    print(f"{'p11 x':>6} {'eps':>5}  " + "  ".join(f"{s.name + ' robust/luen/pred':>44}" for s in scenarios))
    for point in grid:
        cells = "  ".join(f"{m['mse_observer']:14.5f}{m['mse_luenberger']:15.5f}{m['mse_predictor']:15.5f}"
                          for m in point["scenarios"].values())
        print(f"{point['p11_scale']:6g} {point['eps_radps']:5g}  {cells}")
    plot_path = os.path.join(args.out, "tradeoff.png")
    if available("matplotlib"):
        plot_tradeoff(tradeoff_plot_data({"grid": grid}), plot_path)
    else:
        print(plot_skipped(plot_path))
    return 0
