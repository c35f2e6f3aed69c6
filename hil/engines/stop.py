"""Stopping a real-time node cleanly on SIGINT / SIGTERM."""
from __future__ import annotations

import signal


class StopRequest:
    """SIGINT / SIGTERM set ``requested``; the node's loop checks it once per period.

    A flag, not an exception raised from the handler: an exception could land anywhere in a cycle (inside
    a frame decode, whose catch-all would swallow it, or halfway through a CSV flush).
    """

    def __init__(self) -> None:
        self.requested = False
        signal.signal(signal.SIGTERM, self._handler)
        signal.signal(signal.SIGINT, self._handler)

    def _handler(self, signum, frame) -> None:
        self.requested = True
