"""``identification.png`` (``hil identify``): the identified actuator models against the validation data.

Panels: the validation data and the models' free-run simulations (bar); the linear part's frequency response,
magnitude |G| in bar per % of the model input (``u - u_off``; the Hammerstein model's ``phi(u) (u - u_off)``)
and phase in degrees, to 15 Hz with the excitation's 10 Hz band edge; the one-step prediction residuals on
the validation data (measured − predicted, bar; their mean square is ``model.yaml`` → ``metrics.validation.
mse_*``, the paper's figure); with the plant's map, the static curves against it. ``identification_plot_data``
is what is drawn; ``plot_identification`` draws it (matplotlib, the ``[plot]`` extra).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hil.core.report_plot import y_limits
from tcu_design import identification as ident
from tcu_design.identification.structures import DiscreteModel

BAND_EDGE_HZ = 10.0  # the multisine's upper band edge (hil identify's excitation)
FREQS_HZ = np.linspace(0.05, 15.0, 300)
MODEL_KEYS = (("arx10", "ARX(10,10)"), ("reduced", "reduced 2nd order"), ("hammerstein", "Hammerstein"))


@dataclass(frozen=True)
class IdentificationPlotData:
    """Arrays the figure draws; models keyed ``arx10``, ``reduced``, ``hammerstein`` (``model.yaml``'s names)."""

    labels: dict[str, str]
    t_s: np.ndarray  # validation samples from 0 s
    measured_bar: np.ndarray
    simulated_bar: dict[str, np.ndarray]  # free run (reduced, hammerstein)
    freqs_hz: np.ndarray
    gain_bar_per_pct: dict[str, np.ndarray]  # |G|
    phase_deg: dict[str, np.ndarray]  # unwrapped
    residual_bar: dict[str, np.ndarray]  # measured - one-step prediction (NaN before a full past)
    steady: dict | None  # hil identify's steady-state comparison (duty_pct, measured_bar, per model) or None
    static_experiment: dict | None


def identification_plot_data(result: ident.IdentificationResult, steady: dict | None, val_u: np.ndarray,
                             val_p: np.ndarray) -> IdentificationPlotData:
    """What ``identification.png`` draws for an identification ``result`` and its validation data."""
    models: dict[str, DiscreteModel] = {"arx10": result.arx, "reduced": result.reduced.model, "hammerstein": result.hammerstein}
    response = {key: ident.frequency_response(model, FREQS_HZ) for key, model in models.items()}
    return IdentificationPlotData(
        labels=dict(MODEL_KEYS), t_s=np.arange(len(val_u)) * result.sample_time_s, measured_bar=np.asarray(val_p),
        simulated_bar={key: ident.simulate(models[key], val_u, val_p) for key in ("reduced", "hammerstein")},
        freqs_hz=FREQS_HZ, gain_bar_per_pct={key: np.abs(g) for key, g in response.items()},
        phase_deg={key: np.degrees(np.unwrap(np.angle(g))) for key, g in response.items()},
        residual_bar={key: np.asarray(val_p) - ident.one_step_prediction(model, val_u, val_p)
                      for key, model in models.items()},
        steady=steady, static_experiment=result.static_experiment)


def residual_mse_bar2(residual: np.ndarray) -> float:
    """Mean square of a residual trace over its defined samples (bar^2): ``model.yaml``'s ``mse_*``."""
    return float(np.mean(residual[np.isfinite(residual)] ** 2))


def plot_identification(data: IdentificationPlotData, path: str) -> None:
    """Draw ``identification_plot_data`` to ``path``."""
    import matplotlib  # optional extra [plot], heavy: imported only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 4 + int(data.steady is not None)
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.9 * rows))
    ax_sim, ax_gain, ax_phase, ax_res = axes[:4]
    ax_sim.plot(data.t_s, data.measured_bar, "k", lw=1, label="measured (validation)")
    for key, values in data.simulated_bar.items():
        ax_sim.plot(data.t_s, values, lw=1, label=f"{data.labels[key]} (free-run simulation)")
    ax_sim.set_xlabel("t (s)")
    ax_sim.set_ylabel("P_c bar")
    for key, gain in data.gain_bar_per_pct.items():
        ax_gain.semilogy(data.freqs_hz, gain, label=data.labels[key])
        ax_phase.plot(data.freqs_hz, data.phase_deg[key], label=data.labels[key])
    ax_gain.set_ylabel("|G| (bar per % input)")
    ax_phase.set_ylabel("phase (deg)")
    for ax in (ax_gain, ax_phase):
        ax.axvline(BAND_EDGE_HZ, color="grey", ls=":", label=f"excitation band edge {BAND_EDGE_HZ:g} Hz")
        ax.set_xlabel("f (Hz)")
    for key, residual in data.residual_bar.items():
        ax_res.plot(data.t_s, residual, lw=0.7,
                    label=f"{data.labels[key]}: MSE {residual_mse_bar2(residual):.4f} bar²")
    ax_res.axhline(0.0, color="k", lw=0.6)
    ax_res.set_ylim(*y_limits(list(data.residual_bar.values()), 0.02))
    ax_res.set_xlabel("t (s)")
    ax_res.set_ylabel("one-step residual bar")
    ax_res.set_title("validation: measured − one-step prediction", fontsize=9)
    if data.steady is not None:
        ax_map = axes[4]
        ax_map.plot(data.steady["duty_pct"], data.steady["measured_bar"], "k", label="plant steady-state map")
        for key in ("arx10", "reduced", "hammerstein"):
            ax_map.plot(data.steady["duty_pct"], data.steady[key], label=data.labels[key])
        if data.static_experiment is not None:
            se = data.static_experiment
            ax_map.plot(se["duty_pct"], se["pressure_bar"], "k.", label="staircase (measured)")
        ax_map.set_xlabel("duty (%)")
        ax_map.set_ylabel("P_c bar")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
