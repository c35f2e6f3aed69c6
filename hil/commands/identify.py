"""``hil identify``: excite the actuator over the bus, fit the paper's models, write ``model.yaml``.

Over the bus (default, lockstep): the TCU node in identification mode sends a multisine duty schedule
on ``TCU_TccCommand``; the plant applies it. Each realisation is played twice: the first period lets
transients die, the second is recorded. Realisation A (seed) is the fitting set, B (seed + 1) the validation set.

The measured pressure (``--sensor``): ``rig`` (default) is the data as a rig gives it, the bench frame
``BENCH_PressureSensor`` (the transducer of ``plant_node.pressure_sensor``: lag, noise, quantisation) with the
plant's PWM ripple on (``--pwm-ripple``, the actuator option ``pwm_ripple``: the coil sees the on/off PWM);
the models are fitted to it and scored against it and against the truth (``BENCH_PressureTrue`` of the same
run: ``metrics_against_truth`` in model.yaml). ``none`` fits the truth of the averaged plant, the experiment
``configs/actuator_model.yaml`` (the TCU's default model) comes from.

Excitation (paper Sec. 3: 50 sines in 0-10 Hz, N = 1024 at 100 Hz, "various combinations of amplitudes"):
by default the line amplitudes fall as ``f^-1/2`` (``--line-amplitudes pink``: power per line ~ 1/f) and
the multisine is centred at ``--center`` 65 % with a peak deviation of 30 % (35-95 % duty, the actuator's
whole 0-3.7 bar range), while the model offset ``u_off`` stays 60 %. Measured on this plant, the paper's
flat 60 +- 30 % design puts 90 % of its power above 1 Hz, where the valve's response to large fast swings
is 10-25 % below its steady-state map, and only 5 % of its samples above 75 % duty, so the models'
static gains came out 0.5 bar low at 75 % and 0.9-1.1 bar low at 90 %; ``--line-amplitudes flat
--center 60`` reproduces it.

Steady state (``--static-from-staircase``, off by default): after the multisine the TCU plays an
up-and-down duty staircase (``--staircase-range``, ``--staircase-step``; each level ramped in over 0.2 s,
held 0.5 s in all, the last 0.2 s averaged), the measured steady-state map the paper's Fig. 5 compares
with. The Hammerstein ``phi`` is then fitted to it and only the 2nd-order dynamics to the multisine, with
unit static gain (``identification.fit_hammerstein_static``). Measured: exact at 75 / 90 %, but no better
on the validation multisine nor over the 45-90 % map than the default one-experiment fit (its polynomial
cannot follow the 60-63 % dead band), hence off.
Hysteresis (``--play-max-pct``, default 0 = off, the paper's Eq. 3): the Hammerstein model may put a play
operator (backlash of half-width h on the duty, ``actuator_model.DutyPlay``) in front of ``phi``; h is
chosen on the validation set from 0, ``--play-step-pct``, ... ``--play-max-pct`` (kept > 0 only if it
lowers the validation simulation MSE by more than 1 %). Not with the staircase. Off by default because,
measured, it helps only while the duty does not dither: with any torque-estimate noise the slip
controller's small fast duty reversals wash the valve's hysteresis out and the play model is worse
(README, "Hysteresis").
Oil temperature (``--oil-temps-degC 20,80,120``): the same experiment with the plant's oil at each temperature
(``plant.actuator.oil_temp_degC``), each model written to ``DIR/oil_<T>degC/`` as a plain run writes it, and
ONE model file ``DIR/model.yaml`` holding them all under ``oil_temperature_schedule`` (their residuals
included), its top level the model at ``--reference-oil-temp-degC`` (80, the plant's default), so the file also
loads as that model. With ``--schedule-phi best-map`` (the default) each temperature is identified twice, with
``phi`` from the multisine and from the staircase (``--static-from-staircase``), and the point keeps the model
whose static curve is closer to the plant's steady-state map over 45-90 % duty (``steady_state.mse`` of each
model file; measured: the multisine at 80 and 120 degC, the staircase at 20 degC, where the slow, lightly damped
cold valve gives the multisine fit a static curve 0.17 bar low at 75 %). The TCU schedules its predictor by the temperature on ``PT_TransStatus``
(``tcu_emulator.oil_temperature_schedule``).
Offline: ``--from-csv FILE`` (columns ``t_s, duty_pct, pressure_bar``) fits recorded data, e.g. from a real
bench; its second half is the validation set (no staircase: one-experiment fit).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os

import numpy as np
import yaml

from hil.core.bench_pressure import BenchPressureRecord
from hil.core.config import load_bench_config
from hil.core.extras import available, plot_skipped
from hil.core.identification_plot import identification_plot_data, plot_identification
from hil.core.plant_assembly import scenario_plant_params
from hil.core.scenario import load_scenario, with_duration
from hil.engines.lockstep import run_lockstep
from hil.studies.actuator_check import steady_state_map
from tcc_can import messages
from tcc_can.codec import Codec
from tcu_design import identification as ident
from tcu_emulator.actuator_model import actuator_from_dict

MODEL_FILE = "model.yaml"
DATA_FILE = "identification_data.csv"


STAIRCASE_HOLD_S, STAIRCASE_RAMP_S, STAIRCASE_AVERAGE_S = 0.5, 0.2, 0.2


def excitation_schedule(seed: int, n_samples: int, amplitude_pct: float, offset_pct: float,
                        settle_samples: int, line_amplitudes: str = "flat") -> tuple[np.ndarray, slice, slice]:
    """Duty sequence: settle at the offset, A twice, B twice; the slices pick the recorded periods."""
    a = ident.multisine(n_samples=n_samples, offset_pct=offset_pct, amplitude_pct=amplitude_pct, seed=seed,
                        line_amplitudes=line_amplitudes)
    b = ident.multisine(n_samples=n_samples, offset_pct=offset_pct, amplitude_pct=amplitude_pct, seed=seed + 1,
                        line_amplitudes=line_amplitudes)
    settle = np.full(settle_samples, offset_pct)
    schedule = np.concatenate([settle, a, a, b, b])
    fit = slice(settle_samples + n_samples, settle_samples + 2 * n_samples)
    val = slice(settle_samples + 3 * n_samples, settle_samples + 4 * n_samples)
    return schedule, fit, val


def staircase_schedule(lo_pct: float, hi_pct: float, step_pct: float, cycle_s: float, start_pct: float,
                       first_sample: int) -> tuple[np.ndarray, np.ndarray, list[slice], slice]:
    """Up-and-down staircase appended at ``first_sample`` of the schedule, preceded by one hold at
    ``lo - step`` (so the first level is approached from below).

    Returns ``(duty, levels, windows, part)``: the duty to append, the levels, each level's averaging
    window as a slice of the whole schedule, and the slice of the whole staircase.
    """
    hold = int(round(STAIRCASE_HOLD_S / cycle_s))
    ramp = int(round(STAIRCASE_RAMP_S / cycle_s))
    avg = int(round(STAIRCASE_AVERAGE_S / cycle_s))
    levels = ident.staircase_levels(lo_pct, hi_pct, step_pct)
    pre = max(lo_pct - step_pct, 0.0)
    duty, windows = ident.staircase(np.concatenate([[pre], levels]), hold, ramp, avg, start_pct=start_pct)
    shifted = [slice(first_sample + w.start, first_sample + w.stop) for w in windows[1:]]
    return duty, levels, shifted, slice(first_sample, first_sample + duty.size)


SENSORS = ("rig", "none")  # --sensor: the rig's transducer (BENCH_PressureSensor), or the truth


def record_over_bus(cfg, schedule: np.ndarray, scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Play ``schedule`` (one duty per 10 ms cycle) in lockstep; return ``(t_s, duty_pct, true_bar,
    sensed_bar)``: the TCU's log (the truth it logs from ``BENCH_PressureTrue``) and what a bench logger
    reads on ``BENCH_PressureSensor`` at the same times (NaN where the plant sends no sensor frame)."""
    codec = Codec.from_dbc()
    bench = BenchPressureRecord(codec, cfg.tcu.cycle_s)
    scenario = with_duration(scenario, len(schedule) * cfg.tcu.cycle_s)
    result = run_lockstep(cfg, scenario, None, codec=codec, duty_schedule=[float(d) for d in schedule],
                          write_files=False, bench_listener=bench)
    signals = result.signals
    t = signals["t_s"]
    return t, signals["duty_pct"], signals["pressure_true_bar"], bench.series(messages.PRESSURE_SENSOR, t)


def with_pwm_ripple(cfg, on: bool):
    """``cfg`` with the plant actuator's PWM ripple option set to ``on``."""
    actuator = dataclasses.replace(cfg.plant.actuator, pwm_ripple=on)
    return dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, actuator=actuator))


def with_oil_temp(cfg, oil_temp_degC: float):
    """``cfg`` with the plant actuator's oil at ``oil_temp_degC`` (degC)."""
    actuator = dataclasses.replace(cfg.plant.actuator, oil_temp_degC=oil_temp_degC)
    return dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, actuator=actuator))


def oil_temps(text: str) -> tuple[float, ...]:
    """``--oil-temps-degC``: 1-3 comma-separated finite temperatures (degC), increasing."""
    try:
        temps = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected temperatures in degC separated by commas, got {text!r}") from None
    if not 1 <= len(temps) <= 3 or not all(math.isfinite(t) for t in temps) or any(
            b <= a for a, b in zip(temps, temps[1:])):
        raise argparse.ArgumentTypeError(f"expected 1 to 3 finite increasing temperatures, got {text!r}")
    return temps


def run_identify(args) -> int:
    cfg = load_bench_config(args.config)
    temps = args.oil_temps_degC
    if not temps:
        return identify_once(args, cfg, args.out)
    if args.from_csv:
        raise ValueError("--oil-temps-degC runs the bus experiment at each temperature; a CSV holds one")
    reference = args.reference_oil_temp_degC
    if reference not in temps:
        raise ValueError(f"--reference-oil-temp-degC {reference:g} must be one of --oil-temps-degC "
                         f"({', '.join(f'{t:g}' for t in temps)})")
    choices = {"multisine": (False,), "staircase": (True,), "best-map": (False, True)}[args.schedule_phi]
    points = []
    for temp in temps:
        candidates = []
        for staircase in choices:
            out = os.path.join(args.out, f"oil_{temp:g}degC" + ("_staircase" if staircase else ""))
            print(f"-- oil at {temp:g} degC{', phi from the staircase' if staircase else ''} -> {out}")
            identify_once(argparse.Namespace(**{**vars(args), "static_from_staircase": staircase}),
                          with_oil_temp(cfg, temp), out)
            with open(os.path.join(out, MODEL_FILE), encoding="utf-8") as fh:
                candidates.append(yaml.safe_load(fh))
        best = min(candidates, key=map_mse_45_90)
        best.setdefault("source", {})["oil_temp_degC"] = temp
        points.append((temp, best))
    path = ident.write_scheduled_model_yaml(points, reference, os.path.join(args.out, MODEL_FILE))
    print(f"scheduled model (oil_temperature_schedule, reference {reference:g} degC) written to {path}")
    print(f"{'oil degC':>8} {'Hammerstein one-step MSE fit / val.':>38} {'free-run val.':>14} {'f_n Hz':>7} {'zeta':>6} "
          f"{'map MSE 45-90 %':>16}  phi from")
    for temp, model in points:
        fit, val, ham = model["metrics"]["fit"], model["metrics"]["validation"], model["hammerstein"]
        print(f"{temp:8g} {fit['mse_hammerstein']:>24.5f} / {val['mse_hammerstein']:.5f} "
              f"{val['sim_mse_hammerstein']:>14.5f} {ham['natural_frequency_hz']:7.2f} {ham['damping']:6.3f} "
              f"{map_mse_45_90(model):16.4f}  {ham.get('phi_source', 'multisine')}")
    return 0


def map_mse_45_90(model: dict) -> float:
    """A model file's Hammerstein static curve against the plant's steady-state map over 45-90 % duty (bar^2)."""
    steady, actuator = model["steady_state"], actuator_from_dict(model)
    pairs = [(d, p) for d, p in zip(steady["map_duty_pct"], steady["map_pressure_bar"]) if 45.0 <= d <= 90.0]
    return float(np.mean([(actuator.static_pressure_bar(d) - p) ** 2 for d, p in pairs]))


def identify_once(args, cfg, out: str) -> int:
    """One identification experiment (or a CSV) with ``cfg``; the model and its data written to ``out``."""
    sensor = args.sensor
    ripple = (sensor == "rig") if args.pwm_ripple is None else bool(args.pwm_ripple)
    if args.from_csv and (args.pwm_ripple is not None or sensor != "rig"):
        raise ValueError("--sensor and --pwm-ripple choose the bus experiment's data; a CSV holds its own")
    if not args.from_csv and sensor == "rig" and not (cfg.plant_node.publish_bench_frame
                                                      and cfg.plant_node.pressure_sensor.publish):
        raise ValueError("--sensor rig needs the plant's BENCH_PressureSensor frame "
                         "(plant_node.pressure_sensor.publish: true); or use --sensor none")
    os.makedirs(out, exist_ok=True)
    notes: list[str] = []
    center = args.offset if args.center is None else args.center
    use_staircase = bool(args.static_from_staircase)
    if use_staircase and args.from_csv:
        raise ValueError("--static-from-staircase needs the bus (a CSV holds no staircase); "
                         "drop it or use --no-static-from-staircase")
    lo, hi = args.staircase_range
    if not (0.0 <= args.play_max_pct <= 20.0 and args.play_step_pct > 0.0):
        raise ValueError("--play-max-pct needs 0..20 (% duty) and --play-step-pct > 0")
    if use_staircase and args.play_max_pct > 0.0:
        raise ValueError("--play-max-pct > 0 cannot be combined with --static-from-staircase "
                         "(a steady-state map has no hysteresis direction to fit)")
    if use_staircase and not (0.0 <= lo < hi <= 100.0 and args.staircase_step > 0.0):
        raise ValueError("--staircase-range needs 0 <= LO < HI <= 100 and --staircase-step > 0")
    static_u = static_p = None
    staircase_info = None
    truth = None  # (fit, validation) true pressure where the models are fitted to the sensor's reading
    measurement = None
    if args.from_csv:
        t, u, p = ident.read_identification_csv(args.from_csv)
        dt = float(np.median(np.diff(t)))
        half = len(u) // 2
        fit_u, fit_p, val_u, val_p = u[:half], p[:half], u[half:], p[half:]
        source = {"from_csv": os.path.abspath(args.from_csv)}
        map_u = map_p = None
    else:
        scenario = load_scenario(args.scenario)
        schedule, fit, val = excitation_schedule(args.seed, args.samples, args.amplitude, center,
                                                 settle_samples=200, line_amplitudes=args.line_amplitudes)
        stair = None
        if use_staircase:
            duty, levels, windows, stair = staircase_schedule(lo, hi, args.staircase_step, cfg.tcu.cycle_s,
                                                              float(schedule[-1]), schedule.size)
            schedule = np.concatenate([schedule, duty])
        if ripple != cfg.plant.actuator.pwm_ripple:
            cfg = with_pwm_ripple(cfg, ripple)
        t, u, p_true, p_sensed = record_over_bus(cfg, schedule, scenario)
        p = p_sensed if sensor == "rig" else p_true
        dt = cfg.tcu.cycle_s
        fit_u, fit_p, val_u, val_p = u[fit], p[fit], u[val], p[val]
        if sensor == "rig":
            truth = (p_true[fit], p_true[val])
        if sensor == "rig" or ripple:
            measurement = {"pressure": messages.PRESSURE_SENSOR if sensor == "rig" else messages.PRESSURE_TRUE,
                           "pwm_ripple": ripple}
            if sensor == "rig":
                measurement["sensor"] = dataclasses.asdict(cfg.plant_node.pressure_sensor)
        if use_staircase:
            static_u, static_p = levels, ident.staircase_means(p, windows)
            staircase_info = {"levels_pct": [float(x) for x in levels], "hold_s": STAIRCASE_HOLD_S,
                              "ramp_s": STAIRCASE_RAMP_S, "average_s": STAIRCASE_AVERAGE_S,
                              "order": "up then down, first level approached from below"}
        source = {"scenario": scenario.name, "bus": "lockstep virtual"}
        ident_write_csv(os.path.join(out, DATA_FILE), t, u, p, fit, val, stair,
                        true_bar=p_true if sensor == "rig" else None)
        plant_params = scenario_plant_params(cfg, scenario)
        map_u = np.arange(40.0, 100.1, 1.0)
        map_p = steady_state_map(plant_params.actuator, map_u)
    widths = [round(float(h), 6) for h in np.arange(0.0, args.play_max_pct + 1e-9, args.play_step_pct)]
    result = ident.identify(fit_u, fit_p, val_u, val_p, dt, na=args.na, nb=args.na,
                            u_offset_pct=args.offset, poly_degrees=range(0, args.max_degree + 1),
                            static_duty=static_u, static_pressure=static_p, play_halfwidths_pct=widths)
    excitation = {"seed": args.seed, "n_samples": args.samples, "n_sines": 50, "band_hz": [0.0, 10.0],
                  "offset_pct": center, "amplitude_pct": args.amplitude, "phases": "random",
                  "line_amplitudes": args.line_amplitudes, "model_u_offset_pct": args.offset}
    if staircase_info is not None:
        excitation["staircase"] = staircase_info
    extra = {"excitation": excitation, "source": source}
    truth_metrics = None
    if measurement is not None:
        extra["measurement"] = measurement
    if truth is not None:
        truth_metrics = {"fit": ident.metrics_on(result, fit_u, truth[0]),
                         "validation": ident.metrics_on(result, val_u, truth[1])}
        extra["metrics_against_truth"] = {part: {k: (int(v) if k == "n_samples" else float(v))
                                                 for k, v in m.items()} for part, m in truth_metrics.items()}
    steady = None
    if map_u is not None and map_p is not None:
        steady = ident.steady_state_comparison(result, map_u, map_p)
        extra["steady_state"] = {
            "map_duty_pct": [float(x) for x in map_u],
            "map_pressure_bar": [round(float(x), 4) for x in map_p],
            "mse": {k: float(v) for k, v in steady["mse"].items()},
            "error_at_75_90_pct": _errors_at(steady, (75.0, 90.0)),
        }
    path = ident.write_model_yaml(result, os.path.join(out, MODEL_FILE), extra)
    _print(result, steady, path, notes, truth_metrics, measurement)
    plot_path = os.path.join(out, "identification.png")
    if available("matplotlib"):
        plot_identification(identification_plot_data(result, steady, val_u, val_p), plot_path)
    else:
        print(plot_skipped(plot_path))
    return 0


def _errors_at(steady: dict, duties) -> dict:
    out = {}
    for d in duties:
        i = int(np.argmin(np.abs(steady["duty_pct"] - d)))
        out[f"{d:g}"] = {m: round(float(steady[m][i] - steady["measured_bar"][i]), 4)
                         for m in ("arx10", "reduced", "hammerstein")}
    return out


def ident_write_csv(path, t, u, p, fit: slice, val: slice, staircase: slice | None = None,
                    true_bar: np.ndarray | None = None) -> None:
    """The experiment's data: ``t_s, duty_pct, pressure_bar`` (what was fitted; ``hil identify --from-csv``
    reads it back), ``set``; with ``true_bar`` (fitted to a sensor's reading) also ``pressure_true_bar``."""
    role = np.full(len(t), "settle", dtype=object)
    role[fit] = "fit"
    role[val] = "validation"
    if staircase is not None:
        role[staircase] = "staircase"
    with open(path, "w", encoding="utf-8") as fh:
        if true_bar is None:
            fh.write("t_s,duty_pct,pressure_bar,set\n")
            for ti, ui, pi, ri in zip(t, u, p, role):
                fh.write(f"{ti:.4f},{ui:.4f},{pi:.5f},{ri}\n")
        else:
            fh.write("t_s,duty_pct,pressure_bar,set,pressure_true_bar\n")
            for ti, ui, pi, ri, qi in zip(t, u, p, role, true_bar):
                fh.write(f"{ti:.4f},{ui:.4f},{pi:.5f},{ri},{qi:.5f}\n")


def _print_metrics(title: str, m: dict) -> None:
    print(f"{title:<50} fit        validation   paper")
    for key, paper in (("mse_arx10", "0.2376"), ("mse_reduced", "-"), ("mse_hammerstein", "0.1308")):
        print(f"  {key:<18} {m['fit'][key]:>28.5f} {m['validation'][key]:>12.5f}   {paper}")
    for key in ("sim_mse_arx10", "sim_mse_reduced", "sim_mse_hammerstein"):
        print(f"  {key:<18} {m['fit'][key]:>28.5f} {m['validation'][key]:>12.5f}")


def _print(result, steady, path, notes, truth_metrics=None, measurement=None) -> None:
    print(f"model written to {path}")
    if measurement is not None:
        sensor = measurement.get("sensor")
        text = ("the rig's transducer (" + ", ".join(f"{k} {v:g}" for k, v in sensor.items()
                                                     if k not in ("publish", "seed")) + ")") if sensor else "the truth"
        print(f"fitted to {measurement['pressure']}: {text}; plant PWM ripple "
              f"{'on' if measurement['pwm_ripple'] else 'off'}")
    if truth_metrics is None:
        _print_metrics("mean square one-step prediction residual (bar^2)", result.metrics)
    else:
        _print_metrics("residual against the sensed data (fitted) (bar^2)", result.metrics)
        _print_metrics("residual against the truth (BENCH_PressureTrue) (bar^2)", truth_metrics)
    print(f"reduced 2nd order: {result.reduced.natural_frequency_hz:.2f} Hz, damping {result.reduced.damping:.3f}; "
          f"Hammerstein: {result.hammerstein_natural_frequency_hz:.2f} Hz, damping {result.hammerstein_damping:.3f}, "
          f"phi degree {result.hammerstein.degree}")
    if result.play_scores is not None:
        h = result.hammerstein.play_halfwidth_pct
        print(f"Hammerstein play operator: half-width {h:g} % (validation simulation MSE "
              f"{result.play_scores[h]['sim_mse']:.5f} bar^2; without play {result.play_scores[0.0]['sim_mse']:.5f})")
    if result.static_experiment is not None:
        se = result.static_experiment
        print(f"phi from the staircase ({len(se['duty_pct'])} steady-state points, "
              f"{min(se['duty_pct']):g}-{max(se['duty_pct']):g} %): rms residual {se['rms_residual_bar']:.3f} bar")
    if steady is not None:
        print("steady-state map MSE vs plant (bar^2): " + ", ".join(f"{k} {v:.4f}" for k, v in steady["mse"].items()))
        sel = (steady["duty_pct"] >= 45.0) & (steady["duty_pct"] <= 90.0)
        print("  over 45-90 %: " + ", ".join(
            f"{k} {np.mean((steady[k][sel] - steady['measured_bar'][sel]) ** 2):.4f}"
            for k in ("arx10", "reduced", "hammerstein")))
        for d, errs in _errors_at(steady, (75.0, 90.0)).items():
            print(f"  model - plant at {d} % duty (bar): " + ", ".join(f"{k} {v:+.3f}" for k, v in errs.items()))
    for note in list(result.notes) + notes:
        print(f"note: {note}")


def add_arguments(p) -> None:
    p.add_argument("--out", required=True, help="output directory (model.yaml, data, plots)")
    p.add_argument("--from-csv", help="fit recorded data (columns t_s, duty_pct, pressure_bar) instead")
    p.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    p.add_argument("--scenario", default="identification", help="the excitation run's scenario (name or file)")
    p.add_argument("--sensor", choices=SENSORS, default="rig",
                   help="measured pressure: rig = BENCH_PressureSensor, the transducer of plant_node.pressure_sensor "
                        "(default); none = the truth, BENCH_PressureTrue (how configs/actuator_model.yaml was made)")
    p.add_argument("--pwm-ripple", action=argparse.BooleanOptionalAction, default=None,
                   help="the plant's PWM ripple during the experiment (default: on with --sensor rig, off with none)")
    p.add_argument("--seed", type=int, default=1, help="seed of the excitation and the sensor noise")
    p.add_argument("--samples", type=int, default=1024, help="multisine period length, samples of 10 ms")
    p.add_argument("--amplitude", type=float, default=30.0, help="multisine peak deviation from its centre (%% duty)")
    p.add_argument("--offset", type=float, default=60.0, help="model duty offset u_off (%%)")
    p.add_argument("--center", type=float, default=65.0,
                   help="multisine centre (%% duty; default 65: 35-95 %% with the default amplitude)")
    p.add_argument("--line-amplitudes", choices=("flat", "random", "pink"), default="pink",
                   help="multisine line amplitudes: pink = f^-1/2 (default), flat, random in [0.5, 1]")
    p.add_argument("--static-from-staircase", action=argparse.BooleanOptionalAction, default=False,
                   help="also play a steady-state duty staircase; fit phi to it and only the dynamics to "
                        "the multisine (over the bus only; default off)")
    p.add_argument("--staircase-range", type=float, nargs=2, default=(40.0, 90.0), metavar=("LO", "HI"),
                   help="staircase duty range (%%, default 40 90)")
    p.add_argument("--staircase-step", type=float, default=2.5, help="staircase duty step (%%, default 2.5)")
    p.add_argument("--na", type=int, default=10, help="ARX orders na = nb")
    p.add_argument("--max-degree", type=int, default=4, help="highest Hammerstein polynomial degree tried")
    p.add_argument("--play-max-pct", type=float, default=0.0,
                   help="largest play (duty hysteresis) half-width tried for the Hammerstein model "
                        "(%% duty; default 0: none, the paper's Eq. 3; e.g. 4)")
    p.add_argument("--play-step-pct", type=float, default=0.25, help="play half-width grid step (%% duty)")
    p.add_argument("--oil-temps-degC", type=oil_temps, default=None, metavar="T1,T2,T3",
                   help="identify at each oil temperature (degC, 1-3, e.g. 20,80,120) and write one model file "
                        "scheduled by oil temperature (oil_temperature_schedule)")
    p.add_argument("--schedule-phi", choices=("best-map", "multisine", "staircase"), default="best-map",
                   help="with --oil-temps-degC: phi of each point from the multisine, from the staircase, or "
                        "(best-map, default) whichever static curve is closer to the plant's map over 45-90 %%")
    p.add_argument("--reference-oil-temp-degC", type=float, default=80.0,
                   help="the schedule's reference temperature (one of --oil-temps-degC; the top-level model, the "
                        "TCU's fallback without a temperature frame; default 80, the plant's default)")
    p.set_defaults(func=run_identify)



