"""``tradeoff.png`` (``hil study tradeoff``): the observer design sweep (p11 scale x boundary layer eps).

One panel per scenario: the robust observer's MSE (bar^2) against the p11 scale, a line per eps, beside the
Luenberger observer of the same design (dashed) and the pure predictor (grey, the design does not move it);
with two scenarios or more a last panel puts each design at (MSE in the first scenario, MSE in the second):
the trade-off between rejecting W and correcting the actuator-model error, each point labelled with its
design. ``tradeoff_plot_data`` is what is drawn, from ``tradeoff.json`` alone; ``plot_tradeoff`` draws it
(matplotlib, the ``[plot]`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SweepLine:
    """One scenario at one eps: the p11 scales swept and the MSEs there (bar^2)."""

    eps_radps: float
    p11_scales: list[float]
    mse_observer_bar2: list[float | None]
    mse_luenberger_bar2: list[float | None]
    mse_predictor_bar2: list[float | None]


@dataclass(frozen=True)
class DesignPoint:
    """One design and the robust observer's MSE (bar^2) in each scenario, in the JSON's scenario order."""

    p11_scale: float
    eps_radps: float
    mse_observer_bar2: list[float | None]


def tradeoff_plot_data(result: dict) -> tuple[dict[str, list[SweepLine]], list[DesignPoint]]:
    """``({scenario: [line per eps]}, [design point])`` from ``tradeoff.json`` (``grid``)."""
    grid = result["grid"]
    scenarios = list(grid[0]["scenarios"]) if grid else []
    eps_values = sorted({p["eps_radps"] for p in grid})
    lines: dict[str, list[SweepLine]] = {}
    for name in scenarios:
        lines[name] = []
        for eps in eps_values:
            points = sorted((p for p in grid if p["eps_radps"] == eps), key=lambda p: p["p11_scale"])
            per = [p["scenarios"][name] for p in points]
            lines[name].append(SweepLine(eps_radps=eps, p11_scales=[p["p11_scale"] for p in points],
                                         mse_observer_bar2=[m["mse_observer"] for m in per],
                                         mse_luenberger_bar2=[m["mse_luenberger"] for m in per],
                                         mse_predictor_bar2=[m["mse_predictor"] for m in per]))
    designs = [DesignPoint(p11_scale=p["p11_scale"], eps_radps=p["eps_radps"],
                           mse_observer_bar2=[p["scenarios"][name]["mse_observer"] for name in scenarios])
               for p in grid]
    return lines, designs


def _nan(values: list[float | None]) -> list[float]:
    return [float("nan") if v is None else v for v in values]


def plot_tradeoff(data: tuple[dict[str, list[SweepLine]], list[DesignPoint]], path: str) -> None:
    """Draw ``tradeoff_plot_data`` to ``path``."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines, designs = data
    names = list(lines)
    panels = len(names) + int(len(names) >= 2)
    fig, axes = plt.subplots(1, max(1, panels), figsize=(5.2 * max(1, panels), 4.4), squeeze=False)
    axes = axes[0]
    for ax, name in zip(axes, names):
        for k, line in enumerate(lines[name]):
            color = f"C{k}"
            ax.plot(line.p11_scales, _nan(line.mse_observer_bar2), "o-", color=color,
                    label=f"robust, eps {line.eps_radps:g} rad/s")
            ax.plot(line.p11_scales, _nan(line.mse_luenberger_bar2), "s--", color=color, lw=0.9, ms=4,
                    label=f"Luenberger, eps {line.eps_radps:g}")
        if lines[name]:
            first = lines[name][0]
            ax.plot(first.p11_scales, _nan(first.mse_predictor_bar2), ":", color="0.4", label="predictor")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("p11 scale (x the design's p11)")
        ax.set_ylabel("MSE bar²")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
    if len(names) >= 2:
        ax = axes[-1]
        for k, point in enumerate(designs):
            x, y = point.mse_observer_bar2[0], point.mse_observer_bar2[1]
            if x is None or y is None:
                continue
            ax.plot([x], [y], "o", color=f"C{k % 10}", label=f"p11 x{point.p11_scale:g}, eps {point.eps_radps:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"robust MSE bar², {names[0]}")
        ax.set_ylabel(f"robust MSE bar², {names[1]}")
        ax.set_title("trade-off: each design (lower left is better)", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
