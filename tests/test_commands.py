"""The analysis commands end to end: design-observer, study, bench (their files and exit codes; plant-check:
tests/test_actuator.py, which reads its actuator.json)."""
import csv
import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from hil.cli import main
from hil.commands.bench import HEADLINE_KEYS, headline
from tcu_emulator.observer_records import ObserverDesign


def test_design_observer_writes_verified_gains(tmp_path, capsys):
    assert main(["design-observer", "--out", str(tmp_path)]) == 0
    data = yaml.safe_load((tmp_path / "observer.yaml").read_text())
    assert set(data["gears"]) == {1, 2, 3, 4}
    out = capsys.readouterr().out
    assert "eig(A-LC)" in out and "gear 3" in out
    design = ObserverDesign.from_dict(data["gears"][3])  # re-runs the design checks on load
    assert np.all(np.real(design.eigenvalues) < 0)
    assert design.eta >= design.p11 * design.rho_radps2


@pytest.fixture(scope="module")
def initial_error_study(tmp_path_factory):
    """``hil study paper --scenarios initial-error --out DIR`` then ``hil report DIR/initial-error``."""
    out = tmp_path_factory.mktemp("study")
    code = main(["study", "paper", "--out", str(out), "--scenarios", "initial-error"])
    assert main(["report", str(out / "initial-error")]) == 0
    return code, out


def _window_errors(signals_csv) -> dict:
    """The estimation window computed here from signals.csv, apart from hil.core.metrics: inputs valid and a
    true pressure, from 1 s after the first such sample; the error per estimator column."""
    with open(signals_csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    col = {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in rows[0]}
    scored = (col["inputs_valid"] > 0) & np.isfinite(col["pressure_true_bar"])
    start = col["t_s"][scored][0]
    window = scored & (col["t_s"] >= start + 1.0 - 1e-6)
    return {name: (col[f"pressure_{name}_bar"] - col["pressure_true_bar"])[window]
            for name in ("est", "luen", "pred", "kf", "ref")}


def test_study_paper_figures_are_the_window_of_signals_csv(initial_error_study):
    code, out = initial_error_study
    study = json.loads((out / "study.json").read_text())
    m = study["scenarios"]["initial-error"]
    err = _window_errors(out / "initial-error" / "signals.csv")
    mse = {name: float(np.mean(e ** 2)) for name, e in err.items()}
    assert m["samples"] == err["est"].size == 1897  # 20 s from 0.03 s: 2000 - 3 - 100 cycles
    for key, name in (("mse_observer", "est"), ("mse_luenberger", "luen"), ("mse_predictor", "pred"),
                      ("mse_kalman", "kf")):
        assert m[key] == pytest.approx(mse[name], rel=1e-9), key
    assert m["ratio_observer_predictor"] == pytest.approx(mse["est"] / mse["ref"], rel=1e-9)
    assert m["frac_within_0p1_bar"] == pytest.approx(float(np.mean(np.abs(err["est"]) <= 0.1)))
    for name in err:
        f = m["estimators"][name]
        assert f["rms_bar"] == pytest.approx(np.sqrt(mse[name]), rel=1e-9)
        assert f["ratio_to_reference"] == pytest.approx(mse[name] / mse["ref"], rel=1e-9)
    # the default model is scheduled by oil temperature: the ratios are against the fixed reference model beside
    # it ("ref"); at the reference temperature (80 degC, this scenario) the scheduled predictor is that model
    assert study["reference_predictor"]["estimator"] == "ref"
    assert np.array_equal(err["pred"], err["ref"])
    # the README's study table, initial-error row, to its printed digits (lockstep is deterministic)
    readme = {"mse_observer": (0.0131, 5e-5), "mse_luenberger": (0.0111, 5e-5), "mse_predictor": (0.0170, 5e-5),
              "mse_kalman": (0.0165, 5e-5), "ratio_observer_predictor": (0.77, 5e-3),
              "frac_within_0p1_bar": (0.49, 5e-3), "convergence_s": (0.13, 5e-3),
              "slip_rms_rpm": (7.1, 0.05), "slip_rms_rpm_cascade": (5.9, 0.05)}
    for key, (value, tol) in readme.items():
        assert m[key] == pytest.approx(value, abs=tol), key
    # initial-error's acceptance checks, each recomputed from the figures: convergence within 0.3 s (met),
    # the nominal car's RMS <= 0.02 bar and >= 99.5 % within 0.1 bar (issue 10: not met); a missed check: exit 1
    est = m["estimators"]["est"]
    assert study["acceptance"] == {
        "initial_error_converges_within_0p3_s": m["convergence_s"] <= 0.3,
        "nominal_default_rms_le_0p02_bar": est["rms_bar"] <= 0.02,
        "nominal_default_within_0p1_ge_0p995": est["within_0p1"] >= 0.995,
        "convergence_from_1_bar_le_0p3_s": est["convergence_s"] <= 0.3}
    assert study["acceptance"]["initial_error_converges_within_0p3_s"] is True
    assert study["acceptance"]["nominal_default_rms_le_0p02_bar"] is False  # RMS 0.114 bar (README)
    assert code == 1  # the study ran; a target is missed


def test_summary_study_and_report_give_the_same_estimator_figures(initial_error_study):
    _, out = initial_error_study
    study = json.loads((out / "study.json").read_text())["scenarios"]["initial-error"]
    pe = json.loads((out / "initial-error" / "summary.json").read_text())["pressure_error_bar"]
    report = (out / "initial-error" / "report.md").read_text()
    labels = {"est": "robust observer", "luen": "Luenberger", "pred": "predictor", "kf": "Kalman",
              "adaptive": "adaptive", "ref": "reference predictor (fixed model)"}
    assert set(pe["estimators"]) == set(study["estimators"]) == set(labels)
    for name, label in labels.items():
        s, f = pe["estimators"][name], study["estimators"][name]
        for key in ("mse_bar2", "rms_bar", "within_0p1", "max_abs_bar", "convergence_s", "samples"):
            assert s[key] == f[key], (name, key)
        line = (f"| {label} | {s['rms_bar']:.4f} | {s['max_abs_bar']:.3f} | {s['mse_bar2']:.5f} | "
                f"{100 * s['within_0p1']:.0f} % | {s['convergence_s']:.2f} |")
        assert line in report, line
    assert pe["rms"] == pe["estimators"]["est"]["rms_bar"] and pe["samples"] == study["samples"]
    assert pe["predictor"]["rms"] == pe["estimators"]["pred"]["rms_bar"]


def test_hil_tcu_process_imports_neither_scipy_nor_the_plant(tmp_path, scipy_modules_numba_loads):
    """The TCU process (CLI parser + node built from a design file) keeps scipy and the design package out of
    its 100 Hz loop: no plant_sim, no tcu_design, and of scipy only the modules numba's BLAS probe loads (the
    TCU's kernels are numba's; no scipy code runs)."""
    assert main(["design-observer", "--out", str(tmp_path)]) == 0
    # the real process: 'hil tcu' on a virtual bus for 0.05 s (5 slots of 10 ms); its module set printed at exit
    code = f"""
import atexit, sys
atexit.register(lambda: print(sorted(m for m in sys.modules if m.split(".")[0] in ("scipy", "plant_sim", "tcu_design"))))
from hil.cli import main
sys.exit(main(["tcu", "-i", "virtual", "-c", "import-check", "--duration", "0.05", "--out", {str(tmp_path / "run")!r},
               "--observer-design", {str(tmp_path / "observer.yaml")!r}]))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[0].startswith("tcu: "), out.stdout
    # real time: each slot ran a cycle (2 frames) or is a counted deadline miss on a loaded machine
    tcu = json.loads((tmp_path / "run" / "tcu.json").read_text())
    assert tcu["cycles"] + tcu["timing"]["deadline_misses"] == 5 and tcu["tx"] == 2 * tcu["cycles"] > 0
    loaded = set(eval(out.stdout.strip().splitlines()[-1]))  # a printed list of str
    assert loaded <= scipy_modules_numba_loads, sorted(loaded - scipy_modules_numba_loads)


def test_hil_tcu_without_a_design_file_stops_in_one_line_naming_design_observer(tmp_path, capsys):
    """'hil tcu' never runs the design (it would load scipy): no --observer-design and no observer.design_file
    is bad input, reported before the bus is opened."""
    code = main(["tcu", "-i", "virtual", "-c", "no-design", "--duration", "0.05", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "hil design-observer" in err, err
    assert not (tmp_path / "run").exists()  # stopped before the run directory and the bus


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
    started_s = time.perf_counter()
    assert main(["bench", "--quick", "--json", str(path)]) == 0
    elapsed_s = time.perf_counter() - started_s
    data = json.loads(path.read_text())
    assert data["quick"] is True and data["machine"]["cpus"] >= 1
    lk = data["lockstep"]
    assert lk["scenario"] == "slip-steps" and lk["sim_s"] == 5.0 and lk["wall_s"]["n"] == 3
    # not speed, but what the figures mean (bounds true on any load): the repeats were timed in seconds inside
    # this call, and the best real-time factor is at least the n runs' simulated time over the whole call
    assert lk["wall_s"]["n"] * lk["wall_s"]["min"] <= elapsed_s
    factor = lk["realtime_factor"]
    assert factor["min"] <= factor["median"] <= factor["max"] and factor["max"] >= 3 * 5.0 / elapsed_s
    for key in ("plant_step_1ms_us", "actuator_step_1ms_us", "tcu_cycle_us", "frame_encode_check_decode_us"):
        s = data["components"][key]
        assert 0.0 < s["min"] <= s["median"] <= s["max"] and s["n"] == 3
    # every headline figure is there and finite; positive where it must be (a speed, a throughput, a compute time, a
    # start-up); a |period deviation| p99 may round to 0 µs and the deadline-miss ratio is 0 on a quiet machine,
    # so those are only >= 0 (the ratio at most 1)
    for key in HEADLINE_KEYS:
        value = headline(data, key)
        assert isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value), key
    for key in ("lockstep_speed_x", "batch_vehicle_s_per_s", "tcu_compute_us.p99", "plant_compute_us.p99",
                "startup_to_first_frame_s", "lockstep_start_to_exit_s.median"):
        assert headline(data, key) > 0, key
    for key in ("rt_period_dev_us.p99", "floor_period_dev_us.p99", "rt_to_floor_p99_ratio"):
        assert headline(data, key) >= 0, key
    assert 0 <= data["rt_deadline_miss_ratio"] <= 1
    assert data["realtime"]["cycles"] > 0 and data["floor"]["cycles"] > 0
    # the 1,000-car Monte Carlo is the full bench's only; the batch's cars ran on its compiled path
    assert data["montecarlo_1000x20s_wall_s"] is None and data["batch"]["engines_used"] == {"compiled": 16}
