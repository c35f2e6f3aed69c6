"""``hil identify``: over the bus in lockstep, and offline from CSV with one-line errors on bad files.

The bus identification on the truth (``--sensor none``) runs once per module (``identified``, about 7 s); its
``model.yaml`` and printout are the README's identification table and the shipped model. The default, on the
rig's transducer with the plant's PWM ripple (``--sensor rig``), is pinned by a slow test.
"""
import contextlib
import dataclasses
import io
import os
import re

import numpy as np
import pytest
import yaml
from scipy import signal

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.config_loader import CONFIG_DIR
from hil.core.scenario import scenario_from_mapping
from hil.engines.lockstep import run_lockstep
from tcu_design.identification import multisine
from tcu_emulator.actuator_model import load_actuator_model


def _identify(out, *flags):
    """``hil identify --out OUT FLAGS``: (exit code, model.yaml as a dict, what it printed)."""
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["identify", "--out", str(out), *flags])
    return code, yaml.safe_load((out / "model.yaml").read_text()), printed.getvalue()


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify")
    code, model, printed = _identify(out, "--sensor", "none")
    return {"code": code, "model": model, "stdout": printed, "dir": out}


def _write_csv(path, t, u, p):
    with open(path, "w") as fh:
        fh.write("t_s,duty_pct,pressure_bar\n")
        for row in zip(t, u, p):
            fh.write(",".join(f"{x:.6f}" for x in row) + "\n")


@pytest.mark.parametrize("body, fragment", [
    ("t_s,duty_pct\n0,60\n0.01,61\n", "pressure_bar"),
    ("t_s,duty_pct,pressure_bar\n" + "".join(f"{k*0.01},60,{'nan' if k == 50 else 0}\n" for k in range(200)),
     "row"),
    ("t_s,duty_pct,pressure_bar\n0,60,0\n0.01,61,0.1\n", "samples"),
    ("t_s,duty_pct,pressure_bar\n" + "".join(f"{(k if k != 100 else 5)*0.01},60,0\n" for k in range(200)),
     "monotone"),
])
def test_from_csv_rejects_malformed_files_in_one_line(tmp_path, capsys, body, fragment):
    bad = tmp_path / "bad.csv"
    bad.write_text(body)
    assert main(["identify", "--from-csv", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and str(bad) in err and fragment in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out" / "model.yaml").exists()


def test_from_csv_recovers_a_known_actuator(tmp_path, capsys):
    """Offline fit of a known 5 Hz, zeta 0.6, 0.1 bar/% system: the reduced model finds it."""
    dt = 0.01
    wn, zeta = 2 * np.pi * 5.0, 0.6
    num, den, _ = signal.cont2discrete(([0.1 * wn**2], [1, 2 * zeta * wn, wn**2]), dt, method="zoh")
    u = np.concatenate([multisine(seed=3, amplitude_pct=20.0), multisine(seed=4, amplitude_pct=20.0)])
    p = signal.lfilter(np.ravel(num), den, u - 60.0)
    t = np.arange(u.size) * dt
    csv = tmp_path / "bench.csv"
    _write_csv(csv, t, u, p)
    assert main(["identify", "--from-csv", str(csv), "--out", str(tmp_path / "id")]) == 0
    model = yaml.safe_load((tmp_path / "id" / "model.yaml").read_text())
    assert model["reduced"]["natural_frequency_hz"] == pytest.approx(5.0, rel=0.02)
    assert model["reduced"]["damping"] == pytest.approx(0.6, rel=0.05)
    assert model["metrics"]["validation"]["mse_reduced"] < 1e-6
    assert "model written to" in capsys.readouterr().out


def test_identify_over_the_bus_then_the_tcu_runs_with_the_model(identified):
    out, data = identified["dir"], identified["model"]
    assert identified["code"] == 0
    assert len(data["arx"]["a"]) == 11 and data["arx"]["u_offset_pct"] == 60.0
    assert (out / "identification_data.csv").exists() and (out / "identification.png").exists()
    model = load_actuator_model(str(out / "model.yaml"))
    cfg = dataclasses.replace(load_bench_config(), actuator_model_file=str(out / "model.yaml"))
    scenario = scenario_from_mapping({"name": "with-new-model", "duration_s": 6.0, "gear": 3,
                                      "grade_pct": 2.5, "throttle_pct": 35, "target_slip_rpm": 60}, "<test>")
    signals = run_lockstep(cfg, scenario, None, model=model).signals
    late = signals["t_s"] >= 4.0
    slip_error = signals["slip_rpm"][late] - signals["target_slip_rpm"][late]
    assert np.sqrt(np.mean(slip_error ** 2)) < 3.0  # slip holds 60 rpm
    assert np.isfinite(signals["pressure_est_bar"][late]).all()


def test_the_shipped_model_is_what_identify_writes(identified):
    """``configs/actuator_model.yaml``, the fixed reference model (the top level of the TCU's default, scheduled
    model file; the model of ``configs/unscheduled-model.yaml``), is ``hil identify --sensor none``'s model.yaml
    key for key: a change to the identification shows here until the file is regenerated. (The scheduled file's
    points: tests/test_oil_temperature.py.)"""
    with open(os.path.join(CONFIG_DIR, "actuator_model.yaml"), encoding="utf-8") as fh:
        assert identified["model"] == yaml.safe_load(fh)


def _map_mse_45_90(printed: str) -> dict:
    """The printed steady-state map MSE over 45-90 % duty, per model (bar^2)."""
    line = next(x for x in printed.splitlines() if x.strip().startswith("over 45-90 %:"))
    return {name: float(v) for name, v in re.findall(r"(\w+) ([0-9.]+)", line.split(":", 1)[1])}


def test_identify_figures_are_the_readmes(identified):
    """README "Identifying the actuator" table and the lines under it. Lockstep is deterministic: each tolerance
    is half a unit of the README's last printed digit."""
    data = identified["model"]
    fit, val = data["metrics"]["fit"], data["metrics"]["validation"]
    one_step = {"arx10": (0.00228, 0.00189), "reduced": (0.00373, 0.00276), "hammerstein": (0.00269, 0.00204)}
    for name, (fit_mse, val_mse) in one_step.items():
        assert fit[f"mse_{name}"] == pytest.approx(fit_mse, abs=5e-6), name
        assert val[f"mse_{name}"] == pytest.approx(val_mse, abs=5e-6), name
    free_run = {"arx10": 0.0551, "reduced": 0.0636, "hammerstein": 0.0238}
    for name, mse in free_run.items():
        assert val[f"sim_mse_{name}"] == pytest.approx(mse, abs=5e-5), name
    reduced, ham = data["reduced"], data["hammerstein"]
    assert reduced["natural_frequency_hz"] == pytest.approx(6.57, abs=0.005)
    assert reduced["damping"] == pytest.approx(0.68, abs=0.005)
    assert ham["natural_frequency_hz"] == pytest.approx(6.29, abs=0.005)
    assert ham["damping"] == pytest.approx(0.61, abs=0.005)
    assert ham["degree"] == 4 and ham["play_halfwidth_pct"] == 0.0
    assert reduced["in_band_max_rel_error"] == pytest.approx(0.093, abs=5e-4)  # "within 9.3 % up to 6 Hz"
    assert reduced["check_hz"] == 6.0
    # steady state against the plant's map (model minus map, bar) at 75 and 90 % and over 45-90 % (bar^2)
    at = data["steady_state"]["error_at_75_90_pct"]
    assert at["75"]["reduced"] == pytest.approx(-0.27, abs=0.005)
    assert at["75"]["hammerstein"] == pytest.approx(-0.10, abs=0.005)
    assert at["90"]["reduced"] == pytest.approx(-0.61, abs=0.005)
    assert at["90"]["hammerstein"] == pytest.approx(-0.10, abs=0.005)
    mse_45_90 = _map_mse_45_90(identified["stdout"])
    assert mse_45_90["reduced"] == pytest.approx(0.097, abs=5e-4)
    assert mse_45_90["hammerstein"] == pytest.approx(0.0087, abs=5e-5)


@pytest.mark.slow
def test_identify_with_a_play_operator_figures_are_the_readmes(tmp_path):
    """README identification table, last row, and "Hysteresis": ``hil identify --play-max-pct 4`` keeps
    h = 1.5 % (validation free-run MSE 0.0190 against 0.0238 bar^2 without play), 7.04 Hz, zeta 0.58. Half a unit
    of the last printed digit; 10-20 s (17 widths fitted)."""
    code, data, _ = _identify(tmp_path, "--play-max-pct", "4", "--sensor", "none")
    assert code == 0
    ham, fit, val = data["hammerstein"], data["metrics"]["fit"], data["metrics"]["validation"]
    assert ham["play_halfwidth_pct"] == 1.5
    assert ham["natural_frequency_hz"] == pytest.approx(7.04, abs=0.005)
    assert ham["damping"] == pytest.approx(0.58, abs=0.005)
    assert fit["mse_hammerstein"] == pytest.approx(0.00260, abs=5e-6)
    assert val["mse_hammerstein"] == pytest.approx(0.00197, abs=5e-6)
    assert val["sim_mse_hammerstein"] == pytest.approx(0.0190, abs=5e-5)
    scores = ham["play_selection"]["scores"]
    assert len(scores) == 17 and scores["0.0"]["sim_mse"] == pytest.approx(0.0238, abs=5e-5)
    # the play model that configs/play-model.yaml loads is this one
    with open(load_bench_config("configs/play-model.yaml").actuator_model_file, encoding="utf-8") as fh:
        assert data == yaml.safe_load(fh)


@pytest.mark.slow
def test_identify_on_the_rigs_transducer_figures_are_the_readmes(tmp_path):
    """README "Identifying the actuator", the rig rows: the default ``hil identify`` fits BENCH_PressureSensor
    (lag 2 ms, noise 0.01 bar, step 0.01 bar) of the plant with its PWM ripple on, and scores the models against
    the sensed data and against the truth of the same run. Half a unit of the printed digit; ~12 s."""
    code, data, printed = _identify(tmp_path)
    assert code == 0
    assert data["measurement"] == {"pressure": "BENCH_PressureSensor", "pwm_ripple": True, "sensor": {
        "publish": True, "noise_sigma_bar": 0.01, "quantisation_step_bar": 0.01, "lag_time_constant_s": 0.002,
        "seed": 1}}
    sensed, truth = data["metrics"]["validation"], data["metrics_against_truth"]["validation"]
    readme = {"mse_arx10": (0.00817, 0.01227), "mse_hammerstein": (0.01131, 0.02709),
              "sim_mse_hammerstein": (0.03321, 0.03530)}
    for key, (against_sensed, against_truth) in readme.items():
        assert sensed[key] == pytest.approx(against_sensed, abs=5e-6), key
        assert truth[key] == pytest.approx(against_truth, abs=5e-6), key
    assert "residual against the truth (BENCH_PressureTrue)" in printed and "0.1308" in printed
    # the data file holds what was fitted (on the 0.01 bar grid) and the truth beside it
    rows = np.genfromtxt(tmp_path / "identification_data.csv", delimiter=",", names=True, dtype=None,
                         encoding=None)
    fit = rows["set"] == "fit"
    assert np.max(np.abs(rows["pressure_bar"] * 100 - np.round(rows["pressure_bar"] * 100))) < 1e-6
    error = (rows["pressure_bar"] - rows["pressure_true_bar"])[fit]
    assert 0.01 < error.std() < 0.1  # noise plus what the lag takes off the ripple and the fast swings


@pytest.mark.slow
def test_the_band_model_is_what_identify_over_the_band_writes(tmp_path):
    """``configs/actuator_model_band.yaml`` (selected by configs/band-model.yaml) is ``hil identify --center 67
    --amplitude 10 --static-from-staircase --no-pwm-ripple`` key for key: the dynamics from a 57-77 % multisine,
    phi from the 40-90 % staircase, fitted to the rig's transducer. README figures: 5.56 Hz, zeta 0.61, phi
    degree 3, validation free-run MSE 0.0103 bar^2 against the sensed data and the truth; ~12 s."""
    code, data, _ = _identify(tmp_path, "--center", "67", "--amplitude", "10", "--static-from-staircase",
                              "--no-pwm-ripple")
    assert code == 0
    assert data["excitation"]["offset_pct"] == 67.0 and data["excitation"]["amplitude_pct"] == 10.0
    assert data["measurement"]["pressure"] == "BENCH_PressureSensor" and data["measurement"]["pwm_ripple"] is False
    ham = data["hammerstein"]
    assert ham["phi_source"] == "staircase" and ham["degree"] == 3
    assert ham["natural_frequency_hz"] == pytest.approx(5.56, abs=0.005)
    assert ham["damping"] == pytest.approx(0.61, abs=0.005)
    assert data["metrics"]["validation"]["sim_mse_hammerstein"] == pytest.approx(0.0103, abs=5e-5)
    assert data["metrics_against_truth"]["validation"]["sim_mse_hammerstein"] == pytest.approx(0.0103, abs=5e-5)
    with open(load_bench_config("configs/band-model.yaml").actuator_model_file, encoding="utf-8") as fh:
        assert data == yaml.safe_load(fh)
