"""``hil replay``: the TCU's estimators on a recorded CAN log reproduce the recording's estimates."""

import json

import can
import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.summary import SUMMARY_KEYS
from hil.engines.lockstep import run_lockstep
from hil.engines.replay import run_replay
from tcc_can.codec import Codec

CFG = load_bench_config()
SCENARIO = scenario_from_mapping({"name": "rec", "duration_s": 3.0, "gear": 3, "throttle_pct": [[0, 35]],
                                  "grade_pct": [[0, 2.5]], "initial_slip_rpm": 80,
                                  "target_slip_rpm": [[0, 80], [1.5, 80], [1.51, 50]]}, "<test>")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    summary = run_lockstep(CFG, SCENARIO, str(out)).summary
    return out, summary


def test_replay_of_a_bench_log_reproduces_the_recorded_estimates(recording, tmp_path):
    rec_dir, rec = recording
    summary = run_replay(CFG, str(rec_dir / "can.blf"), str(tmp_path))
    assert summary["mode"] == "replay" and summary["cycles"] == rec["cycles"] == 300
    vs = summary["replay"]["vs_log"]
    assert vs["cycles_compared"] == 300
    # the log holds the estimates at 1 mbar and the duty at 0.01 %: agreement within those resolutions
    for key in ("pressure_est_max_abs_diff_bar", "pressure_pred_max_abs_diff_bar", "pressure_luen_max_abs_diff_bar"):
        assert vs[key] < 2e-3, key
    assert summary["pressure_error_bar"]["rms"] == pytest.approx(rec["pressure_error_bar"]["rms"], abs=2e-4)
    assert summary["slip_error_rpm"]["rms"] == pytest.approx(rec["slip_error_rpm"]["rms"], abs=1e-9)
    assert summary["e2e"] == rec["e2e"]
    assert summary["frames"]["rejected"] == 0
    # one summary builder: the replay's summary has the lockstep run's keys, null where it has no figure
    assert list(summary) == list(rec) == list(SUMMARY_KEYS)
    assert summary["plant"] == {"ticks": None, "timing": None} and rec["plant"]["ticks"] == 300
    assert summary["interrupted"] is False and summary["faults_injected"] == {} and rec["replay"] is None
    assert summary["diagnosis"]["state"] == rec["diagnosis"]["state"] == "PASSED"
    assert set(summary["pressure_error_bar"]) == set(rec["pressure_error_bar"])
    assert (tmp_path / "signals.csv").exists() and (tmp_path / "can.blf").exists()


def test_replay_with_another_observer_design_changes_only_the_observers(recording, tmp_path):
    rec_dir, _ = recording
    cfg = load_bench_config()
    import dataclasses

    cfg = dataclasses.replace(cfg, observer=dataclasses.replace(cfg.observer, p11_scale=10.0))
    vs = run_replay(cfg, str(rec_dir / "can.blf"), str(tmp_path))["replay"]["vs_log"]
    assert vs["pressure_pred_max_abs_diff_bar"] < 2e-3  # the predictor needs only the recorded duty
    assert vs["pressure_luen_max_abs_diff_bar"] > 0.05  # stronger pressure gains: other estimates


def test_a_log_without_tcu_frames_is_a_clear_error(tmp_path, capsys):
    codec = Codec.from_dbc()
    path = tmp_path / "plant-only.asc"
    sender = codec.sender("PT_Speeds")
    with can.Logger(str(path)) as log:
        for k in range(5):
            log(sender.build({"SlipSpeed": 50.0, "EngineSpeed": 2000.0, "TurbineSpeed": 1950.0}, 0.01 * k))
    assert main(["replay", str(path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: no valid TCU_TccCommand frames") and err.count("\n") == 1


@pytest.mark.parametrize("name, fragment", [("missing.blf", "no such log file"), ("notes.xyz", "")])
def test_unreadable_logs_are_named(tmp_path, capsys, name, fragment):
    path = tmp_path / name
    if name.endswith(".xyz"):
        path.write_text("hello\n")
    assert main(["replay", str(path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: ") and fragment in err and "Traceback" not in err


def _rewrite(src, dst, transform):
    """Copy a log through ``transform(msg) -> [msgs]`` (python-can reader and writer)."""
    with can.LogReader(str(src)) as reader, can.Logger(str(dst)) as writer:
        for msg in reader:
            for out in transform(msg):
                writer(out)


def _copy(msg, **changes):
    return can.Message(timestamp=changes.get("timestamp", msg.timestamp), arbitration_id=msg.arbitration_id,
                       data=msg.data, is_extended_id=False, channel=changes.get("channel", msg.channel))


def test_frames_of_one_cycle_spread_as_on_a_real_bus_still_form_one_cycle(recording, tmp_path):
    rec_dir, _ = recording
    observer_id = Codec.from_dbc().spec("TCU_Observer").frame_id
    spread = tmp_path / "spread.asc"  # the TCU's second frame 0.22 ms after its first (500 kbit/s)
    _rewrite(rec_dir / "can.blf", spread, lambda m: [_copy(m, timestamp=m.timestamp + (
        0.00022 if m.arbitration_id == observer_id else 0.0))])
    summary = run_replay(CFG, str(spread), str(tmp_path / "r"))
    assert summary["cycles"] == 300
    assert summary["replay"]["vs_log"]["pressure_est_max_abs_diff_bar"] < 2e-3


def test_a_two_channel_log_needs_a_channel(recording, tmp_path, capsys):
    rec_dir, _ = recording
    both = tmp_path / "both.asc"
    _rewrite(rec_dir / "can.blf", both, lambda m: [_copy(m, channel=1), _copy(m, channel=2)])
    assert main(["replay", str(both), "--out", str(tmp_path / "r")]) == 2
    assert "frames of channels 1, 2: choose the bench's with --channel" in capsys.readouterr().err
    summary = run_replay(CFG, str(both), str(tmp_path / "r2"), channel="2")
    assert summary["cycles"] == 300 and summary["frames"]["rejected"] == 0


def test_a_log_without_commands_or_a_corrupt_one_is_refused(recording, tmp_path, capsys):
    rec_dir, _ = recording
    command_id = Codec.from_dbc().spec("TCU_TccCommand").frame_id
    no_cmd = tmp_path / "no-command.asc"
    _rewrite(rec_dir / "can.blf", no_cmd, lambda m: [] if m.arbitration_id == command_id else [_copy(m)])
    assert main(["replay", str(no_cmd), "--out", str(tmp_path / "r")]) == 2
    assert "no valid TCU_TccCommand frames" in capsys.readouterr().err
    bad = tmp_path / "broken.blf"
    bad.write_bytes(b"LOGG" + bytes(20))
    assert main(["replay", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}: not a readable .blf CAN log") and err.count("\n") == 1


def test_a_20_s_paper_combined_log_replays_to_the_readmes_agreement(tmp_path):
    """README "Replaying a recording": a 20 s lockstep paper-combined log replays with at most 0.0009 bar
    difference (half a unit of that digit; the robust observer's, which starts from the predictor's pressure at
    the recorded duty) and the same pressure-error RMS to 2e-5 bar, every estimator."""
    rec = run_lockstep(CFG, load_scenario("paper-combined"), str(tmp_path / "rec")).summary
    assert main(["replay", str(tmp_path / "rec" / "can.blf"), "--out", str(tmp_path / "replay")]) == 0
    rep = json.loads((tmp_path / "replay" / "summary.json").read_text())
    vs = rep["replay"]["vs_log"]
    assert vs["cycles_compared"] == rec["cycles"] == 2000
    largest = max(vs[f"pressure_{name}_max_abs_diff_bar"] for name in ("est", "pred", "luen"))
    assert largest == pytest.approx(0.0009, abs=5e-5)
    for name, recorded in rec["pressure_error_bar"]["estimators"].items():
        assert rep["pressure_error_bar"]["estimators"][name]["rms_bar"] == pytest.approx(recorded["rms_bar"], abs=2e-5)
    assert rep["e2e"] == rec["e2e"] and rep["frames"]["rejected"] == 0
