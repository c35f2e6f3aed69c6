"""The analysis commands end to end: design-observer, plant-check, study (their files and exit codes)."""
import json

import numpy as np
import pytest
import yaml

from hil.cli import main


def test_design_observer_writes_verified_gains(tmp_path, capsys):
    assert main(["design-observer", "--out", str(tmp_path)]) == 0
    data = yaml.safe_load((tmp_path / "observer.yaml").read_text())
    assert set(data["gears"]) == {1, 2, 3, 4}
    out = capsys.readouterr().out
    assert "eig(A-LC)" in out and "gear 3" in out
    from tcu_emulator.observer_design import ObserverDesign
    design = ObserverDesign.from_dict(data["gears"][3])  # re-runs the design checks on load
    assert np.all(np.real(design.eigenvalues) < 0)
    assert design.eta >= design.p11 * design.rho_radps2


def test_plant_check_writes_actuator_json(tmp_path, capsys):
    assert main(["plant-check", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "actuator.json").read_text())
    for key in ("zero_pressure_duty_pct", "hysteresis_width_pct", "natural_frequency_hz", "damping_ratio",
                "max_pressure_bar", "map_duty_pct", "map_pressure_up_bar", "map_pressure_down_bar"):
        assert key in data
    assert abs(data["zero_pressure_duty_pct"] - 60.0) <= 2.0
    assert 2.0 <= data["hysteresis_width_pct"] <= 4.0
    assert 4.0 <= data["natural_frequency_hz"] <= 6.0
    assert len(data["map_duty_pct"]) == len(data["map_pressure_up_bar"]) == len(data["map_pressure_down_bar"])
    assert (tmp_path / "actuator.png").stat().st_size > 1000
    assert "slope breaks" in capsys.readouterr().out


def test_study_paper_writes_study_json_and_reports_missed_targets(tmp_path):
    code = main(["study", "paper", "--out", str(tmp_path), "--scenarios", "initial-error"])
    study = json.loads((tmp_path / "study.json").read_text())
    m = study["scenarios"]["initial-error"]
    for key in ("mse_observer", "mse_luenberger", "mse_predictor", "ratio_observer_predictor",
                "frac_within_0p1_bar", "convergence_s"):
        assert key in m
    assert m["ratio_observer_predictor"] == pytest.approx(m["mse_observer"] / m["mse_predictor"])
    assert 0.0 <= m["frac_within_0p1_bar"] <= 1.0
    # exit code follows the acceptance checks: 0 only if every one passed
    assert code == (0 if all(study["acceptance"].values()) else 1)
    assert (tmp_path / "initial-error" / "summary.json").exists()


def test_hil_tcu_process_imports_neither_scipy_nor_the_plant(tmp_path):
    """The TCU process (CLI parser + node built from a design file) keeps scipy out of its 100 Hz loop."""
    import subprocess
    import sys
    assert main(["design-observer", "--out", str(tmp_path)]) == 0
    # the real process: 'hil tcu' on a virtual bus for 5 cycles; its module set printed at exit
    code = f"""
import atexit, sys
atexit.register(lambda: print(sorted(m for m in sys.modules if m.split(".")[0] in ("scipy", "plant_sim"))))
from hil.cli import main
sys.exit(main(["tcu", "-i", "virtual", "-c", "import-check", "--duration", "0.05", "--out", {str(tmp_path / "run")!r},
               "--observer-design", {str(tmp_path / "observer.yaml")!r}]))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[0].startswith("tcu: 5 cycles"), out.stdout
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout  # neither scipy nor plant_sim loaded


def test_tradeoff_sweep_applies_each_design(tmp_path):
    assert main(["study", "tradeoff", "--out", str(tmp_path), "--scenarios", "initial-error",
                 "--p11-scales", "1", "10", "--eps", "0.5"]) == 0
    grid = json.loads((tmp_path / "tradeoff.json").read_text())["grid"]
    assert [(g["p11_scale"], g["eps_radps"]) for g in grid] == [(1.0, 0.5), (10.0, 0.5)]
    a, b = (g["scenarios"]["initial-error"] for g in grid)
    assert a["mse_predictor"] == b["mse_predictor"]        # the predictor does not depend on the design
    assert b["mse_luenberger"] < 0.5 * a["mse_luenberger"]  # stronger pressure gains: nominal car corrected


def test_bench_quick_writes_its_figures(tmp_path):
    path = tmp_path / "bench" / "bench.json"
    assert main(["bench", "--quick", "--json", str(path)]) == 0
    data = json.loads(path.read_text())
    assert data["quick"] is True and data["machine"]["cpus"] >= 1
    lk = data["lockstep"]
    assert lk["scenario"] == "slip-steps" and lk["sim_s"] == 5.0 and lk["wall_s"]["n"] == 3
    # consistency, not speed: the factor is simulated over wall seconds
    assert lk["realtime_factor"]["median"] == pytest.approx(5.0 / lk["wall_s"]["median"])
    for key in ("plant_step_1ms_us", "actuator_step_1ms_us", "tcu_cycle_us", "frame_encode_check_decode_us"):
        s = data["components"][key]
        assert 0.0 < s["min"] <= s["median"] <= s["max"] and s["n"] == 3
