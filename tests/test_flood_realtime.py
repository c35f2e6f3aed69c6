"""A flood over ``hil run --bus remote`` (two processes and the parent's flood sender on python-can-remote):
the bench's frames keep flowing through it and no backlog of stale frames outlives it; a delay beyond the
E2E window opens the clutch once. Asserts counts in the TCU's can.blf (received frames before each of its
command frames) and summary.json, never wall time."""
import json
import os
import subprocess
import sys

import can
import pytest

from hil.core.flood import frame_bits
from tcc_can.codec import Codec

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLOOD_FROM_S, FLOOD_TO_S, CYCLE_S = 1.0, 2.0, 0.01
SPEEDS_ID, COMMAND_ID = 0x100, 0x200


def _cycles(run_dir):
    """(time of the TCU's command s, foreign frames, PT_Speeds frames received before it) per TCU cycle."""
    with open(run_dir / "tcu.started", encoding="utf-8") as fh:
        t0 = json.load(fh)["wall_clock_s"]
    out, foreign, speeds = [], 0, 0
    for msg in can.BLFReader(str(run_dir / "can.blf")):
        if msg.arbitration_id == COMMAND_ID:
            out.append((msg.timestamp - t0, foreign, speeds))
            foreign, speeds = 0, 0
        elif msg.arbitration_id >= 0x700:
            foreign += 1
        elif msg.arbitration_id == SPEEDS_ID:
            speeds += 1
    return out


@pytest.mark.two_process
def test_a_short_flood_over_remote_leaves_no_backlog(tmp_path):
    pytest.importorskip("can_remote")
    scenario = tmp_path / "flood.yaml"
    scenario.write_text("name: flood-short\nduration_s: 3\ntarget_slip_rpm: 80\ninitial_slip_rpm: 80\n"
                        f"faults:\n  - {{kind: flood, from_s: {FLOOD_FROM_S}, to_s: {FLOOD_TO_S}, "
                        "rate_hz: 100000, ids: [0x700]}\n")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--scenario", str(scenario),
                           "--out", str(out)], cwd=PROJECT, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["warnings"] == []
    codec = Codec.from_dbc()
    # the bench's frames of every slot (the 10 ms messages; PT_TransStatus takes a tenth of the slots only)
    per_slot = (500_000 * 10 // 1000 - sum(frame_bits(s.message.length) for s in codec.specs.values()
                                           if s.cycle_time_ms == 10)) // frame_bits(8)
    slots = int(round((FLOOD_TO_S - FLOOD_FROM_S) / CYCLE_S))
    injected = summary["faults_injected"]["FLOOD:flood"]
    # at most what the bitrate leaves in each slot of the window (one slot more for the parent's clock phase)
    assert slots * per_slot // 2 < injected <= (slots + 1) * per_slot
    assert summary["frames"]["ignored_by_reason"]["unknown_id"] == 2 * injected  # both nodes saw all of it
    assert summary["frames"]["rejected"] == 0 and summary["e2e"]["failsafe_entries"] == 0
    cycles = _cycles(out)
    during = [c for c in cycles if FLOOD_FROM_S + 2 * CYCLE_S <= c[0] < FLOOD_TO_S]
    after = [c for c in cycles if c[0] >= FLOOD_TO_S + 2 * CYCLE_S]
    # genuine frames keep flowing: one PT_Speeds per cycle on average, through the flood and after it. A slot a
    # node missed on a loaded machine moves the count by one (the TCU's: two frames before its next command; the
    # plant's: a slot integrated without publishing), so each missed slot of the run widens the band by one
    misses = summary["timing"]["deadline_misses"] + summary["plant"]["timing"]["deadline_misses"]
    assert abs(sum(c[2] for c in during) - len(during)) <= 3 + misses
    assert abs(sum(c[2] for c in after) - len(after)) <= 3 + misses
    # no stale backlog: the flood's frames stop reaching the TCU within one cycle of the window's last one
    assert sum(c[1] for c in during) > 0 and sum(c[1] for c in after) == 0


@pytest.mark.two_process
def test_a_delay_beyond_the_e2e_window_in_real_time(tmp_path):
    pytest.importorskip("can_remote")
    scenario = tmp_path / "delay.yaml"
    scenario.write_text("name: delay-rt\nduration_s: 3\ntarget_slip_rpm: 80\ninitial_slip_rpm: 80\nfaults:\n"
                        "  - {message: PT_Speeds, kind: delay, from_s: 1.5, to_s: 2.0, delay_ms: 80}\n")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--scenario", str(scenario),
                           "--out", str(out)], cwd=PROJECT, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    # 0.5 s of a 10 ms message: 50 frames, less one for each slot the plant missed on a loaded machine (a missed
    # slot is integrated without publishing: no frame to delay; measured 47 at load 8 on 2 cores)
    delayed = summary["faults_injected"]["PT_Speeds:delay"]
    assert 50 - summary["plant"]["timing"]["deadline_misses"] <= delayed <= 50
    assert summary["frames"]["rejected"] == 0 and summary["frames"]["lost"] == 0  # late, not altered or lost
    assert summary["e2e"]["failsafe_entries"] == 1  # 8 cycles without a new frame: beyond the window's 4
    assert summary["warnings"] == []
