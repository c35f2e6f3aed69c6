"""The run summary (``summary.json``): one builder for lockstep, real-time (two-process) and replay runs.

Every run gets the same keys, in this order: ``scenario, mode, bus, duration_s, cycles, pressure_error_bar,
slip_error_rpm, timing, frames, interrupted, e2e, diagnosis, faults_injected, plant, expected_cycles,
incomplete, replay, drive_cycle, status, failure`` (null where a figure does not exist for the kind of run, e.g. a replay's
plant ticks, or a figure a dead node never reported). ``status`` is ``"ok"``, ``"failed"`` (``failure``:
``{node, reason}``, the first thing that went wrong: a node or server death, a bus error, an early stop) or
``"interrupted"`` (Ctrl-C / SIGTERM, data kept); ``failure`` is null unless failed. ``warnings``: a list of
one-line strings, always present (``hil.core.run_warnings``: rejects or fail-safe entries without injected
faults, implausible frames, frames on the bus that are not the bench's, lost frames); ``frames`` holds
``ignored_by_reason`` (``unknown_id``, ``extended_id``, ``own_id``: frames never decoded as the bench's).
The error figures come from the run's signals through ``hil.core.metrics`` (one estimation window); a run
with a run directory passes what its ``signals.csv`` holds, so ``hil report`` recomputes the same numbers.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hil.core import metrics
from hil.core.drive_cycle import load_speed_trace, trace_speed_kph
from hil.core.run_warnings import run_warnings
from tcu_emulator.adaptive_estimator import AdaptiveStatus
from tcu_emulator.signal_columns import ADAPTIVE

HEADLINE_ESTIMATOR = "est"  # pressure_error_bar.{rms, max_abs, samples}: the robust observer
STATUS_SUFFIX = "_status"  # signals.csv: <name>_status, an estimator's status code (signal_columns.status_column)
STATUS_ENUMS = {ADAPTIVE: AdaptiveStatus}  # the names of an estimator's status codes
LEGACY_ESTIMATOR_KEYS = (("pred", "predictor"), ("luen", "luenberger"), ("kf", "kalman"))
SUMMARY_KEYS = ("scenario", "mode", "bus", "duration_s", "cycles", "pressure_error_bar", "slip_error_rpm", "timing",
                "frames", "interrupted", "e2e", "diagnosis", "faults_injected", "plant", "expected_cycles",
                "incomplete", "replay", "drive_cycle", "status", "failure", "warnings")
STATUS_OK, STATUS_FAILED, STATUS_INTERRUPTED = "ok", "failed", "interrupted"
# added after SUMMARY_KEYS by ``hil run`` when the scenario has checks: [{check, passed, message}] (hil report shows it)
CHECKS_KEY = "checks"


def merge_counts(*counts: dict) -> dict:
    """Sum of ``{key: count}`` mappings, keys sorted."""
    total: dict = {}
    for part in counts:
        for key, n in part.items():
            total[key] = total.get(key, 0) + n
    return dict(sorted(total.items()))


# -- error figures -------------------------------------------------------------------------------------
def pressure_error_summary(signals: dict[str, np.ndarray]) -> dict:
    """``pressure_error_bar``: the robust observer's ``rms``, ``max_abs``, ``samples`` (bar; over the
    estimation window), the same for ``predictor`` / ``luenberger`` / ``kalman``, the window, and every
    estimator's figures under ``estimators.<name>`` (``hil.core.metrics``)."""
    window = metrics.estimation_window(signals)
    figures = metrics.pressure_figures(signals)

    def brief(name: str) -> dict:
        f = figures.get(name)
        return {"rms": f.rms_bar if f else None, "max_abs": f.max_abs_bar if f else None}

    return {**brief(HEADLINE_ESTIMATOR), "samples": window.samples,
            **{key: brief(name) for name, key in LEGACY_ESTIMATOR_KEYS},
            "estimation_start_s": window.start_s, "settle_s": metrics.SETTLE_S,
            "estimators": {name: f.to_dict() for name, f in figures.items()},
            "estimator_status": estimator_status_summary(signals)}


def estimator_status_summary(signals: dict[str, np.ndarray]) -> dict:
    """Per estimator with a status column (``<name>_status``), over the cycles with valid inputs:
    ``cycles_by_status`` (every code of its enum, by name), ``final`` (the last cycle's) and the share of
    cycles in each status (``share_by_status``). The adaptive estimator's ``AMBIGUOUS``: mu and the actuator
    gain could not be told apart from slip."""
    valid = signals["inputs_valid"] > 0 if "inputs_valid" in signals else np.ones(signals["t_s"].shape, dtype=bool)
    out = {}
    for column in signals:
        if not column.endswith(STATUS_SUFFIX):
            continue
        name = column[: -len(STATUS_SUFFIX)]
        codes = signals[column][valid]
        codes = codes[np.isfinite(codes)].astype(int)
        enum = STATUS_ENUMS.get(name)
        labels = {int(m): m.name for m in enum} if enum else {int(c): str(int(c)) for c in np.unique(codes)}
        counts = {label: int(np.sum(codes == code)) for code, label in labels.items()}
        total = max(int(codes.size), 1)
        out[name] = {"cycles_by_status": counts,
                     "share_by_status": {label: n / total for label, n in counts.items()},
                     "final": labels.get(int(codes[-1]), str(int(codes[-1]))) if codes.size else None}
    return out


def slip_error_summary(signals: dict[str, np.ndarray]) -> dict:
    """``slip_error_rpm``: slip tracking error (rpm) in slip control (``hil.core.metrics.slip_figures``)."""
    s = metrics.slip_figures(signals)
    return {"rms": s.rms, "max_abs": s.max_abs, "mean": s.mean, "from_s": metrics.SLIP_SETTLE_S,
            "samples": s.samples, "steady_rms": s.steady_rms, "steady_max_abs": s.steady_max_abs,
            "steady_after_step_s": metrics.STEADY_AFTER_STEP_S, "steady_samples": s.steady_samples}


def drive_cycle_summary(cycle: str, signals: dict[str, np.ndarray]) -> dict:
    """``drive_cycle``: the trace's name and length (s) and ``metrics.drive_cycle_figures`` against it."""
    trace = load_speed_trace(cycle)
    return {"cycle": trace.name, "cycle_duration_s": trace.duration_s,
            **metrics.drive_cycle_figures(signals, trace_speed_kph(trace, signals["t_s"]))}


def error_summary(signals: dict[str, np.ndarray]) -> dict:
    """``{"pressure_error_bar": ..., "slip_error_rpm": ...}`` of a run's signals."""
    return {"pressure_error_bar": pressure_error_summary(signals), "slip_error_rpm": slip_error_summary(signals)}


# -- the summary ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlantFacts:
    """The plant node's part: ``ticks`` (10 ms node periods it ran), ``timing``: in real time its own scheduler's
    (``period_us``, ``deadline_misses``, ``compute_us``, ``period_deviation_us``), in lockstep ``compute_us`` only
    (the plant's wall-clock time per 10 ms cycle). None where the run has no plant of its own (replay)."""

    ticks: int | None = None
    timing: dict | None = None


@dataclass(frozen=True)
class Failure:
    """Why a run failed: ``node`` (``plant``, ``tcu``, ``server``, ``bus``) and one line of ``reason``, e.g.
    ``Failure("plant", "process killed by SIGKILL at t=7.31 s")``."""

    node: str
    reason: str

    def to_dict(self) -> dict:
        return {"node": self.node, "reason": self.reason}


@dataclass(frozen=True)
class RunFacts:
    """What a run engine knows of its run, beside the signals."""

    scenario: str
    mode: str  # lockstep | realtime | replay
    bus: str
    duration_s: float
    # the TCU task: period_us{p50, p99, max}, deadline_misses, clock; compute_us{p50, p99, max} (its execution time
    # per cycle, start to end of its work, wall clock in lockstep too); real time: period_deviation_us{...}
    timing: dict
    frames: dict  # recorder.frame_statistics(...)
    e2e: dict | None = None  # TcuNode.e2e_summary()
    diagnosis: dict | None = None  # the actuator monitor's summary (None: no monitor)
    faults_injected: dict = field(default_factory=dict)
    interrupted: bool = False
    expected_cycles: int | None = None
    incomplete: bool = False  # the TCU stopped early (real time)
    plant: PlantFacts = PlantFacts()
    replay: dict | None = None  # replay runs: log, log_frames, input_frames_played, vs_log
    failure: Failure | None = None  # what went wrong first (None: nothing; an incomplete run blames the TCU)
    drive_cycle: str = ""  # the speed trace a driver followed (scenario drive_cycle; hil.core.drive_cycle)


def run_status(facts: RunFacts, cycles: int) -> tuple[str, Failure | None]:
    """``(status, failure)`` of a run: failed with the engine's failure, or with the TCU's early stop (an
    incomplete run); interrupted on Ctrl-C / SIGTERM; else ok."""
    failure = facts.failure
    if failure is None and facts.incomplete:
        failure = Failure("tcu", f"stopped after {cycles} of {facts.expected_cycles} cycles")
    if failure is not None:
        return STATUS_FAILED, failure
    return (STATUS_INTERRUPTED if facts.interrupted else STATUS_OK), None


def build_summary(facts: RunFacts, signals: dict[str, np.ndarray]) -> dict:
    """``summary.json`` of a run: ``facts`` plus the error figures of ``signals`` (keys: ``SUMMARY_KEYS``)."""
    errors = error_summary(signals)
    status, failure = run_status(facts, int(signals["t_s"].size))
    summary = {
        "scenario": facts.scenario,
        "mode": facts.mode,
        "bus": facts.bus,
        "duration_s": facts.duration_s,
        "cycles": int(signals["t_s"].size),
        "pressure_error_bar": errors["pressure_error_bar"],
        "slip_error_rpm": errors["slip_error_rpm"],
        "timing": facts.timing,
        "frames": facts.frames,
        "interrupted": facts.interrupted,
        "e2e": facts.e2e,
        "diagnosis": facts.diagnosis,
        "faults_injected": dict(facts.faults_injected),
        "plant": {"ticks": facts.plant.ticks, "timing": facts.plant.timing},
        "expected_cycles": facts.expected_cycles,
        "incomplete": facts.incomplete,
        "replay": facts.replay,
        "drive_cycle": drive_cycle_summary(facts.drive_cycle, signals) if facts.drive_cycle else None,
        "status": status,
        "failure": failure.to_dict() if failure is not None else None,
        "warnings": run_warnings(facts.mode, facts.frames, facts.e2e, facts.faults_injected),
    }
    return summary
