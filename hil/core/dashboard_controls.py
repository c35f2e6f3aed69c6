"""The dashboard's control panel: the page's changes merged into one override set, sent as ``BENCH_Control``.

A ``BENCH_Control`` frame states the whole override set (``tcc_can.bench_control``), so the panel keeps the set
it last sent and each change edits it: ``{"target_slip_rpm": 90}`` sets one input and keeps the others,
``{"throttle_pct": null}`` gives that input back to the scenario, ``{"release": true}`` gives back all. The
merged set is checked against the DBC's ranges (``hil.core.bench_control.checked_request``: a ``ValueError``
naming the field) before anything is sent; an empty set goes out as a release. Each send joins the bench's
bus on a handle of its own and leaves (as ``hil control`` does): an idle handle kept open would be one more
client for a python-can-remote server to relay every frame to, unread. Sends are serialised.
"""
from __future__ import annotations

import threading

from hil.core.bench_control import LIMITS, checked_request, send_control
from tcc_can.bench_control import OVERRIDE_BITS, ControlRequest

UNITS = {"target_slip_rpm": "rpm", "throttle_pct": "%", "grade_pct": "%", "gear": ""}


class DashboardControls:
    """``apply(change)`` -> ``{"overrides": {...}, "frames": n}``. ``send(request) -> frames``: what sends;
    ``DashboardControls.on_bus(open_bus, codec)`` sends with ``send_control`` on a handle ``open_bus()`` opens."""

    def __init__(self, send):
        self._send = send
        self._lock = threading.Lock()
        self._overrides: dict[str, float] = {}
        self.frames = 0

    @classmethod
    def on_bus(cls, open_bus, codec) -> DashboardControls:
        def send(request: ControlRequest) -> int:
            bus = open_bus()
            try:
                return send_control(bus, codec, request)
            finally:
                bus.shutdown()

        return cls(send)

    @staticmethod
    def ranges() -> dict[str, dict]:
        """The overridable inputs, their range (the DBC's) and unit, for the page's fields."""
        return {name: {"min": lo, "max": hi, "unit": UNITS[name]} for name, (lo, hi) in LIMITS.items()}

    def overrides(self) -> dict[str, float]:
        with self._lock:
            return dict(self._overrides)

    def apply(self, change) -> dict:
        if not isinstance(change, dict) or not change:
            raise ValueError("expected a JSON object such as {\"target_slip_rpm\": 90} or {\"release\": true}")
        unknown = sorted(set(change) - set(OVERRIDE_BITS) - {"release"})
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown control (known: {', '.join(OVERRIDE_BITS)}, release)")
        with self._lock:
            if change.get("release") is True:
                merged: dict = {}
            elif "release" in change and change["release"] is not False:
                raise ValueError(f"release: expected true or false, got {change['release']!r}")
            else:
                merged = dict(self._overrides)
                for name in OVERRIDE_BITS:
                    if name in change:
                        if change[name] is None:
                            merged.pop(name, None)
                        else:
                            merged[name] = change[name]
            request = checked_request(merged, "control") if merged else ControlRequest(release=True)
            frames = self._send(request)
            self.frames += frames
            self._overrides = {name: getattr(request, name) for name in OVERRIDE_BITS
                               if getattr(request, name) is not None}
            return {"overrides": dict(self._overrides), "frames": frames}
