"""The live status line of a real-time run: one line, refreshed a few times a second, from a ``LiveMonitor``.

On a terminal the line is rewritten in place (``\\r``) every ``refresh_s``. Elsewhere (a CI log, a pipe, a
script reading the output) nothing is drawn and no listener joins the bus: stdout and stderr stay what
scripts parse (the summary; errors in one line). It runs in its own thread of the parent process, never in a
node's 100 Hz task. ``--quiet`` does not start it.
"""
from __future__ import annotations

import contextlib
import sys
import threading

from hil.core.bus import open_bus
from hil.core.config_loader import ConfigError
from hil.core.live_monitor import LiveMonitor, LiveSnapshot
from tcc_can.codec import Codec

# where a second handle on the bus is a matter of course (a python-can-remote server, SocketCAN); many USB
# adapters' drivers give a channel to one handle only, so there the live view stays off (said in one line)
WATCHABLE_INTERFACES = ("remote", "socketcan")


def _f(x, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def format_status(s: LiveSnapshot, duration_s: float | None = None) -> str:
    """``t 12.3/30 s  gear 3  slip 80.2/80.0 rpm  duty 65.4 %  p 0.412 est 0.405 (-0.007) bar  ...``"""
    t = _f(s.t_s, ".1f") + (f"/{duration_s:g}" if duration_s else "")
    return (f"t {t} s  gear {_f(s.gear, 'd')}  slip {_f(s.slip_rpm, '.1f')}/{_f(s.target_slip_rpm, '.1f')} rpm  "
            f"duty {_f(s.duty_pct, '.1f')} %  p {_f(s.pressure_true_bar, '.3f')} est {_f(s.pressure_est_bar, '.3f')} "
            f"({_f(s.pressure_error_bar, '+.3f')}) bar  {s.mode or '-'} {s.observer_status or '-'}  "
            f"rejects {s.rejected}  period dev p99 {_f(s.command_period_dev_p99_ms, '.2f')} ms  "
            f"misses {s.command_misses}")


def is_terminal(stream) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


class StatusLine:
    """Prints ``format_status(monitor.snapshot())`` until ``stop()``."""

    def __init__(self, monitor: LiveMonitor, duration_s: float | None = None, stream=None, refresh_s: float = 0.25):
        self.monitor = monitor
        self.duration_s = duration_s
        self.stream = sys.stderr if stream is None else stream
        self.tty = is_terminal(self.stream)
        self.interval_s = refresh_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._width = 0

    def _write(self, line: str) -> None:
        pad = max(0, self._width - len(line))
        self.stream.write("\r" + line + " " * pad)
        self._width = len(line)
        self.stream.flush()

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            self._write(format_status(self.monitor.snapshot(), self.duration_s))

    def start(self) -> StatusLine:
        if not self.tty:  # nothing to draw on: a log or a pipe
            return self
        self._thread = threading.Thread(target=self._run, name="status-line", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.tty and self._width:
            self.stream.write("\n")  # leave the last picture on screen, the summary below it
            self.stream.flush()


@contextlib.contextmanager
def live_status(bus_cfg, cycle_s: float, duration_s: float | None, enabled: bool = True, stream=None):
    """Watch the run's bus and print the status line while the ``with`` body runs (yields the monitor, or None
    when the view is off: ``enabled`` False, or an interface outside ``WATCHABLE_INTERFACES``)."""
    stream = sys.stderr if stream is None else stream
    if not enabled or not is_terminal(stream):
        yield None
        return
    if bus_cfg.interface not in WATCHABLE_INTERFACES:
        print(f"live view: off on interface {bus_cfg.interface} (its driver may give a channel to one handle "
              "only); watch the run's can.blf or signals.csv", file=stream)
        yield None
        return
    try:
        bus = open_bus(bus_cfg)
    except ConfigError as exc:
        print(f"live view: off ({exc})", file=stream)
        yield None
        return
    monitor = LiveMonitor(bus, Codec.from_dbc(), cycle_s).start()
    line = StatusLine(monitor, duration_s, stream=stream).start()
    try:
        yield monitor
    finally:
        line.stop()
        monitor.stop()
