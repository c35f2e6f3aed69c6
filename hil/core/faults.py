"""Fault injection on the bench's CAN wire: what a node sends can be dropped or corrupted in a time window.

A scenario lists faults (``faults:``); every node passes each frame it sends through the injector, which
returns the frames that really go on the bus (and into ``can.blf``, so the log shows the wire, faults
included). The sender's alive counter keeps running under a dropped frame, as in a real ECU whose frame is
lost. Kinds (what the receiver's E2E check then sees):

    drop          the frame is not sent                                  -> NONEWDATA, a counter gap
    corrupt_crc   the CRC byte is inverted                               -> ERROR (crc)
    wrong_dlc     the last byte is cut off                               -> ERROR (dlc)
    repeat_frame  the last frame sent is sent again (a frozen sender)     -> REPEATED (stale data)
    skip_counter  the counter is 4 ahead (CRC recomputed, it is valid)   -> WRONGSEQUENCE where it jumps:
                  at the first affected frame and at the next one sent normally (with every_n > 1: each)

``every_n``: only every n-th frame of the message inside ``[from_s, to_s)`` (1: all of them).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import can
from cantools.autosar.end_to_end import apply_profile2_crc

from hil.core.config_loader import ConfigError

FAULT_KINDS = ("drop", "corrupt_crc", "wrong_dlc", "repeat_frame", "skip_counter")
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


FAULT_KEYS = ("message", "kind", "from_s", "to_s", "every_n")


def faults_from_list(data, source: str) -> tuple[Fault, ...]:
    """Parse a scenario's ``faults:`` list; a bad entry is a ``ConfigError`` naming ``faults[i].key``."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise ConfigError(f"{source}: faults: expected a list of mappings (message, kind, from_s, to_s)")
    out = []
    for i, item in enumerate(data):
        where = f"{source}: faults[{i}]"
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
            raise ConfigError(f"{where}.kind: {item['kind']!r} is not one of {', '.join(FAULT_KINDS)}")
        times = {}
        for key in ("from_s", "to_s"):
            value = item[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0 \
                    or value == float("inf"):
                raise ConfigError(f"{where}.{key}: expected a time >= 0 s, got {value!r}")
            times[key] = float(value)
        if times["to_s"] <= times["from_s"]:
            raise ConfigError(f"{where}.to_s: must be after from_s ({times['from_s']:g} s)")
        every_n = item.get("every_n", 1)
        if isinstance(every_n, bool) or not isinstance(every_n, int) or every_n < 1:
            raise ConfigError(f"{where}.every_n: expected an integer >= 1, got {every_n!r}")
        out.append(Fault(item["message"], item["kind"], times["from_s"], times["to_s"], every_n))
    return tuple(out)


class FaultInjector:
    """Applies the faults of the messages one node sends. ``apply(name, msg, t_s)`` -> frames to send."""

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
        self.injected: Counter = Counter()  # "MESSAGE:kind" -> frames affected

    def apply(self, name: str, msg: can.Message, t_s: float) -> tuple[can.Message, ...]:
        faults = self._by_message.get(name)
        if not faults:
            return (msg,)
        out = self._apply(faults, name, msg, t_s)
        if out:
            self._previous[name] = out[-1]  # what really went on the wire
        return out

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
                data = bytearray(apply_profile2_crc(bytes(data), spec.data_ids[counter]))
        return (can.Message(arbitration_id=msg.arbitration_id, data=bytes(data), is_extended_id=msg.is_extended_id,
                            timestamp=msg.timestamp),)


def fault_injector(scenario, codec) -> FaultInjector | None:
    """The scenario's faults (``faults:``) as an injector, or None; each node applies those of what it sends."""
    return FaultInjector(scenario.faults, codec, scenario.source) if scenario.faults else None
