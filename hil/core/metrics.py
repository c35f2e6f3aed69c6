"""The error figures of a run, defined once: the estimation window, each estimator's pressure error, slip.

Every figure is computed from a run's signals, ``dict[str, np.ndarray]`` keyed by ``signals.csv`` column
(what ``recorder.read_signals_csv`` returns). An estimator is any column ``pressure_<name>_bar`` other than
``pressure_true_bar`` (the bench truth) and ``pressure_demand_bar`` (the controller's demand), so a new
estimator gets its figures without a code change; a column without any finite value (an estimator that
is not configured, e.g. ``pressure_kf_bar`` without the Kalman filter) gets none.

**The estimation window.** *Scored* samples have valid inputs (``inputs_valid``: E2E-VALID, fresh, gear
known) and a finite true pressure (the bench frame arrived). The estimation starts at the first scored
sample; the window is the scored samples from ``SETTLE_S`` = 1 s after that on. MSE (bar²), RMS (bar),
max |error| (bar) and the share of samples within ``WITHIN_BAR`` = 0.1 bar are over the window. The
convergence time is measured on all scored samples from the estimation start: the first sample from which
|error| stays <= 0.1 bar for ``HOLD_S`` = 0.5 s (that many consecutive scored cycles), in s after the
estimation start (None if it never does). An estimator *diverged* if its estimate is not finite, or its
|error| exceeds ``DIVERGED_BAR`` = 10 bar, at any scored sample.

**Slip.** Slip error = ``slip_rpm - target_slip_rpm`` (rpm), over the samples in slip control
(``mode`` = slip control) from ``SLIP_SETTLE_S`` = 2 s after the first sample: RMS, max |error|, mean;
``steady_*`` over those of them at least ``STEADY_AFTER_STEP_S`` = 3 s after the last target change.
**A drive cycle** (``drive_cycle_figures``, given the trace's speed at the samples' times): vehicle speed
error against the trace over the run; gears used and changes (valid inputs); the share of cycles in slip
control; each estimator's RMS and max |error| over the samples in slip control with valid inputs and a finite
truth, from ``SETTLE_S`` after the first of them (re-entries after the open clutch included).
Times are compared to within ``TIME_TOL_S`` = 1 µs, so ``signals.csv`` (times at 6 digits) and the run in
memory select the same samples.

Until this module, the pressure error was computed four times with four windows:
- ``recorder.error_statistics`` (``summary.json`` → ``pressure_error_bar``): RMS and max over all scored
  samples, the first second included (the start-up transient): predictor RMS 0.129 bar in paper-combined;
- ``studies.paper.estimator_metrics`` (``study.json``, the README's tables, ``hil batch``, Monte Carlo,
  trade-off): this module's window (MSE, share within 0.1 bar, max over the window; convergence from the
  estimation start over the scored samples): predictor RMS 0.085 bar in paper-combined;
- ``run_report.estimator_table`` (``report.md``, ``report.html``): MSE and share over this window, but RMS
  and max over all scored samples, like the summary;
- ``studies.diagnosis`` (``diagnosis.json`` → ``predictor_rms_bar``): samples with a finite true pressure
  from t = 1 s of the run, valid inputs or not.
The paper study's window is the one kept, as the README's headline figures and ``study.json`` use it.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from tcc_can.enums import TccMode

SETTLE_S = 1.0  # the window starts this long after the estimation starts (observer start-up transient)
WITHIN_BAR = 0.1  # "within" band of |error|, bar
HOLD_S = 0.5  # convergence: |error| within the band for this long
DIVERGED_BAR = 10.0  # |error| beyond this at any scored sample: the estimator diverged
SLIP_SETTLE_S = 2.0  # slip figures exclude the first seconds (start-up transient)
STEADY_AFTER_STEP_S = 3.0  # "steady" slip error: samples whose target has not changed for this long
# a target change is a step above this (rpm): far below TargetSlip's 0.1 rpm CAN resolution, far above the
# float noise of a profile evaluated at sums of periods (1e-9 rpm) and signals.csv's 6 digits, so a run
# scored in memory and the same run scored from its signals.csv see the same changes
TARGET_CHANGE_RPM = 1e-3
TIME_TOL_S = 1e-6  # time comparisons: a sample 1 s (or 3 s) after another counts whether t_s reads 1.03 from
# signals.csv or 1.0299999999999998 from the cycle arithmetic in memory
TRUTH_COLUMN = "pressure_true_bar"
NOT_ESTIMATES = (TRUTH_COLUMN, "pressure_demand_bar")


# -- primitives over an error array -------------------------------------------------------------------
def mse(err: np.ndarray) -> float | None:
    """Mean square of ``err`` (unit²); None for no samples."""
    return float(np.mean(err * err)) if err.size else None


def rms(err: np.ndarray) -> float | None:
    """Root mean square of ``err`` (its unit); None for no samples."""
    return float(np.sqrt(np.mean(err * err))) if err.size else None


def max_abs(err: np.ndarray) -> float | None:
    """max |err| (its unit); None for no samples."""
    return float(np.max(np.abs(err))) if err.size else None


def share_within(err: np.ndarray, bound: float = WITHIN_BAR) -> float | None:
    """Share (0..1) of samples with |err| <= ``bound`` (a non-finite error is outside); None for no samples."""
    return float(np.mean(np.abs(err) <= bound)) if err.size else None


def convergence_time_s(t_s: np.ndarray, err: np.ndarray, start_s: float, hold_samples: int,
                       bound: float = WITHIN_BAR) -> float | None:
    """Time (s after ``start_s``) of the first sample from which |err| <= ``bound`` for ``hold_samples``
    consecutive samples; None if it never does. ``t_s`` and ``err`` are the scored samples, in order."""
    within = np.abs(err) <= bound
    if hold_samples < 1 or within.size < hold_samples:
        return None
    runs = np.convolve(within.astype(np.int64), np.ones(hold_samples, dtype=np.int64), mode="valid")
    hits = np.flatnonzero(runs == hold_samples)
    return round(float(t_s[hits[0]] - start_s), 3) if hits.size else None


# -- the estimation window ----------------------------------------------------------------------------
def estimator_columns(signals: dict[str, np.ndarray]) -> dict[str, str]:
    """``{name: column}`` of every ``pressure_<name>_bar`` estimate column, in column order."""
    return {column[len("pressure_"):-len("_bar")]: column for column in signals
            if column.startswith("pressure_") and column.endswith("_bar") and column not in NOT_ESTIMATES}


@dataclass(frozen=True)
class EstimationWindow:
    """Which samples are scored and which are in the window (boolean masks over the run's samples)."""

    scored: np.ndarray  # valid inputs and a finite true pressure
    window: np.ndarray  # scored, from SETTLE_S after the estimation start
    start_s: float | None  # the estimation start: time of the first scored sample (None: nothing scored)
    hold_samples: int  # HOLD_S in cycles

    @property
    def samples(self) -> int:
        return int(self.window.sum())


def _cycle_s(t_s: np.ndarray) -> float:
    steps = np.diff(t_s)
    steps = steps[steps > 0]
    return float(np.median(steps)) if steps.size else math.nan


def estimation_window(signals: dict[str, np.ndarray]) -> EstimationWindow:
    t = signals["t_s"]
    valid = signals["inputs_valid"] > 0 if "inputs_valid" in signals else np.ones(t.shape, dtype=bool)
    scored = valid & np.isfinite(signals[TRUTH_COLUMN])
    start_s = float(t[scored][0]) if scored.any() else None
    window = scored & (t >= start_s + SETTLE_S - TIME_TOL_S) if start_s is not None else scored
    cycle_s = _cycle_s(t)
    hold = int(round(HOLD_S / cycle_s)) if math.isfinite(cycle_s) else 0
    return EstimationWindow(scored=scored, window=window, start_s=start_s, hold_samples=hold)


# -- per-estimator figures ----------------------------------------------------------------------------
@dataclass(frozen=True)
class EstimatorFigures:
    """One estimator's pressure error against the bench truth (see the module doc for the window)."""

    samples: int  # in the window
    mse_bar2: float | None
    rms_bar: float | None
    max_abs_bar: float | None
    within_0p1: float | None  # share of window samples with |error| <= 0.1 bar
    convergence_s: float | None  # after the estimation start
    diverged: bool

    def to_dict(self) -> dict:
        return asdict(self)


def estimator_figures(signals: dict[str, np.ndarray], column: str,
                      window: EstimationWindow | None = None) -> EstimatorFigures | None:
    """The figures of the estimate in ``column``; None if the column holds no finite value (no estimator)."""
    estimate = signals[column]
    if not np.isfinite(estimate).any():
        return None
    w = window or estimation_window(signals)
    err = estimate - signals[TRUTH_COLUMN]
    late = err[w.window]
    scored = err[w.scored]
    convergence = (convergence_time_s(signals["t_s"][w.scored], scored, w.start_s, w.hold_samples)
                   if w.start_s is not None else None)
    diverged = bool(scored.size and not (np.isfinite(scored).all() and np.max(np.abs(scored)) <= DIVERGED_BAR))
    return EstimatorFigures(samples=int(late.size), mse_bar2=mse(late), rms_bar=rms(late), max_abs_bar=max_abs(late),
                            within_0p1=share_within(late), convergence_s=convergence, diverged=diverged)


def pressure_figures(signals: dict[str, np.ndarray]) -> dict[str, EstimatorFigures]:
    """``{name: figures}`` of every estimator the signals hold (module doc: columns, window)."""
    window = estimation_window(signals)
    out = {}
    for name, column in estimator_columns(signals).items():
        figures = estimator_figures(signals, column, window)
        if figures is not None:
            out[name] = figures
    return out


def ratio(numerator: float | None, denominator: float | None) -> float | None:
    """``numerator / denominator`` (e.g. an MSE over the reference's); None if either is missing or the
    denominator is not > 0."""
    if numerator is None or denominator is None or not denominator > 0:
        return None
    return numerator / denominator


# -- slip ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SlipFigures:
    """Slip tracking error (rpm) in slip control after the settle time; ``steady_*``: away from target steps."""

    rms: float | None
    max_abs: float | None
    mean: float | None
    samples: int
    steady_rms: float | None
    steady_max_abs: float | None
    steady_samples: int


def slip_figures(signals: dict[str, np.ndarray]) -> SlipFigures:
    t = signals["t_s"]
    if not t.size:
        return SlipFigures(None, None, None, 0, None, None, 0)
    target = signals["target_slip_rpm"]
    err = signals["slip_rpm"] - target
    in_control = (signals["mode"] == TccMode.SLIP_CONTROL) & (t >= t[0] + SLIP_SETTLE_S - TIME_TOL_S)
    changed = np.r_[True, np.abs(np.diff(target)) > TARGET_CHANGE_RPM]
    last_change = np.maximum.accumulate(np.where(changed, t, -np.inf))
    steady = in_control & (t - last_change >= STEADY_AFTER_STEP_S - TIME_TOL_S)
    e, s = err[in_control], err[steady]
    return SlipFigures(rms=rms(e), max_abs=max_abs(e), mean=float(np.mean(e)) if e.size else None,
                       samples=int(e.size), steady_rms=rms(s), steady_max_abs=max_abs(s),
                       steady_samples=int(s.size))


# -- drive cycle --------------------------------------------------------------------------------------
def drive_cycle_figures(signals: dict[str, np.ndarray], target_speed_kph: np.ndarray) -> dict:
    """``speed_rms_kph`` / ``speed_max_abs_kph`` (``vehicle_speed_kph`` against ``target_speed_kph`` at each
    sample), ``gears_used`` (distinct gears), ``gear_max``, ``gear_changes``, ``slip_control_share``,
    ``slip_control_samples`` and ``slip_control``: ``{name: {rms, max_abs}}`` (bar) per estimator (module doc)."""
    t = signals["t_s"]
    valid = signals["inputs_valid"] > 0 if "inputs_valid" in signals else np.ones(t.shape, dtype=bool)
    speed_error = signals["vehicle_speed_kph"] - target_speed_kph
    gear = signals["gear"][valid]
    gear = gear[gear >= 1]
    in_control = signals["mode"] == TccMode.SLIP_CONTROL
    control = valid & in_control & np.isfinite(signals[TRUTH_COLUMN])
    if control.any():
        control &= t >= t[control][0] + SETTLE_S - TIME_TOL_S
    by_estimator = {}
    for name, column in estimator_columns(signals).items():
        if np.isfinite(signals[column]).any():
            err = (signals[column] - signals[TRUTH_COLUMN])[control]
            by_estimator[name] = {"rms": rms(err), "max_abs": max_abs(err)}
    return {"speed_rms_kph": rms(speed_error), "speed_max_abs_kph": max_abs(speed_error),
            "gears_used": int(np.unique(gear).size), "gear_max": int(gear.max()) if gear.size else None,
            "gear_changes": int(np.count_nonzero(np.diff(gear))),
            "slip_control_share": float(np.mean(in_control)) if t.size else None,
            "slip_control_samples": int(control.sum()), "slip_control": by_estimator}
