"""python-can imported for the whole ``hil`` process with its MF4 support loaded on first use, not at start.

``import can`` imports ``can.io.mf4``, which imports asammdf (the ``mf4`` extra) and with it pandas and
canmatrix: 0.35 s of every start of every ``hil`` process where the extra is installed (measured on the
2-core machine idle: ``import can`` 0.34-0.39 s with asammdf, 0.06 s without), for one log format that few runs
write (``--log-format mf4``, an ``.mf4`` replay).

Importing this module imports python-can with asammdf hidden, so ``can.io.mf4`` comes up as python-can
makes it where asammdf is not installed (``asammdf = None``; its classes defined, their asammdf names unset).
The first use of that support (a ``can.MF4Writer`` or ``can.MF4Reader`` made, directly or through
``can.Logger``/``can.LogReader``, or a name such as ``can.io.mf4.STD_DTYPE`` that only exists with asammdf)
runs ``can.io.mf4`` again (``importlib.reload``) with asammdf importable: its functions read those names as
module globals, so every reference to its classes that python-can already handed out works from then on,
as if asammdf had been imported at start. Where asammdf is not installed, or python-can was imported
already, nothing is deferred. ``hil.cli`` imports this module before anything that imports python-can.
"""
from __future__ import annotations

import functools
import importlib
import importlib.abc
import importlib.util
import sys
from types import ModuleType

DEFERRED_PACKAGE = "asammdf"
CAN_MF4_MODULE = "can.io.mf4"
MF4_CLASSES = ("MF4Writer", "MF4Reader")
DEFERRED_MARK = "_asammdf_deferred_by_hil"


class HiddenPackage(importlib.abc.MetaPathFinder):
    """A finder that makes importing ``package`` (or a submodule of it) fail as if it were not installed."""

    def __init__(self, package: str):
        self.package = package

    def find_spec(self, fullname, path=None, target=None):
        if fullname == self.package or fullname.startswith(self.package + "."):
            raise ModuleNotFoundError(f"{fullname} is imported on first use (hil.core.python_can)", name=fullname)
        return None


def import_can_deferring_mf4() -> bool:
    """Import python-can with ``can.io.mf4``'s asammdf deferred to its first use; True if it was deferred."""
    if "can" in sys.modules or importlib.util.find_spec(DEFERRED_PACKAGE) is None:
        return False
    hidden = HiddenPackage(DEFERRED_PACKAGE)
    sys.meta_path.insert(0, hidden)
    try:
        importlib.import_module("can")
    finally:
        sys.meta_path.remove(hidden)
    mf4 = sys.modules.get(CAN_MF4_MODULE)
    if mf4 is None or getattr(mf4, DEFERRED_PACKAGE, None) is not None:
        return False  # this python-can did not import its MF4 module at start, or has asammdf anyway
    if not all(isinstance(getattr(mf4, name, None), type) for name in MF4_CLASSES):
        importlib.reload(mf4)  # a layout this module does not know: asammdf imported now, as python-can does
        return False
    _complete_on_first_use(mf4)
    return True


def mf4_deferred() -> bool:
    """True while python-can's MF4 module runs without asammdf because its import was deferred here."""
    mf4 = sys.modules.get(CAN_MF4_MODULE)
    return mf4 is not None and getattr(mf4, DEFERRED_MARK, False) and mf4.asammdf is None


def _complete_on_first_use(mf4: ModuleType) -> None:
    def complete() -> None:
        if mf4.asammdf is None:
            importlib.reload(mf4)  # the same module dict: python-can's existing classes see asammdf from now on

    def first_use_of(init):
        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            complete()
            init(self, *args, **kwargs)
        return __init__

    for name in MF4_CLASSES:
        cls = getattr(mf4, name)
        cls.__init__ = first_use_of(cls.__init__)

    def module_getattr(name: str):  # names the module defines only with asammdf (STD_DTYPE, ERR_DTYPE...)
        if name.startswith("__"):
            raise AttributeError(name)
        complete()
        try:
            return mf4.__dict__[name]
        except KeyError:
            raise AttributeError(f"module {CAN_MF4_MODULE!r} has no attribute {name!r}") from None

    namespace = vars(mf4)  # the module's globals: PEP 562's __getattr__ and our mark
    namespace["__getattr__"] = module_getattr
    namespace[DEFERRED_MARK] = True


import_can_deferring_mf4()
