"""The live view: a passive bus monitor's picture of the bench, and the status line drawn from it."""
import io
import os
import pty
import subprocess
import sys
import time

import can
import pytest

from hil.core.live_monitor import LiveMonitor
from hil.core.status_line import StatusLine, format_status
from tcc_can import messages
from tcc_can.codec import Codec


class FakeClock:
    def __init__(self):
        self.t_s = 100.0

    def __call__(self):
        return self.t_s


def _cycle(codec_senders, monitor, clock, t_s, slip_rpm=80.2, true_bar=0.412, est_bar=0.405):
    clock.t_s = 100.0 + t_s
    frames = [codec_senders[messages.SPEEDS].build({"SlipSpeed": slip_rpm, "EngineSpeed": 1800.0,
                                                    "TurbineSpeed": 1800.0 - slip_rpm}),
              codec_senders[messages.ENGINE_TORQUE].build({"Gear": 3, "EngineTorqueEst": 120.0}),
              codec_senders[messages.PRESSURE_TRUE].build({"PressureTrue": true_bar}),
              codec_senders[messages.TCC_COMMAND].build({"TccMode": 1, "TccDuty": 65.4, "TargetSlip": 80.0}),
              codec_senders[messages.OBSERVER].build({"ObserverStatus": 2, "PressureEst": est_bar})]
    for frame in frames:
        monitor.feed(frame)


@pytest.fixture
def watched():
    codec = Codec.from_dbc()
    clock = FakeClock()
    monitor = LiveMonitor(can.Bus(interface="virtual", channel="live-test"), codec, clock=clock)
    senders = {name: codec.sender(name) for name in messages.ALL}
    yield monitor, senders, clock
    monitor.stop()


def test_the_monitor_shows_the_newest_values_and_the_command_period(watched):
    monitor, senders, clock = watched
    for k in range(10):
        _cycle(senders, monitor, clock, 0.01 * k)
    _cycle(senders, monitor, clock, 0.13)  # the command 40 ms after the last: 3 cycles missing on the bus
    s = monitor.snapshot()
    assert (s.gear, s.mode, s.observer_status) == (3, "SLIP_CONTROL", "VALID")
    assert s.slip_rpm == pytest.approx(80.2, abs=0.05) and s.target_slip_rpm == pytest.approx(80.0, abs=0.05)
    assert s.duty_pct == pytest.approx(65.4, abs=0.005)
    assert s.pressure_error_bar == pytest.approx(-0.007, abs=0.0011)
    assert s.commands == 11 and s.command_misses == 3
    assert s.command_period_dev_p99_ms == pytest.approx(30.0, abs=1e-6)  # |40 - 10| ms, the worst of 10
    assert s.rejected == 0 and s.t_s == pytest.approx(0.13)


def test_the_monitor_counts_what_fails_the_e2e_check(watched):
    monitor, senders, clock = watched
    _cycle(senders, monitor, clock, 0.0)
    bad = senders[messages.SPEEDS].build({"SlipSpeed": 500.0, "EngineSpeed": 1800.0, "TurbineSpeed": 1300.0})
    bad.data[0] ^= 0xFF  # CRC broken
    monitor.feed(bad)
    s = monitor.snapshot()
    assert s.rejected == 1 and s.slip_rpm == pytest.approx(80.2, abs=0.05)  # the bad frame's values are not shown


def test_status_line_text_and_its_two_outputs(watched):
    monitor, senders, clock = watched
    assert format_status(monitor.snapshot()).startswith("t - s  gear -  slip -/- rpm")  # nothing seen yet
    _cycle(senders, monitor, clock, 0.0)
    text = format_status(monitor.snapshot(), duration_s=30)
    assert text.startswith("t 0.0/30 s  gear 3  slip 80.2/80.0 rpm  duty 65.4 %  p 0.412 est 0.405 (-0.007) bar")
    assert "SLIP_CONTROL VALID  rejects 0" in text

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, log = Tty(), io.StringIO()
    line = StatusLine(monitor, 30, stream=tty, refresh_s=0.01).start()
    give_up = time.monotonic() + 30.0  # a stuck thread fails the test, not a timing check
    while tty.getvalue().count("gear 3") < 2 and time.monotonic() < give_up:
        time.sleep(0.005)
    line.stop()
    assert tty.getvalue().startswith("\rt ") and tty.getvalue().endswith("\n") and "\n" not in tty.getvalue()[:-1]
    quiet = StatusLine(monitor, 30, stream=log, refresh_s=0.01).start()  # a log or a pipe: nothing drawn
    time.sleep(0.1)
    quiet.stop()
    assert log.getvalue() == ""


def _run_in_a_terminal(tmp_path, *extra):
    """``hil run --bus remote`` with its stdout and stderr on a pseudo-terminal; everything it wrote there."""
    pytest.importorskip("can_remote")
    controller, terminal = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", "3",
                             "--out", str(tmp_path / "run"), *extra], stdout=terminal, stderr=terminal,
                            stdin=subprocess.DEVNULL, close_fds=True)
    os.close(terminal)
    chunks = []
    while True:
        try:
            chunk = os.read(controller, 4096)
        except OSError:  # EIO: the process closed the terminal's last handle
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(controller)
    assert proc.wait(timeout=180) == 0
    return b"".join(chunks).decode(errors="replace")


@pytest.mark.two_process
def test_a_real_time_run_on_a_terminal_shows_the_status_line_and_quiet_does_not(tmp_path):
    shown = _run_in_a_terminal(tmp_path / "a")
    lines = [part for part in shown.split("\r") if part.startswith("t ")]
    assert lines and any("gear 3" in line and "SLIP_CONTROL" in line for line in lines), shown
    quiet = _run_in_a_terminal(tmp_path / "b", "--quiet")
    assert "gear " not in quiet and "status ok" in quiet, quiet
