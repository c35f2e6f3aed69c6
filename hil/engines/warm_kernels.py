"""Compile every numba kernel into numba's on-disk cache: ``python -m hil.engines.warm_kernels``.

The Makefile's venv step runs it, so no run pays a compile: the plant's kernels (``plant_sim.warm_kernels``), the
TCU's (``tcu_emulator.warm_kernels``) and the batch engine's vehicle kernel (``hil.engines.vehicle_kernel``,
compiled by running one short car of ``hil study montecarlo``'s scenario on ``hil.engines.fleet``).
"""
from __future__ import annotations

import dataclasses
import sys
import time

from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario
from hil.engines.fleet import COMPILED, FleetEngine
from plant_sim import warm_kernels as plant_kernels
from tcu_emulator import warm_kernels as tcu_kernels

WARM_SCENARIO = "paper-combined"


def main() -> int:
    for name, warm in (("plant", plant_kernels.warm), ("TCU", tcu_kernels.warm)):
        start = time.perf_counter()
        warm()
        print(f"{name} kernels ready ({time.perf_counter() - start:.1f} s)")
    start = time.perf_counter()
    scenario = dataclasses.replace(load_scenario(WARM_SCENARIO), duration_s=0.05)
    used = FleetEngine().run(load_bench_config(), scenario).engine_used
    print(f"vehicle kernel ready ({time.perf_counter() - start:.1f} s{'' if used == COMPILED else ', not taken: ' + used})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
