"""What a run report says, independent of its format: a title, facts and sections of text and tables.

Built from a run directory's ``summary.json`` (or, for a ``hil tcu`` directory, the node's ``tcu.json``) and
``signals.csv``: status, failure and warnings, the scenario's check verdicts, the task's timing, the frames,
E2E supervision and injected faults, slip tracking, and each estimator's pressure error against the bench
truth (``hil.core.metrics``, recomputed from ``signals.csv``, so it equals ``summary.json`` for a run of this
bench). ``hil.core.report_render`` writes it as Markdown or self-contained HTML; one content, two formats.
Paragraph text uses Markdown's inline marks only: ``code`` in backticks and **bold**.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from hil.core import metrics, recorder
from hil.core.config_loader import ConfigError
from hil.core.summary import CHECKS_KEY

SUMMARY_FILE = "summary.json"
TCU_NODE_FILE = "tcu.json"  # what ``hil tcu`` writes (the node's own result): a report is made of it too
SIGNALS_FILE = "signals.csv"
# else the name; "ref": the fixed reference model beside a scheduled predictor (not shipped: the yardstick)
LABELS = {"est": "robust observer", "luen": "Luenberger", "pred": "predictor", "kf": "Kalman",
          "ref": "reference predictor (fixed model)"}
REQUIRED_COLUMNS = ("t_s", "slip_rpm", "target_slip_rpm", "duty_pct", "pressure_true_bar")


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]


@dataclass
class Section:
    title: str
    blocks: list[str | Table] = field(default_factory=list)  # paragraphs and tables, in order


@dataclass
class Report:
    title: str
    facts: list[str]
    sections: list[Section]
    regenerate: str  # the command that makes this report again


def fmt(x, spec: str = ".3f") -> str:
    """``x`` formatted, or ``n/a`` for a missing or non-finite figure."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, spec)


def _read_json(path: str) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def summary_of_tcu_node(node: dict) -> dict:
    """A ``hil tcu`` node result (``tcu.json``) in the summary's terms: the keys the report reads."""
    receive = node.get("receive") or {}
    rejected = receive.get("rejected_by_reason") or {}
    failure = node.get("failure")
    return {"scenario": "hil tcu", "mode": "tcu (node alone)", "bus": node.get("bus", "?"), "cycles": node.get("cycles"),
            "timing": node.get("timing"), "e2e": node.get("e2e"), "faults_injected": node.get("faults_injected"),
            "frames": {"tx": node.get("tx"), "rx": receive.get("accepted"), "rejected": sum(rejected.values()),
                       "rejected_by_reason": rejected, "lost": receive.get("lost"),
                       "saturated": node.get("saturated")},
            "status": "failed" if failure else "ok",
            "failure": {"node": "tcu", "reason": failure} if failure else None, "warnings": []}


def load_run(run_dir: str) -> tuple[dict, dict[str, np.ndarray]]:
    """The run's summary and signals; ConfigError (one line) naming what is missing or bad."""
    if not os.path.isdir(run_dir):
        raise ConfigError(f"{run_dir}: no such run directory")
    summary_path, node_path = os.path.join(run_dir, SUMMARY_FILE), os.path.join(run_dir, TCU_NODE_FILE)
    signals_path = os.path.join(run_dir, SIGNALS_FILE)
    if not os.path.isfile(summary_path) and not os.path.isfile(node_path):
        raise ConfigError(f"{run_dir}: no summary.json (not a run directory of 'hil run', 'hil replay', "
                          "'hil tcu' or a study)")
    if not os.path.isfile(signals_path):
        raise ConfigError(f"{run_dir}: no signals.csv (not a run directory of 'hil run', 'hil replay', "
                          "'hil tcu' or a study)")
    if os.path.isfile(summary_path):
        summary = _read_json(summary_path)
    else:
        summary = summary_of_tcu_node(_read_json(node_path))
    try:
        signals = recorder.read_signals_csv(signals_path)
    except (ValueError, StopIteration) as exc:
        raise ConfigError(f"{signals_path}: not a signals table ({exc or 'empty'})") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in signals]
    if missing:
        raise ConfigError(f"{signals_path}: missing column '{missing[0]}'")
    return summary, signals


def estimator_table(signals: dict[str, np.ndarray]) -> list[dict]:
    """Per estimator the signals hold: its label and figures (``hil.core.metrics``: window, MSE, RMS, max,
    share within 0.1 bar, convergence)."""
    return [{"estimator": LABELS.get(name, name), **f.to_dict()}
            for name, f in metrics.pressure_figures(signals).items()]


def _status_section(summary: dict) -> Section | None:
    status, failure, warnings = summary.get("status"), summary.get("failure"), summary.get("warnings") or []
    if status is None and not warnings:
        return None
    blocks: list[str | Table] = [f"Status: **{status or 'n/a'}**"
                                 + (f" — {failure.get('node')}: {failure.get('reason')}" if failure else "") + "."]
    if warnings:
        blocks.append("Warnings: " + "; ".join(warnings) + ".")
    return Section("Status", blocks)


def _checks_section(summary: dict) -> Section | None:
    checks = summary.get(CHECKS_KEY)
    if not checks:
        return None
    rows = [[c.get("check", "?"), "pass" if c.get("passed") else "**FAIL**", c.get("message") or ""] for c in checks]
    passed = sum(1 for c in checks if c.get("passed"))
    return Section("Scenario checks", [f"{passed} of {len(checks)} passed.", Table(["check", "verdict", "why"], rows)])


def _timing_section(summary: dict) -> Section:
    timing = summary.get("timing") or {}
    period = timing.get("period_us") or {}
    text = (f"Start-to-start period p50 / p99 / max: {fmt(period.get('p50'), '.0f')} / "
            f"{fmt(period.get('p99'), '.0f')} / {fmt(period.get('max'), '.0f')} µs "
            f"({timing.get('clock', 'clock n/a')}); deadline misses: {timing.get('deadline_misses', 'n/a')}.")
    compute = timing.get("compute_us")
    if compute:
        text += (f" Compute time per cycle p50 / p99 / max: {fmt(compute.get('p50'), '.0f')} / "
                 f"{fmt(compute.get('p99'), '.0f')} / {fmt(compute.get('max'), '.0f')} µs.")
    return Section("Task timing", [text])


def _frames_section(summary: dict) -> Section:
    fr = summary.get("frames") or {}
    by_reason = fr.get("rejected_by_reason") or {}
    return Section("CAN frames", [
        f"Sent {fr.get('tx', 'n/a')}, received {fr.get('rx', 'n/a')}, rejected {fr.get('rejected', 'n/a')}"
        + (" (" + ", ".join(f"{k} {v}" for k, v in sorted(by_reason.items())) + ")" if by_reason else "")
        + f", lost {fr.get('lost', 'n/a')}, values clamped to the DBC range {fr.get('saturated', 'n/a')}."])


def _e2e_section(summary: dict) -> Section | None:
    faults, e2e = summary.get("faults_injected") or {}, summary.get("e2e")
    if not (e2e or faults):
        return None
    section = Section("E2E supervision and faults")
    if faults:
        section.blocks.append("Injected: " + ", ".join(f"{k} {v}" for k, v in faults.items()) + ".")
    if e2e:
        rows = []
        for name, m in (e2e.get("messages") or {}).items():
            c = m.get("cycles_by_state") or {}
            rows.append([name, *(str(c.get(s, 0)) for s in ("NODATA", "INIT", "VALID", "INVALID")),
                         str(m.get("transitions", 0)), str(m.get("state", "?"))])
        section.blocks += [Table(["message", "NODATA", "INIT", "VALID", "INVALID", "transitions", "final"], rows),
                           f"Fail-safe entries (clutch opened): {e2e.get('failsafe_entries', 0)}."]
    return section


def _slip_section(summary: dict) -> Section:
    se = summary.get("slip_error_rpm") or {}
    return Section("Slip tracking", [
        f"RMS / max |slip - target| after {fmt(se.get('from_s'), '.0f')} s: {fmt(se.get('rms'), '.2f')} / "
        f"{fmt(se.get('max_abs'), '.2f')} rpm; steady state ({fmt(se.get('steady_after_step_s'), '.0f')} s "
        f"after a target change): {fmt(se.get('steady_rms'), '.2f')} / {fmt(se.get('steady_max_abs'), '.2f')} rpm."])


def _pressure_section(signals: dict[str, np.ndarray]) -> Section:
    section = Section("Pressure estimates against the bench truth")
    table = estimator_table(signals)
    window = metrics.estimation_window(signals)
    if not (table and window.start_s is not None):
        section.blocks.append("No bench truth in this run (no `BENCH_PressureTrue` frames): estimates not scored.")
        return section
    section.blocks.append(
        f"Window: {window.samples} samples with valid inputs and a finite true pressure, from "
        f"{fmt(metrics.SETTLE_S, '.0f')} s after the estimation start ({fmt(window.start_s, '.2f')} s); "
        f"convergence: |error| <= {metrics.WITHIN_BAR} bar for {metrics.HOLD_S} s, from the start.")
    rows = []
    for r in table:
        share = r["within_0p1"]
        rows.append([r["estimator"], fmt(r["rms_bar"], ".4f"), fmt(r["max_abs_bar"], ".3f"), fmt(r["mse_bar2"], ".5f"),
                     f"{fmt(None if share is None else 100 * share, '.0f')} %", fmt(r["convergence_s"], ".2f")])
    section.blocks.append(Table(["estimator", "RMS bar", "max abs bar", "MSE bar²", "within 0.1 bar",
                                 "convergence s"], rows))
    return section


def _replay_section(summary: dict) -> Section | None:
    replay = summary.get("replay")
    if not replay:
        return None
    vs = replay.get("vs_log") or {}
    return Section("Replay", [
        f"Log `{replay.get('log')}`: {replay.get('log_frames')} frames, {replay.get('input_frames_played')} input "
        "frames played; against the recorded estimates (max |diff|): "
        + ", ".join(f"{k.replace('_max_abs_diff_bar', '')} {fmt(v, '.4f')} bar"
                    for k, v in vs.items() if k != "cycles_compared") + "."])


def build_report(run_dir: str, summary: dict, signals: dict[str, np.ndarray]) -> Report:
    """The report of one run directory (see the module's docstring)."""
    facts = [f"directory: `{os.path.abspath(run_dir)}`",
             f"mode: {summary.get('mode', '?')}, bus: `{summary.get('bus', '?')}`",
             f"duration: {fmt(summary.get('duration_s'), '.2f')} s, TCU cycles: "
             f"{summary.get('cycles', len(signals['t_s']))}"
             + (" — **interrupted**" if summary.get("interrupted") else "")]
    optional = [_status_section(summary), _checks_section(summary)]
    sections = [s for s in optional if s is not None] + [_timing_section(summary), _frames_section(summary)]
    sections += [s for s in (_e2e_section(summary),) if s is not None]
    sections += [_slip_section(summary), _pressure_section(signals)]
    sections += [s for s in (_replay_section(summary),) if s is not None]
    return Report(f"Run report: {summary.get('scenario', '?')}", facts, sections, f"hil report {run_dir}")
