"""Frame layouts compiled once from the DBC: a message's signals encoded and decoded with integer operations.

cantools parses the DBC and stays the source of truth for every layout (and the oracle of
``tests/test_codec_oracle.py``: byte-identical encoding, identical decoding). When a message is loaded, each
signal's start bit, length, byte order, signedness, scale and offset are read from its cantools ``Signal``
and turned into a shift and a mask on the payload read as one integer, so encoding a frame is a few ``|``
and ``<<`` and decoding a few ``>>`` and ``&``: no bitstruct format, no per-signal conversion object. The
message's encoder and decoder are written out as Python source with those numbers in it and compiled once
(no loop over the signals per frame).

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

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import CodeType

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
    decode_choices=False, scaling=True)`` (signals in the DBC's order).

    Both are straight-line functions generated for the message when it is loaded (``_encoder_source``,
    ``_decoder_source``: one statement per signal, its shift, mask, range, scale and offset written in as
    constants), so the per-frame path runs no loop over signals and looks nothing up but the values."""

    def __init__(self, message, signals: tuple[SignalLayout, ...]):
        self.message = message
        self.length = message.length
        self.signals = signals
        self._has_big_endian = any(not s.little_endian for s in signals)
        self.encode: Callable[[Mapping[str, float]], bytes] = _compile(
            _encoder_source(signals, self.length), "encode", {"_cantools_encode": self._cantools_encode})
        """The payload of ``values`` (physical units, every signal of the message present)."""
        self.decode: Callable[[bytes | bytearray], dict] = _compile(
            _decoder_source(signals, self._has_big_endian), "decode", {})
        """Physical values of a payload of the message's length (cantools' types: ``int`` for identity and
        integer conversions, else ``float``)."""

    def _cantools_encode(self, values: Mapping[str, float]) -> bytes:
        return self.message.encode(dict(values), scaling=True, strict=False)


def _compile(source: str, name: str, namespace: dict) -> Callable:
    """The function ``name`` that ``source`` defines, its globals ``namespace``."""
    exec(_code_of(source), namespace)  # noqa: S102 -- our own generated source, from the DBC's numbers only
    return namespace[name]


@functools.lru_cache(maxsize=1024)
def _code_of(source: str) -> CodeType:
    """``source`` compiled, once per process: compiling costs ~0.3 ms a message, every codec after the first
    (a run builds its own) reuses the code (a pure function of the source; nothing else is kept)."""
    return compile(source, "<frame_layout>", "exec")


def _encoder_source(signals: tuple[SignalLayout, ...], length: int) -> str:
    """``def encode(values)``: per signal, its raw value by the conversion cantools applies (a raw value outside
    the signal's bits, or a value that does not convert: cantools encodes, and raises its own error), then
    the raw values shifted into the payload read as one integer (Motorola ones through the big-endian one)."""
    lines = ["def encode(values):", "    try:"]
    little: list[str] = []
    big: list[str] = []
    for i, s in enumerate(signals):
        lines.append(f"        value = values[{s.name!r}]")
        if s.kind == LINEAR:
            lines.append(f"        r{i} = round((value - {s.offset!r}) / {s.scale!r})")
        elif s.kind == IDENTITY:
            lines.append(f"        r{i} = round(value)")
        else:  # LinearIntegerConversion.numeric_scaled_to_raw: exact when the step divides
            lines += [f"        shifted = value - {s.offset!r}",
                      f"        quotient, remainder = divmod(shifted, {s.scale!r})",
                      f"        r{i} = round(quotient if remainder == 0 else shifted / {s.scale!r})"]
        lines += [f"        if not {s.raw_min} <= r{i} <= {s.raw_max}:",
                  "            return _cantools_encode(values)"]
        (little if s.little_endian else big).append(f"((r{i} & {s.mask}) << {s.shift})")
    lines += ["    except (TypeError, ValueError, OverflowError):  # not a number cantools would take: its own error",
              "        return _cantools_encode(values)",
              f"    little = {' | '.join(little) or '0'}"]
    if big:
        lines.append(f"    little |= int.from_bytes(({' | '.join(big)}).to_bytes({length}, 'big'), 'little')")
    lines.append(f"    return little.to_bytes({length}, 'little')")
    return "\n".join(lines) + "\n"


def _decoder_source(signals: tuple[SignalLayout, ...], has_big_endian: bool) -> str:
    """``def decode(data)``: per signal, its raw value from the payload read as one integer (two's complement
    if signed), scaled as cantools scales it: ``raw * scale + offset`` (an identity conversion: the raw int)."""
    lines = ["def decode(data):", "    little = int.from_bytes(data, 'little')"]
    if has_big_endian:
        lines.append("    big = int.from_bytes(data, 'big')")
    items = []
    for i, s in enumerate(signals):
        lines.append(f"    r{i} = ({'little' if s.little_endian else 'big'} >> {s.shift}) & {s.mask}")
        if s.signed:
            lines += [f"    if r{i} & {1 << (s.length - 1)}:", f"        r{i} -= {1 << s.length}"]
        identity = type(s.scale) is int and s.scale == 1 and type(s.offset) is int and s.offset == 0
        items.append(f"{s.name!r}: r{i}" if identity else f"{s.name!r}: r{i} * {s.scale!r} + {s.offset!r}")
    lines.append("    return {" + ", ".join(items) + "}")
    return "\n".join(lines) + "\n"


def compile_layout(message) -> FrameLayout | None:
    """``message``'s layout, or None where cantools must do the work (float signals, multiplexed or
    container messages)."""
    if message.is_container or message.is_multiplexed() or any(s.conversion.is_float for s in message.signals):
        return None
    return FrameLayout(message, tuple(_signal_layout(s, message.length) for s in message.signals))

