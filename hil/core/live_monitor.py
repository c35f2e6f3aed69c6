"""A passive listener on the bench's bus: the latest picture of a running bench, as a CAN trace tool sees it.

``LiveMonitor`` is one more client on the bus (like ``python -m can.logger``): it sends nothing, so it
cannot disturb the nodes; it checks every frame of the DBC with the same E2E checks as the nodes (no
plausibility: it only watches) and keeps the newest values: gear, slip, target, duty, the TCU's mode and
observer status, true and estimated pressure, the rejects it saw, and the TCU's command period as it arrives
on the bus (|period - cycle| p99 over the last ``window`` commands, and gaps of more than 1.5 cycles counted
as misses). ``snapshot()`` is safe to call from another thread (the status line, the dashboard).

For the dashboard's strip charts it also keeps the last ``history`` TCU cycles as ``LiveSample`` rows (a
bounded ring buffer): a cycle is the TCU's command frame and the observer frame the TCU sends right after it
(same cycle), with the newest slip and true pressure the plant sent before them; ``samples(since_s)``.
"""
from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass

import can

from tcc_can import bench_control, messages
from tcc_can.codec import Codec
from tcc_can.enums import ObserverStatus, TccMode

MISS_FACTOR = 1.5  # a command gap longer than this many cycles is a missed cycle as the bus shows it
HISTORY_CYCLES = 12_000  # samples kept for the dashboard: 120 s of 10 ms cycles, about 1 MB


@dataclass(frozen=True)
class LiveSample:
    """One TCU cycle as the bus showed it. ``t_s``: the command frame's arrival, s since the first command frame
    (as ``LiveSnapshot.t_s``); pressures in bar (``None``: not seen yet); ``mode`` / ``observer_status`` the DBC's numbers
    (``TccMode``, ``ObserverStatus``); ``rejected`` the monitor's E2E rejects so far."""

    t_s: float
    slip_rpm: float | None
    target_slip_rpm: float | None
    pressure_true_bar: float | None
    pressure_est_bar: float | None
    pressure_pred_bar: float | None
    pressure_luen_bar: float | None
    duty_pct: float | None
    mode: int | None
    observer_status: int | None
    rejected: int


@dataclass(frozen=True)
class LiveSnapshot:
    """The bench as the bus shows it now. ``t_s``: s since the first TCU command frame the monitor saw (the TCU's
    cycle 0 when it watched from the start: the run's time, as signals.csv counts it); None: not seen yet."""

    t_s: float | None
    gear: int | None
    slip_rpm: float | None
    target_slip_rpm: float | None
    duty_pct: float | None
    mode: str | None
    observer_status: str | None
    pressure_true_bar: float | None
    pressure_est_bar: float | None
    rejected: int
    commands: int
    command_period_dev_p99_ms: float | None
    command_misses: int
    overrides: dict[str, float] | None = None  # the newest BENCH_Control frame's override set (any sender); None: none seen

    @property
    def pressure_error_bar(self) -> float | None:
        if self.pressure_true_bar is None or self.pressure_est_bar is None:
            return None
        return self.pressure_est_bar - self.pressure_true_bar


def _name(enum_type, value) -> str | None:
    try:
        return enum_type(int(value)).name
    except (TypeError, ValueError):
        return None


def _overrides(control: dict | None) -> dict[str, float] | None:
    """A decoded ``BENCH_Control`` frame as ``{input: value}`` of the inputs its mask overrides."""
    if control is None:
        return None
    mask = int(control[bench_control.MASK_SIGNAL])
    return {name: control[bench_control.SIGNALS[name]] for name, bit in bench_control.OVERRIDE_BITS.items()
            if mask & bit}


class LiveMonitor:
    """Watches ``bus`` (a handle of its own) in a thread until ``stop()``; ``feed()`` is the same for tests."""

    def __init__(self, bus: can.BusABC, codec: Codec, cycle_s: float = 0.01, window: int = 500, clock=time.monotonic,
                 history: int = HISTORY_CYCLES):
        self.bus = bus
        self.cycle_s = cycle_s
        self.clock = clock
        self.history = history
        self._receiver = codec.receiver(list(messages.ALL))
        self._lock = threading.Lock()
        self._values: dict[str, dict] = {}
        self._first_command_s: float | None = None  # the time base: the TCU's first command frame seen
        self._last_command_s: float | None = None
        self._deviations_ms: deque[float] = deque(maxlen=window)
        self._commands = 0
        self._misses = 0
        self._samples: deque[LiveSample] = deque(maxlen=history)
        self._pending_command: tuple[float, dict] | None = None  # (arrival s, values): waits for its observer frame
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def feed(self, msg: can.Message, now_s: float | None = None) -> None:
        """Take one frame received at ``now_s`` (the monitor's clock if None)."""
        now_s = self.clock() if now_s is None else now_s
        decoded = self._receiver.decode(msg)
        with self._lock:
            if decoded is None:
                return
            name, values = decoded
            self._values[name] = values
            if name == messages.OBSERVER and self._pending_command is not None:
                self._take_sample()
            if name == messages.TCC_COMMAND:
                if self._pending_command is not None:  # its observer frame never came: the cycle with the old one
                    self._take_sample()
                if self._first_command_s is None:
                    self._first_command_s = now_s
                self._pending_command = (now_s - self._first_command_s, values)
                self._commands += 1
                if self._last_command_s is not None:
                    period_s = now_s - self._last_command_s
                    self._deviations_ms.append(abs(period_s - self.cycle_s) * 1e3)
                    if period_s > MISS_FACTOR * self.cycle_s:
                        self._misses += int(round(period_s / self.cycle_s)) - 1
                self._last_command_s = now_s

    def _take_sample(self) -> None:
        """Close the pending command's cycle (the lock is held)."""
        assert self._pending_command is not None
        t_s, command = self._pending_command
        self._pending_command = None
        speeds, observer = self._values.get(messages.SPEEDS, {}), self._values.get(messages.OBSERVER, {})
        truth = self._values.get(messages.PRESSURE_TRUE, {})
        mode, status = command.get("TccMode"), observer.get("ObserverStatus")
        self._samples.append(LiveSample(
            t_s=t_s, slip_rpm=speeds.get("SlipSpeed"), target_slip_rpm=command.get("TargetSlip"),
            pressure_true_bar=truth.get("PressureTrue"), pressure_est_bar=observer.get("PressureEst"),
            pressure_pred_bar=observer.get("PressurePred"), pressure_luen_bar=observer.get("PressureLuen"),
            duty_pct=command.get("TccDuty"), mode=None if mode is None else int(mode),
            observer_status=None if status is None else int(status), rejected=self._receiver.stats.rejected))

    def samples(self, since_s: float | None = None) -> list[LiveSample]:
        """The kept cycles later than ``since_s`` (all if None), oldest first."""
        with self._lock:
            kept = list(self._samples)
        if since_s is None:
            return kept
        first_new = len(kept)
        while first_new > 0 and kept[first_new - 1].t_s > since_s:  # the new ones are at the end
            first_new -= 1
        return kept[first_new:]

    def snapshot(self) -> LiveSnapshot:
        with self._lock:
            v = self._values
            speeds, torque = v.get(messages.SPEEDS, {}), v.get(messages.ENGINE_TORQUE, {})
            command, observer = v.get(messages.TCC_COMMAND, {}), v.get(messages.OBSERVER, {})
            truth = v.get(messages.PRESSURE_TRUE, {})
            deviations = sorted(self._deviations_ms)
            p99 = deviations[min(len(deviations) - 1, int(round(0.99 * (len(deviations) - 1))))] if deviations else None
            return LiveSnapshot(
                t_s=None if self._first_command_s is None else self.clock() - self._first_command_s,
                gear=int(torque["Gear"]) if "Gear" in torque else None,
                slip_rpm=speeds.get("SlipSpeed"), target_slip_rpm=command.get("TargetSlip"),
                duty_pct=command.get("TccDuty"),
                mode=_name(TccMode, command.get("TccMode")) if command else None,
                observer_status=_name(ObserverStatus, observer.get("ObserverStatus")) if observer else None,
                pressure_true_bar=truth.get("PressureTrue"), pressure_est_bar=observer.get("PressureEst"),
                rejected=self._receiver.stats.rejected, commands=self._commands,
                command_period_dev_p99_ms=p99, command_misses=self._misses,
                overrides=_overrides(v.get(messages.BENCH_CONTROL)))

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=0.1)
            except (can.CanError, OSError):  # the bus went away with the run: the watcher just stops
                return
            if msg is not None:
                self.feed(msg)

    def start(self) -> LiveMonitor:
        self._thread = threading.Thread(target=self._run, name="live-monitor", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        try:
            self.bus.shutdown()
        except (can.CanError, OSError):
            pass
