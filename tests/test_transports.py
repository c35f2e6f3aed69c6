"""The same nodes over other transports: two OS processes over python-can-remote; SocketCAN vcan0.

Real time on a shared machine: the tests assert behaviour (exit codes, frames exchanged and decoded, every
10 ms slot either run or counted as a deadline miss, no rejected frame, the loop closed), never how long
something took; waits have generous timeouts, not deadlines.
"""
import json
import os
import signal
import subprocess
import sys
import time

import can
import cantools
import numpy as np
import pytest

from hil.core.bus import RemoteServer, free_loopback_port, socketcan_available
from hil.core.recorder import read_signals_csv
from hil.core.summary import CHECKS_KEY, SUMMARY_KEYS, pressure_error_summary
from hil.core.tcu_config import BusConfig
from tcc_can.codec import DEFAULT_DBC_PATH

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOCKETCAN_OK, SOCKETCAN_WHY = socketcan_available()


def _hil(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "hil.cli", *args], cwd=PROJECT, capture_output=True,
                          text=True, timeout=timeout)


def _every_slot_accounted_for(summary, duration_s):
    """Each 10 ms slot of the run either ran a TCU cycle or is a counted deadline miss (a loaded machine skips
    slots, it does not stop the TCU); and enough cycles ran to close the loop."""
    expected = int(round(duration_s / 0.01))
    assert summary["expected_cycles"] == expected and summary["incomplete"] is False
    assert expected - 1 <= summary["cycles"] + summary["timing"]["deadline_misses"] <= expected + 1
    assert summary["cycles"] > expected // 4


@pytest.mark.two_process
def test_two_processes_over_python_can_remote(tmp_path):
    pytest.importorskip("can_remote")
    port = free_loopback_port()
    out = tmp_path / "run"
    wall_start = time.time()
    proc = _hil("run", "--bus", "remote", "--remote-url", f"ws://127.0.0.1:{port}", "--duration", "4",
                "--out", str(out))
    wall_end = time.time()
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "realtime"
    assert summary["bus"].startswith("remote:")
    _every_slot_accounted_for(summary, 4.0)
    assert summary["frames"]["rejected"] == 0
    # one summary builder: the lockstep run's keys; the figures are those of its signals.csv
    assert [k for k in summary if k != CHECKS_KEY] == list(SUMMARY_KEYS) and summary["plant"]["ticks"] > 0
    # slip-steps' two checks, recorded by hil run with the verdict its own figures give. Real time on a shared
    # machine may miss a slot (counted above), so the verdict is compared with the figure, not assumed to pass
    steady_rms = summary["slip_error_rpm"]["steady_rms"]
    misses = summary["timing"]["deadline_misses"]
    assert steady_rms is not None and misses is not None
    assert [(c["check"], c["passed"]) for c in summary[CHECKS_KEY]] == [
        ("slip_error_rpm.steady_rms <= 2", steady_rms <= 2.0), ("timing.deadline_misses == 0", misses == 0)]
    assert summary["pressure_error_bar"] == pressure_error_summary(read_signals_csv(str(out / "signals.csv")))
    # a real-time directory gets its report like any other (report.html self-contained, the run's numbers)
    assert _hil("report", str(out)).returncode == 0
    assert f"TCU cycles: {summary['cycles']}" in (out / "report.html").read_text()
    # the TCU process received the plant's frames: its log decodes with the DBC
    db = cantools.database.load_file(DEFAULT_DBC_PATH)
    frames = list(can.BLFReader(str(out / "can.blf")))
    names = {db.get_message_by_frame_id(m.arbitration_id).name for m in frames}
    assert {"PT_Speeds", "PT_EngineTorque", "BENCH_PressureTrue", "TCU_TccCommand"} <= names
    # sent and received frames share the wall-clock time base of the run (a tool lines them up)
    stamps = np.array([m.timestamp for m in frames])
    assert wall_start - 1.0 <= stamps.min() and stamps.max() <= wall_end + 1.0
    # one command frame per TCU cycle, its E2E counter stepping by one each (a skipped slot sends nothing)
    command_id = db.get_message_by_name("TCU_TccCommand").frame_id
    counters = np.array([m.data[1] & 0x0F for m in frames if m.arbitration_id == command_id])
    assert counters.size == summary["cycles"]
    assert (np.diff(counters) % 16 == 1).all()
    # the loop was closed across processes: the plant applied the TCU's duty. An open clutch would leave the
    # converter's own slip, ~135 rpm against the 80 rpm target (an RMS error above 50 rpm); the bound says
    # "closed", not how well a loaded machine tracks
    assert summary["slip_error_rpm"]["samples"] > 100
    assert summary["slip_error_rpm"]["rms"] < 15.0


@pytest.mark.socketcan
@pytest.mark.skipif(not (SOCKETCAN_OK and os.path.exists("/sys/class/net/vcan0")),
                    reason=f"SocketCAN unavailable: {SOCKETCAN_WHY}" if not SOCKETCAN_OK else
                    "no vcan0 (modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0)")
def test_two_processes_over_vcan0(tmp_path):
    out = tmp_path / "run"
    proc = _hil("run", "--bus", "vcan0", "--duration", "3", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["bus"] == "socketcan:vcan0"
    assert summary["frames"]["rejected"] == 0
    _every_slot_accounted_for(summary, 3.0)


def test_virtual_bus_cannot_span_processes_is_a_clear_error(tmp_path):
    proc = _hil("run", "--bus", "virtual", "--duration", "1", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: python-can 'virtual' is in-process only")
    assert "Traceback" not in proc.stderr


@pytest.mark.two_process
def test_ctrl_c_keeps_what_was_recorded(tmp_path):
    """Ctrl-C (SIGINT to the process group) mid-run: exit 0, summary.json marked interrupted, data kept."""
    port = free_loopback_port()
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--remote-url",
                             f"ws://127.0.0.1:{port}", "--duration", "60", "--out", str(out)], cwd=PROJECT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    def rows_written():
        path = out / "signals.csv"
        return path.read_text().count("\n") - 1 if path.exists() else 0

    give_up = time.monotonic() + 120  # a generous wait for start-up on a loaded machine, not a timing check
    while rows_written() <= 50:  # streamed (flushed at least once a second): interrupt after 50 cycles ran
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < give_up, "no 50 cycles in signals.csv after 120 s"
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["status"] == "interrupted" and summary["failure"] is None
    rows = (out / "signals.csv").read_text().splitlines()
    assert summary["cycles"] == len(rows) - 1 > 50
    assert summary["duration_s"] < 60


@pytest.mark.two_process
def test_two_remote_runs_back_to_back_on_a_free_port_then_on_the_same_port(tmp_path):
    """Without --remote-url the bench serves on a free loopback port and prints it; a second run on that very
    port right after the first (its sockets in TIME_WAIT) starts too (the issue: "port 54701 ... is in use")."""
    pytest.importorskip("can_remote")
    first = _hil("run", "--bus", "remote", "--duration", "2", "--out", str(tmp_path / "a"))
    assert first.returncode == 0, first.stderr
    line = first.stdout.splitlines()[0]
    assert line.startswith("bus: python-can-remote server on ws://127.0.0.1:")
    url = line.split(" on ")[1]
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["bus"] == f"remote:{url}"
    second = _hil("run", "--bus", "remote", "--remote-url", url, "--duration", "2", "--out", str(tmp_path / "b"))
    assert second.returncode == 0, second.stderr
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["bus"] == f"remote:{url}"


@pytest.mark.two_process
def test_interface_remote_joins_a_running_server_and_starts_none(tmp_path):
    """-i remote -c URL: the nodes join the server that runs (here one with a token), the bench starts no other."""
    pytest.importorskip("can_remote")
    with RemoteServer(BusConfig(remote_token="t0ken"), log_path=str(tmp_path / "server.log")) as server:
        out = tmp_path / "run"
        proc = _hil("run", "-i", "remote", "-c", server.url, "--remote-token", "t0ken", "--duration", "2",
                    "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.splitlines()[0] == f"bus: joining the python-can-remote server on {server.url}"
        assert server.process.poll() is None  # still serving: the run did not own it
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == "ok" and summary["bus"] == f"remote:{server.url}"
        assert not (out / "remote-server.log").exists()
        # on this server: the bench's check that it admits us (joins and leaves), the plant, the TCU
        assert (tmp_path / "server.log").read_text().count("bus request") == 3
        refused = _hil("run", "-i", "remote", "-c", server.url, "--duration", "2", "--out", str(tmp_path / "x"))
        assert refused.returncode == 2 and "the server refused the connection" in refused.stderr
    gone = _hil("run", "-i", "remote", "-c", server.url, "--duration", "2", "--out", str(tmp_path / "y"))
    assert gone.returncode == 2 and "no python-can-remote server answers there" in gone.stderr
