"""Pass/fail checks on a run's ``summary.json`` (a scenario's ``checks:`` and the bench's own).

A scenario may list ``checks:``, each ``{metric: DOTTED.PATH, max: X}`` (or ``min:``, or ``equals:``; ``max``
and ``min`` together give a band), where the path names a number in ``summary.json`` (e.g.
``slip_error_rpm.steady_rms``, ``frames.rejected``, ``e2e.failsafe_entries``,
``e2e.messages.PT_Speeds.cycles_by_state.INVALID``), or, with ``equals:`` only, a string (``{metric: status,
equals: failed}``, ``{metric: failure.node, equals: plant}``: what a scenario with a ``kill`` fault expects).
Every scenario also gets the bench's own checks: the run completed, its estimates stayed finite, no frame
was rejected and the TCU never entered its fail-safe unless the scenario injects faults, no frame was
implausible (none of the fault kinds makes one), and no frame of another sender was on the bus (unless a
fault puts foreign frames there).

``hil test-scenarios`` (hil.studies.scenario_tests) runs scenarios and evaluates these.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from hil.core.config_loader import ConfigError
from hil.core.run_warnings import FOREIGN_FRAME_FAULT_KINDS
from tcc_can.codec import REJECT_PLAUSIBILITY

BOUND_KEYS = ("max", "min", "equals")


@dataclass(frozen=True)
class Check:
    """``metric`` (dotted path into summary.json) must satisfy ``min <= value <= max`` or ``value == equals``
    (a number, or a string such as a run's ``status``)."""

    metric: str
    max: float | None = None
    min: float | None = None
    equals: float | str | None = None

    def describe(self) -> str:
        if isinstance(self.equals, str):
            return f"{self.metric} == {self.equals!r}"
        if self.equals is not None:
            return f"{self.metric} == {self.equals:g}"
        parts = ([f"{self.min:g} <="] if self.min is not None else []) + [self.metric] + (
            [f"<= {self.max:g}"] if self.max is not None else [])
        return " ".join(parts)


def checks_from_list(data, source: str) -> tuple[Check, ...]:
    """Parse a scenario's ``checks:``; a bad entry is a ``ConfigError`` naming ``checks[i].key``."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise ConfigError(f"{source}: checks: expected a list of mappings ({{metric: PATH, max: X}})")
    out = []
    for i, item in enumerate(data):
        where = f"{source}: checks[{i}]"
        if not isinstance(item, dict):
            raise ConfigError(f"{where}: expected a mapping with metric and max, min or equals")
        unknown = sorted(set(item) - {"metric", *BOUND_KEYS})
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: metric, {', '.join(BOUND_KEYS)})")
        metric = item.get("metric")
        if not isinstance(metric, str) or not metric:
            raise ConfigError(f"{where}.metric: expected a dotted path into summary.json, got {metric!r}")
        text = item.get("equals")
        if isinstance(text, str):  # a string to match (e.g. status: failed); nothing else beside it
            if not text:
                raise ConfigError(f"{where}.equals: expected a number or a non-empty string, got ''")
            if len(item) > 2:
                raise ConfigError(f"{where}.equals: cannot be combined with max or min")
            out.append(Check(metric, equals=text))
            continue
        bounds = {}
        for key in BOUND_KEYS:
            if key in item:
                value = item[key]
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    kind = "a number or a string" if key == "equals" else "a number"
                    raise ConfigError(f"{where}.{key}: expected {kind}, got {value!r}")
                bounds[key] = float(value)
        if not bounds:
            raise ConfigError(f"{where}: needs max, min or equals")
        if "equals" in bounds and len(bounds) > 1:
            raise ConfigError(f"{where}.equals: cannot be combined with max or min")
        if "max" in bounds and "min" in bounds and bounds["min"] > bounds["max"]:
            raise ConfigError(f"{where}.min: {bounds['min']:g} is above max {bounds['max']:g}")
        out.append(Check(metric, **bounds))
    return tuple(out)


def summary_value(summary: dict, path: str):
    """The value at ``path`` in ``summary`` (``None`` if absent)."""
    node = summary
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def metric_value(summary: dict, path: str):
    """The number at ``path`` in ``summary`` (``None`` if absent or not a number)."""
    node = summary_value(summary, path)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return None
    return float(node)


def evaluate(check: Check, summary: dict) -> str | None:
    """``None`` if the check passes, else the failure message (measured against the bound)."""
    if isinstance(check.equals, str):
        text = summary_value(summary, check.metric)
        if not isinstance(text, str):
            return f"{check.metric}: not a string in summary.json (measured {text!r})"
        return None if text == check.equals else f"{check.describe()} failed: measured {text!r}"
    value = metric_value(summary, check.metric)
    if value is None:
        return f"{check.metric}: not a number in summary.json"
    ok = (value == check.equals) if check.equals is not None else (
        (check.min is None or value >= check.min) and (check.max is None or value <= check.max))
    return None if ok else f"{check.describe()} failed: measured {value:g}"


def bench_checks(summary: dict, scenario) -> list[tuple[str, str | None]]:
    """The bench's own checks, for every scenario: ``[(name, failure message or None)]``."""
    out: list[tuple[str, str | None]] = [
        ("run completed", "run was interrupted" if summary.get("interrupted") else None)]
    pe = summary.get("pressure_error_bar", {})
    finite = all(x is None or math.isfinite(x) for x in (pe.get("rms"), pe.get("predictor", {}).get("rms")))
    out.append(("estimates finite", None if finite else "pressure estimate not finite"))
    frames = summary["frames"]
    if not scenario.faults and not scenario.floods:
        rejected = frames["rejected"]
        out.append(("no frame rejected", None if not rejected else
                    f"{rejected} frames rejected without injected faults ({frames['rejected_by_reason']})"))
        failsafe = (summary.get("e2e") or {}).get("failsafe_entries") or 0
        out.append(("no fail-safe entry", None if not failsafe else
                    f"{failsafe} fail-safe entries without injected faults"))
    implausible = (frames.get("rejected_by_reason") or {}).get(REJECT_PLAUSIBILITY, 0)
    out.append(("no implausible frame", None if not implausible else
                f"{implausible} frames rejected as implausible (no injected fault makes one)"))
    if not scenario.floods and not any(fault.kind in FOREIGN_FRAME_FAULT_KINDS for fault in scenario.faults):
        ignored = frames.get("ignored_by_reason") or {}
        out.append(("no frame of another sender", None if not sum(ignored.values()) else
                    f"{sum(ignored.values())} frames on the bus that are not the bench's ({ignored})"))
    return out
