"""E2E supervision of received frames: the AUTOSAR E2E state machine (E2E_SMCheck), one per message.

cantools checks a single frame (``cantools.autosar.end_to_end.check_profile2_crc``); AUTOSAR's state machine
that turns a stream of per-frame check results into "may I use this signal?" is not in cantools or
python-can, hence this module. Each TCU cycle every supervised message gets one check status (the newest
frame received in that cycle, or ``NONEWDATA``), which goes into a sliding window of the last
``window_size`` statuses:

    OK            counter step 1..MaxDeltaCounter, CRC good (a step > 1 is "OK, some lost" and maps to OK)
    REPEATED      same counter as the previous frame (a stale frame)
    WRONGSEQUENCE counter step > MaxDeltaCounter
    ERROR         CRC or length wrong, or the payload does not decode
    NONEWDATA     no frame of that message in the cycle

Only OK and ERROR are counted (``ok_count``, ``error_count`` over the window); REPEATED, WRONGSEQUENCE and
NONEWDATA count as neither, so a message that stops arriving loses its OKs and leaves VALID. States and
transitions (E2E_SMCheck, AUTOSAR E2E protocol specification):

    NODATA  -> INIT     on the first status that is neither ERROR nor NONEWDATA (not added to the window:
                        AUTOSAR adds statuses from INIT on, so VALID comes at the 4th good frame by default)
    INIT    -> VALID    error_count <= max_error_state_init and ok_count >= min_ok_state_init
    INIT    -> INVALID  error_count > max_error_state_init
    VALID   -> INVALID  unless error_count <= max_error_state_valid and ok_count >= min_ok_state_valid
    INVALID -> VALID    error_count <= max_error_state_invalid and ok_count >= min_ok_state_invalid

Plain Python, no allocation per check: it runs in the 100 Hz task.
"""
from __future__ import annotations

from dataclasses import dataclass, field

OK, REPEATED, WRONGSEQUENCE, ERROR, NONEWDATA = "OK", "REPEATED", "WRONGSEQUENCE", "ERROR", "NONEWDATA"
CHECK_STATUSES = (OK, REPEATED, WRONGSEQUENCE, ERROR, NONEWDATA)
NODATA, INIT, VALID, INVALID = "NODATA", "INIT", "VALID", "INVALID"
STATES = (NODATA, INIT, VALID, INVALID)


@dataclass(frozen=True)
class E2ESupervisionParams:
    """E2E_SMConfigType, counted in checks (one per TCU cycle, 10 ms). Defaults: VALID at the 4th good frame;
    INVALID after 2 corrupted frames within 6 cycles, or 5 cycles (50 ms) without a good frame; back to
    VALID after 4 good frames and no error in the last 6."""

    window_size: int = field(default=6, metadata={"min": 1, "max": 255})
    min_ok_state_init: int = field(default=3, metadata={"min": 1, "max": 255})
    max_error_state_init: int = field(default=1, metadata={"min": 0, "max": 255})
    min_ok_state_valid: int = field(default=2, metadata={"min": 1, "max": 255})
    max_error_state_valid: int = field(default=1, metadata={"min": 0, "max": 255})
    min_ok_state_invalid: int = field(default=4, metadata={"min": 1, "max": 255})
    max_error_state_invalid: int = field(default=0, metadata={"min": 0, "max": 255})

    def problems(self) -> list[str]:
        """What makes this configuration unusable (empty if none): a threshold the window can never reach."""
        out = []
        for name in ("min_ok_state_init", "min_ok_state_valid", "min_ok_state_invalid"):
            if getattr(self, name) > self.window_size:
                out.append(f"{name} ({getattr(self, name)}) > window_size ({self.window_size}): never reached")
        for name in ("min_ok_state_init", "min_ok_state_invalid"):
            if self.min_ok_state_valid > getattr(self, name):
                out.append(f"min_ok_state_valid ({self.min_ok_state_valid}) > {name} ({getattr(self, name)}): "
                           "VALID would be left at once")
        for name in ("max_error_state_init", "max_error_state_invalid"):
            if self.max_error_state_valid < getattr(self, name):
                out.append(f"max_error_state_valid ({self.max_error_state_valid}) < {name} "
                           f"({getattr(self, name)}): VALID would be left at once")
        return out


class E2EStateMachine:
    """One message's supervision state. ``check(status)`` adds this cycle's status and returns the state."""

    __slots__ = ("params", "state", "_window", "_next", "ok_count", "error_count", "transitions")

    def __init__(self, params: E2ESupervisionParams = E2ESupervisionParams()):
        problems = params.problems()
        if problems:
            raise ValueError("E2E supervision: " + "; ".join(problems))
        self.params = params
        self.state = NODATA
        self._window: list[str | None] = [None] * params.window_size
        self._next = 0
        self.ok_count = 0
        self.error_count = 0
        self.transitions = 0

    def _clear(self) -> None:
        self._window = [None] * self.params.window_size
        self._next = 0
        self.ok_count = self.error_count = 0

    def _add(self, status: str) -> None:
        old = self._window[self._next]
        if old == OK:
            self.ok_count -= 1
        elif old == ERROR:
            self.error_count -= 1
        if status == OK:
            self.ok_count += 1
        elif status == ERROR:
            self.error_count += 1
        self._window[self._next] = status
        self._next = (self._next + 1) % self.params.window_size

    def check(self, status: str) -> str:
        """Feed one check status (``OK`` ... ``NONEWDATA``); returns the new state."""
        if status not in CHECK_STATUSES:
            raise ValueError(f"E2E supervision: unknown check status {status!r}")
        p = self.params
        before = self.state
        if before == NODATA:
            if status not in (ERROR, NONEWDATA):
                self._clear()
                self.state = INIT
        else:
            self._add(status)
            ok, err = self.ok_count, self.error_count
            if before == INIT:
                if err <= p.max_error_state_init and ok >= p.min_ok_state_init:
                    self.state = VALID
                elif err > p.max_error_state_init:
                    self.state = INVALID
            elif before == VALID:
                if not (err <= p.max_error_state_valid and ok >= p.min_ok_state_valid):
                    self.state = INVALID
            elif err <= p.max_error_state_invalid and ok >= p.min_ok_state_invalid:  # INVALID
                self.state = VALID
        if self.state != before:
            self.transitions += 1
        return self.state
