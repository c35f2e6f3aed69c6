"""Fault injection on the bench's CAN wire: what a node sends can be dropped or corrupted in a time window.

A scenario lists faults (``faults:``); the bench puts a :class:`FaultInjectingBus` (a ``can.BusABC``) between
each node and its bus, which passes every frame the node sends through the faults of its message and sends
on what really goes on the wire (a CAN log beneath it, ``recorder.LoggedBus``, holds the wire's frames, faults
included). The sender's alive counter keeps running under a dropped frame, as in a real ECU whose frame is
lost. Kinds (what the receiver's E2E check then sees):

    drop          the frame is not sent                                  -> NONEWDATA, a counter gap
    corrupt_crc   the CRC byte is inverted                               -> ERROR (crc)
    wrong_dlc     the last byte is cut off                               -> ERROR (dlc)
    repeat_frame  the last frame sent is sent again (a frozen sender)     -> REPEATED (stale data)
    skip_counter  the counter is 4 ahead (CRC recomputed, it is valid)   -> WRONGSEQUENCE where it jumps:
                  at the first affected frame and at the next one sent normally (with every_n > 1: each)
    delay         the frame is sent ``delay_ms`` later, unchanged (its  -> a late frame: NONEWDATA while it is
                  E2E counter too); frames of the message stay in order:   late, the input timeout beyond it
                  a frame after the window waits behind the delayed ones

A delayed frame goes out at the first send of its node at or after its due time (node time): the delay is
quantised to the sender's period (10 ms), as the receiver reads once a cycle anyway. It goes out with the
timestamp of that send (the time it is on the wire), so the logs stay in time order.
(``kind: flood`` entries are a foreign sender's frames, not faults of the bench's: ``hil.core.flood``.)

(``kind: kill`` entries are faults of a node's process, not of its frames: ``hil.core.node_faults``.)

``every_n``: only every n-th frame of the message inside ``[from_s, to_s)`` (1: all of them). Windows are in
node time (the scenario's clock): the bus reads the node time of the frame in flight from the node's
``frame_clock.FrameClock``.
"""
from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass

import can
from cantools.autosar.end_to_end import apply_profile2_crc

from hil.core.config_loader import ConfigError, checked_time_s
from hil.core.flood import check_floods, is_flood
from hil.core.frame_clock import FrameClock
from hil.core.node_faults import NODE_FAULT_KINDS, is_node_fault, refuse_node_faults

FAULT_KINDS = ("drop", "corrupt_crc", "wrong_dlc", "repeat_frame", "skip_counter", "delay")
TIME_TOLERANCE_S = 1e-6
SKIP_COUNTER_BY = 4  # > MaxDeltaCounter (2): a wrong sequence, not "some lost"


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` on frames of DBC message ``message`` sent in ``from_s <= t < to_s`` (s)."""

    message: str
    kind: str
    from_s: float
    to_s: float
    every_n: int = 1
    delay_ms: float = 0.0  # kind delay: how late its frames are sent (ms)


FAULT_KEYS = ("message", "kind", "from_s", "to_s", "every_n", "delay_ms")


def faults_from_list(data, source: str) -> tuple[Fault, ...]:
    """Parse a scenario's ``faults:`` list; a bad entry is a ``ConfigError`` naming ``faults[i].key``."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise ConfigError(f"{source}: faults: expected a list of mappings (message, kind, from_s, to_s)")
    out = []
    for i, item in enumerate(data):
        where = f"{source}: faults[{i}]"
        if is_node_fault(item) or is_flood(item):  # kill: hil.core.node_faults; flood: hil.core.flood
            continue
        if not isinstance(item, dict):
            raise ConfigError(f"{where}: expected a mapping with message, kind, from_s, to_s")
        unknown = sorted(set(item) - set(FAULT_KEYS))
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(FAULT_KEYS)})")
        for key in ("message", "kind", "from_s", "to_s"):
            if key not in item:
                raise ConfigError(f"{where}.{key}: missing")
        if not isinstance(item["message"], str):
            raise ConfigError(f"{where}.message: expected a DBC message name, got {item['message']!r}")
        if item["kind"] not in FAULT_KINDS:
            raise ConfigError(f"{where}.kind: {item['kind']!r} is not one of "
                              f"{', '.join(FAULT_KINDS + NODE_FAULT_KINDS + ('flood',))}")
        times = {key: checked_time_s(item[key], f"{where}.{key}") for key in ("from_s", "to_s")}
        if times["to_s"] <= times["from_s"]:
            raise ConfigError(f"{where}.to_s: must be after from_s ({times['from_s']:g} s)")
        every_n = item.get("every_n", 1)
        if isinstance(every_n, bool) or not isinstance(every_n, int) or every_n < 1:
            raise ConfigError(f"{where}.every_n: expected an integer >= 1, got {every_n!r}")
        delay_ms = item.get("delay_ms")
        if item["kind"] == "delay":
            if isinstance(delay_ms, bool) or not isinstance(delay_ms, (int, float)) or not 0 < delay_ms < 1e6:
                raise ConfigError(f"{where}.delay_ms: expected a delay > 0 ms (below 1e6), got {delay_ms!r}")
        elif delay_ms is not None:
            raise ConfigError(f"{where}.delay_ms: only for kind delay, not {item['kind']}")
        out.append(Fault(item["message"], item["kind"], times["from_s"], times["to_s"], every_n,
                         float(delay_ms or 0.0)))
    return tuple(out)


class FaultInjector:
    """The faults of a scenario on single frames: ``apply(name, msg, t_s)`` -> the frames to send instead of
    ``msg`` (DBC message ``name``, sent at node time ``t_s``): ``(msg,)``, a corrupted copy, or none."""

    def __init__(self, faults: tuple[Fault, ...], codec, source: str = "scenario"):
        known = set(codec.specs)
        for i, fault in enumerate(faults):
            if fault.message not in known:
                raise ConfigError(f"{source}: faults[{i}].message: {fault.message!r} is not in the DBC "
                                  f"(known: {', '.join(sorted(known))})")
        self._by_message: dict[str, list[Fault]] = {}
        for fault in faults:
            self._by_message.setdefault(fault.message, []).append(fault)
        self._codec = codec
        self._in_window: Counter = Counter()  # frames seen inside each fault's window
        self._previous: dict[str, can.Message] = {}
        self._late: dict[str, deque] = {}  # delay: (due node time s, frame) per message, in order
        self.injected: Counter = Counter()  # "MESSAGE:kind" -> frames affected
        self.dropped = 0  # frames a drop fault kept off the wire

    def apply(self, name: str, msg: can.Message, t_s: float) -> tuple[can.Message, ...]:
        faults = self._by_message.get(name)
        if not faults:
            return (msg,)
        out = self._apply(faults, name, msg, t_s)
        late = self._late.get(name)
        if late and out:  # frames of a message stay in order: behind the delayed ones
            late.extend((t_s, frame) for frame in out)
            out = ()
        if out:
            self._previous[name] = out[-1]  # what really went on the wire
        return out

    def due(self, t_s: float) -> tuple[can.Message, ...]:
        """The delayed frames whose time has come at node time ``t_s`` (s), oldest first."""
        out = []
        for name, late in self._late.items():
            while late and late[0][0] <= t_s + TIME_TOLERANCE_S:
                out.append(late.popleft()[1])
                self._previous[name] = out[-1]
        return tuple(out)

    def _apply(self, faults: list[Fault], name: str, msg: can.Message, t_s: float) -> tuple[can.Message, ...]:
        previous = self._previous.get(name)
        for fault in faults:
            # node times are sums of periods: a tolerance keeps a window's edges where they were written
            if not fault.from_s - TIME_TOLERANCE_S <= t_s < fault.to_s - TIME_TOLERANCE_S:
                continue
            seen = self._in_window[fault]
            self._in_window[fault] = seen + 1
            if seen % fault.every_n:
                continue
            self.injected[f"{name}:{fault.kind}"] += 1
            if fault.kind == "delay":
                self._late.setdefault(name, deque()).append((t_s + fault.delay_ms / 1000.0, msg))
                return ()
            if fault.kind == "drop":
                self.dropped += 1
            return self._corrupt(fault.kind, name, msg, previous)
        return (msg,)

    def _corrupt(self, kind: str, name: str, msg: can.Message, previous: can.Message | None):
        data = bytearray(msg.data)
        if kind == "drop":
            return ()
        if kind == "corrupt_crc":
            data[0] ^= 0xFF
        elif kind == "wrong_dlc":
            data = data[:-1]
        elif kind == "repeat_frame":
            data = bytearray(previous.data) if previous is not None else data
        elif kind == "skip_counter":
            spec = self._codec.spec(name)
            if spec.data_ids is not None:
                counter = ((data[1] & 0x0F) + SKIP_COUNTER_BY) % 16
                data[1] = (data[1] & 0xF0) | counter
                protected = apply_profile2_crc(bytes(data), spec.data_ids[counter])
                if protected is not None:  # cantools: None only for a payload too short for profile 2
                    data = bytearray(protected)
        return (can.Message(arbitration_id=msg.arbitration_id, data=bytes(data), is_extended_id=msg.is_extended_id,
                            timestamp=msg.timestamp),)


def check_faults(scenario, codec, node_faults_allowed: bool = False) -> None:
    """Refuse a scenario whose faults name a message the DBC lacks (``ConfigError`` naming ``faults[i]``), or
    that kills a node where the run cannot (``node_faults_allowed`` False: lockstep)."""
    FaultInjector(scenario.faults, codec, scenario.source)
    check_floods(scenario, codec)
    if not node_faults_allowed:
        refuse_node_faults(scenario)


class FaultInjectingBus(can.BusABC):
    """A node's bus behind the scenario's faults: ``send`` puts on ``bus`` what the faults of the frame's
    message leave of it at the node time of the frame (``clock.node_time_s``); receiving passes through.
    ``injected``: ``"MESSAGE:kind" -> frames`` affected; ``dropped``: frames not sent. Shutting it down shuts
    down the bus it wraps."""

    def __init__(self, bus: can.BusABC, faults: tuple[Fault, ...], codec, clock: FrameClock,
                 source: str = "scenario"):
        self.bus = bus
        self.clock = clock
        self.injector = FaultInjector(faults, codec, source)
        self._names = {spec.frame_id: name for name, spec in codec.specs.items()}
        self.channel_info = f"{bus.channel_info} (with faults)"
        super().__init__(channel=bus.channel_info)

    @property
    def injected(self) -> Counter:
        return self.injector.injected

    @property
    def dropped(self) -> int:
        return self.injector.dropped

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        name = self._names.get(msg.arbitration_id)
        t_s = self.clock.node_time_s
        frames = self.injector.due(t_s)
        for frame in frames:  # a delayed frame is on the wire now: its timestamp is this send's, as a log sees it
            frame.timestamp = msg.timestamp
        frames += (msg,) if name is None else self.injector.apply(name, msg, t_s)
        for frame in frames:
            self.bus.send(frame, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.bus.recv(timeout), True

    def shutdown(self) -> None:
        super().shutdown()
        self.bus.shutdown()


def with_faults(bus: can.BusABC, scenario, codec, clock: FrameClock) -> can.BusABC:
    """``bus`` behind the scenario's faults (a :class:`FaultInjectingBus`), or ``bus`` itself if it has none."""
    if not scenario.faults:
        return bus
    return FaultInjectingBus(bus, scenario.faults, codec, clock, scenario.source)


def injected_faults(*buses: can.BusABC) -> dict:
    """``{"MESSAGE:kind": frames}`` the buses' faults affected (empty without faults), keys sorted."""
    total: Counter = Counter()
    for bus in buses:
        if isinstance(bus, FaultInjectingBus):
            total.update(bus.injected)
    return dict(sorted(total.items()))


def frames_dropped(*buses: can.BusABC) -> int:
    """Frames the buses' ``drop`` faults kept off the wire."""
    return sum(bus.dropped for bus in buses if isinstance(bus, FaultInjectingBus))
