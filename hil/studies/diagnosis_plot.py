"""``diagnosis.png`` (``hil study diagnosis``): the actuator monitor's ratio |w| / bound over time, per run.

One panel per run (healthy cars left, actuator faults right; a fault variation acts for the whole run): the
ratio (log scale) against its bound, 1, and the monitor's windows shaded: PENDING (the ratio above 1, amber)
and CONFIRMED (red, latched). ``diagnosis_plot_data`` is what is drawn, from each run's ``diag_ratio`` and
``diag_state`` columns (a test checks it against ``diagnosis.json``); ``plot_diagnosis`` draws it
(matplotlib, the ``[plot]`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PENDING, CONFIRMED = 1, 2  # diag_state in signals.csv (0 PASSED, 1 PENDING, 2 CONFIRMED, -1 no monitor)
RATIO_FLOOR = 1e-3  # the log axis' floor (a ratio of 0: the monitor not stepped yet)


@dataclass(frozen=True)
class MonitorTrace:
    """One run: the monitor's ratio (|w| over its bound, dimensionless) and its state windows (s)."""

    title: str
    fault: bool  # an actuator-fault run (else healthy)
    t_s: np.ndarray
    ratio: np.ndarray
    pending_spans_s: list[tuple[float, float]]
    confirmed_spans_s: list[tuple[float, float]]


def state_spans(t_s: np.ndarray, state: np.ndarray, value: int) -> list[tuple[float, float]]:
    """``[(from_s, to_s)]`` where ``state == value``; a span open at the end closes one cycle after it."""
    inside = np.concatenate([[False], state == value, [False]])
    starts = np.flatnonzero(~inside[:-1] & inside[1:])
    ends = np.flatnonzero(inside[:-1] & ~inside[1:])
    cycle_s = float(np.median(np.diff(t_s))) if t_s.size > 1 else 0.01
    return [(float(t_s[a]), float(t_s[b]) if b < t_s.size else float(t_s[-1]) + cycle_s)
            for a, b in zip(starts, ends)]


def monitor_trace(title: str, fault: bool, signals: dict[str, np.ndarray]) -> MonitorTrace:
    """What one run's panel draws, from its ``signals.csv`` columns ``t_s``, ``diag_ratio``, ``diag_state``."""
    t, state = signals["t_s"], signals["diag_state"]
    return MonitorTrace(title=title, fault=fault, t_s=t, ratio=signals["diag_ratio"],
                        pending_spans_s=state_spans(t, state, PENDING),
                        confirmed_spans_s=state_spans(t, state, CONFIRMED))


def diagnosis_plot_data(healthy: dict[str, dict], faults: dict[str, dict],
                        traces: dict[str, dict[str, np.ndarray]]) -> list[MonitorTrace]:
    """Every run of ``diagnosis.json`` (``healthy``, ``faults``) with its signals in ``traces``, in that order."""
    out = []
    for name in healthy:
        out.append(monitor_trace(f"healthy: {name}", False, traces[name]))
    for name, record in faults.items():
        verdict = (f"CONFIRMED at {record['confirmed_at_s']:.2f} s" if record["confirmed"]
                   else "not detected")
        out.append(monitor_trace(f"fault {record['variation']} on {record['profile']}: {verdict}", True,
                                 traces[name]))
    return out


def plot_diagnosis(data: list[MonitorTrace], path: str) -> None:
    """Draw ``diagnosis_plot_data`` to ``path``: healthy runs in the left column, faults in the right."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [[d for d in data if not d.fault], [d for d in data if d.fault]]
    columns = [c for c in columns if c]
    rows = max(1, max((len(c) for c in columns), default=1))
    fig, axes = plt.subplots(rows, max(1, len(columns)), figsize=(7 * max(1, len(columns)), 2.1 * rows + 0.6),
                             squeeze=False)
    for col, traces in enumerate(columns):
        for row in range(rows):
            ax = axes[row, col]
            if row >= len(traces):
                ax.set_visible(False)
                continue
            d = traces[row]
            ax.plot(d.t_s, np.maximum(d.ratio, RATIO_FLOOR), lw=0.8, label="|w| / bound")
            ax.axhline(1.0, color="k", ls="--", lw=0.9, label="bound (ratio 1)")
            for k, (a, b) in enumerate(d.pending_spans_s):
                ax.axvspan(a, b, color="tab:orange", alpha=0.25, lw=0, label="PENDING" if k == 0 else None)
            for k, (a, b) in enumerate(d.confirmed_spans_s):
                ax.axvspan(a, b, color="tab:red", alpha=0.15, lw=0, label="CONFIRMED" if k == 0 else None)
            ax.set_yscale("log")
            ax.set_ylabel("ratio")
            ax.set_title(d.title, fontsize=8)
            ax.legend(loc="lower right", fontsize=6, ncol=2)
            ax.grid(alpha=0.3, which="both")
        axes[min(rows, len(traces)) - 1, col].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
