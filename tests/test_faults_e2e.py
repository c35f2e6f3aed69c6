"""The ``faults-e2e`` scenario as the README measures it (section "E2E supervision and fault injection").

``hil test-scenarios --scenarios faults-e2e`` runs once per module (lockstep, 10 s simulated, about 2 s); the
tests read its JUnit report, ``summary.json`` and ``signals.csv``. Lockstep is deterministic: times are
compared to the cycle, other figures to half a unit of the README's last printed digit. The transitions of
the E2E state machine on the TCU's own small scenarios: tests/test_faults.py.
"""
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hil.cli import main
from hil.core.recorder import read_signals_csv
from tcc_can.enums import TccMode

TARGET_RPM = 80.0
VALID, INVALID = 2, 3  # signals.csv e2e_*_state codes as the README documents them (0 NODATA, 1 INIT)
# (fail-safe entered, left = slip control again, next fault starts) [s], from the README
FAILSAFES_S = [(2.04, 2.34, 4.0), (4.02, 4.24, 5.5), (5.54, 5.64, 6.5), (7.51, 7.58, 8.5)]
COMMANDS_LOST_S = (8.5, 8.8)


@pytest.fixture(scope="module")
def faults_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults-e2e")
    junit = out / "junit.xml"
    code = main(["test-scenarios", "--scenarios", "faults-e2e", "--junit", str(junit), "--out", str(out / "runs")])
    run_dir = out / "runs" / "faults-e2e"
    return {"code": code, "junit": ET.parse(junit).getroot(),
            "summary": json.loads((run_dir / "summary.json").read_text()),
            "signals": read_signals_csv(str(run_dir / "signals.csv"))}


def _index(t, t_s):
    return int(np.flatnonzero(np.abs(t - t_s) < 1e-6)[0])


def test_the_scenario_checks_pass(faults_run):
    """``hil test-scenarios --scenarios faults-e2e``: 4 fail-safe entries, 10 CRC and 3 DLC rejects, exit 0."""
    assert faults_run["code"] == 0
    root = faults_run["junit"]
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("1", "0", "0")


def test_fail_safe_windows_are_the_readmes_to_the_cycle(faults_run):
    signals = faults_run["signals"]
    t, open_clutch = signals["t_s"], signals["mode"] == TccMode.OPEN
    after_start = t >= 0.5  # the clutch is open at start-up until the inputs are VALID (0.03 s)
    edges = np.flatnonzero(np.diff(open_clutch.astype(int)) != 0) + 1
    windows = [float(t[k]) for k in edges if after_start[k]]
    expected = [x for entered, left, _ in FAILSAFES_S for x in (entered, left)]
    assert windows == pytest.approx(expected, abs=1e-6)  # no fail-safe for the counter jumps at 6.5 s
    assert faults_run["summary"]["e2e"]["failsafe_entries"] == 4
    # which input caused it: PT_Speeds (lost, frozen), PT_EngineTorque (CRC, DLC)
    speeds_invalid = signals["e2e_speeds_state"] == INVALID
    torque_invalid = signals["e2e_torque_state"] == INVALID
    for (entered, _, _), speeds in zip(FAILSAFES_S, (True, False, True, False)):
        k = _index(t, entered)
        assert (speeds_invalid[k], torque_invalid[k]) == (speeds, not speeds), entered


def test_rejects_by_reason_and_injected_faults(faults_run):
    summary = faults_run["summary"]
    assert summary["frames"]["rejected_by_reason"] == {"crc": 10, "counter_repeat": 10, "sequence": 6, "dlc": 3}
    assert summary["frames"]["rejected"] == 29
    assert summary["faults_injected"] == {"PT_Speeds:drop": 30, "PT_EngineTorque:corrupt_crc": 10,
                                          "PT_Speeds:repeat_frame": 10, "PT_Speeds:skip_counter": 2,
                                          "PT_EngineTorque:wrong_dlc": 3, "TCU_TccCommand:drop": 30}


def test_slip_after_each_fail_safe_is_the_readmes(faults_run):
    """Slip when the TCU resumes 114-135 rpm, peaks 125-135 rpm, within 5 rpm of 80 rpm for good (until the next
    fault) from 0.29-0.32 s after it resumed."""
    signals = faults_run["signals"]
    t, slip = signals["t_s"], signals["slip_rpm"]
    at_resume, peaks, settled_after_s = [], [], []
    for entered, left, next_fault in FAILSAFES_S:
        at_resume.append(slip[_index(t, left)])
        peaks.append(slip[(t >= entered) & (t < next_fault)].max())
        after = (t >= left - 1e-6) & (t < next_fault)
        last_out = np.flatnonzero(after & (np.abs(slip - TARGET_RPM) > 5.0))[-1]
        settled_after_s.append(t[last_out + 1] - left)
    assert min(at_resume) == pytest.approx(114, abs=0.5) and max(at_resume) == pytest.approx(135, abs=0.5)
    assert min(peaks) == pytest.approx(125, abs=0.5) and max(peaks) == pytest.approx(135, abs=0.5)
    assert min(settled_after_s) == pytest.approx(0.29, abs=0.005)
    assert max(settled_after_s) == pytest.approx(0.32, abs=0.005)


def test_lost_commands_are_seen_on_the_solenoid_current_and_hold_the_integrator(faults_run):
    """TCU_TccCommand lost 8.5-8.8 s: the plant's timeout opens the clutch at 8.6 s with the TCU's inputs VALID;
    the solenoid current read-back (PT_EngineTorque SolenoidCurrent) falls to 0 A, so the TCU sees its command
    lost 8.63-8.81 s (19 cycles) and holds its integrator: the slip dips only to 70 rpm (61 rpm with the
    integrator winding up) and is within 5 rpm of 80 rpm for good 0.19 s after the commands return (1.10 s);
    1 s after them 0.8 rpm below target (5 rpm)."""
    signals, summary = faults_run["signals"], faults_run["summary"]
    t, slip = signals["t_s"], signals["slip_rpm"]
    lost, back = COMMANDS_LOST_S
    during = (t >= lost) & (t < back)
    assert (signals["mode"][during] == TccMode.SLIP_CONTROL).all()
    assert (signals["e2e_speeds_state"][during] == VALID).all() and (signals["e2e_torque_state"][during] == VALID).all()
    seen = np.flatnonzero(signals["command_loss"] == 1)
    assert (t[seen[0]], t[seen[-1]], len(seen)) == pytest.approx((8.63, 8.81, 19), abs=1e-6)
    assert np.all(np.diff(seen) == 1)  # one loss, nowhere else in the run
    assert (summary["e2e"]["command_loss_cycles"], summary["e2e"]["command_loss_entries"]) == (19, 1)
    assert signals["solenoid_current_A"][seen].max() == 0.0
    assert slip[t >= lost].min() == pytest.approx(70, abs=0.5)
    last_out = np.flatnonzero((t >= back - 1e-6) & (np.abs(slip - TARGET_RPM) > 5.0))[-1]
    assert t[last_out + 1] - back == pytest.approx(0.19, abs=0.005)
    assert TARGET_RPM - slip[_index(t, back + 1.0)] == pytest.approx(0.8, abs=0.05)  # was 5 rpm below


def test_the_actuator_monitor_stays_below_its_bound(faults_run):
    """README "On-board diagnosis": during the command loss the ratio |w|/bound rose only to 0.86, no alarm."""
    diagnosis = faults_run["summary"]["diagnosis"]
    assert diagnosis["state"] == "PASSED" and diagnosis["first_pending_s"] is None
    assert diagnosis["max_ratio"] == pytest.approx(0.86, abs=0.005)
    signals = faults_run["signals"]
    t = signals["t_s"]
    assert t[np.argmax(signals["diag_ratio"])] == pytest.approx(8.86, abs=1e-6)  # as the clutch recloses
