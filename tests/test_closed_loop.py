"""Closed loop in lockstep on a simulated clock: the TCU holds the target slip over CAN.

The README's closed-loop runs happen once per module, each with its run directory: ``hil run --lockstep``
(slip-steps, 30 s: ``slip_steps``, ~4 s) and ``hil run --lockstep --duration 60`` (``run_60s``, ~8 s). Lockstep is
deterministic: the README's figures are pinned to half a unit of their last printed digit.
"""
import dataclasses
import json

import can
import cantools
import numpy as np
import pytest
from cantools.autosar.end_to_end import check_profile2_crc

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.recorder import read_signals_csv
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.signal_log import SignalStore
from hil.engines.lockstep import run_lockstep
from tcc_can.codec import DEFAULT_DBC_PATH, Codec
from tcc_can.enums import TccMode

CFG = load_bench_config()


MESSAGES = ("PT_Speeds", "PT_EngineTorque", "TCU_TccCommand", "TCU_Observer", "BENCH_PressureTrue",
            "BENCH_PressureSensor")  # every 10 ms; PT_TransStatus every 100 ms


def _hil_run(out, *flags):
    """``hil run --lockstep --out OUT FLAGS``: (exit code, summary.json, signals.csv, OUT)."""
    code = main(["run", "--lockstep", "--out", str(out), *flags])
    return code, json.loads((out / "summary.json").read_text()), read_signals_csv(str(out / "signals.csv")), out


@pytest.fixture(scope="module")
def slip_steps(tmp_path_factory):
    """``hil run --lockstep``, as the README's table: scenario slip-steps, 30 s."""
    return _hil_run(tmp_path_factory.mktemp("run-30s"))


@pytest.fixture(scope="module")
def run_60s(tmp_path_factory):
    return _hil_run(tmp_path_factory.mktemp("run-60s"), "--duration", "60")


def _steady_slip_error(signals, t_from, t_to):
    t = signals["t_s"]
    sel = (t >= t_from - 1e-6) & (t < t_to - 1e-6)  # signals.csv holds times to 6 digits
    return signals["slip_rpm"][sel] - signals["target_slip_rpm"][sel]


def test_lockstep_run_directory_and_can_log(run_60s):
    """README: 6000 cycles, 0 rejected frames, 36600 frames in can.blf, each of the 6 10-ms messages 6000 times and
    PT_TransStatus 600 times, every one with a valid E2E counter and CRC; 500 frames/s of 8 bytes, 100 of 4 bytes
    and 10 of 3 bytes = 12.8 % - 15.6 % of 500 kbit/s."""
    code, s, _, out = run_60s
    assert code == 0
    assert s["mode"] == "lockstep" and s["cycles"] == 6000
    assert s["frames"]["rejected"] == 0 and s["timing"]["deadline_misses"] == 0
    assert s["timing"]["period_us"]["p50"] == pytest.approx(10_000.0)
    db = cantools.database.load_file(DEFAULT_DBC_PATH)
    codec = Codec.from_dbc()
    counts = {}
    last_counter = {}
    frames = list(can.BLFReader(str(out / "can.blf")))
    for msg in frames:
        m = db.get_message_by_frame_id(msg.arbitration_id)
        counter = msg.data[1] & 0x0F
        assert check_profile2_crc(msg.data, codec.spec(m.name).data_ids[counter])
        if m.name in last_counter:
            assert counter == (last_counter[m.name] + 1) % 16
        last_counter[m.name] = counter
        counts[m.name] = counts.get(m.name, 0) + 1
    assert counts == {**{name: 6000 for name in MESSAGES}, "PT_TransStatus": 600} and len(frames) == 36600
    # bus load: a standard data frame of n bytes is 1 + 11 + 3 + 4 + 8n + 15 + 1 + 2 + 7 + 3 = 47 + 8n bits (SOF,
    # ID, RTR/IDE/r0, DLC, data, CRC, delimiter, ACK, EOF, interframe space): 111 for 8 bytes, 79 for 4;
    # worst-case stuffing adds one bit per 4 of the 34 + 8n stuffed bits (SOF to CRC): 135 and 95 bits
    sizes = {len(m.data) for m in frames}
    assert sizes == {8, 4, 3} and not any(m.is_extended_id for m in frames)
    assert {db.get_message_by_frame_id(m.arbitration_id).name for m in frames if len(m.data) == 4} == {
        "BENCH_PressureSensor"}
    per_s = {n: sum(len(m.data) == n for m in frames) / s["duration_s"] for n in sizes}
    assert {db.get_message_by_frame_id(m.arbitration_id).name for m in frames if len(m.data) == 3} == {
        "PT_TransStatus"}
    assert per_s == {8: 500.0, 4: 100.0, 3: 10.0}

    def bits(n, stuffed):
        return 47 + 8 * n + ((34 + 8 * n - 1) // 4 if stuffed else 0)

    assert sum(f * bits(n, False) for n, f in per_s.items()) / 500_000 == pytest.approx(0.128, abs=5e-4)
    assert sum(f * bits(n, True) for n, f in per_s.items()) / 500_000 == pytest.approx(0.156, abs=5e-4)
    assert (bits(8, False), bits(8, True), bits(4, False), bits(4, True)) == (111, 135, 79, 95)
    assert (bits(3, False), bits(3, True)) == (71, 85)
    without_sensor = {8: 500.0, 3: 10.0}  # plant_node: pressure_sensor: publish: false
    assert sum(f * bits(n, False) for n, f in without_sensor.items()) / 500_000 == pytest.approx(0.112, abs=5e-4)
    assert sum(f * bits(n, True) for n, f in without_sensor.items()) / 500_000 == pytest.approx(0.137, abs=5e-4)
    header = (out / "signals.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["t_s", "slip_rpm", "target_slip_rpm", "duty_pct", "pressure_true_bar",
                          "pressure_est_bar"]


def test_slip_tracks_each_target_step(slip_steps):
    signals = slip_steps[2]
    # last 3 s of each plateau of the default scenario: 80, 40, 120, 60 rpm; RMS and max |error| as the
    # README's closed-loop table prints them (lockstep is deterministic: the tolerance is the printed
    # rounding, half a unit of the last digit; the CAN resolution of SlipSpeed is 0.1 rpm)
    readme = {(5, 8): (0.01, 0.10), (13, 16): (0.11, 0.30), (20, 23): (0.17, 0.60), (27, 30): (0.15, 0.50)}
    for (t_from, t_to), (rms_rpm, max_rpm) in readme.items():
        err = _steady_slip_error(signals, t_from, t_to)
        assert np.sqrt(np.mean(err**2)) == pytest.approx(rms_rpm, abs=0.005), (t_from, t_to)
        assert np.max(np.abs(err)) == pytest.approx(max_rpm, abs=0.005), (t_from, t_to)


def test_slip_steps_summary_figures(slip_steps):
    """README: slip-steps 30 s steady slip RMS 0.587 rpm over 1800 samples (``hil test-scenarios``: 0.59 against
    its 2 rpm check), the samples exactly 3 s after a target change included."""
    _, summary, signals, _ = slip_steps
    slip = summary["slip_error_rpm"]
    assert slip["steady_rms"] == pytest.approx(0.587, abs=5e-4) and slip["steady_samples"] == 1800
    # the steady samples, selected here: in slip control, >= 3 s after the start or a target change (8.01, 16.01,
    # 23.01 s), i.e. [3, 8.01) + [11.01, 16.01) + [19.01, 23.01) + [26.01, 30) s: 501 + 500 + 400 + 399 cycles
    steps = ((0.0, 80.0), (8.0, 80.0), (8.01, 40.0), (16.0, 40.0), (16.01, 120.0), (23.0, 120.0), (23.01, 60.0))
    assert load_scenario("slip-steps").target_slip_rpm == steps  # the steps these windows follow
    t = signals["t_s"]
    steady = np.zeros(t.size, dtype=bool)
    for t_from, t_to in ((3.0, 8.01), (11.01, 16.01), (19.01, 23.01), (26.01, 30.0)):
        steady |= (t >= t_from - 1e-6) & (t < t_to - 1e-6)
    assert (signals["mode"][steady] == TccMode.SLIP_CONTROL).all() and steady.sum() == 1800
    err = signals["slip_rpm"][steady] - signals["target_slip_rpm"][steady]
    assert np.sqrt(np.mean(err**2)) == pytest.approx(slip["steady_rms"], rel=1e-12)


def test_slip_over_60_s_is_the_readmes(run_60s):
    """README closed-loop table, last column (60 rpm, 30-60 s): RMS 0.04, max 0.10 rpm; summary.json over 60 s:
    slip_error_rpm.rms 5.3 rpm (steps included), steady_rms 0.36 rpm."""
    _, s, signals, _ = run_60s
    err = _steady_slip_error(signals, 30.0, 60.0)
    assert err.size == 3000
    assert np.sqrt(np.mean(err**2)) == pytest.approx(0.04, abs=0.005)
    assert np.max(np.abs(err)) == pytest.approx(0.10, abs=0.005)
    assert s["slip_error_rpm"]["rms"] == pytest.approx(5.3, abs=0.05)
    assert s["slip_error_rpm"]["steady_rms"] == pytest.approx(0.36, abs=0.005)
    # the first 30 s are the 30 s run's: the table's four plateaus hold in the 60 s run too
    assert np.sqrt(np.mean(_steady_slip_error(signals, 20.0, 23.0) ** 2)) == pytest.approx(0.17, abs=0.005)


def test_lockstep_is_deterministic():
    scenario = scenario_from_mapping({"name": "short", "duration_s": 2.0}, "<test>")
    a = run_lockstep(CFG, scenario, None).signals
    b = run_lockstep(CFG, scenario, None).signals
    assert list(a) == list(b) and a["t_s"].size == 200
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_fail_safe_opens_clutch_without_plant_frames():
    """A TCU that stops hearing the plant falls back to duty 0 (clutch open) within the input timeout."""
    from hil.core.tcu_assembly_with_design import build_tcu_node
    scenario = scenario_from_mapping({"name": "silent", "duration_s": 1.0}, "<test>")
    bus = can.Bus(interface="virtual", channel="silent-test", receive_own_messages=False)
    store = SignalStore()
    try:
        tcu = build_tcu_node(CFG, scenario, bus, Codec.from_dbc(), store)
        for k in range(10):
            tcu.cycle(k * 0.01)
    finally:
        bus.shutdown()
    signals = store.signals()
    assert signals["t_s"].size == 10
    assert (signals["duty_pct"] == 0.0).all() and (signals["mode"] == TccMode.OPEN).all()


def test_estimates_do_not_depend_on_the_bench_truth_frame():
    """The TCU never feeds the bench pressure frame to control or estimation: identical estimates without it."""
    scenario = scenario_from_mapping({"name": "no-truth", "duration_s": 3.0,
                                      "target_slip_rpm": [[0, 60], [1.5, 60], [1.51, 40]]}, "<test>")
    a = run_lockstep(CFG, scenario, None).signals
    b = run_lockstep(CFG, scenario, None, plant_bench_frame=False).signals
    assert np.isnan(b["pressure_true_bar"]).all() and np.isfinite(a["pressure_true_bar"][5:]).all()
    # every estimator (each pressure_<name>_bar but the truth) and every estimator's status column
    estimates = [name for name in a if name.startswith("pressure_") and name != "pressure_true_bar"]
    statuses = [name for name in a if name.endswith("_status")]
    assert {"pressure_est_bar", "pressure_pred_bar", "pressure_luen_bar", "pressure_kf_bar",
            "pressure_adaptive_bar", "adaptive_status"} <= set(estimates + statuses)
    for name in ["slip_rpm", "duty_pct", *estimates, *statuses]:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_values_clamped_to_the_dbc_range_are_counted_in_the_summary(tmp_path):
    """A target slip beyond the DBC range of TargetSlip (max 3276.7 rpm) is sent at the limit, once per cycle,
    and summary.json says how often; a normal run clamps nothing."""
    # beyond what a scenario file may ask (target slip up to 3000 rpm): the codec's clamp, not the loader's check
    scenario = dataclasses.replace(scenario_from_mapping({"name": "clamp", "duration_s": 0.5}, "<test>"),
                                   target_slip_rpm=((0.0, 4000.0),))
    summary = run_lockstep(CFG, scenario, str(tmp_path)).summary
    assert summary["frames"]["saturated"] == summary["cycles"] == 50
    normal = scenario_from_mapping({"name": "normal", "duration_s": 0.5}, "<test>")
    assert run_lockstep(CFG, normal, None).summary["frames"]["saturated"] == 0
