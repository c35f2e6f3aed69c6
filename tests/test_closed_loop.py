"""Closed loop in lockstep on a simulated clock: the TCU holds the target slip over CAN."""
import can
import cantools
import numpy as np
import pytest
from cantools.autosar.end_to_end import check_profile2_crc

from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.signal_log import SignalStore
from hil.engines.lockstep import run_lockstep
from tcc_can.codec import DEFAULT_DBC_PATH, Codec
from tcc_can.enums import TccMode

CFG = load_bench_config()


def _steady_slip_error(signals, t_from, t_to):
    t = signals["t_s"]
    sel = (t >= t_from) & (t < t_to)
    return signals["slip_rpm"][sel] - signals["target_slip_rpm"][sel]


def test_lockstep_run_directory_and_can_log(tmp_path):
    scenario = load_scenario("slip-steps")
    result = run_lockstep(CFG, scenario, str(tmp_path), codec=Codec.from_dbc())
    s = result.summary
    assert s["mode"] == "lockstep" and s["cycles"] == 3000
    assert s["frames"]["rejected"] == 0 and s["timing"]["deadline_misses"] == 0
    assert s["timing"]["period_us"]["p50"] == pytest.approx(10_000.0)
    db = cantools.database.load_file(DEFAULT_DBC_PATH)
    codec = Codec.from_dbc()
    counts = {}
    last_counter = {}
    for msg in can.BLFReader(str(tmp_path / "can.blf")):
        m = db.get_message_by_frame_id(msg.arbitration_id)
        counter = msg.data[1] & 0x0F
        assert check_profile2_crc(msg.data, codec.spec(m.name).data_ids[counter])
        if m.name in last_counter:
            assert counter == (last_counter[m.name] + 1) % 16
        last_counter[m.name] = counter
        counts[m.name] = counts.get(m.name, 0) + 1
    for name in ("PT_Speeds", "PT_EngineTorque", "TCU_TccCommand", "TCU_Observer", "BENCH_PressureTrue"):
        assert counts[name] == pytest.approx(3000, abs=2), name
    header = (tmp_path / "signals.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["t_s", "slip_rpm", "target_slip_rpm", "duty_pct", "pressure_true_bar",
                          "pressure_est_bar"]


def test_slip_tracks_each_target_step():
    scenario = load_scenario("slip-steps")
    signals = run_lockstep(CFG, scenario, None).signals
    # last 3 s of each plateau of the default scenario: 80, 40, 120, 60 rpm; RMS and max |error| as the
    # README's closed-loop table prints them (lockstep is deterministic: the tolerance is the printed
    # rounding, half a unit of the last digit; the CAN resolution of SlipSpeed is 0.1 rpm)
    readme = {(5, 8): (0.01, 0.10), (13, 16): (0.11, 0.30), (20, 23): (0.17, 0.60), (27, 30): (0.15, 0.50)}
    for (t_from, t_to), (rms_rpm, max_rpm) in readme.items():
        err = _steady_slip_error(signals, t_from, t_to)
        assert np.sqrt(np.mean(err**2)) == pytest.approx(rms_rpm, abs=0.005), (t_from, t_to)
        assert np.max(np.abs(err)) == pytest.approx(max_rpm, abs=0.005), (t_from, t_to)


def test_lockstep_is_deterministic():
    scenario = scenario_from_mapping({"name": "short", "duration_s": 2.0}, "<test>")
    a = run_lockstep(CFG, scenario, None).signals
    b = run_lockstep(CFG, scenario, None).signals
    assert list(a) == list(b) and a["t_s"].size == 200
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_fail_safe_opens_clutch_without_plant_frames():
    """A TCU that stops hearing the plant falls back to duty 0 (clutch open) within the input timeout."""
    from hil.core.tcu_assembly import build_tcu_node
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
    for name in ("slip_rpm", "duty_pct", "pressure_est_bar", "pressure_pred_bar", "pressure_luen_bar",
                 "pressure_kf_bar"):
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_values_clamped_to_the_dbc_range_are_counted_in_the_summary(tmp_path):
    """A target slip beyond the DBC range of TargetSlip (max 3276.7 rpm) is sent at the limit, once per cycle,
    and summary.json says how often; a normal run clamps nothing."""
    scenario = scenario_from_mapping({"name": "clamp", "duration_s": 0.5,
                                      "target_slip_rpm": [[0, 4000]]}, "<test>")
    summary = run_lockstep(CFG, scenario, str(tmp_path)).summary
    assert summary["frames"]["saturated"] == summary["cycles"] == 50
    normal = scenario_from_mapping({"name": "normal", "duration_s": 0.5}, "<test>")
    assert run_lockstep(CFG, normal, None).summary["frames"]["saturated"] == 0
