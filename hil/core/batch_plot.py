"""``batch.png`` (``hil batch``): one bar per run of the plan's headline metric, and every estimator's RMS.

Top: the headline metric (``batch.json`` → ``headline``; a key of a run's ``metrics``, or ``slip_rms_rpm``...),
one bar per run in plan order, red where the run failed a check; a ratio to the reference predictor gets its
1.0 line. Bottom: each estimator's RMS error per run (bar; ``estimators.<name>.rms_bar``) with the 0.1 bar
line. ``batch_plot_data`` is what is drawn, from ``batch.json`` alone; ``plot_batch`` draws it (matplotlib,
the ``[plot]`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass

from hil.core import metrics
from hil.core.run_report import LABELS

# what a plan's ``headline:`` may name: a key of the run's ``metrics`` or of the run itself (batch.json), its unit
HEADLINE_UNITS = {"ratio_observer_predictor": "MSE / reference MSE", "mse_observer": "bar²",
                  "mse_luenberger": "bar²", "mse_predictor": "bar²", "mse_kalman": "bar²",
                  "frac_within_0p1_bar": "share", "convergence_s": "s", "slip_rms_rpm": "rpm",
                  "slip_steady_rms_rpm": "rpm", "frames_rejected": "frames", "failsafe_entries": "entries"}
DEFAULT_HEADLINE = "ratio_observer_predictor"


@dataclass(frozen=True)
class BatchPlotData:
    """Per run (plan order): its name, the headline value, whether it failed a check, each estimator's RMS."""

    headline: str
    unit: str
    runs: list[str]
    values: list[float | None]
    failed: list[bool]
    rms_bar: dict[str, list[float | None]]  # estimator name -> RMS per run (None: not in that run)


def headline_value(run: dict, headline: str) -> float | None:
    """A run's headline figure (``batch.json`` run record): from ``metrics``, else the run's own key."""
    value = run["metrics"][headline] if headline in run["metrics"] else run.get(headline)
    return None if value is None else float(value)


def batch_plot_data(result: dict) -> BatchPlotData:
    """What ``batch.png`` draws, from ``batch.json``."""
    headline = result.get("headline", DEFAULT_HEADLINE)
    runs = result["runs"]
    names = sorted({n for r in runs for n in r.get("estimators", {})}, key=lambda n: (n not in LABELS, n))
    return BatchPlotData(headline=headline, unit=HEADLINE_UNITS.get(headline, ""), runs=[r["run"] for r in runs],
                         values=[headline_value(r, headline) for r in runs],
                         failed=[bool(r["checks_failed"]) for r in runs],
                         rms_bar={n: [(r.get("estimators", {}).get(n) or {}).get("rms_bar") for r in runs]
                                  for n in names})


def plot_batch(data: BatchPlotData, path: str, title: str) -> None:
    """Draw ``batch_plot_data`` to ``path``."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(data.runs)
    x = list(range(n))
    fig, (ax_h, ax_e) = plt.subplots(2, 1, figsize=(max(7.0, 0.6 * n + 3), 7.5), sharex=True)
    heights = [float("nan") if v is None else v for v in data.values]
    ax_h.bar(x, heights, color=["tab:red" if f else "tab:blue" for f in data.failed])
    ax_h.bar([], [], color="tab:blue", label="checks passed")
    if any(data.failed):
        ax_h.bar([], [], color="tab:red", label="a check failed")
    if data.headline.startswith("ratio_"):
        ax_h.axhline(1.0, color="k", ls="--", lw=0.9, label="1.0: as good as the reference")
    ax_h.set_ylabel(f"{data.headline} ({data.unit})" if data.unit else data.headline)
    ax_h.set_title(title, fontsize=9)
    ax_h.legend(fontsize=7)
    spread = 0.5 / max(1, len(data.rms_bar))  # side by side within a run's slot, so equal values stay visible
    for k, (name, values) in enumerate(data.rms_bar.items()):
        offset = (k - (len(data.rms_bar) - 1) / 2) * spread
        ax_e.plot([i + offset for i in x], [float("nan") if v is None else v for v in values], "o", ms=5,
                  color=f"C{k % 10}", label=LABELS.get(name, name))
    ax_e.axhline(metrics.WITHIN_BAR, color="tab:red", ls="--", lw=0.9, label="0.1 bar")
    ax_e.set_yscale("log")
    ax_e.set_ylabel("RMS error bar")
    ax_e.legend(fontsize=7, ncol=3)
    ax_e.set_xticks(x, data.runs, rotation=40, ha="right", fontsize=7)
    for ax in (ax_h, ax_e):
        ax.grid(alpha=0.3, axis="y", which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
