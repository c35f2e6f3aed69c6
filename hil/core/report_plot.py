"""``report.png``: a run's signals over time, drawn so the errors that matter are visible.

Panels: slip against target; true pressure and every estimate (the y range from the scored window, so the
start transient does not flatten the rest); each estimate's error against the truth with the ±0.1 bar band;
duty; the E2E states. Fail-safe time (an input message's E2E state INVALID: the TCU opens the clutch) is
shaded in every panel. Each panel has its own legend. Needs matplotlib (the ``[plot]`` extra).
"""
from __future__ import annotations

import numpy as np

from hil.core import metrics
from hil.core.run_report import LABELS

E2E_INVALID = 3  # the E2E state number in signals.csv (NODATA 0, INIT 1, VALID 2, INVALID 3)
E2E_COLUMNS = {"e2e_speeds_state": "PT_Speeds", "e2e_torque_state": "PT_EngineTorque"}


def failsafe_spans(signals: dict[str, np.ndarray]) -> list[tuple[float, float]]:
    """``[(from_s, to_s)]`` where an input message's E2E state is INVALID (the TCU's fail-safe)."""
    t = signals["t_s"]
    columns = [signals[c] for c in E2E_COLUMNS if c in signals]
    if not columns or t.size == 0:
        return []
    invalid = np.any([c == E2E_INVALID for c in columns], axis=0)
    cycle_s = float(np.median(np.diff(t))) if t.size > 1 else 0.01
    spans, start = [], None
    for i, bad in enumerate(invalid):
        if bad and start is None:
            start = float(t[i])
        elif not bad and start is not None:
            spans.append((start, float(t[i])))
            start = None
    if start is not None:
        spans.append((start, float(t[-1]) + cycle_s))
    return spans


def y_limits(values: list[np.ndarray], floor: float) -> tuple[float, float]:
    """A y range ``(lo, hi)`` holding 99 % of the finite ``values`` (0.5-99.5 percentiles) with a margin of at
    least ``floor`` (in their unit): drawn from the scored window, a start transient does not set the scale."""
    finite = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.empty(0)
    if finite.size == 0:
        return -floor, floor
    lo, hi = np.percentile(finite, [0.5, 99.5])
    margin = max(floor, 0.1 * (hi - lo))
    return float(lo - margin), float(hi + margin)


def plot_run(signals: dict[str, np.ndarray], path: str, title: str) -> None:
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = signals["t_s"]
    truth = signals["pressure_true_bar"]
    window = metrics.estimation_window(signals).window
    estimates = {name: signals[column] for name, column in metrics.estimator_columns(signals).items()
                 if np.isfinite(signals[column]).any()}
    has_e2e = any(c in signals for c in E2E_COLUMNS)
    scored = bool(window.any())
    rows = 3 + int(scored) + int(has_e2e)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.3 * rows + 1), sharex=True)
    ax_slip, ax_p = axes[0], axes[1]
    ax_slip.plot(t, signals["slip_rpm"], label="slip")
    ax_slip.plot(t, signals["target_slip_rpm"], "--", label="target")
    ax_slip.set_ylabel("slip rpm")
    ax_slip.set_title(title)
    ax_p.plot(t, truth, "k", lw=1.6, label="true (bench)")
    for name, values in estimates.items():
        ax_p.plot(t, values, lw=0.9, label=LABELS.get(name, name))
    if scored:
        ax_p.set_ylim(*y_limits([truth[window], *(v[window] for v in estimates.values())], 0.1))
    ax_p.set_ylabel("pressure bar")
    next_row = 2
    if scored:
        ax_err = axes[next_row]
        next_row += 1
        ax_err.axhspan(-metrics.WITHIN_BAR, metrics.WITHIN_BAR, color="tab:green", alpha=0.12,
                       label=f"±{metrics.WITHIN_BAR} bar")
        errors = {name: values - truth for name, values in estimates.items()}
        for name, error in errors.items():
            ax_err.plot(t, error, lw=0.8, label=LABELS.get(name, name))
        ax_err.axhline(0.0, color="k", lw=0.6)
        ax_err.set_ylim(*y_limits([e[window] for e in errors.values()], 0.15))
        ax_err.set_ylabel("error bar")
    ax_duty = axes[next_row]
    next_row += 1
    ax_duty.plot(t, signals["duty_pct"], label="duty")
    ax_duty.set_ylabel("duty %")
    if has_e2e:
        ax_e2e = axes[next_row]
        for column, message in E2E_COLUMNS.items():
            if column in signals:
                ax_e2e.step(t, signals[column], where="post", label=message)
        ax_e2e.set_yticks([0, 1, 2, 3], ["NODATA", "INIT", "VALID", "INVALID"])
    spans = failsafe_spans(signals)
    for ax in axes:
        for start_s, end_s in spans:
            ax.axvspan(start_s, end_s, color="tab:red", alpha=0.12, lw=0)
        handles, labels = ax.get_legend_handles_labels()
        if spans and ax is axes[0]:
            handles.append(plt.Rectangle((0, 0), 1, 1, color="tab:red", alpha=0.12))
            labels.append("fail-safe (E2E INVALID)")
        if handles:
            ax.legend(handles, labels, loc="upper right", fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
