"""A bench child process dies with the ``hil run`` that started it: plant, TCU and bus server never outlive it.

The parent puts its pid in the child's environment (``child_environment``); the child, at its start, calls
``die_with_parent``: on Linux it asks the kernel for a signal when its parent dies (``prctl(PR_SET_PDEATHSIG)``
through ctypes), and everywhere a watchdog thread polls its parent pid twice a second as the fallback (other
systems; a parent that died before the ``prctl``). The signal is SIGTERM: a node stops as on Ctrl-C, writing its
files; the bus server exits and the kernel releases its port. A process started by hand (``hil plant`` alone)
has no such variable and is left alone.
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PARENT_PID_ENV = "HIL_PARENT_PID"
PR_SET_PDEATHSIG = 1  # linux/prctl.h
WATCH_EVERY_S = 0.5


def child_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a child that must die with this process (``base``: default ``os.environ``)."""
    env = dict(os.environ if base is None else base)
    env[PARENT_PID_ENV] = str(os.getpid())
    return env


def _set_parent_death_signal(signum: int) -> bool:
    """Linux: the kernel sends ``signum`` to this process when its parent dies. False where unavailable."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, signum: int, every_s: float) -> None:
    while os.getppid() == parent_pid:
        time.sleep(every_s)
    os.kill(os.getpid(), signum)


def die_with_parent(signum: int = signal.SIGTERM, every_s: float = WATCH_EVERY_S) -> bool:
    """If this process was started by a bench parent (``PARENT_PID_ENV``), make it get ``signum`` when that
    parent dies (kernel death signal where there is one, and a watchdog thread). Returns whether it watches."""
    value = os.environ.pop(PARENT_PID_ENV, "")  # not passed on to any process this one starts
    if not value.isdigit():
        return False
    parent_pid = int(value)
    _set_parent_death_signal(signum)
    threading.Thread(target=_watch_parent, args=(parent_pid, signum, every_s), name="parent-watch",
                     daemon=True).start()  # also covers a parent that died before the prctl above
    return True
