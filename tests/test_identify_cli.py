"""``hil identify``: over the bus in lockstep, and offline from CSV with one-line errors on bad files."""
import dataclasses

import numpy as np
import pytest
import yaml
from scipy import signal

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.scenario import scenario_from_mapping
from hil.engines.lockstep import run_lockstep
from tcu_design.identification import multisine
from tcu_emulator.actuator_model import load_actuator_model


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


def test_identify_over_the_bus_then_the_tcu_runs_with_the_model(tmp_path):
    out = tmp_path / "id"
    assert main(["identify", "--out", str(out)]) == 0
    data = yaml.safe_load((out / "model.yaml").read_text())
    for key in ("mse_arx10", "mse_reduced", "mse_hammerstein"):
        assert data["metrics"]["validation"][key] < 0.05
    assert len(data["arx"]["a"]) == 11 and data["arx"]["u_offset_pct"] == 60.0
    assert 3.0 < data["reduced"]["natural_frequency_hz"] < 10.0
    assert (out / "identification_data.csv").exists()
    model = load_actuator_model(str(out / "model.yaml"))
    cfg = dataclasses.replace(load_bench_config(), actuator_model_file=str(out / "model.yaml"))
    scenario = scenario_from_mapping({"name": "with-new-model", "duration_s": 6.0, "gear": 3,
                                      "grade_pct": 2.5, "throttle_pct": 35, "target_slip_rpm": 60}, "<test>")
    signals = run_lockstep(cfg, scenario, None, model=model).signals
    late = signals["t_s"] >= 4.0
    slip_error = signals["slip_rpm"][late] - signals["target_slip_rpm"][late]
    assert np.sqrt(np.mean(slip_error ** 2)) < 3.0  # slip holds 60 rpm
    assert np.isfinite(signals["pressure_est_bar"][late]).all()
