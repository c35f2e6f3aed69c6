"""CAN codec: the DBC is the single truth; frames encoded and decoded by layouts compiled from it, with AUTOSAR E2E.

cantools parses the DBC; each message's layout is compiled from it once (``tcc_can.frame_layout``: encoding
byte-identical to cantools', decoding identical; a message the compiler does not take is coded by cantools).
A frame is protected by AUTOSAR E2E profile 2 when its DBC message has the ``E2EDataIdBase`` attribute
(our own DBC attribute; DBC has no standard place for AUTOSAR data IDs). The profile-2 layout is fixed:
byte 0 is the CRC, the low nibble of byte 1 the alive counter (0..15). The DataIDList of 16 entries is
``(E2EDataIdBase + counter) & 0xFF``. The CRC itself is computed by the ``autosar-e2e`` package (import name
``e2e``, C; not ours), which gives cantools.autosar's CRC (``tests/test_codec_oracle.py``) ~20x cheaper.

Receive-side checks here are the per-frame ones (DLC, CRC, counter repeat / jump); the E2E
supervision state machine over many frames is a separate concern and builds on ``FrameReceiver``.
"""
from __future__ import annotations

import importlib.resources
import os
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import can
import cantools
from e2e.p02 import e2e_p02_check, e2e_p02_protect

from . import dbc_cache, e2e
from .frame_layout import FrameLayout, compile_layout

# The repository's dbc/ is installed as the data package ``tcc_can.dbc`` (pyproject.toml: package-dir).
DEFAULT_DBC_PATH = str(importlib.resources.files("tcc_can.dbc") / "tcc_hil.dbc")  # installed as files (pip)
E2E_ATTRIBUTE = "E2EDataIdBase"
COUNTER_MODULO = 16

# Reasons a received frame can be rejected; summary.json reports counts by these names.
REJECT_DLC = "dlc"
REJECT_CRC = "crc"
REJECT_COUNTER_REPEAT = "counter_repeat"
REJECT_SEQUENCE = "sequence"
REJECT_DECODE = "decode"
REJECT_PLAUSIBILITY = "plausibility"  # E2E-valid, but values no car can have (the receiving node's check)
# per-frame E2E check status for the supervision state machine (tcc_can.e2e)
CHECK_STATUS_BY_REJECT = {REJECT_DLC: e2e.ERROR, REJECT_CRC: e2e.ERROR, REJECT_DECODE: e2e.ERROR,
                          REJECT_COUNTER_REPEAT: e2e.REPEATED, REJECT_SEQUENCE: e2e.WRONGSEQUENCE,
                          REJECT_PLAUSIBILITY: e2e.ERROR}

# Reasons a received frame is ignored without being looked at (never decoded as one of ours); summary.json
# reports counts by these names. The bench's matrix is 11-bit only: an extended (29-bit) frame is never ours,
# whatever its ID's low bits say. Frames of DBC messages a node does not receive are ignored uncounted.
IGNORE_UNKNOWN_ID = "unknown_id"  # an 11-bit ID that is not in the DBC
IGNORE_EXTENDED_ID = "extended_id"  # a 29-bit ID
IGNORE_OWN_ID = "own_id"  # a frame of a message this node sends itself: another sender on the bus uses its ID
IGNORE_REASONS = (IGNORE_UNKNOWN_ID, IGNORE_EXTENDED_ID, IGNORE_OWN_ID)


def load_database(path: str = DEFAULT_DBC_PATH) -> cantools.database.can.Database:
    """Load the project DBC (raises ``ValueError`` naming the file if it cannot be parsed): from the parsed
    copy in ``tcc_can.dbc_cache`` when the file's bytes are those it was parsed from, else parsed and kept."""
    try:
        with open(path, "rb") as fh:
            key = dbc_cache.entry_key(fh.read(), os.path.splitext(path)[1])
    except OSError:  # not readable: cantools' attempt below says why, as without a cache
        key = None
    database = dbc_cache.load(key) if key is not None else None
    if database is None:
        database = _parse_database(path)
        if key is not None:
            dbc_cache.store(key, database)
    return database


def _parse_database(path: str) -> cantools.database.can.Database:
    try:
        database = cantools.database.load_file(path, strict=True)
    except FileNotFoundError:
        raise ValueError(f"{path}: DBC file not found") from None
    except Exception as exc:  # cantools raises several parse error types
        raise ValueError(f"{path}: cannot load DBC: {exc}") from exc
    if not isinstance(database, cantools.database.can.Database):  # e.g. a diagnostics (.cdd) file
        raise ValueError(f"{path}: not a CAN database")
    return database


def _e2e_data_ids(message) -> tuple[int, ...] | None:
    attributes = message.dbc.attributes if message.dbc is not None else {}
    if E2E_ATTRIBUTE not in attributes:
        return None
    base = int(attributes[E2E_ATTRIBUTE].value)
    return tuple((base + counter) & 0xFF for counter in range(COUNTER_MODULO))


@dataclass
class FrameSpec:
    """One DBC message prepared once: its cantools message, E2E data IDs, signal names and compiled layout
    (None: cantools codes it, ``frame_layout.compile_layout``)."""

    # a cantools.database.can.Message; Any because its annotations (bytes only, limits optional) are
    # narrower than what it takes at run time, and the per-frame path should not convert for the checker
    message: Any
    data_ids: tuple[int, ...] | None
    crc_signal: str | None
    counter_signal: str | None
    layout: FrameLayout | None = None
    # the 16 data IDs as profile 2's DataIDList (``autosar-e2e``'s argument), or None
    data_id_list: bytes | None = field(init=False)

    def __post_init__(self) -> None:
        self.data_id_list = None if self.data_ids is None else bytes(self.data_ids)

    def encode(self, values: dict[str, float]) -> bytes:
        """Payload of ``values`` (every signal present), as cantools' ``encode(scaling=True, strict=False)``."""
        if self.layout is not None:
            return self.layout.encode(values)
        return self.message.encode(values, scaling=True, strict=False)

    def decode(self, data: bytes | bytearray) -> dict:
        """Physical values of a payload of the message's length, as cantools' ``decode(decode_choices=False)``."""
        if self.layout is not None:
            return self.layout.decode(data)
        return self.message.decode(data, decode_choices=False, scaling=True)

    @property
    def name(self) -> str:
        return self.message.name

    @property
    def frame_id(self) -> int:
        return self.message.frame_id

    @property
    def cycle_time_ms(self) -> int | None:
        return self.message.cycle_time


def _prepare(message) -> FrameSpec:
    data_ids = _e2e_data_ids(message)
    crc_signal = counter_signal = None
    if data_ids is not None:
        for signal in message.signals:
            if signal.start == 0 and signal.length == 8:
                crc_signal = signal.name
            elif signal.start == 8 and signal.length == 4:
                counter_signal = signal.name
        if crc_signal is None or counter_signal is None:
            raise ValueError(f"DBC message {message.name}: E2E profile 2 needs a CRC signal at bits 0-7 "
                             "and a counter at bits 8-11")
    return FrameSpec(message, data_ids, crc_signal, counter_signal, compile_layout(message))


def standard_frame(frame_id: int, payload: bytes | bytearray, timestamp_s: float) -> can.Message:
    """``can.Message(arbitration_id=frame_id, data=payload, is_extended_id=False, timestamp=timestamp_s)``, slot by
    slot (``can.Message.__slots__``) rather than through ``__init__``'s keyword arguments: a bytearray payload
    is the frame's data, anything else copied into one; dlc its length; every other field the default."""
    msg = object.__new__(can.Message)  # can.Message has no __new__ of its own: a bare instance, slots unset
    msg.timestamp = timestamp_s
    msg.arbitration_id = frame_id
    msg.is_extended_id = False
    msg.is_remote_frame = False
    msg.is_error_frame = False
    msg.channel = None
    msg.data = data = payload if isinstance(payload, bytearray) else bytearray(payload)
    msg.dlc = len(data)
    msg.is_fd = False
    msg.is_rx = True
    msg.bitrate_switch = False
    msg.error_state_indicator = False
    return msg


class FrameSender:
    """Builds protected ``can.Message`` objects for one DBC message; keeps its alive counter."""

    def __init__(self, spec: FrameSpec):
        self.spec = spec
        self.counter = 0
        self._values: dict[str, float] = {s.name: 0 for s in spec.message.signals}
        self._encode = spec.layout.encode if spec.layout is not None else spec.encode
        self._data_id_list = spec.data_id_list
        # the E2E signals (both set where data_id_list is)
        self._counter_signal: str = spec.counter_signal or ""
        self._crc_signal: str = spec.crc_signal or ""
        self._frame_id = spec.frame_id
        # physical range of each signal, looked up once: values outside are clamped (and counted)
        self._limits = {s.name: (s.minimum, s.maximum) for s in spec.message.signals
                        if s.minimum is not None and s.maximum is not None}
        self.saturated = 0

    def build(self, values: dict[str, float], timestamp_s: float = 0.0) -> can.Message:
        """Encode ``values`` (physical units, DBC names) into a frame with counter and CRC.

        A value outside the DBC range is sent at the range limit, NaN as 0 (both counted in ``saturated``):
        a diverging estimate must not stop the node.
        """
        merged = self._values
        limits = self._limits
        for name, value in values.items():
            bounds = limits.get(name)
            if bounds is None:
                if value != value:  # NaN
                    value = 0
                    self.saturated += 1
            elif not bounds[0] <= value <= bounds[1]:  # outside the range, or NaN (no comparison holds)
                lo, hi = bounds
                value = 0 if value != value else (lo if value < lo else hi)
                self.saturated += 1
            merged[name] = value
        data_id_list = self._data_id_list
        if data_id_list is None:
            payload: bytes | bytearray = self._encode(merged)
        else:
            counter = self.counter
            merged[self._counter_signal] = counter
            merged[self._crc_signal] = 0
            payload = bytearray(self._encode(merged))
            e2e_p02_protect(payload, data_id_list, length=0, increment_counter=False)  # CRC into byte 0
            self.counter = (counter + 1) % COUNTER_MODULO
        return standard_frame(self._frame_id, payload, timestamp_s)

    def send(self, bus: can.BusABC, values: dict[str, float], timestamp_s: float) -> int:
        """Build the frame (timestamp ``timestamp_s``, s) and send it on ``bus``; returns 1, the frames handed
        to the bus. Whatever stands between the node and the wire (the bench's fault injection, its CAN log)
        is a ``can.BusABC`` wrapper around the bus."""
        bus.send(self.build(values, timestamp_s))
        return 1


@dataclass
class ReceiveStats:
    """Counts of received frames: accepted, rejected by reason, lost (counter gaps), ignored (all frames not
    looked at, also those of DBC messages the node does not receive), ignored by reason (``IGNORE_REASONS``:
    frames that do not belong on the bench's bus as this node sees it)."""

    accepted: int = 0
    ignored: int = 0
    lost: int = 0
    rejected_by_reason: Counter = field(default_factory=Counter)
    ignored_by_reason: Counter = field(default_factory=Counter)

    @property
    def rejected(self) -> int:
        return sum(self.rejected_by_reason.values())


class FrameReceiver:
    """Checks and decodes frames of the DBC messages it is asked for; everything else is ignored.

    ``max_delta_counter`` is the E2E profile-2 MaxDeltaCounter: a counter step of 1..max is accepted
    (a step > 1 counts its missing frames as lost), a step of 0 is a repeated frame, a larger step a wrong
    sequence (a gap or a jump: the counter cannot tell, so nothing is counted lost). A gap of 15 or 16
    frames reads as a repeat or as nothing; the E2E state machine and the input timeout catch those.
    Messages without a cycle time (event-triggered) get the CRC check only.

    Only standard (11-bit) frames are ours: an extended frame is ignored (``extended_id``) whatever its ID,
    so is an 11-bit ID outside ``known_ids`` (the DBC's; ``unknown_id``) or one of ``own_ids`` (what this
    node sends; ``own_id``). ``plausibility(name, values)``: the receiving node's check of a decoded frame's
    values, None if plausible, else why not; an implausible frame is rejected (``plausibility``), i.e. an
    E2E ERROR for the supervision state machine, like a bad CRC.
    """

    def __init__(self, specs: list[FrameSpec], max_delta_counter: int = 2, known_ids=None, own_ids=(),
                 plausibility=None):
        self._by_id = {spec.frame_id: spec for spec in specs}
        self._known_ids = frozenset(self._by_id if known_ids is None else known_ids) | frozenset(self._by_id)
        # per frame ID, what the per-frame checks read: (name, length, E2E DataIDList or None, whether the
        # counter's step is supervised, the decode function). Event-triggered messages (no cycle time in the
        # DBC, e.g. BENCH_Control): their senders come and go, so the counter is not supervised for sequence
        # (the CRC over the counter's data ID still is). The plausibility check is read at each frame.
        self._plans = {spec.frame_id: (spec.name, spec.message.length, spec.data_id_list, bool(spec.cycle_time_ms),
                                       spec.layout.decode if spec.layout is not None else spec.decode)
                       for spec in specs}
        self._own_ids = frozenset(own_ids)
        self._last_counter: dict[int, int] = {}
        self._status: dict[str, str] = {}  # newest check status per message since take_status()
        self._last_reject = e2e.ERROR
        self.max_delta_counter = max_delta_counter
        self.plausibility = plausibility
        self.last_implausibility: str | None = None  # why the newest implausible frame was rejected
        self.stats = ReceiveStats()

    def take_status(self, name: str) -> str:
        """E2E check status of the newest frame of ``name`` since the last call (``NONEWDATA`` if none)."""
        return self._status.pop(name, e2e.NONEWDATA)

    def decode(self, msg: can.Message) -> tuple[str, dict] | None:
        """Return ``(message_name, physical_values)`` or ``None`` if ignored or rejected."""
        if msg.is_extended_id:
            self._ignore(IGNORE_EXTENDED_ID)
            return None
        frame_id = msg.arbitration_id
        plan = self._plans.get(frame_id)
        if plan is None:
            if msg.is_error_frame or msg.is_remote_frame:
                self.stats.ignored += 1
            elif frame_id in self._own_ids:
                self._ignore(IGNORE_OWN_ID)
            elif frame_id not in self._known_ids:
                self._ignore(IGNORE_UNKNOWN_ID)
            else:  # a DBC message for the other nodes
                self.stats.ignored += 1
            return None
        if msg.is_error_frame or msg.is_remote_frame:
            self.stats.ignored += 1
            return None
        name, length, data_id_list, sequence_checked, decode = plan
        data = msg.data
        result = None
        if len(data) != length:
            self._reject(REJECT_DLC)
        elif data_id_list is None or self._counter_ok(data, data_id_list, frame_id, sequence_checked):
            try:
                values = decode(data)
            except Exception:  # cantools raises various errors on malformed payloads
                self._reject(REJECT_DECODE)
            else:
                plausibility = self.plausibility
                problem = None if plausibility is None else plausibility(name, values)
                if problem is None:
                    self.stats.accepted += 1
                    result = name, values
                else:
                    self.last_implausibility = problem
                    self._reject(REJECT_PLAUSIBILITY)
        self._status[name] = e2e.OK if result is not None else self._last_reject
        return result

    def _ignore(self, reason: str) -> None:
        self.stats.ignored += 1
        self.stats.ignored_by_reason[reason] += 1

    def _reject(self, reason: str) -> None:
        self.stats.rejected_by_reason[reason] += 1
        self._last_reject = CHECK_STATUS_BY_REJECT[reason]

    def _counter_ok(self, data: bytes | bytearray, data_id_list: bytes, frame_id: int,
                    sequence_checked: bool) -> bool:
        """The profile-2 CRC and, for a cyclic message, the alive counter's step; a failed check is rejected
        (counted by reason) and returns False. A step of 2..max counts the frames between as lost."""
        if not e2e_p02_check(data, data_id_list, length=0):
            self._reject(REJECT_CRC)
            return False
        counter = data[1] & 0x0F
        last = self._last_counter.get(frame_id)
        self._last_counter[frame_id] = counter
        if last is not None and sequence_checked:  # event messages: CRC only
            delta = (counter - last) % COUNTER_MODULO
            if delta == 0:
                self._reject(REJECT_COUNTER_REPEAT)
                return False
            if delta > self.max_delta_counter:
                self._reject(REJECT_SEQUENCE)  # a gap or a jump: a 4-bit counter cannot tell which
                return False
            self.stats.lost += delta - 1
        return True


class Codec:
    """The project's CAN matrix: look messages up once, hand out senders and receivers."""

    def __init__(self, database):
        self.database = database
        self.specs = {m.name: _prepare(m) for m in database.messages}

    @classmethod
    def from_dbc(cls, path: str = DEFAULT_DBC_PATH) -> Codec:
        return cls(load_database(path))

    def spec(self, name: str) -> FrameSpec:
        try:
            return self.specs[name]
        except KeyError:
            raise ValueError(f"DBC has no message named {name!r}") from None

    def sender(self, name: str) -> FrameSender:
        return FrameSender(self.spec(name))

    def receiver(self, names: list[str], max_delta_counter: int = 2, sends=(), plausibility=None) -> FrameReceiver:
        """A receiver of the messages ``names``; ``sends``: the messages the receiving node sends itself (a frame
        of theirs on the bus comes from another sender); ``plausibility``: see ``FrameReceiver``."""
        return FrameReceiver([self.spec(n) for n in names], max_delta_counter,
                             known_ids={spec.frame_id for spec in self.specs.values()},
                             own_ids={self.spec(n).frame_id for n in sends}, plausibility=plausibility)

    def bitrate(self) -> int:
        attributes = self.database.dbc.attributes if self.database.dbc else {}
        return int(attributes["Baudrate"].value) if "Baudrate" in attributes else 500_000
