"""``study.png`` (``hil study paper``): per scenario the true pressure and every estimate, and each estimate's
error against the truth with the ±0.1 bar band.

The y ranges come from the scored window (``hil.core.metrics.estimation_window``), so the start transient
(about −1.9 bar before the observers converge) does not flatten the 0.05–0.1 bar errors that matter; the time
before the window is shaded grey ("not scored"), the TCU's fail-safe red. Every panel has its legend.
``study_plot_data`` is what the figure draws (a test checks it against ``study.json``); ``plot_study`` draws it
(matplotlib, the ``[plot]`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hil.core import metrics
from hil.core.report_plot import failsafe_spans, y_limits
from hil.core.run_report import LABELS


@dataclass(frozen=True)
class ScenarioPanels:
    """One scenario's two panels: pressures (bar) and errors (estimate − truth, bar) over ``t_s`` (s)."""

    t_s: np.ndarray
    truth_bar: np.ndarray
    estimates_bar: dict[str, np.ndarray]  # estimator name -> estimate, every estimator with a finite value
    errors_bar: dict[str, np.ndarray]  # estimator name -> estimate - truth
    window: np.ndarray  # the scored window (boolean mask): what study.json's figures are over
    window_start_s: float | None  # first sample of the window (None: nothing scored)
    pressure_ylim_bar: tuple[float, float]
    error_ylim_bar: tuple[float, float]
    failsafe_spans_s: list[tuple[float, float]]


def scenario_panels(signals: dict[str, np.ndarray]) -> ScenarioPanels:
    """What ``study.png`` draws for one scenario's signals (``signals.csv`` columns)."""
    t, truth = signals["t_s"], signals[metrics.TRUTH_COLUMN]
    window = metrics.estimation_window(signals).window
    estimates = {name: signals[column] for name, column in metrics.estimator_columns(signals).items()
                 if np.isfinite(signals[column]).any()}
    errors = {name: values - truth for name, values in estimates.items()}
    if window.any():
        pressure_ylim = y_limits([truth[window], *(v[window] for v in estimates.values())], 0.1)
        error_ylim = y_limits([e[window] for e in errors.values()], 0.15)
    else:
        pressure_ylim = y_limits([truth, *estimates.values()], 0.1)
        error_ylim = (-0.3, 0.3)
    return ScenarioPanels(t_s=t, truth_bar=truth, estimates_bar=estimates, errors_bar=errors, window=window,
                          window_start_s=float(t[window][0]) if window.any() else None,
                          pressure_ylim_bar=pressure_ylim, error_ylim_bar=error_ylim,
                          failsafe_spans_s=failsafe_spans(signals))


def study_plot_data(traces: dict[str, dict[str, np.ndarray]]) -> dict[str, ScenarioPanels]:
    """``{scenario: panels}`` for ``hil study paper``'s traces (its scenarios' signals), in run order."""
    return {name: scenario_panels(signals) for name, signals in traces.items()}


def plot_study(data: dict[str, ScenarioPanels], path: str) -> None:
    """Draw ``study_plot_data`` to ``path``: one row per scenario, pressures left, errors right."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = max(1, len(data))
    fig, axes = plt.subplots(rows, 2, figsize=(14, 2.5 * rows + 0.6), squeeze=False)
    for (ax_p, ax_e), (name, panels) in zip(axes, data.items()):
        t = panels.t_s
        ax_p.plot(t, panels.truth_bar, "k", lw=1.5, label="true (bench)")
        for estimator, values in panels.estimates_bar.items():
            ax_p.plot(t, values, lw=0.9, label=LABELS.get(estimator, estimator))
        ax_p.set_ylim(*panels.pressure_ylim_bar)
        ax_p.set_ylabel("P_c bar")
        ax_p.set_title(f"{name}: pressure", fontsize=9)
        ax_e.axhspan(-metrics.WITHIN_BAR, metrics.WITHIN_BAR, color="tab:green", alpha=0.12,
                     label=f"±{metrics.WITHIN_BAR} bar")
        for estimator, error in panels.errors_bar.items():
            ax_e.plot(t, error, lw=0.8, label=LABELS.get(estimator, estimator))
        ax_e.axhline(0.0, color="k", lw=0.6)
        ax_e.set_ylim(*panels.error_ylim_bar)
        ax_e.set_ylabel("error bar")
        ax_e.set_title(f"{name}: estimate − truth", fontsize=9)
        for ax in (ax_p, ax_e):
            if panels.window_start_s is not None and t.size:
                ax.axvspan(float(t[0]), panels.window_start_s, color="0.5", alpha=0.15, lw=0,
                           label="not scored (settling)")
            for k, (start_s, end_s) in enumerate(panels.failsafe_spans_s):
                ax.axvspan(start_s, end_s, color="tab:red", alpha=0.12, lw=0,
                           label="fail-safe (E2E INVALID)" if k == 0 else None)
            ax.legend(loc="upper right", fontsize=6, ncol=3)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
