"""``hil report RUN_DIR``: a readable report of a run directory -> ``RUN_DIR/report.md`` and ``report.png``.

From ``summary.json`` and ``signals.csv`` (any run: lockstep, real time, replay): what ran, the task's
timing, the frames (rejected by reason, lost, clamped), the E2E supervision and injected faults, slip
tracking, and each estimator's pressure error against the bench truth (MSE, RMS, max, share within 0.1 bar
over the estimation window of ``hil.core.metrics``, and convergence), with plots of slip, pressures, duty
and E2E states over time. The estimator figures are recomputed from ``signals.csv`` (every
``pressure_<name>_bar`` column), so a report can be made of any run directory, also one copied from another
machine; for a run of this bench they equal its ``summary.json`` → ``pressure_error_bar.estimators``.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from hil.core import metrics, recorder
from hil.core.config_loader import ConfigError
from hil.core.extras import available, plot_skipped

REPORT_FILE = "report.md"
PLOT_FILE = "report.png"
LABELS = {"est": "robust observer", "luen": "Luenberger", "pred": "predictor", "kf": "Kalman"}  # else the name


def _fmt(x, spec: str = ".3f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, spec)


def load_run(run_dir: str) -> tuple[dict, dict[str, np.ndarray]]:
    if not os.path.isdir(run_dir):
        raise ConfigError(f"{run_dir}: no such run directory")
    paths = {name: os.path.join(run_dir, name) for name in ("summary.json", "signals.csv")}
    for name, path in paths.items():
        if not os.path.isfile(path):
            raise ConfigError(f"{run_dir}: no {name} (not a run directory of 'hil run', 'hil replay' or a study)")
    try:
        with open(paths["summary.json"], encoding="utf-8") as fh:
            summary = json.load(fh)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{paths['summary.json']}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(summary, dict):
        raise ConfigError(f"{paths['summary.json']}: expected a JSON object, got {type(summary).__name__}")
    try:
        signals = recorder.read_signals_csv(paths["signals.csv"])
    except (ValueError, StopIteration) as exc:
        raise ConfigError(f"{paths['signals.csv']}: not a signals table ({exc or 'empty'})") from None
    missing = [c for c in ("t_s", "slip_rpm", "target_slip_rpm", "duty_pct", "pressure_true_bar") if c not in signals]
    if missing:
        raise ConfigError(f"{paths['signals.csv']}: missing column '{missing[0]}'")
    return summary, signals


def estimator_table(signals: dict[str, np.ndarray]) -> list[dict]:
    """Per estimator the signals hold: its label and figures (``hil.core.metrics``: window, MSE, RMS, max,
    share within 0.1 bar, convergence)."""
    return [{"estimator": LABELS.get(name, name), **f.to_dict()}
            for name, f in metrics.pressure_figures(signals).items()]


def render_markdown(run_dir: str, summary: dict, signals: dict[str, np.ndarray]) -> str:
    t = signals["t_s"]
    lines = [f"# Run report: {summary.get('scenario', '?')}", "",
             f"- directory: `{os.path.abspath(run_dir)}`",
             f"- mode: {summary.get('mode', '?')}, bus: `{summary.get('bus', '?')}`",
             f"- duration: {_fmt(summary.get('duration_s'), '.2f')} s, TCU cycles: {summary.get('cycles', len(t))}"
             + (" — **interrupted**" if summary.get("interrupted") else ""), ""]
    timing = (summary.get("timing") or {})
    period = (timing.get("period_us") or {})
    lines += ["## Task timing", "",
              f"Start-to-start period p50 / p99 / max: {_fmt(period.get('p50'), '.0f')} / "
              f"{_fmt(period.get('p99'), '.0f')} / {_fmt(period.get('max'), '.0f')} µs "
              f"({timing.get('clock', 'clock n/a')}); deadline misses: {timing.get('deadline_misses', 'n/a')}.", ""]
    fr = (summary.get("frames") or {})
    by_reason = fr.get("rejected_by_reason") or {}
    lines += ["## CAN frames", "",
              f"Sent {fr.get('tx', 'n/a')}, received {fr.get('rx', 'n/a')}, rejected {fr.get('rejected', 'n/a')}"
              + (" (" + ", ".join(f"{k} {v}" for k, v in sorted(by_reason.items())) + ")" if by_reason else "")
              + f", lost {fr.get('lost', 'n/a')}, values clamped to the DBC range {fr.get('saturated', 'n/a')}.", ""]
    faults = summary.get("faults_injected") or {}
    e2e = summary.get("e2e")
    if e2e or faults:
        lines += ["## E2E supervision and faults", ""]
        if faults:
            lines += ["Injected: " + ", ".join(f"{k} {v}" for k, v in faults.items()) + ".", ""]
        if e2e:
            lines += ["| message | NODATA | INIT | VALID | INVALID | transitions | final |", "|---|---|---|---|---|---|---|"]
            for name, m in (e2e.get("messages") or {}).items():
                c = m.get("cycles_by_state") or {}
                lines.append(f"| {name} | {c.get('NODATA', 0)} | {c.get('INIT', 0)} | {c.get('VALID', 0)} | "
                             f"{c.get('INVALID', 0)} | {m.get('transitions', 0)} | {m.get('state', '?')} |")
            lines += ["", f"Fail-safe entries (clutch opened): {e2e.get('failsafe_entries', 0)}.", ""]
    se = (summary.get("slip_error_rpm") or {})
    lines += ["## Slip tracking", "",
              f"RMS / max |slip - target| after {_fmt(se.get('from_s'), '.0f')} s: {_fmt(se.get('rms'), '.2f')} / "
              f"{_fmt(se.get('max_abs'), '.2f')} rpm; steady state ({_fmt(se.get('steady_after_step_s'), '.0f')} s "
              f"after a target change): {_fmt(se.get('steady_rms'), '.2f')} / {_fmt(se.get('steady_max_abs'), '.2f')} rpm.",
              ""]
    table = estimator_table(signals)
    lines += ["## Pressure estimates against the bench truth", ""]
    window = metrics.estimation_window(signals)
    if table and window.start_s is not None:
        lines += [f"Window: {window.samples} samples with valid inputs and a finite true pressure, from "
                  f"{_fmt(metrics.SETTLE_S, '.0f')} s after the estimation start ({_fmt(window.start_s, '.2f')} s); "
                  f"convergence: |error| <= {metrics.WITHIN_BAR} bar for {metrics.HOLD_S} s, from the start.", "",
                  "| estimator | RMS bar | max abs bar | MSE bar² | within 0.1 bar | convergence s |",
                  "|---|---|---|---|---|---|"]
        for r in table:
            share = r["within_0p1"]
            lines.append(f"| {r['estimator']} | {_fmt(r['rms_bar'], '.4f')} | {_fmt(r['max_abs_bar'], '.3f')} | "
                         f"{_fmt(r['mse_bar2'], '.5f')} | {_fmt(None if share is None else 100 * share, '.0f')} % | "
                         f"{_fmt(r['convergence_s'], '.2f')} |")
        lines.append("")
    else:
        lines += ["No bench truth in this run (no `BENCH_PressureTrue` frames): estimates not scored.", ""]
    replay = summary.get("replay")
    if replay:
        vs = replay.get("vs_log") or {}
        lines += ["## Replay", "", f"Log `{replay.get('log')}`: {replay.get('log_frames')} frames, "
                  f"{replay.get('input_frames_played')} input frames played; against the recorded estimates "
                  "(max |diff|): " + ", ".join(f"{k.replace('_max_abs_diff_bar', '')} {_fmt(v, '.4f')} bar"
                                              for k, v in vs.items() if k != "cycles_compared") + ".", ""]
    lines += [f"![signals]({PLOT_FILE})", "", "Regenerate: `hil report " + run_dir + "`", ""]
    return "\n".join(lines)


def plot_run(signals: dict[str, np.ndarray], path: str, title: str) -> None:
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = signals["t_s"]
    has_e2e = "e2e_speeds_state" in signals
    fig, axes = plt.subplots(4 if has_e2e else 3, 1, figsize=(11, 10 if has_e2e else 8), sharex=True)
    axes[0].plot(t, signals["slip_rpm"], label="slip")
    axes[0].plot(t, signals["target_slip_rpm"], "--", label="target")
    axes[0].set_ylabel("rpm")
    axes[0].legend(loc="upper right")
    axes[0].set_title(title)
    axes[1].plot(t, signals["pressure_true_bar"], "k", lw=1.5, label="true (bench)")
    for name, column in metrics.estimator_columns(signals).items():
        if np.isfinite(signals[column]).any():
            axes[1].plot(t, signals[column], lw=0.9, label=LABELS.get(name, name))
    axes[1].set_ylabel("bar")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].plot(t, signals["duty_pct"], label="duty")
    axes[2].set_ylabel("duty %")
    if has_e2e:
        axes[3].step(t, signals["e2e_speeds_state"], where="post", label="PT_Speeds")
        axes[3].step(t, signals["e2e_torque_state"], where="post", label="PT_EngineTorque")
        axes[3].set_yticks([0, 1, 2, 3], ["NODATA", "INIT", "VALID", "INVALID"])
        axes[3].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run_report_cmd(args) -> int:
    summary, signals = load_run(args.run_dir)
    text = render_markdown(args.run_dir, summary, signals)
    path = os.path.join(args.run_dir, REPORT_FILE)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    plot_path = os.path.join(args.run_dir, PLOT_FILE)
    if available("matplotlib"):
        plot_run(signals, plot_path, f"{summary.get('scenario', '')} ({summary.get('mode', '')})")
        print(f"written {path} and {PLOT_FILE}")
    else:
        print(f"written {path}")
        print(plot_skipped(plot_path))
    return 0


def add_subparser(subparsers) -> None:
    p = subparsers.add_parser("report", help="a readable report of a run directory -> RUN_DIR/report.md, report.png")
    p.add_argument("run_dir", help="a run directory (summary.json, signals.csv)")
    p.set_defaults(func=run_report_cmd)
