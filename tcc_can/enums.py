"""Value tables of the CAN matrix as Python enums, built from the DBC's ``VAL_`` tables when imported.

The DBC is the truth; each enum has one member per ``VAL_`` entry, its DBC name turned to UPPER_SNAKE:

- ``TccMode`` (``TCU_TccCommand.TccMode``): OPEN 0, SLIP_CONTROL 1, LOCK 2, IDENTIFICATION 3, FIXED_DUTY 4
- ``ObserverStatus`` (``TCU_Observer.ObserverStatus``): INIT 0, CONVERGING 1, VALID 2, INPUT_INVALID 3

Members are ``enum.IntEnum``: they encode as their number and compare equal to the plain numbers that
``tcc_can.codec`` decodes (it decodes with ``decode_choices=False``), so the wire and the logs hold numbers.
"""
from __future__ import annotations

import enum
import re
from typing import Any, cast

from . import messages
from .codec import load_database


def member_name(dbc_name: str) -> str:
    """A ``VAL_`` entry's DBC name as an enum member name: ``SlipControl`` -> ``SLIP_CONTROL``."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", dbc_name).upper()


def value_table_enum(database, message_name: str, signal_name: str) -> type[enum.IntEnum]:
    """An ``IntEnum`` named ``signal_name`` from the ``VAL_`` table of one DBC signal (``ValueError`` if none)."""
    signal = database.get_message_by_name(message_name).get_signal_by_name(signal_name)
    if not signal.choices:
        raise ValueError(f"DBC signal {message_name}.{signal_name} has no VAL_ table")
    members = [(member_name(str(name)), int(value)) for value, name in sorted(signal.choices.items())]
    # the functional API builds a class; typeshed types the call as an instance
    return cast(type[enum.IntEnum], enum.IntEnum(signal_name, members, module=__name__, qualname=signal_name))


def _value_table_enums() -> tuple[type[enum.IntEnum], type[enum.IntEnum]]:
    database = load_database()
    return (value_table_enum(database, messages.TCC_COMMAND, "TccMode"),
            value_table_enum(database, messages.OBSERVER, "ObserverStatus"))


# Typed Any: the members exist once the DBC is read, so a type checker cannot know them (tests/test_can_matrix.py
# checks them against the DBC).
TccMode: Any
ObserverStatus: Any
TccMode, ObserverStatus = _value_table_enums()
