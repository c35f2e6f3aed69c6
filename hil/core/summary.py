"""The run summary (``summary.json``): what a run did, built from the nodes' statistics."""
from __future__ import annotations

from hil.core import recorder


def injected_faults(*nodes) -> dict:
    """``{"MESSAGE:kind": frames}`` the nodes' fault injectors affected (empty without faults)."""
    total: dict = {}
    for node in nodes:
        injector = getattr(node, "fault_injector", None)
        if injector is not None:
            for key, n in injector.injected.items():
                total[key] = total.get(key, 0) + n
    return dict(sorted(total.items()))


def run_summary(scenario, mode: str, bus: str, duration_s: float, tcu, scheduler_stats: dict, tx: int,
             receive_stats: list, extra: dict | None = None, saturated: int = 0) -> dict:
    errors = recorder.error_statistics(tcu.rows)
    summary = {
        "scenario": scenario.name,
        "mode": mode,
        "bus": bus,
        "duration_s": duration_s,
        "cycles": len(tcu.rows),
        "pressure_error_bar": errors["pressure_error_bar"],
        "slip_error_rpm": errors["slip_error_rpm"],
        "timing": scheduler_stats,
        "frames": recorder.frame_statistics(tx, receive_stats, saturated),
    }
    if extra:
        summary.update(extra)
    return summary
