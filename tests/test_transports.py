"""The same nodes over other transports: two OS processes over python-can-remote; SocketCAN vcan0."""
import json
import os
import subprocess
import sys
import time

import can
import cantools
import numpy as np
import pytest

from hil.core.bus import free_loopback_port, socketcan_available
from hil.core.recorder import read_signals_csv
from hil.core.summary import SUMMARY_KEYS, pressure_error_summary
from tcc_can.codec import DEFAULT_DBC_PATH

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOCKETCAN_OK, SOCKETCAN_WHY = socketcan_available()


def _hil(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "hil.cli", *args], cwd=PROJECT, capture_output=True,
                          text=True, timeout=timeout)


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
    assert 380 <= summary["cycles"] <= 401
    assert summary["frames"]["rejected"] == 0
    # one summary builder: the lockstep run's keys; the figures are those of its signals.csv
    assert list(summary) == list(SUMMARY_KEYS) and summary["plant"]["ticks"] > 300
    assert summary["pressure_error_bar"] == pressure_error_summary(read_signals_csv(str(out / "signals.csv")))
    # the TCU process received the plant's frames: its log decodes with the DBC
    db = cantools.database.load_file(DEFAULT_DBC_PATH)
    frames = list(can.BLFReader(str(out / "can.blf")))
    names = {db.get_message_by_frame_id(m.arbitration_id).name for m in frames}
    assert {"PT_Speeds", "PT_EngineTorque", "BENCH_PressureTrue", "TCU_TccCommand"} <= names
    # sent and received frames share the wall-clock time base of the run (a tool lines them up)
    stamps = np.array([m.timestamp for m in frames])
    assert wall_start - 1.0 <= stamps.min() and stamps.max() <= wall_end + 1.0
    own = np.array([m.timestamp for m in frames if m.arbitration_id == db.get_message_by_name("TCU_TccCommand").frame_id])
    assert np.median(np.diff(own)) == pytest.approx(0.01, abs=0.002)
    # the loop was closed across processes: the plant applied the TCU's duty (slip left its open-loop path)
    assert summary["slip_error_rpm"]["samples"] > 100
    assert summary["slip_error_rpm"]["rms"] < 3.0  # holds the 80 rpm target in real time too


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
    assert summary["cycles"] >= 290


def test_virtual_bus_cannot_span_processes_is_a_clear_error(tmp_path):
    proc = _hil("run", "--bus", "virtual", "--duration", "1", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: python-can 'virtual' is in-process only")
    assert "Traceback" not in proc.stderr


@pytest.mark.two_process
def test_ctrl_c_keeps_what_was_recorded(tmp_path):
    """Ctrl-C (SIGINT to the process group) mid-run: exit 0, summary.json marked interrupted, data kept."""
    import signal
    import time
    port = free_loopback_port()
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--remote-url",
                             f"ws://127.0.0.1:{port}", "--duration", "60", "--out", str(out)], cwd=PROJECT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 90
    while not (out / "signals.csv").exists() or (out / "signals.csv").stat().st_size < 2000:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else "slow"
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    rows = (out / "signals.csv").read_text().splitlines()
    assert summary["cycles"] == len(rows) - 1 > 50
    assert summary["duration_s"] < 60
