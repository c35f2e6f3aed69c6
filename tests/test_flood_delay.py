"""The ``flood`` and ``delay`` faults in lockstep: a foreign sender's frames limited to what 500 kbit/s carries
with the bench's IDs winning every arbitration, and a message's frames sent late with its E2E counter
unchanged (the TCU's E2E window and fail-safe, to the cycle)."""
import dataclasses

import numpy as np
import pytest

from hil.core.checks import bench_checks
from hil.core.config import load_bench_config
from hil.core.config_loader import ConfigError
from hil.core.faults import check_faults, faults_from_list
from hil.core.flood import floods_from_list, frame_bits
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep
from tcc_can.codec import Codec
from tcc_can.e2e import E2ESupervisionParams

VALID, INVALID = 2, 3  # signals.csv e2e_*_state codes
CYCLE_S = 0.01


def _run(faults, duration_s=3.0):
    scenario = dataclasses.replace(load_scenario("slip-steps"), duration_s=duration_s,
                                   faults=faults_from_list(faults, "test"), floods=floods_from_list(faults, "test"))
    return run_lockstep(load_bench_config(), scenario, None, write_files=False)


def test_worst_case_frame_lengths():
    # 8 data bytes: 111 bits without stuffing, 24 stuff bits at most (the figures the issue quotes)
    assert frame_bits(8) == 111 + 24
    assert frame_bits(0) == 47 + 8  # 33 stuffed bits: 8 stuff bits at most
    assert 500_000 // frame_bits(8) == 3703  # frames/s an 8-byte flood alone could have


@pytest.fixture(scope="module")
def flood_run():
    return _run([{"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 100_000, "ids": [0x700, 0x7FF]}])


def test_a_flood_at_the_bitrates_limit_gets_what_the_bench_leaves(flood_run):
    summary = flood_run.summary
    codec = Codec.from_dbc()
    every_cycle = [spec for spec in codec.specs.values() if spec.cycle_time_ms == 10]
    trans = codec.spec("PT_TransStatus")  # every 10th cycle (100 ms)
    bench_bits_per_cycle = sum(frame_bits(spec.message.length) for spec in every_cycle)
    cycles = int(round(summary["duration_s"] / CYCLE_S))
    # every 10 ms message every cycle, PT_TransStatus every 10th (+ the first publish of the plant's 5)
    assert summary["frames"]["tx"] == len(every_cycle) * cycles + cycles // 10 + 5
    per_cycle = (500_000 * 10 // 1000 - bench_bits_per_cycle) // frame_bits(8)
    assert per_cycle == 31  # (5000 - 5 x 135 - 95) // 135
    per_trans_cycle = (500_000 * 10 // 1000 - bench_bits_per_cycle - frame_bits(trans.message.length)) // frame_bits(8)
    assert per_trans_cycle == 30  # (5000 - 5 x 135 - 95 - 85) // 135: the 10 slots with a PT_TransStatus
    flood_frames = 90 * per_cycle + 10 * per_trans_cycle
    assert summary["faults_injected"] == {"FLOOD:flood": flood_frames}
    # both nodes saw every flood frame and ignored it as an unknown ID
    assert summary["frames"]["ignored_by_reason"] == {"unknown_id": 2 * flood_frames, "extended_id": 0,
                                                      "own_id": 0}
    assert summary["frames"]["rejected"] == 0 and summary["frames"]["lost"] == 0
    assert summary["e2e"]["failsafe_entries"] == 0
    assert summary["warnings"] == []  # the scenario's own flood is no stranger


def test_genuine_frames_arrive_every_cycle_under_the_flood(flood_run):
    signals = flood_run.signals
    in_flood = (signals["t_s"] >= 1.0) & (signals["t_s"] < 2.0 + CYCLE_S)
    assert in_flood.sum() == 101
    assert np.all(signals["e2e_speeds_state"][in_flood] == VALID)
    assert np.all(signals["e2e_torque_state"][in_flood] == VALID)
    assert np.all(signals["inputs_valid"][in_flood] == 1)


def test_a_flood_below_the_limit_is_sent_at_its_rate():
    summary = _run([{"kind": "flood", "from_s": 0.5, "to_s": 1.5, "rate_hz": 1250, "dlc": 2,
                     "payload": [0xAA, 0x55]}], duration_s=2.0).summary
    assert summary["faults_injected"] == {"FLOOD:flood": 1250}  # 12.5 per cycle, the halves carried over
    assert summary["warnings"] == []


@pytest.mark.parametrize("entry, key", [
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 100, "ids": [0x100]}, "ids"),
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 100, "ids": [0x050]}, "ids"),
])
def test_a_flood_that_would_win_arbitration_is_refused(entry, key):
    scenario = dataclasses.replace(load_scenario("slip-steps"), floods=floods_from_list([entry], "s.yaml"))
    with pytest.raises(ConfigError, match=rf"s.yaml: faults\[0\].{key}: 0x(100|50) is not above"):
        check_faults(scenario, Codec.from_dbc())


@pytest.mark.parametrize("entry, message", [
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0}, r"faults\[0\].rate_hz: missing"),
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 0}, r"faults\[0\].rate_hz: expected"),
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 10, "ids": [0x800]}, r"faults\[0\].ids"),
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 10, "dlc": 9}, r"faults\[0\].dlc"),
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 10, "dlc": 2, "payload": [1]}, r"faults\[0\].payload"),
    ({"kind": "flood", "from_s": 2.0, "to_s": 1.0, "rate_hz": 10}, r"faults\[0\].to_s: must be after"),
    ({"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 10, "message": "PT_Speeds"}, r"faults\[0\].message"),
])
def test_bad_flood_entries_are_refused_naming_the_key(entry, message):
    with pytest.raises(ConfigError, match=message):
        floods_from_list([entry], "s.yaml")


@pytest.mark.parametrize("entry, message", [
    ({"message": "PT_Speeds", "kind": "delay", "from_s": 1.0, "to_s": 2.0}, r"faults\[0\].delay_ms: expected"),
    ({"message": "PT_Speeds", "kind": "delay", "from_s": 1.0, "to_s": 2.0, "delay_ms": -5},
     r"faults\[0\].delay_ms: expected"),
    ({"message": "PT_Speeds", "kind": "drop", "from_s": 1.0, "to_s": 2.0, "delay_ms": 5},
     r"faults\[0\].delay_ms: only for kind delay"),
])
def test_bad_delay_entries_are_refused_naming_the_key(entry, message):
    with pytest.raises(ConfigError, match=message):
        faults_from_list([entry], "s.yaml")


def _delay_run(delay_ms):
    return _run([{"message": "PT_Speeds", "kind": "delay", "from_s": 2.0, "to_s": 3.0, "delay_ms": delay_ms}],
                duration_s=4.0)


def _transitions(signals):
    mode = signals["inputs_valid"]
    changes = np.flatnonzero(np.diff(mode)) + 1
    return [(round(float(signals["t_s"][i]), 3), int(mode[i])) for i in changes]


def test_a_delay_beyond_the_e2e_window_opens_the_clutch_to_the_cycle():
    e2e = E2ESupervisionParams()
    # the first late frame would have been read at 2.00 s: the window holds no OK from then on; VALID needs
    # min_ok_state_valid OKs among window_size statuses; INVALID -> VALID needs min_ok_state_invalid OKs
    first_missing_s = 2.00
    entry_s = first_missing_s + (e2e.window_size - e2e.min_ok_state_valid) * CYCLE_S  # 2.04
    delay_ms = 80
    recovery_s = first_missing_s + delay_ms / 1000 + (e2e.min_ok_state_invalid - 1) * CYCLE_S  # 2.11
    run = _delay_run(delay_ms)
    summary = run.summary
    assert summary["faults_injected"] == {"PT_Speeds:delay": 100}
    assert summary["frames"]["rejected"] == 0 and summary["frames"]["lost"] == 0  # the counter is unchanged
    assert summary["e2e"]["failsafe_entries"] == 1
    transitions = [tr for tr in _transitions(run.signals) if tr[0] > 1.0]
    assert transitions == [(round(entry_s, 3), 0), (round(recovery_s, 3), 1)]
    at = int(np.flatnonzero(np.abs(run.signals["t_s"] - entry_s) < 1e-6)[0])
    assert run.signals["e2e_speeds_state"][at - 1] == VALID and run.signals["e2e_speeds_state"][at] == INVALID
    assert run.signals["duty_pct"][at] == 0.0  # fail-safe: the clutch opened
    assert summary["warnings"] == []


def test_a_delay_the_e2e_window_tolerates_changes_nothing():
    # 40 ms: 4 cycles without a new frame, one fewer than window_size - min_ok_state_valid + 1
    summary = _delay_run(40).summary
    assert summary["faults_injected"] == {"PT_Speeds:delay": 100}
    assert summary["e2e"]["failsafe_entries"] == 0
    assert summary["frames"]["rejected"] == 0 and summary["frames"]["lost"] == 0


def test_the_bench_checks_expect_a_scenarios_own_flood(flood_run):
    scenario = dataclasses.replace(load_scenario("slip-steps"), floods=floods_from_list(
        [{"kind": "flood", "from_s": 1.0, "to_s": 2.0, "rate_hz": 100_000}], "test"))
    checks = dict(bench_checks(flood_run.summary, scenario))
    assert "no frame of another sender" not in checks
    assert all(why is None for why in checks.values()), checks
    # the same frames in a scenario without the flood are another sender's
    plain = dict(bench_checks(flood_run.summary, load_scenario("slip-steps")))
    assert plain["no frame of another sender"].startswith("6180 frames on the bus that are not the bench's")  # 2 x 3090
