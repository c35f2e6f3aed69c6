"""``hil batch PLAN.yaml --out DIR [--jobs N]``: a grid of lockstep runs in parallel -> batch.json, batch.csv.

A plan names scenarios and, optionally, grid axes; every combination is one run::

    name: mu-sweep
    scenarios: [paper-combined, initial-error]     # names or files
    variations: [[], [mu_low], [mu_high]]         # optional axis: lists of plant variations (config)
    configs:                                      # optional axis: named config overrides
      default: {}
      strong-gains: {observer: {p11_scale: 10}}
    duration_s: 10                                # optional, for every run
    keep_runs: true                               # optional: each run's directory under DIR/runs/
    headline: ratio_observer_predictor            # optional: the figure batch.png shows per run (default)

Per run, ``batch.json`` holds its key figures (the estimators' MSE and within-0.1-bar share over the
estimation window of ``hil.core.metrics``, the same as the run's summary.json; every estimator's figures
under ``estimators``; slip error, frames, E2E fail-safe entries, diagnosis) and the scenario's ``checks:`` results;
``batch.csv`` is the same as one row per run, for a spreadsheet or pandas; ``batch.png`` (matplotlib) one bar per run
of the plan's ``headline`` figure and every estimator's RMS (``hil.core.batch_plot``). Runs are deterministic
(lockstep), so a batch gives the same numbers on every machine, with any ``--jobs`` and on a dask cluster
(``--scheduler tcp://HOST:PORT``, ``hil.engines.pool``). By default the runs go on the batch engine
(``hil.engines.batch``: the same nodes on DBC-quantised signals, no frames, the figures of the lockstep runs;
no ``keep_runs``, no scenario with faults, floods or controls); ``--engine lockstep`` runs each with its CAN
frames. Exit 1 if any
run fails a check, 2 on a bad plan (all of it is checked before the first run).
"""
from __future__ import annotations

import csv
import dataclasses
import math
import os

from hil.core import recorder
from hil.core.batch_plot import DEFAULT_HEADLINE, HEADLINE_UNITS, batch_plot_data, plot_batch
from hil.core.checks import bench_checks, evaluate
from hil.core.config import ConfigError, load_bench_config, read_yaml, with_overrides
from hil.core.config_loader import find_file
from hil.core.extras import available, plot_skipped
from hil.core.faults import check_faults
from hil.core.plant_assembly import scenario_plant_params
from hil.core.scenario import duration_problem, load_scenario
from hil.engines.batch import BATCH_ENGINE, ENGINES, batch_problem, vehicle_chunks
from hil.engines.fleet import FleetEngine
from hil.engines.lockstep import run_lockstep
from hil.engines.pool import map_runs
from hil.studies.paper import estimator_metrics
from tcc_can.codec import Codec

PLAN_KEYS = ("name", "scenarios", "variations", "configs", "duration_s", "keep_runs", "headline")
CSV_COLUMNS = ("run", "scenario", "variations", "config", "mse_observer", "mse_luenberger", "mse_predictor",
               "mse_kalman", "ratio_observer_predictor", "frac_within_0p1_bar", "slip_rms_rpm",
               "slip_steady_rms_rpm", "frames_rejected", "failsafe_entries", "diagnosis_state", "checks_failed")




def load_plan(path: str) -> dict:
    """Read and check a plan; returns ``{"name", "jobs": [...], "keep_runs", "headline"}``; errors name
    ``PLAN: key``."""

    data = read_yaml(find_file(path))  # a plan file, or a packaged one (configs/batch/...)
    unknown = sorted(set(data) - set(PLAN_KEYS))
    if unknown:
        raise ConfigError(f"{path}: {unknown[0]}: unknown key (known: {', '.join(PLAN_KEYS)})")
    scenarios = data.get("scenarios")
    if not isinstance(scenarios, list) or not scenarios or not all(isinstance(s, str) for s in scenarios):
        raise ConfigError(f"{path}: scenarios: expected a non-empty list of scenario names or files")
    variations = data.get("variations", [[]])
    if not isinstance(variations, list) or not variations or not all(
            isinstance(v, list) and all(isinstance(x, str) for x in v) for v in variations):
        raise ConfigError(f"{path}: variations: expected a list of lists of variation names, e.g. [[], [mu_low]]")
    configs = data.get("configs", {"default": {}})
    if not isinstance(configs, dict) or not configs:
        raise ConfigError(f"{path}: configs: expected a mapping of name -> config overrides")
    duration = data.get("duration_s")
    if duration is not None and (isinstance(duration, bool) or not isinstance(duration, (int, float))
                                 or not 0 < duration < math.inf):
        raise ConfigError(f"{path}: duration_s: expected a time > 0 s, finite, got {duration!r}")
    headline = data.get("headline", DEFAULT_HEADLINE)
    if headline not in HEADLINE_UNITS:
        raise ConfigError(f"{path}: headline: {headline!r} is not a run figure (known: {', '.join(HEADLINE_UNITS)})")
    jobs = []
    for scenario_name in scenarios:
        scenario = load_scenario(scenario_name)
        for variation_list in variations:
            for config_name, overrides in configs.items():
                run = "__".join([scenario.name] + list(variation_list) + ([str(config_name)] if len(configs) > 1 else []))
                jobs.append({"run": run, "scenario": scenario_name, "variations": list(variation_list),
                             "config": str(config_name), "overrides": overrides or {},
                             "duration_s": float(duration) if duration is not None else None})
    names = [j["run"] for j in jobs]
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: two runs would be named alike (a scenario listed twice?)")
    return {"name": str(data.get("name", os.path.splitext(os.path.basename(path))[0])), "jobs": jobs,
            "keep_runs": bool(data.get("keep_runs", False)), "headline": headline}


def _prepare(config_path: str | None, plan_path: str, job: dict):
    """The run's config and scenario (raises ConfigError naming the plan's entry)."""

    cfg = with_overrides(load_bench_config(config_path), job["overrides"], f"{plan_path}: configs.{job['config']}",
                         relative_to=os.path.dirname(find_file(plan_path)))
    scenario = load_scenario(job["scenario"])
    scenario = dataclasses.replace(scenario, variations=tuple(scenario.variations) + tuple(job["variations"]),
                                   duration_s=job["duration_s"] or scenario.duration_s)
    problem = duration_problem(scenario.duration_s, cfg.tcu.cycle_s)
    if problem:
        raise ConfigError(f"{plan_path}: duration_s: {problem}")
    scenario_plant_params(cfg, scenario)  # unknown variations fail here, before any run
    check_faults(scenario, Codec.from_dbc())
    return cfg, scenario


def run_job(args: tuple) -> dict:
    """One run of the batch in lockstep (``--engine lockstep``; top level: it runs in a worker process)."""

    config_path, plan_path, job, run_dir = args
    cfg, scenario = _prepare(config_path, plan_path, job)
    return _run_record(job, scenario, run_lockstep(cfg, scenario, run_dir).summary)


def run_jobs_batch(chunk: list) -> list[dict]:
    """A chunk of the batch's runs on the batch engine (compiled where ``hil.engines.fleet`` takes the run), one
    after the other (top level: it is pickled)."""
    engine, out = FleetEngine(), []
    for config_path, plan_path, job, _ in chunk:
        cfg, scenario = _prepare(config_path, plan_path, job)
        out.append(_run_record(job, scenario, engine.run(cfg, scenario).summary))
    return out


def _run_record(job: dict, scenario, summary: dict) -> dict:
    """A run's record in batch.json: its key figures and check results, from its summary."""
    metrics = estimator_metrics(summary)
    outcomes = bench_checks(summary, scenario) + [(c.describe(), evaluate(c, summary)) for c in scenario.checks]
    diagnosis = summary.get("diagnosis") or {}
    return {**{k: job[k] for k in ("run", "scenario", "variations", "config")},
            "metrics": {k: metrics[k] for k in ("mse_observer", "mse_luenberger", "mse_predictor", "mse_kalman",
                                                "ratio_observer_predictor", "frac_within_0p1_bar",
                                                "convergence_s", "diverged")},
            "estimators": metrics["estimators"],
            "slip_rms_rpm": summary["slip_error_rpm"].get("rms"),
            "slip_steady_rms_rpm": summary["slip_error_rpm"].get("steady_rms"),
            "frames_rejected": summary["frames"]["rejected"],
            "failsafe_entries": (summary.get("e2e") or {}).get("failsafe_entries"),
            "diagnosis_state": diagnosis.get("state"),
            "checks_passed": [name for name, message in outcomes if not message],
            "checks_failed": [message for _, message in outcomes if message]}


def _csv_row(r: dict) -> list:
    m = r["metrics"]
    values = {"run": r["run"], "scenario": r["scenario"], "variations": "+".join(r["variations"]),
              "config": r["config"], **{k: m[k] for k in ("mse_observer", "mse_luenberger", "mse_predictor",
                                                          "mse_kalman", "ratio_observer_predictor",
                                                          "frac_within_0p1_bar")},
              "slip_rms_rpm": r["slip_rms_rpm"], "slip_steady_rms_rpm": r["slip_steady_rms_rpm"],
              "frames_rejected": r["frames_rejected"], "failsafe_entries": r["failsafe_entries"],
              "diagnosis_state": r["diagnosis_state"], "checks_failed": "; ".join(r["checks_failed"])}
    return ["" if values[c] is None else (f"{values[c]:.6g}" if isinstance(values[c], float) else values[c])
            for c in CSV_COLUMNS]


def run_batch_cmd(args) -> int:
    plan = load_plan(args.plan)
    engine = getattr(args, "engine", BATCH_ENGINE)
    if engine == BATCH_ENGINE and plan["keep_runs"]:
        raise ConfigError(f"{args.plan}: keep_runs: the batch engine writes no run directories: use --engine lockstep")
    for job in plan["jobs"]:  # the whole plan checks out before the first run
        _, scenario = _prepare(args.config, args.plan, job)
        problem = batch_problem(scenario) if engine == BATCH_ENGINE else None
        if problem:
            raise ConfigError(f"{args.plan}: {problem}")
    keep = os.path.join(args.out, "runs") if plan["keep_runs"] else None
    work = [(args.config, args.plan, job, keep and os.path.join(keep, job["run"])) for job in plan["jobs"]]
    if engine == BATCH_ENGINE:
        chunks, workers = map_runs(run_jobs_batch, vehicle_chunks(work, args.jobs), args.jobs, scheduler=args.scheduler,
                                   progress_label="batch (chunks of runs)")
        results = [r for chunk in chunks for r in chunk]
    else:
        results, workers = map_runs(run_job, work, args.jobs, scheduler=args.scheduler, progress_label="batch (runs)")
    os.makedirs(args.out, exist_ok=True)
    batch = {"plan": plan["name"], "plan_file": os.path.abspath(args.plan), "engine": engine, "headline": plan["headline"],
             "runs": results}
    recorder.write_json(os.path.join(args.out, "batch.json"), batch)
    with open(os.path.join(args.out, "batch.csv"), "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        writer.writerows(_csv_row(r) for r in results)
    failed = [r for r in results if r["checks_failed"]]
    print(f"{'run':<48} {'MSE robust':>10} {'MSE pred':>9} {'ratio':>6} {'slip rms':>9}  checks")
    for r in results:
        m = r["metrics"]
        ratio = m["ratio_observer_predictor"]
        print(f"{r['run']:<48} {m['mse_observer']:10.5f} {m['mse_predictor']:9.5f} "
              f"{(ratio if ratio is not None else float('nan')):6.3f} "
              f"{(r['slip_rms_rpm'] if r['slip_rms_rpm'] is not None else float('nan')):9.2f}  "
              f"{'FAIL: ' + '; '.join(r['checks_failed']) if r['checks_failed'] else 'pass'}")
    print(f"{len(results)} runs ({workers} workers), {len(failed)} failed a check; written "
          f"{os.path.join(args.out, 'batch.json')} and batch.csv")
    plot_path = os.path.join(args.out, "batch.png")
    if available("matplotlib"):
        plot_batch(batch_plot_data(batch), plot_path, f"batch {plan['name']}: {plan['headline']} per run")
    else:
        print(plot_skipped(plot_path))
    return 1 if failed else 0


def add_arguments(p) -> None:
    p.add_argument("plan", help="plan YAML: scenarios and optional variations / configs axes")
    p.add_argument("--out", required=True, help="directory for batch.json, batch.csv, batch.png and the runs")
    p.add_argument("--jobs", type=int, help="worker processes (default: CPU count)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this dask.distributed scheduler's workers (extra [dask]) instead of --jobs here")
    p.add_argument("--config", help="bench config the plan's overrides apply to")
    p.add_argument("--engine", choices=ENGINES, default=BATCH_ENGINE,
                   help="batch: the nodes on DBC-quantised signals, no frames (default; hil.engines.batch); "
                        "lockstep: each run a full lockstep run with CAN frames (needed for keep_runs and faults)")
    p.set_defaults(func=run_batch_cmd)
