"""Sending ``BENCH_Control`` (``tcc_can.bench_control``): from ``hil control``, the dashboard, or a scenario's
scripted ``control:`` list in lockstep.

``send_control(bus, codec, request)`` sends the request as ``repeats`` identical frames ``interval_s`` apart (a
frame lost on a real bus is covered by the next; the state is the same, so repeats are harmless).

A scenario's ``control:`` list scripts a panel, reproducibly: ``[{at_s: 3, target_slip_rpm: 90}, {at_s: 6,
throttle_pct: 40}, {at_s: 9, release: true}]``; each entry is the whole override set from its time on (as the
frame is), checked like every scenario key (one line naming file and key). In lockstep a third client on the
bus sends each entry at the first cycle at or after ``at_s``.
"""
from __future__ import annotations

import time

from hil.core.config_loader import ConfigError, checked_time_s
from tcc_can import messages
from tcc_can.bench_control import OVERRIDE_BITS, ControlRequest

# the overridable inputs and their physical ranges (the DBC's: BENCH_Control's signals)
LIMITS = {"target_slip_rpm": (-500.0, 3000.0), "throttle_pct": (0.0, 100.0), "grade_pct": (-40.0, 40.0),
          "gear": (1, 4)}
CONTROL_KEYS = ("at_s", *OVERRIDE_BITS, "release")


def checked_request(values: dict, where: str, names: dict[str, str] | None = None) -> ControlRequest:
    """A ``ControlRequest`` from a mapping of override values (``ConfigError`` naming ``where.key``, or the
    key's name in ``names`` where given: a command's flags)."""
    def label(key: str) -> str:
        return names[key] if names else f"{where}.{key}"

    fields: dict = {}
    for name, (lo, hi) in LIMITS.items():
        value = values.get(name)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
            raise ConfigError(f"{label(name)}: expected a number in [{lo:g}, {hi:g}], got {value!r}")
        if name == "gear" and int(value) != value:
            raise ConfigError(f"{label('gear')}: expected a gear 1..4, got {value!r}")
        fields[name] = int(value) if name == "gear" else float(value)
    release = values.get("release", False)
    if not isinstance(release, bool):
        raise ConfigError(f"{label('release')}: expected true or false, got {release!r}")
    if release and fields:
        raise ConfigError(f"{label('release')}: give either release or override values, not both")
    request = ControlRequest(**fields, release=release)
    if request.is_empty:
        choices = [label(k) for k in OVERRIDE_BITS] if names else list(OVERRIDE_BITS)
        release_name = label("release") if names else "release: true"
        raise ConfigError(f"{where}: nothing to do (give {', '.join(choices)} or {release_name})")
    return request


def controls_from_list(data, source: str) -> tuple[tuple[float, ControlRequest], ...]:
    """A scenario's ``control:`` list as ``((at_s, request), ...)`` in time order."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise ConfigError(f"{source}: control: expected a list of {{at_s: ..., <override>: ...}} entries")
    out = []
    for i, item in enumerate(data):
        where = f"{source}: control[{i}]"
        if not isinstance(item, dict):
            raise ConfigError(f"{where}: expected a mapping, got {item!r}")
        unknown = sorted(set(item) - set(CONTROL_KEYS))
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(CONTROL_KEYS)})")
        if "at_s" not in item:
            raise ConfigError(f"{where}.at_s: missing")
        out.append((checked_time_s(item["at_s"], f"{where}.at_s"), checked_request(item, where)))
    times = [t for t, _ in out]
    if times != sorted(times):
        raise ConfigError(f"{source}: control: entries must be in time order (at_s never backwards)")
    return tuple(out)


def send_control(bus, codec, request: ControlRequest, repeats: int = 3, interval_s: float = 0.01,
                 sleep=time.sleep, sender=None) -> int:
    """Send ``request`` as ``repeats`` frames ``interval_s`` apart on ``bus``; the frames sent."""
    sender = sender or codec.sender(messages.BENCH_CONTROL)
    values = request.signal_values()
    for k in range(repeats):
        if k:
            sleep(interval_s)
        bus.send(sender.build(values, time.time()))
    return repeats


class ControlScript:
    """A scenario's scripted controls in lockstep: ``slot(t_s)`` after each cycle sends the entries now due
    (one frame each: the bus of a lockstep run loses nothing) on its own handle of the run's bus."""

    def __init__(self, bus, codec, controls: tuple[tuple[float, ControlRequest], ...]):
        self.bus = bus
        self.sender = codec.sender(messages.BENCH_CONTROL)
        self.pending = list(controls)
        self.sent = 0

    def slot(self, t_s: float) -> None:
        while self.pending and self.pending[0][0] <= t_s + 1e-9:
            _, request = self.pending.pop(0)
            self.bus.send(self.sender.build(request.signal_values(), t_s))
            self.sent += 1

    def shutdown(self) -> None:
        self.bus.shutdown()
