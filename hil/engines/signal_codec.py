"""The batch engine's CAN I/O without frames: signals quantised exactly as the DBC's compiled layouts code them.

The nodes (``plant_sim.node.PlantNode``, ``tcu_emulator.node.TcuNode``) are given a codec and a bus when they
are built and call only ``codec.sender(name).send(bus, values, t_s)``, ``codec.receiver(...).decode(item)`` /
``take_status(name)`` and ``bus.recv()``. :class:`SignalCodec` hands them objects with that interface that build
no frame: a sender turns ``values`` into what a receiver of the real frame decodes (the range clamp and NaN
rule of ``tcc_can.codec.FrameSender``, then the raw value of ``tcc_can.frame_layout``'s compiled layout — the
same arithmetic, signal by signal: ``round((value - offset) / scale)`` or its identity and integer cases — and
its physical value ``raw * scale + offset``), and puts ``(message, values)`` on a :class:`SignalChannel`; a
receiver takes those, runs the receiving node's own plausibility check on them and reports every accepted one
as an E2E check ``OK``. ``tests/test_batch_engine.py`` checks the quantisation against the codec's frames.

Not modelled (by construction): CRC, alive counter, DLC, frame bytes, bus timing and arbitration, frames of a
message no node receives (``TCU_Observer``, ``BENCH_PressureSensor``: not even quantised), foreign frames, CAN
logs. Every sent value arrives, in send order, in the same cycle; the E2E state machines still run, on ``OK``
statuses only.
"""
from __future__ import annotations

from collections import deque

from tcc_can import e2e
from tcc_can.codec import REJECT_PLAUSIBILITY, Codec, FrameSpec, ReceiveStats
from tcc_can.frame_layout import IDENTITY, LINEAR


class SignalQuantiser:
    """``quantise(values)``: the physical values a receiver decodes from the frame ``FrameSender`` builds of
    ``values`` (a dict of every signal of the message but its CRC and counter). ``saturated`` counts the values
    clamped to their DBC range or sent as 0 for NaN, as ``FrameSender.saturated``."""

    def __init__(self, spec: FrameSpec):
        layout = spec.layout
        if layout is None:  # float or multiplexed signals: cantools codes them (no such message in the matrix)
            raise ValueError(f"DBC message {spec.name}: no compiled layout, the batch engine cannot quantise it")
        limits = {s.name: (s.minimum, s.maximum) for s in spec.message.signals
                  if s.minimum is not None and s.maximum is not None}
        # per signal: name, conversion kind, scale, offset, raw range, DBC range (None: unlimited)
        self._plan = tuple((s.name, s.kind, s.scale, s.offset, s.raw_min, s.raw_max, *limits.get(s.name, (None, None)))
                           for s in layout.signals if s.name not in (spec.crc_signal, spec.counter_signal))
        self.name = spec.name
        self.saturated = 0

    @property
    def plan(self) -> tuple:
        """Per signal: name, conversion kind, scale, offset, raw range, DBC range (None: unlimited)."""
        return self._plan

    def quantise(self, values: dict) -> dict:
        out = {}
        for name, kind, scale, offset, raw_min, raw_max, lo, hi in self._plan:
            value = values[name]
            if value != value:  # NaN: sent as 0 (FrameSender.build)
                value = 0
                self.saturated += 1
            elif lo is not None and not lo <= value <= hi:
                value = lo if value < lo else hi
                self.saturated += 1
            if kind == LINEAR:  # FrameLayout.encode, case by case
                raw = round((value - offset) / scale)
            elif kind == IDENTITY:
                raw = round(value)
            else:  # LINEAR_INTEGER
                shifted = value - offset
                quotient, remainder = divmod(shifted, scale)
                raw = round(quotient if remainder == 0 else shifted / scale)
            if not raw_min <= raw <= raw_max:  # the codec would hand it to cantools, which raises
                raise ValueError(f"{self.name}.{name} {value!r}: raw value {raw} outside the signal's bits")
            out[name] = raw if kind == IDENTITY else raw * scale + offset  # FrameLayout.decode
        return out


class SignalChannel:
    """The wire of a batch run: ``open()`` gives a node its handle; ``(message, values)`` sent on one handle
    reach every other handle, in send order (one thread: nothing is ever waited for)."""

    def __init__(self) -> None:
        self.handles: list[SignalBus] = []

    def open(self) -> SignalBus:
        handle = SignalBus(self)
        self.handles.append(handle)
        return handle


class SignalBus:
    """One node's handle on a :class:`SignalChannel`: ``send(item)``, ``recv(timeout) -> item | None`` (None at
    once when nothing waits), ``shutdown()``."""

    def __init__(self, channel: SignalChannel):
        self.channel = channel
        self.queue: deque[tuple[str, dict]] = deque()

    def send(self, item: tuple[str, dict]) -> None:
        for handle in self.channel.handles:
            if handle is not self:
                handle.queue.append(item)

    def recv(self, timeout: float | None = None) -> tuple[str, dict] | None:
        queue = self.queue
        return queue.popleft() if queue else None

    def shutdown(self) -> None:
        if self in self.channel.handles:
            self.channel.handles.remove(self)


class SignalSender:
    """``FrameSender``'s interface without the frame: ``send(bus, values, t_s)`` puts the quantised values on
    ``bus`` when some node receives the message (else only counts it); returns 1, the 'frames' handed on."""

    def __init__(self, quantiser: SignalQuantiser, received: set[str]):
        self.quantiser = quantiser
        self._received = received  # the messages any receiver of this codec takes (filled as nodes are built)

    @property
    def saturated(self) -> int:
        return self.quantiser.saturated

    def send(self, bus: SignalBus, values: dict, timestamp_s: float) -> int:
        quantiser = self.quantiser
        if quantiser.name in self._received:
            bus.send((quantiser.name, quantiser.quantise(values)))
        return 1


class SignalReceiver:
    """``FrameReceiver``'s interface for :class:`SignalBus` items: ``decode(item) -> (message, values) | None``
    (its messages only; the node's ``plausibility(name, values)`` rejects as ``FrameReceiver`` does, an E2E
    ``ERROR``), ``take_status(name)`` (``OK`` for an accepted item since the last call, else ``NONEWDATA`` or
    ``ERROR``), ``stats`` (accepted, rejected by reason; nothing is ever lost or ignored by reason)."""

    def __init__(self, names: list[str], plausibility=None):
        self._names = frozenset(names)
        self.plausibility = plausibility
        self._status: dict[str, str] = {}
        self.last_implausibility: str | None = None
        self.stats = ReceiveStats()

    def take_status(self, name: str) -> str:
        return self._status.pop(name, e2e.NONEWDATA)

    def decode(self, item: tuple[str, dict]) -> tuple[str, dict] | None:
        name, values = item
        if name not in self._names:
            self.stats.ignored += 1
            return None
        if self.plausibility is not None:
            problem = self.plausibility(name, values)
            if problem is not None:
                self.last_implausibility = problem
                self.stats.rejected_by_reason[REJECT_PLAUSIBILITY] += 1
                self._status[name] = e2e.ERROR
                return None
        self.stats.accepted += 1
        self._status[name] = e2e.OK
        return item


class SignalCodec:
    """The codec interface the nodes use (``spec``, ``sender``, ``receiver``, ``bitrate``) over a real
    ``tcc_can.codec.Codec`` (the DBC and its compiled layouts), coding signals instead of frames. One per run:
    its senders skip the messages none of its receivers takes."""

    def __init__(self, codec: Codec):
        self.codec = codec
        self._received: set[str] = set()

    def spec(self, name: str) -> FrameSpec:
        return self.codec.spec(name)

    def sender(self, name: str) -> SignalSender:
        return SignalSender(SignalQuantiser(self.codec.spec(name)), self._received)

    def receiver(self, names: list[str], max_delta_counter: int = 2, sends=(), plausibility=None) -> SignalReceiver:
        for name in names:
            self.codec.spec(name)
        self._received.update(names)
        return SignalReceiver(names, plausibility)

    def bitrate(self) -> int:
        return self.codec.bitrate()
