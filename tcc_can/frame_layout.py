"""Frame layouts compiled once from the DBC: a message's signals encoded and decoded with integer operations.

cantools parses the DBC and stays the source of truth for every layout (and the oracle of
``tests/test_codec_oracle.py``: byte-identical encoding, identical decoding). When a message is loaded, each
signal's start bit, length, byte order, signedness, scale and offset are read from its cantools ``Signal``
and turned into a shift and a mask on the payload read as one integer, so encoding a frame is a few ``|``
and ``<<`` and decoding a few ``>>`` and ``&``: no bitstruct format, no per-signal conversion object.

The conversions are cantools' own, case by case (``cantools.database.conversion``): an identity signal
(scale 1, offset 0) is ``round(value)`` and decodes to the raw ``int``; integer scale and offset (a
``LinearIntegerConversion``) keep integer arithmetic; any other is ``round((value - offset) / scale)``
and decodes to ``raw * scale + offset`` (a ``float``). Only what cantools would encode is encoded here:
a raw value outside its signal's bits, or anything that does not convert, goes to cantools
(``Message.encode``), which raises its own error, so the behaviour stays cantools' exactly.

A message with a float signal, a multiplexer or a container is not compiled (``compile_layout`` returns
None) and its codec uses cantools itself.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from cantools.database.conversion import BaseConversion, IdentityConversion, LinearIntegerConversion

# conversion kinds, as cantools' factory chooses them (BaseConversion.factory)
IDENTITY, LINEAR_INTEGER, LINEAR = 0, 1, 2


@dataclass(frozen=True)
class SignalLayout:
    """One signal's place and scaling. ``shift``: bit of the raw value's LSB in the payload read as an
    integer (little-endian for Intel signals, big-endian for Motorola ones); ``mask``: ``2**length - 1``;
    ``raw_min``/``raw_max``: what the signal's bits hold (two's complement if ``signed``)."""

    name: str
    little_endian: bool
    shift: int
    length: int
    signed: bool
    kind: int
    scale: float | int
    offset: float | int

    @property
    def mask(self) -> int:
        return (1 << self.length) - 1

    @property
    def raw_min(self) -> int:
        return -(1 << (self.length - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        return (1 << (self.length - 1)) - 1 if self.signed else (1 << self.length) - 1


def _signal_layout(signal, length_bytes: int) -> SignalLayout:
    conversion = signal.conversion
    # the conversion cantools applies once choices are set aside (NamedSignalConversion wraps this one)
    effective = BaseConversion.factory(scale=conversion.scale, offset=conversion.offset, choices=None,
                                       is_float=conversion.is_float)
    if isinstance(effective, IdentityConversion):
        kind = IDENTITY
    elif isinstance(effective, LinearIntegerConversion):
        kind = LINEAR_INTEGER
    else:
        kind = LINEAR
    if signal.byte_order == "little_endian":
        shift, little = signal.start, True
    else:  # Motorola: ``start`` is the MSB in sawtooth numbering; count from the big-endian integer's LSB
        msb_from_top = 8 * (signal.start // 8) + (7 - signal.start % 8)
        shift, little = 8 * length_bytes - (msb_from_top + signal.length), False
    return SignalLayout(signal.name, little, shift, signal.length, bool(signal.is_signed), kind,
                        effective.scale, effective.offset)


class FrameLayout:
    """A message's signals compiled for ``encode(values) -> bytes`` and ``decode(data) -> dict``, equal to
    cantools' ``Message.encode(values, scaling=True, strict=False)`` and ``Message.decode(data,
    decode_choices=False, scaling=True)`` (signals in the DBC's order)."""

    def __init__(self, message, signals: tuple[SignalLayout, ...]):
        self.message = message
        self.length = message.length
        self.signals = signals
        self._has_big_endian = any(not s.little_endian for s in signals)
        # one tuple per signal, in the order of the hot loops below
        self._encode_plan = tuple((s.name, s.kind, s.scale, s.offset, s.raw_min, s.raw_max, s.mask, s.shift,
                                   s.little_endian) for s in signals)
        self._decode_plan = tuple((s.name, s.shift, s.mask, (1 << (s.length - 1)) if s.signed else 0,
                                   1 << s.length, s.scale, s.offset, s.little_endian) for s in signals)

    def encode(self, values: Mapping[str, float]) -> bytes:
        """The payload of ``values`` (physical units, every signal of the message present)."""
        little = big = 0
        try:
            for name, kind, scale, offset, raw_min, raw_max, mask, shift, is_little in self._encode_plan:
                value = values[name]
                if kind == LINEAR:
                    raw = round((value - offset) / scale)
                elif kind == IDENTITY:
                    raw = round(value)
                else:  # LinearIntegerConversion.numeric_scaled_to_raw: exact when the step divides
                    shifted = value - offset
                    quotient, remainder = divmod(shifted, scale)
                    raw = round(quotient if remainder == 0 else shifted / scale)
                if not raw_min <= raw <= raw_max:
                    return self._cantools_encode(values)
                if is_little:
                    little |= (raw & mask) << shift
                else:
                    big |= (raw & mask) << shift
        except (TypeError, ValueError, OverflowError):  # not a number cantools would take: its own error
            return self._cantools_encode(values)
        if self._has_big_endian:
            little |= int.from_bytes(big.to_bytes(self.length, "big"), "little")
        return little.to_bytes(self.length, "little")

    def _cantools_encode(self, values: Mapping[str, float]) -> bytes:
        return self.message.encode(dict(values), scaling=True, strict=False)

    def decode(self, data: bytes | bytearray) -> dict:
        """Physical values of a payload of the message's length (cantools' types: ``int`` for identity and
        integer conversions, else ``float``)."""
        little = int.from_bytes(data, "little")
        big = int.from_bytes(data, "big") if self._has_big_endian else 0
        out = {}
        for name, shift, mask, sign_bit, modulo, scale, offset, is_little in self._decode_plan:
            raw = ((little if is_little else big) >> shift) & mask
            if raw & sign_bit:
                raw -= modulo
            out[name] = raw * scale + offset
        return out


def compile_layout(message) -> FrameLayout | None:
    """``message``'s layout, or None where cantools must do the work (float signals, multiplexed or
    container messages)."""
    if message.is_container or message.is_multiplexed() or any(s.conversion.is_float for s in message.signals):
        return None
    return FrameLayout(message, tuple(_signal_layout(s, message.length) for s in message.signals))

