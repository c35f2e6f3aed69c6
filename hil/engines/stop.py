"""Stopping a real-time node cleanly on SIGINT / SIGTERM."""
from __future__ import annotations

import signal


class StopRequest:
    """SIGINT / SIGTERM set ``requested``; the node's loop checks it once per period.

    A flag, not an exception raised from the handler: an exception could land anywhere in a cycle (inside
    a frame decode, whose catch-all would swallow it, or halfway through a CSV flush).

    ``ignore()`` once the loop is over (a second signal must not cut the files short), ``restore()`` when the
    node has written its results: the handlers it found go back, so a caller in the same process (a test, a
    script) keeps its own, and processes it starts later do not inherit an ignored SIGTERM.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous = {signum: signal.getsignal(signum) for signum in (signal.SIGTERM, signal.SIGINT)}
        signal.signal(signal.SIGTERM, self._handler)
        signal.signal(signal.SIGINT, self._handler)

    def _handler(self, signum, frame) -> None:
        self.requested = True

    def ignore(self) -> None:
        for signum in self._previous:
            signal.signal(signum, signal.SIG_IGN)

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
