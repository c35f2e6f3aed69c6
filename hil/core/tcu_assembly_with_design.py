"""The TCU node where the bench's own process runs it (lockstep, replay, ``hil bench``, the studies): as
:func:`hil.core.tcu_assembly.build_tcu_node`, and when no design file is given its observer and Kalman designs
are made here, once, from the model file and the configured ranges (:mod:`hil.core.observer_design_setup`:
``tcu_design``, scipy), or read from the design cache where these inputs were designed before (no scipy).

The separate TCU process (``hil tcu``) uses :mod:`hil.core.tcu_assembly` itself and reads its designs from a
file, so it never loads scipy; ``hil run`` in real time designs in its parent process and hands it that file.
"""
from __future__ import annotations

from hil.core import tcu_assembly
from hil.core.design_cache import cached_design_estimators, design_estimators_now
from hil.core.scenario import Scenario
from hil.core.tcu_config import TcuSideConfig
from tcu_emulator.actuator_model import IdentifiedActuator
from tcu_emulator.node import TcuNode, frames_carry_node_time


def build_tcu_node(cfg: TcuSideConfig, scenario: Scenario, bus, codec, signal_sink, stamp=frames_carry_node_time,
                   duty_schedule=None, model: IdentifiedActuator | None = None, estimators=None,
                   observer_design_file: str | None = None) -> TcuNode:
    """:func:`hil.core.tcu_assembly.build_tcu_node`, designing the estimators here when no file is given (for
    the config's own model file through the design cache, :mod:`hil.core.design_cache`; for a model given here
    anew)."""
    design = cached_design_estimators if model is None else design_estimators_now
    return tcu_assembly.build_tcu_node(cfg, scenario, bus, codec, signal_sink, stamp=stamp,
                                       duty_schedule=duty_schedule, model=model, estimators=estimators,
                                       observer_design_file=observer_design_file, design=design)
