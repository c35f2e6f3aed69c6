"""``hil identify``: excite the actuator over the bus, fit the paper's models, write ``model.yaml``.

Over the bus (default, lockstep): the TCU node in identification mode sends a multisine duty schedule
on ``TCU_TccCommand``; the plant applies it; the bench frame ``BENCH_PressureTrue`` (a rig pressure sensor)
gives the measured pressure. Each realisation is played twice: the first period lets transients die, the
second is recorded. Realisation A (seed) is the fitting set, B (seed + 1) the validation set.
Offline: ``--from-csv FILE`` (columns ``t_s, duty_pct, pressure_bar``) fits recorded data, e.g. from a real
bench; its second half is the validation set.
"""
from __future__ import annotations

import os

import numpy as np

from tcu_emulator import identification as ident

from .config import load_bench_config

MODEL_FILE = "model.yaml"
DATA_FILE = "identification_data.csv"


def excitation_schedule(seed: int, n_samples: int, amplitude_pct: float, offset_pct: float,
                        settle_samples: int) -> tuple[np.ndarray, slice, slice]:
    """Duty sequence: settle at the offset, A twice, B twice; the slices pick the recorded periods."""
    a = ident.multisine(n_samples=n_samples, offset_pct=offset_pct, amplitude_pct=amplitude_pct, seed=seed)
    b = ident.multisine(n_samples=n_samples, offset_pct=offset_pct, amplitude_pct=amplitude_pct, seed=seed + 1)
    settle = np.full(settle_samples, offset_pct)
    schedule = np.concatenate([settle, a, a, b, b])
    fit = slice(settle_samples + n_samples, settle_samples + 2 * n_samples)
    val = slice(settle_samples + 3 * n_samples, settle_samples + 4 * n_samples)
    return schedule, fit, val


def record_over_bus(cfg, schedule: np.ndarray, scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Play ``schedule`` (one duty per 10 ms cycle) in lockstep; return (t_s, duty_pct, pressure_bar)."""
    from .assembly import with_duration
    from .run import run_lockstep

    scenario = with_duration(scenario, len(schedule) * cfg.tcu.cycle_s)
    result = run_lockstep(cfg, scenario, None, duty_schedule=[float(d) for d in schedule], write_files=False)
    rows = np.asarray(result.tcu.rows, dtype=float)
    return rows[:, 0], rows[:, 3], rows[:, 4]


def run_identify(args) -> int:
    from plant_sim.actuator_check import steady_state_map

    from .assembly import scenario_plant_params
    from .scenario import load_scenario

    cfg = load_bench_config(args.config)
    out = args.out
    os.makedirs(out, exist_ok=True)
    notes = []
    if args.from_csv:
        t, u, p = ident.read_identification_csv(args.from_csv)
        dt = float(np.median(np.diff(t)))
        half = len(u) // 2
        fit_u, fit_p, val_u, val_p = u[:half], p[:half], u[half:], p[half:]
        source = {"from_csv": os.path.abspath(args.from_csv)}
        map_u = map_p = None
    else:
        scenario = load_scenario(args.scenario)
        schedule, fit, val = excitation_schedule(args.seed, args.samples, args.amplitude, args.offset,
                                                 settle_samples=200)
        t, u, p = record_over_bus(cfg, schedule, scenario)
        dt = cfg.tcu.cycle_s
        fit_u, fit_p, val_u, val_p = u[fit], p[fit], u[val], p[val]
        source = {"scenario": scenario.name, "bus": "lockstep virtual"}
        ident_write_csv(os.path.join(out, DATA_FILE), t, u, p, fit, val)
        plant_params = scenario_plant_params(cfg, scenario)
        map_u = np.arange(40.0, 100.1, 1.0)
        map_p = steady_state_map(plant_params.actuator, map_u)
    result = ident.identify(fit_u, fit_p, val_u, val_p, dt, na=args.na, nb=args.na,
                            u_offset_pct=args.offset, poly_degrees=range(0, args.max_degree + 1))
    extra = {"excitation": {"seed": args.seed, "n_samples": args.samples, "n_sines": 50, "band_hz": [0.0, 10.0],
                            "offset_pct": args.offset, "amplitude_pct": args.amplitude, "phases": "random"},
             "source": source}
    steady = None
    if map_u is not None:
        steady = ident.steady_state_comparison(result, map_u, map_p)
        extra["steady_state"] = {
            "map_duty_pct": [float(x) for x in map_u],
            "map_pressure_bar": [round(float(x), 4) for x in map_p],
            "mse": {k: float(v) for k, v in steady["mse"].items()},
            "error_at_75_90_pct": _errors_at(steady, (75.0, 90.0)),
        }
    path = ident.write_model_yaml(result, os.path.join(out, MODEL_FILE), extra)
    _print(result, steady, path, notes)
    _plot(result, steady, fit_u, fit_p, val_u, val_p, os.path.join(out, "identification.png"))
    return 0


def _errors_at(steady: dict, duties) -> dict:
    out = {}
    for d in duties:
        i = int(np.argmin(np.abs(steady["duty_pct"] - d)))
        out[f"{d:g}"] = {m: round(float(steady[m][i] - steady["measured_bar"][i]), 4)
                         for m in ("arx10", "reduced", "hammerstein")}
    return out


def ident_write_csv(path, t, u, p, fit: slice, val: slice) -> None:
    role = np.full(len(t), "settle", dtype=object)
    role[fit] = "fit"
    role[val] = "validation"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("t_s,duty_pct,pressure_bar,set\n")
        for ti, ui, pi, ri in zip(t, u, p, role):
            fh.write(f"{ti:.4f},{ui:.4f},{pi:.5f},{ri}\n")


def _print(result, steady, path, notes) -> None:
    m = result.metrics
    print(f"model written to {path}")
    print("mean square one-step prediction residual (bar^2)   fit        validation   paper")
    for key, paper in (("mse_arx10", "0.2376"), ("mse_reduced", "-"), ("mse_hammerstein", "0.1308")):
        print(f"  {key:<18} {m['fit'][key]:>28.5f} {m['validation'][key]:>12.5f}   {paper}")
    for key in ("sim_mse_arx10", "sim_mse_reduced", "sim_mse_hammerstein"):
        print(f"  {key:<18} {m['fit'][key]:>28.5f} {m['validation'][key]:>12.5f}")
    print(f"reduced 2nd order: {result.reduced.natural_frequency_hz:.2f} Hz, damping {result.reduced.damping:.3f}; "
          f"Hammerstein: {result.hammerstein_natural_frequency_hz:.2f} Hz, damping {result.hammerstein_damping:.3f}, "
          f"phi degree {result.hammerstein.degree}")
    if steady is not None:
        print("steady-state map MSE vs plant (bar^2): " + ", ".join(f"{k} {v:.4f}" for k, v in steady["mse"].items()))
    for note in list(result.notes) + notes:
        print(f"note: {note}")


def _plot(result, steady, fit_u, fit_p, val_u, val_p, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 10))
    t = np.arange(len(val_u)) * result.sample_time_s
    axes[0].plot(t, val_p, "k", lw=1, label="measured (validation)")
    for name, mdl in (("reduced", result.reduced.model), ("hammerstein", result.hammerstein)):
        axes[0].plot(t, ident.simulate(mdl, val_u, val_p), lw=1, label=f"{name} (simulation)")
    axes[0].set_xlabel("t [s]"); axes[0].set_ylabel("P_c [bar]"); axes[0].legend(); axes[0].grid(True)
    f = np.linspace(0.05, 15.0, 300)
    for name, mdl in (("ARX(10,10)", result.arx), ("reduced", result.reduced.model), ("Hammerstein", result.hammerstein)):
        axes[1].plot(f, 20 * np.log10(np.abs(ident.frequency_response(mdl, f)) + 1e-12), label=name)
    axes[1].axvline(10.0, color="grey", ls=":"); axes[1].set_xlabel("f [Hz]"); axes[1].set_ylabel("|G| [dB]")
    axes[1].legend(); axes[1].grid(True)
    if steady is not None:
        axes[2].plot(steady["duty_pct"], steady["measured_bar"], "k", label="plant steady-state map")
        for name in ("arx10", "reduced", "hammerstein"):
            axes[2].plot(steady["duty_pct"], steady[name], label=name)
        axes[2].set_xlabel("duty [%]"); axes[2].set_ylabel("P_c [bar]"); axes[2].legend(); axes[2].grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def add_subparser(subparsers) -> None:
    p = subparsers.add_parser("identify", help="identify the actuator model (paper Sec. 3) -> model.yaml")
    p.add_argument("--out", required=True, help="output directory (model.yaml, data, plots)")
    p.add_argument("--from-csv", help="fit recorded data (columns t_s, duty_pct, pressure_bar) instead")
    p.add_argument("--config")
    p.add_argument("--scenario", default="identification")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--samples", type=int, default=1024)
    p.add_argument("--amplitude", type=float, default=30.0, help="multisine amplitude around the offset (%% duty)")
    p.add_argument("--offset", type=float, default=60.0, help="duty offset u_off (%%)")
    p.add_argument("--na", type=int, default=10, help="ARX orders na = nb")
    p.add_argument("--max-degree", type=int, default=4, help="highest Hammerstein polynomial degree tried")
    p.set_defaults(func=run_identify)



