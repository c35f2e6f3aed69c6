"""Warnings of a run (``summary.json`` → ``warnings``, printed on the console): what the bus did that the
scenario did not ask for, one line each.

- frames rejected, or fail-safe entries, in a run that injected no faults (a faulty or foreign sender, a
  transport that corrupts or reorders);
- frames rejected as implausible (E2E-valid values no car can have: none of the bench's fault kinds makes one);
- frames that are not the bench's on its bus (``frames.ignored_by_reason``: unknown or extended IDs, a node's
  own IDs from another sender), unless an injected fault puts foreign frames there on purpose; not for a
  replay, whose log may hold a whole car's bus;
- frames lost (E2E counter gaps) beyond what the injected faults explain (every injected fault affects one
  frame, and a lost frame is at most one of those).

A run without surprises has ``warnings: []``.
"""
from __future__ import annotations

from tcc_can.codec import REJECT_PLAUSIBILITY

FOREIGN_FRAME_FAULT_KINDS = ("flood",)  # injected faults that put frames of foreign IDs on the bus on purpose


def _by_reason(counts: dict) -> str:
    return ", ".join(f"{reason} {n}" for reason, n in sorted(counts.items()) if n)


def run_warnings(mode: str, frames: dict, e2e: dict | None, faults_injected: dict) -> list[str]:
    """The warnings of a run from its summary's ``frames``, ``e2e`` and ``faults_injected`` (``mode``: lockstep,
    realtime, replay)."""
    out: list[str] = []
    injected = sum(faults_injected.values())
    rejected_by_reason = frames.get("rejected_by_reason") or {}
    rejected = sum(rejected_by_reason.values())
    if rejected and not injected:
        out.append(f"{rejected} frames rejected ({_by_reason(rejected_by_reason)}) in a run that injected no "
                   "faults: a faulty or foreign sender on the bus?")
    elif rejected_by_reason.get(REJECT_PLAUSIBILITY):
        out.append(f"{rejected_by_reason[REJECT_PLAUSIBILITY]} frames rejected as implausible (E2E-valid values "
                   "no car can have): a faulty or foreign sender on the bus?")
    failsafe_entries = (e2e or {}).get("failsafe_entries") or 0
    if failsafe_entries and not injected:
        out.append(f"{failsafe_entries} fail-safe entries (clutch opened: the TCU's inputs went bad) in a run that "
                   "injected no faults")
    ignored = frames.get("ignored_by_reason") or {}
    foreign_on_purpose = any(key.rsplit(":", 1)[-1] in FOREIGN_FRAME_FAULT_KINDS for key in faults_injected)
    if sum(ignored.values()) and mode != "replay" and not foreign_on_purpose:
        out.append(f"{sum(ignored.values())} frames on the bench's bus that are not the bench's "
                   f"({_by_reason(ignored)}): another sender is on the bus")
    lost = frames.get("lost") or 0
    if lost > injected:
        explained = f", {injected} frames affected by injected faults" if injected else ""
        out.append(f"{lost} frames lost (E2E counter gaps){explained}")
    return out
