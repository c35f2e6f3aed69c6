"""Faults of a whole node, not of its frames: ``kill`` (the node's process dies by SIGKILL at a time).

A scenario's ``faults:`` may hold, beside the wire faults of ``hil.core.faults``, entries ``{node:
plant|tcu|server, kind: kill, at_s: 3.0}``: at node time ``at_s`` (the TCU's clock, from its first cycle) the
bench kills that process with SIGKILL, as a crash or a power loss would (``server``: the bench's own
python-can-remote server, ``--bus remote``). Only a real-time run (``hil run`` with two processes) can do
that; a lockstep run refuses such a scenario (``refuse_node_faults``). The run then ends
``failed`` with the killed node named, which a scenario states with checks such as
``{metric: status, equals: failed}`` and ``{metric: failure.node, equals: plant}``.
"""
from __future__ import annotations

from dataclasses import dataclass

from hil.core.config_loader import ConfigError, checked_time_s

NODE_FAULT_KINDS = ("kill",)
NODES = ("plant", "tcu", "server")
NODE_FAULT_KEYS = ("node", "kind", "at_s")


@dataclass(frozen=True)
class NodeFault:
    """``kind`` (``kill``) of node ``node`` at node time ``at_s`` (s); ``index``: its place in ``faults:``."""

    node: str
    kind: str
    at_s: float
    index: int = 0


def is_node_fault(item) -> bool:
    """Whether a ``faults:`` entry is a node fault (its ``kind`` is one), not a wire fault."""
    return isinstance(item, dict) and item.get("kind") in NODE_FAULT_KINDS


def node_faults_from_list(data, source: str) -> tuple[NodeFault, ...]:
    """The node faults of a scenario's ``faults:`` list (the wire faults are ``faults.faults_from_list``'s);
    a bad entry is a ``ConfigError`` naming ``faults[i].key``."""
    if not isinstance(data, (list, tuple)):
        return ()  # None, or a malformed list that faults_from_list reports
    out = []
    for i, item in enumerate(data):
        if not is_node_fault(item):
            continue
        where = f"{source}: faults[{i}]"
        unknown = sorted(set(item) - set(NODE_FAULT_KEYS))
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key for kind {item['kind']} "
                              f"(known: {', '.join(NODE_FAULT_KEYS)})")
        for key in NODE_FAULT_KEYS:
            if key not in item:
                raise ConfigError(f"{where}.{key}: missing")
        if item["node"] not in NODES:
            raise ConfigError(f"{where}.node: {item['node']!r} is not one of {', '.join(NODES)}")
        out.append(NodeFault(item["node"], item["kind"], checked_time_s(item["at_s"], f"{where}.at_s"), i))
    return tuple(out)


def refuse_node_faults(scenario) -> None:
    """A run that cannot kill a process (lockstep: both nodes in one) refuses a scenario with node faults."""
    for fault in getattr(scenario, "node_faults", ()):
        raise ConfigError(f"{scenario.source}: faults[{fault.index}].kind: {fault.kind} (of the {fault.node}) "
                          "needs a real-time run with two processes (hil run --bus remote|vcan0), not lockstep")
