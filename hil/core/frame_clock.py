"""Frame timestamps: the stamp function a node is built with, and the node time of the frame it is sending.

A node stamps each frame just before it sends it: ``stamp(t_s)`` gives the frame's timestamp (s) for node
time ``t_s`` (s). ``FrameClock`` is that function, and it remembers the node time of the frame it stamped
last (``node_time_s``), which a fault-injecting bus between the node and its bus reads to place the frame in
a fault's time window (node time, the scenario's clock, in lockstep and in real time alike).
"""
from __future__ import annotations

import math
import time


class FrameClock:
    """``clock(t_s)`` -> timestamp of a frame sent at node time ``t_s``: ``t_s + offset_s`` (simulated time:
    lockstep from 0, a replay in the recording's time), or with ``wall_clock`` the wall-clock time it is sent
    at (``time.time()``, real time)."""

    def __init__(self, offset_s: float = 0.0, wall_clock: bool = False):
        self.offset_s = offset_s
        self.wall_clock = wall_clock
        self.node_time_s = -math.inf  # no frame stamped yet

    def __call__(self, t_s: float) -> float:
        self.node_time_s = t_s
        return time.time() if self.wall_clock else t_s + self.offset_s
