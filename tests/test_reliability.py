"""Trustworthy runs: a failed run says so, a crash keeps the record, no process outlives the bench.

Units: the crash-safe CAN log, the children's parent watch, the ``kill`` fault and string checks, the run
status. Two-process runs (marked ``two_process``, python-can-remote on a free loopback port): SIGKILL of the
plant (the scenario's ``kill`` fault), of the TCU and of the bus server -> exit 1, ``summary.json`` with
``status: failed`` naming the node, the records readable up to their last second; SIGKILL of ``hil run``
itself -> none of its processes left. They assert behaviour (exit codes, what the files hold, frame and
cycle counts), never how long something took; waits have generous deadlines.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import can
import cantools
import numpy as np
import pytest

from hil.core import recorder
from hil.core.checks import checks_from_list, evaluate
from hil.core.config_loader import ConfigError
from hil.core.parent_watch import PARENT_PID_ENV
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.summary import Failure, RunFacts, run_status
from tcc_can.codec import DEFAULT_DBC_PATH, Codec

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DB = cantools.database.load_file(DEFAULT_DBC_PATH)
COMMAND_ID = DB.get_message_by_name("TCU_TccCommand").frame_id
SPEEDS_ID = DB.get_message_by_name("PT_Speeds").frame_id
GIVE_UP_S = 120  # generous waits for a loaded machine: deadlines for a hang, not timing checks


# -- the crash-safe CAN log ----------------------------------------------------------------------------
def _frames(t0, n, period_s=0.002):
    return [can.Message(arbitration_id=0x100 + i % 3, data=bytes([i % 256] * 8), is_extended_id=False,
                        timestamp=t0 + i * period_s) for i in range(n)]


def test_can_log_is_a_readable_blf_file_with_absolute_times_while_it_is_written(tmp_path):
    """Never stopped (as a killed process): the file holds every frame up to the last whole second of frame
    time, with its absolute timestamps; python-can's own writer holds nothing yet (its 128 kB container)."""
    t0 = 1_800_000_000.25
    frames = _frames(t0, 2500)  # 5 s at 500 frames/s
    log = recorder.CanLog(str(tmp_path / "can.blf"))
    plain = can.BLFWriter(str(tmp_path / "plain.blf"))
    for msg in frames:
        log.on_message_received(msg)
        plain.on_message_received(msg)
    read = list(can.BLFReader(str(tmp_path / "can.blf")))
    assert frames[-1].timestamp - read[-1].timestamp <= 1.0  # at most the last second is missing
    assert len(read) >= len(frames) - 500
    assert [(m.arbitration_id, bytes(m.data)) for m in read] == [(m.arbitration_id, bytes(m.data))
                                                                 for m in frames[:len(read)]]
    np.testing.assert_allclose([m.timestamp for m in read], [m.timestamp for m in frames[:len(read)]], atol=2e-3)
    assert (tmp_path / "plain.blf").stat().st_size == 0  # python-can's own writer: nothing on disk yet
    log.stop()
    plain.stop()
    assert len(list(can.BLFReader(str(tmp_path / "can.blf")))) == len(frames)


def test_can_log_commits_once_a_second_of_frame_time_after_what_it_wrote(tmp_path, monkeypatch):
    """A flush writes the frames up to REORDER_WINDOW_S (0.1 s) before the newest (the first flush, at the
    first frame, none: no file, no commit), the next comes when the newest frame is 1 s after that: commits
    0.9 s of frame time apart (the first frame at or after each due time), so at most 1 s is ever unwritten."""
    committed_at = []
    log = recorder.CanLog(str(tmp_path / "can.blf"))
    for msg in _frames(100.0, 2000):  # 4 s at 500 frames/s
        monkeypatch.setattr(recorder.DurableBLFWriter, "commit", lambda self, t=msg.timestamp: committed_at.append(t))
        log.on_message_received(msg)
    assert len(committed_at) == 4 and committed_at[0] == pytest.approx(100.9)
    gaps = np.diff(committed_at)
    assert np.all(gaps >= 0.9 - 1e-9) and np.all(gaps <= 0.9 + 0.002 + 1e-9)


# -- children die with their parent ----------------------------------------------------------------------
CHILD = textwrap.dedent("""
    import os, sys, time
    import hil.core.parent_watch as watch
    if sys.argv[1] == "watchdog":  # the fallback alone, as on a system without prctl
        watch._set_parent_death_signal = lambda signum: False
    watched = watch.die_with_parent(every_s=0.1)
    with open(sys.argv[2], "w") as fh:
        fh.write(f"{os.getpid()} {watched} {os.environ.get(watch.PARENT_PID_ENV)}")
    time.sleep(600)
""")
PARENT = textwrap.dedent("""
    import subprocess, sys, time
    from hil.core.parent_watch import child_environment
    subprocess.Popen([sys.executable, "-c", sys.argv[1], sys.argv[2], sys.argv[3]], env=child_environment())
    time.sleep(600)
""")


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] in ("Z", "X")  # a zombie is dead, awaiting its reaper
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("mechanism", ["prctl", "watchdog"])
def test_a_child_dies_with_its_parent(tmp_path, mechanism):
    pid_file = tmp_path / "child"
    parent = subprocess.Popen([sys.executable, "-c", PARENT, CHILD, mechanism, str(pid_file)], cwd=PROJECT)
    give_up = time.monotonic() + GIVE_UP_S
    while not (pid_file.exists() and pid_file.read_text()):
        assert time.monotonic() < give_up and parent.poll() is None
        time.sleep(0.05)
    child_pid, watched, env_left = pid_file.read_text().split()
    assert watched == "True" and env_left == "None"  # the variable is not passed on further
    assert not _gone(int(child_pid))
    parent.kill()
    parent.wait()
    while not _gone(int(child_pid)):
        assert time.monotonic() < give_up, "the child outlived its parent"
        time.sleep(0.05)


def test_a_process_started_by_hand_is_not_watched(monkeypatch):
    from hil.core.parent_watch import die_with_parent

    monkeypatch.delenv(PARENT_PID_ENV, raising=False)
    assert die_with_parent() is False


# -- the kill fault, string checks, the run status ----------------------------------------------------
def test_kill_faults_are_parsed_beside_the_wire_faults_and_refused_in_lockstep():
    scenario = scenario_from_mapping({"faults": [
        {"message": "PT_Speeds", "kind": "drop", "from_s": 1.0, "to_s": 2.0},
        {"node": "plant", "kind": "kill", "at_s": 3.0}]}, "s.yaml")
    assert [f.kind for f in scenario.faults] == ["drop"]
    assert [(f.node, f.kind, f.at_s, f.index) for f in scenario.node_faults] == [("plant", "kill", 3.0, 1)]
    from hil.core.faults import check_faults

    check_faults(scenario, Codec.from_dbc(), node_faults_allowed=True)
    with pytest.raises(ConfigError, match=r"s\.yaml: faults\[1\]\.kind: kill .*not lockstep"):
        check_faults(scenario, Codec.from_dbc())


@pytest.mark.parametrize("fault, message", [
    ({"node": "gearbox", "kind": "kill", "at_s": 1}, r"faults\[0\]\.node: 'gearbox' is not one of plant, tcu, server"),
    ({"node": "tcu", "kind": "kill"}, r"faults\[0\]\.at_s: missing"),
    ({"node": "tcu", "kind": "kill", "at_s": -1}, r"faults\[0\]\.at_s: expected a time >= 0 s"),
    ({"node": "tcu", "kind": "kill", "at_s": float("nan")}, r"faults\[0\]\.at_s: expected a time >= 0 s"),
    ({"node": "tcu", "kind": "kill", "at_s": 1, "to_s": 2}, r"faults\[0\]\.to_s: unknown key for kind kill"),
    ({"message": "PT_Speeds", "kind": "kil", "from_s": 0, "to_s": 1}, r"faults\[0\]\.kind: 'kil' is not one of .*kill"),
])
def test_bad_kill_faults_are_named(fault, message):
    with pytest.raises(ConfigError, match=message):
        scenario_from_mapping({"faults": [fault]}, "s.yaml")


def test_checks_compare_strings_such_as_the_run_status():
    checks = checks_from_list([{"metric": "status", "equals": "failed"},
                               {"metric": "failure.node", "equals": "plant"},
                               {"metric": "cycles", "equals": 3}], "s.yaml")
    failed = {"status": "failed", "failure": {"node": "plant", "reason": "x"}, "cycles": 3}
    assert [evaluate(c, failed) for c in checks] == [None, None, None]
    ok = {"status": "ok", "failure": None, "cycles": 3}
    assert evaluate(checks[0], ok) == "status == 'failed' failed: measured 'ok'"
    assert evaluate(checks[1], ok) == "failure.node: not a string in summary.json (measured None)"
    with pytest.raises(ConfigError, match=r"checks\[0\]\.equals: cannot be combined with max or min"):
        checks_from_list([{"metric": "status", "equals": "ok", "max": 1}], "s.yaml")
    with pytest.raises(ConfigError, match=r"checks\[0\]\.max: expected a number, got 'x'"):
        checks_from_list([{"metric": "status", "max": "x"}], "s.yaml")


@pytest.mark.parametrize("facts, expected", [
    ({}, ("ok", None)),
    ({"interrupted": True}, ("interrupted", None)),
    ({"incomplete": True, "expected_cycles": 400}, ("failed", Failure("tcu", "stopped after 120 of 400 cycles"))),
    ({"failure": Failure("plant", "process killed by SIGKILL at t=2.00 s"), "interrupted": True},
     ("failed", Failure("plant", "process killed by SIGKILL at t=2.00 s"))),
])
def test_run_status(facts, expected):
    base = {"scenario": "s", "mode": "realtime", "bus": "b", "duration_s": 1.0, "timing": {}, "frames": {}}
    assert run_status(RunFacts(**base, **facts), 120) == expected


# -- two processes: kills -------------------------------------------------------------------------------
def _children(pid: int) -> dict[str, int]:
    """``{"plant"|"tcu"|"server": pid}`` of the ``hil run`` process ``pid``."""
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        kids = [int(x) for x in fh.read().split()]
    out = {}
    for kid in kids:
        try:
            with open(f"/proc/{kid}/cmdline", "rb") as fh:
                cmd = fh.read().replace(b"\0", b" ").decode()
        except FileNotFoundError:
            continue
        for role, marker in (("plant", "hil.cli plant "), ("tcu", "hil.cli tcu "), ("server", "hil.core.remote_server")):
            if marker in cmd:
                out[role] = kid
    return out


def _start_run(out, *extra, duration="8"):
    return subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", duration,
                             "--out", str(out), *extra], cwd=PROJECT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_rows(proc, out, rows):
    """Until signals.csv holds ``rows`` cycles (it is flushed once a second)."""
    give_up = time.monotonic() + GIVE_UP_S
    path = out / "signals.csv"
    while not (path.exists() and path.read_text().count("\n") - 1 >= rows):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < give_up, f"no {rows} cycles in signals.csv"
        time.sleep(0.05)


def _finished(proc):
    stdout, stderr = proc.communicate(timeout=GIVE_UP_S)
    return proc.returncode, stdout, stderr


def _error_line(stderr: str) -> str:
    """The one error line of a failed run (warnings, if any, are lines of their own), no traceback."""
    lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith("warning: ")]
    assert len(lines) == 1 and "Traceback (most recent call last)" not in stderr, stderr
    return lines[0]


def _blf(out):
    reader = can.BLFReader(str(out / "can.blf"))
    return reader, list(reader)


@pytest.mark.two_process
def test_a_killed_plant_fails_the_run_and_the_tcu_goes_fail_safe(tmp_path):
    """The scenario's kill fault: SIGKILL of the plant at 2 s -> exit 1 with one line naming it, summary.json
    failed; the TCU, which survives, saw its inputs go (E2E INVALID, clutch open) and its records are whole."""
    pytest.importorskip("can_remote")
    scenario = tmp_path / "kill-plant.yaml"
    scenario.write_text(textwrap.dedent("""
        name: kill-plant
        gear: 3
        initial_speed_kph: 60
        throttle_pct: 35
        target_slip_rpm: 80
        faults:
          - {node: plant, kind: kill, at_s: 2.0}
        checks:
          - {metric: status, equals: failed}
          - {metric: failure.node, equals: plant}
    """))
    out = tmp_path / "run"
    wall_start = time.time()
    code, stdout, stderr = _finished(_start_run(out, "--scenario", str(scenario), duration="6"))
    assert code == 1
    line = _error_line(stderr)
    assert line.startswith("error: run failed: plant: process killed by SIGKILL at t=2.")
    assert "faults[0]: kill at 2 s" in line
    assert "scenario checks: 2 of 2 passed" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failure"]["node"] == "plant"
    assert summary["failure"]["reason"] == line.split("plant: ", 1)[1].split(" (summary.json")[0]
    assert summary["plant"]["ticks"] is None  # the dead plant never reported
    assert summary["e2e"]["failsafe_entries"] >= 1 and summary["timing"]["deadline_misses"] is not None
    assert summary["faults_injected"]["plant:kill"] == 1  # an injected fault: no warning about the fail-safe
    assert not [w for w in summary["warnings"] if "fail-safe" in w]
    # the TCU ran on after the kill (then was stopped): its inputs went INVALID, the clutch opened
    signals = recorder.read_signals_csv(str(out / "signals.csv"))
    assert summary["cycles"] == signals["t_s"].size < 600
    assert signals["e2e_speeds_state"][-1] == 3 and signals["duty_pct"][-1] == 0.0
    # the survivor's log is whole, with absolute wall-clock times; the plant's frames stop at the kill
    reader, frames = _blf(out)
    stamps = np.array([m.timestamp for m in frames])
    assert wall_start - 1.0 <= reader.start_timestamp <= stamps.min() and stamps.max() <= time.time()
    speeds = stamps[[m.arbitration_id == SPEEDS_ID for m in frames]]
    commands = stamps[[m.arbitration_id == COMMAND_ID for m in frames]]
    assert commands.size == summary["cycles"] and speeds.max() < commands.max()
    assert [evaluate(c, summary) for c in load_scenario(str(scenario)).checks] == [None, None]


@pytest.mark.two_process
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the run's processes in /proc")
def test_a_killed_tcu_fails_the_run_and_its_records_keep_all_but_the_last_second(tmp_path):
    pytest.importorskip("can_remote")
    out = tmp_path / "run"
    proc = _start_run(out)
    _wait_rows(proc, out, 150)
    os.kill(_children(proc.pid)["tcu"], signal.SIGKILL)
    code, stdout, stderr = _finished(proc)
    assert code == 1
    assert _error_line(stderr).startswith("error: run failed: tcu: process killed by SIGKILL at t=")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failure"]["node"] == "tcu"
    assert summary["timing"]["deadline_misses"] is None and summary["e2e"] is None  # only the TCU knew them
    assert summary["plant"]["ticks"] > 0  # the survivor's record
    # the plant received every command the TCU sent before it died: the TCU's files hold all but <= 1 s of them
    plant = json.loads((out / "plant.json").read_text())
    sent = plant["receive"]["accepted"]
    signals = recorder.read_signals_csv(str(out / "signals.csv"))
    assert summary["cycles"] == signals["t_s"].size >= 150
    assert sent - 102 <= signals["t_s"].size <= sent + 2
    reader, frames = _blf(out)
    commands = [m for m in frames if m.arbitration_id == COMMAND_ID]
    assert sent - 102 <= len(commands) <= sent
    assert reader.start_timestamp > 1e9 and abs(frames[0].timestamp - reader.start_timestamp) < 1.0  # absolute
    assert all(np.diff([m.data[1] & 0x0F for m in commands]) % 16 == 1)  # whole frames, none torn


@pytest.mark.two_process
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the run's processes in /proc")
def test_a_killed_bus_server_is_a_bus_error_both_nodes_stop_cleanly(tmp_path):
    pytest.importorskip("can_remote")
    out = tmp_path / "run"
    proc = _start_run(out)
    _wait_rows(proc, out, 150)
    os.kill(_children(proc.pid)["server"], signal.SIGKILL)
    code, stdout, stderr = _finished(proc)
    assert code == 1
    assert _error_line(stderr).startswith("error: run failed: server: process killed by SIGKILL at t=")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failure"]["node"] == "server"
    # both nodes handled the lost link as a bus error: one line each, no traceback, their results written
    for node in ("tcu", "plant"):
        log = (out / f"{node}.log").read_text()
        assert "Traceback (most recent call last)" not in log and "bus link lost" in log, log
        assert len(log.strip().splitlines()) == 1 and log.startswith("error: "), log
        assert json.loads((out / f"{node}.json").read_text())["failure"].startswith("bus failed after")
    assert summary["plant"]["ticks"] > 0 and summary["e2e"] is not None
    signals = recorder.read_signals_csv(str(out / "signals.csv"))
    reader, frames = _blf(out)
    assert sum(m.arbitration_id == COMMAND_ID for m in frames) == signals["t_s"].size == summary["cycles"]


@pytest.mark.two_process
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds the run's processes in /proc")
def test_a_killed_hil_run_leaves_no_process_of_the_run(tmp_path):
    pytest.importorskip("can_remote")
    out = tmp_path / "run"
    proc = _start_run(out, duration="30")
    _wait_rows(proc, out, 50)
    children = _children(proc.pid)
    assert set(children) == {"plant", "tcu", "server"}
    proc.kill()
    proc.communicate()
    give_up = time.monotonic() + GIVE_UP_S
    while not all(_gone(pid) for pid in children.values()):
        assert time.monotonic() < give_up, f"left running: {[r for r, p in children.items() if not _gone(p)]}"
        time.sleep(0.1)
    # the nodes stopped as on SIGTERM: they wrote their results
    assert json.loads((out / "tcu.json").read_text())["cycles"] >= 50
    assert (out / "plant.json").exists()


class _Exited:
    """A child process that has exited with ``returncode`` (what Supervisor.look polls)."""

    def __init__(self, returncode):
        self.returncode = returncode

    def poll(self):
        return self.returncode


def test_a_node_that_stops_cleanly_fails_the_run_only_after_the_interrupt_grace(tmp_path, monkeypatch):
    """A Ctrl-C reaches the whole process group: the plant may exit 0 before the parent sees its own SIGINT.
    The parent waits CLEAN_EXIT_GRACE_S for it; a clean stop that no interrupt explains is then a failure,
    reported at the time it was first seen. A death by a signal fails at once."""
    from hil.engines import two_process

    now = [100.0]
    monkeypatch.setattr(two_process.time, "monotonic", lambda: now[0])
    supervisor = two_process.Supervisor(str(tmp_path), plant=_Exited(0))
    supervisor.look()
    assert supervisor.failure is None  # within the grace: an interrupt of this run may be on its way
    now[0] += two_process.CLEAN_EXIT_GRACE_S - 0.01
    supervisor.look()
    assert supervisor.failure is None
    now[0] += 0.02
    supervisor.look()
    assert supervisor.failure is not None and supervisor.failure.node == "plant"
    assert "exited with code 0 before the TCU's first cycle" in supervisor.failure.reason
    killed = two_process.Supervisor(str(tmp_path), plant=_Exited(-signal.SIGKILL))
    killed.look()
    assert killed.failure is not None and "SIGKILL" in killed.failure.reason


def test_ctrl_c_interrupts_hil_even_when_sigint_came_in_ignored(tmp_path):
    """A shell's background job starts with SIGINT ignored; `hil` installs its own handler (as its nodes do),
    so a Ctrl-C still stops a run the documented way: lockstep exit 130 with the run directory written."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--lockstep", "--duration", "600", "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    give_up = time.monotonic() + 120  # start-up on a loaded machine, not a timing check
    while not (out / "can.blf").exists():
        assert proc.poll() is None and time.monotonic() < give_up
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["status"] == "interrupted"


def test_a_real_time_node_gives_back_the_signal_handlers_it_found(tmp_path):
    """A node run in-process (a test, a script) leaves SIGTERM/SIGINT as it found them: an ignored SIGTERM left
    behind was inherited by every process started later (the child-dies-with-its-parent test then failed)."""
    from hil.core.config import load_bench_config
    from hil.core.scenario import load_scenario
    from hil.core.tcu_config import BusConfig
    from hil.engines.realtime_plant import run_plant_realtime

    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    run_plant_realtime(load_bench_config(), load_scenario("slip-steps"),
                       BusConfig(interface="virtual", channel="handlers-back"), 0.1, str(tmp_path),
                       wait_for_tcu=False)
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before
