"""``montecarlo.png`` (``hil study montecarlo``): each estimator's RMS error over the draws.

Left the empirical distribution function of the per-draw RMS (bar) per estimator with its p50 and p95
marked (``montecarlo.json`` → ``summary``) and the 0.1 bar line of the p95 target; right the same draws as
histograms. ``montecarlo_plot_data`` is what is drawn, from ``montecarlo.json`` alone (a test checks the
marks against the draws); ``plot_montecarlo`` draws it (matplotlib, the ``[plot]`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hil.core import metrics
from hil.core.run_report import LABELS

# montecarlo.json's per-draw key -> the estimator's name (labels of hil.core.run_report)
RMS_KEYS = (("rms_observer", "est"), ("rms_luenberger", "luen"), ("rms_predictor", "pred"),
            ("rms_kalman", "kf"), ("rms_reference", "ref"))


@dataclass(frozen=True)
class RmsDistribution:
    """One estimator's per-draw RMS errors (bar, sorted) and the JSON's p50 / p95 of them."""

    label: str
    rms_bar: np.ndarray  # sorted ascending, draws without a value left out
    share: np.ndarray  # ECDF: share of draws with an RMS <= rms_bar[i]
    p50_bar: float | None
    p95_bar: float | None


def montecarlo_plot_data(result: dict) -> dict[str, RmsDistribution]:
    """``{key: distribution}`` per ``rms_*`` key of ``montecarlo.json`` with at least one value. The
    reference predictor is left out where it is the predictor itself (the same draws, one curve)."""
    out = {}
    for key, name in RMS_KEYS:
        values = np.sort(np.asarray([r[key] for r in result["runs"] if r.get(key) is not None], dtype=float))
        if values.size == 0:
            continue
        summary = result["summary"].get(key) or {}
        label = LABELS.get(name, name)
        out[key] = RmsDistribution(label=label, rms_bar=values, share=np.arange(1, values.size + 1) / values.size,
                                   p50_bar=summary.get("p50"), p95_bar=summary.get("p95"))
    if "rms_reference" in out and "rms_predictor" in out and np.array_equal(
            out["rms_reference"].rms_bar, out["rms_predictor"].rms_bar):
        del out["rms_reference"]
    return out


def plot_montecarlo(data: dict[str, RmsDistribution], path: str, title: str) -> None:
    """Draw ``montecarlo_plot_data`` to ``path``: ECDF with p50/p95 marks, and histograms."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_cdf, ax_hist) = plt.subplots(1, 2, figsize=(13, 4.8))
    every = np.concatenate([d.rms_bar for d in data.values()]) if data else np.asarray([0.0, 0.1])
    bins = np.linspace(0.0, max(float(np.max(every)) * 1.05, 1e-3), 30)
    for d in data.values():
        line, = ax_cdf.step(d.rms_bar, d.share, where="post", lw=1.2, label=d.label)
        color = line.get_color()
        for q, value, marker in ((0.5, d.p50_bar, "o"), (0.95, d.p95_bar, "^")):
            if value is not None:
                ax_cdf.plot([value], [q], marker, color=color, ms=6)
        ax_hist.hist(d.rms_bar, bins=bins, histtype="step", lw=1.2, color=color,
                     label=f"{d.label}: p50 {_fmt(d.p50_bar)}, p95 {_fmt(d.p95_bar)} bar")
    ax_cdf.plot([], [], "ko", ms=5, label="p50")
    ax_cdf.plot([], [], "k^", ms=5, label="p95")
    for ax in (ax_cdf, ax_hist):
        ax.axvline(metrics.WITHIN_BAR, color="tab:red", ls="--", lw=0.9, label="0.1 bar (p95 target)")
        ax.set_xlabel("RMS error per draw (bar)")
        ax.legend(loc="lower right" if ax is ax_cdf else "upper right", fontsize=7)
        ax.grid(alpha=0.3)
    ax_cdf.set_ylabel("share of draws")
    ax_cdf.set_ylim(0.0, 1.02)
    ax_hist.set_ylabel("draws")
    ax_cdf.set_title(title, fontsize=9)
    ax_hist.set_title("histogram of the same draws", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f}"
