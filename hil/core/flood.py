"""The ``flood`` fault: a foreign sender puts frames of IDs that are not the bench's on its bus, as fast as a
scenario asks and no faster than the bus's bitrate can carry.

A scenario's ``faults:`` may hold entries ``{kind: flood, from_s, to_s, rate_hz, ids: [0x700], dlc: 8,
payload: [0xAA, ...]}`` (``ids``, ``dlc``, ``payload`` optional: 0x7FF, 8, zeros). The flood is a third client
on the bench's bus (:class:`FloodSender`): in lockstep the engine calls it once a TCU cycle, in a real-time
run (``hil run``) the parent runs it in a thread on its own connection to the bus, paced to the cycle.

The bus is modelled as a shared time budget per cycle (a *slot* of ``cycle_s``): ``bitrate * cycle_s`` bits
(5,000 at 500 kbit/s and 10 ms). Every frame is charged its worst-case length (standard 11-bit frame with the
most stuff bits it can have, interframe space included: ``frame_bits``, 135 bits for 8 bytes, 95 for 4).
Arbitration by ID: a flood's IDs must be above every bench ID (refused otherwise), so the bench's frames win
every arbitration and take their bits of the slot first; the flood gets what is left, up to ``rate_hz``
frames/s (fractions carried from slot to slot). What does not fit is dropped at the flooding sender, not
queued: a sender that keeps losing arbitration with a full queue loses frames, and a queue carried over would
only delay the bench's frames of the next slot, which no bus with the bench's IDs winning does.
The loopback transports (``virtual``, python-can-remote) have no bitrate: this pacing is what keeps the flood
to a real bus's load. Counted in ``faults_injected`` as ``FLOOD:flood`` (frames sent; what did not fit is
not injected).
"""
from __future__ import annotations

import math
import threading
import time
from collections import Counter
from dataclasses import dataclass

import can

from hil.core.config_loader import ConfigError, checked_time_s

FLOOD_KIND = "flood"
FLOOD_KEYS = ("kind", "from_s", "to_s", "rate_hz", "ids", "dlc", "payload")
DEFAULT_FLOOD_ID = 0x7FF
MAX_STANDARD_ID = 0x7FF
FLOOD_FAULT_KEY = "FLOOD:flood"
TIME_TOLERANCE_S = 1e-6


def frame_bits(dlc: int, extended: bool = False) -> int:
    """Worst-case bits of a data frame of ``dlc`` bytes on the wire, 3 bits of interframe space included:
    standard (11-bit ID): 47 + 8 dlc fixed bits and one stuff bit per 4 of the 34 + 8 dlc stuffed bits after
    the first (111 + 24 = 135 for 8 bytes); extended (29-bit ID): 67 + 8 dlc and (54 + 8 dlc - 1) // 4."""
    if extended:
        return 67 + 8 * dlc + (54 + 8 * dlc - 1) // 4
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


@dataclass(frozen=True)
class Flood:
    """Frames of ``ids`` (in turn), ``dlc`` bytes of ``payload``, at ``rate_hz`` frames/s in ``from_s <= t <
    to_s`` (node time, s); ``index``: its place in ``faults:``."""

    from_s: float
    to_s: float
    rate_hz: float
    ids: tuple[int, ...] = (DEFAULT_FLOOD_ID,)
    dlc: int = 8
    payload: bytes = bytes(8)
    index: int = 0


def is_flood(item) -> bool:
    """Whether a ``faults:`` entry is a flood (not a fault of one of the bench's messages)."""
    return isinstance(item, dict) and item.get("kind") == FLOOD_KIND


def _number(value, where: str, minimum: float, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < minimum or (strict and value == minimum):
        raise ConfigError(f"{where}: expected a finite number {'>' if strict else '>='} {minimum:g}, got {value!r}")
    return float(value)


def floods_from_list(data, source: str) -> tuple[Flood, ...]:
    """The floods of a scenario's ``faults:`` list; a bad entry is a ``ConfigError`` naming ``faults[i].key``."""
    if not isinstance(data, (list, tuple)):
        return ()  # None, or a malformed list that faults_from_list reports
    out = []
    for i, item in enumerate(data):
        if not is_flood(item):
            continue
        where = f"{source}: faults[{i}]"
        unknown = sorted(set(item) - set(FLOOD_KEYS))
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key for kind flood (known: {', '.join(FLOOD_KEYS)})")
        for key in ("from_s", "to_s", "rate_hz"):
            if key not in item:
                raise ConfigError(f"{where}.{key}: missing")
        from_s = checked_time_s(item["from_s"], f"{where}.from_s")
        to_s = checked_time_s(item["to_s"], f"{where}.to_s")
        if to_s <= from_s:
            raise ConfigError(f"{where}.to_s: must be after from_s ({from_s:g} s)")
        rate_hz = _number(item["rate_hz"], f"{where}.rate_hz", 0.0, strict=True)
        ids = item.get("ids", [DEFAULT_FLOOD_ID])
        ids = [ids] if isinstance(ids, int) and not isinstance(ids, bool) else ids
        if not isinstance(ids, (list, tuple)) or not ids or not all(
                isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= MAX_STANDARD_ID for v in ids):
            raise ConfigError(f"{where}.ids: expected a list of 11-bit IDs (0..0x7FF), got {ids!r}")
        dlc = item.get("dlc", 8)
        if isinstance(dlc, bool) or not isinstance(dlc, int) or not 0 <= dlc <= 8:
            raise ConfigError(f"{where}.dlc: expected an integer 0..8, got {dlc!r}")
        payload = item.get("payload", [0] * dlc)
        if not isinstance(payload, (list, tuple)) or len(payload) != dlc or not all(
                isinstance(b, int) and not isinstance(b, bool) and 0 <= b <= 255 for b in payload):
            raise ConfigError(f"{where}.payload: expected {dlc} bytes (0..255), got {payload!r}")
        out.append(Flood(from_s, to_s, rate_hz, tuple(ids), dlc, bytes(payload), i))
    return tuple(out)


def check_floods(scenario, codec) -> None:
    """Refuse a flood with an ID of the bench's or below its highest (the model lets the bench win every
    arbitration: a lower foreign ID would win instead, and starve the bench, which it does not model)."""
    bench_ids = {spec.frame_id for spec in codec.specs.values()}
    highest = max(bench_ids)
    for flood in getattr(scenario, "floods", ()):
        for flood_id in flood.ids:
            if flood_id <= highest:
                raise ConfigError(f"{scenario.source}: faults[{flood.index}].ids: 0x{flood_id:X} is not above the "
                                  f"bench's highest ID 0x{highest:X} (a flood must lose every arbitration to "
                                  "the bench's frames)")


class FloodSender:
    """The floods of a scenario sent on ``bus`` (a client of its own on the bench's bus, which receives the
    bench's frames): ``slot(t_s)`` once a cycle charges the bench frames received since the last slot to the
    slot's budget (``bitrate * slot_s`` bits) and sends what of each active flood fits in the rest.
    ``injected``: ``{FLOOD:flood: frames sent}``; ``not_sent``: frames that did not fit."""

    def __init__(self, bus: can.BusABC, floods: tuple[Flood, ...], bitrate: int, slot_s: float):
        self.bus = bus
        self.floods = floods
        self.slot_bits = bitrate * slot_s
        self.slot_s = slot_s
        self._owed = [0.0] * len(floods)  # frames/s * s: what each flood asked for and was not yet sent
        self._next_id = [0] * len(floods)
        self.injected: Counter = Counter()
        self.not_sent = 0  # frames the floods asked for that did not fit in their slot (dropped)
        self.bench_bits_last_slot = 0.0  # bits the frames received in the last slot took

    def drain_bench_bits(self) -> int:
        """The worst-case bits of the frames received since the last call (the bench's, and any other's)."""
        bits = 0
        while True:
            msg = self.bus.recv(0.0)
            if msg is None:
                return bits
            bits += frame_bits(len(msg.data), msg.is_extended_id)

    def slot(self, t_s: float) -> int:
        """The slot at node time ``t_s`` (s): the frames sent (all floods)."""
        bits_left = self.slot_bits - self.drain_bench_bits()
        self.bench_bits_last_slot = self.slot_bits - bits_left
        sent_total = 0
        for i, flood in enumerate(self.floods):
            if not flood.from_s - TIME_TOLERANCE_S <= t_s < flood.to_s - TIME_TOLERANCE_S:
                self._owed[i] = 0.0
                continue
            self._owed[i] += flood.rate_hz * self.slot_s
            wanted = int(self._owed[i] + 1e-9)
            self._owed[i] -= wanted
            fits = max(0, int(bits_left // frame_bits(flood.dlc)))
            n = min(wanted, fits)
            for _ in range(n):
                frame_id = flood.ids[self._next_id[i] % len(flood.ids)]
                self._next_id[i] += 1
                self.bus.send(can.Message(arbitration_id=frame_id, data=flood.payload, is_extended_id=False,
                                          timestamp=t_s))
            bits_left -= n * frame_bits(flood.dlc)
            sent_total += n
            self.injected[FLOOD_FAULT_KEY] += n
            self.not_sent += wanted - n
        return sent_total

    def counts(self) -> dict:
        """``faults_injected`` entries of the floods (none before a flood sent a frame)."""
        return {key: n for key, n in sorted(self.injected.items()) if n}

    def shutdown(self) -> None:
        self.bus.shutdown()


class FloodThread:
    """A :class:`FloodSender` in real time: a thread calls ``slot`` every ``slot_s`` of wall time (no catch-up
    after a stall: a late slot is one slot) at the node time ``node_time_s()`` (s; None until the TCU's cycle
    0 is known: nothing is sent before, the frames received then are no slot's of the run)."""

    def __init__(self, sender: FloodSender, node_time_s):
        self.sender = sender
        self._node_time_s = node_time_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="flood", daemon=True)
        self.error: str | None = None

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        period = self.sender.slot_s
        next_due = time.monotonic()
        try:
            while not self._stop.is_set():
                t_s = self._node_time_s()
                if t_s is None:
                    self.sender.drain_bench_bits()
                else:
                    self.sender.slot(t_s)
                next_due = max(next_due + period, time.monotonic())
                self._stop.wait(max(0.0, next_due - time.monotonic()))
        except (can.CanError, OSError) as exc:  # the bus went away: the nodes report that themselves
            self.error = str(exc)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
