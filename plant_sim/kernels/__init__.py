"""The plant's numeric core as numba kernels: plain float arrays and scalars in, no Python objects.

One source for the compiled and the uncompiled plant: every function here is ``@njit(cache=True,
error_model="numpy")`` and runs as plain Python under ``NUMBA_DISABLE_JIT=1`` (tests/test_plant_kernels.py checks
both against the reference trajectories of the pure-Python plant). ``error_model="numpy"``: a float division by
zero gives inf/NaN compiled (it raises ZeroDivisionError uncompiled) instead of a checked division; no division in
the plant's domain has a zero divisor, and without the checks the plant step is 1.35x faster (11.3 -> 8.4 us per
10 ms, bitwise the same trajectories). The parameter dataclasses are packed into arrays once
(``actuator_physics.ACTUATOR_CONSTANTS``, ``mechanics.MECHANICS_CONSTANTS``); the classes in ``plant_sim``
(``Plant``, ``ActuatorStepper``, ``TorqueConverter``, ``Engine``...) keep their interface and call these.

- ``interpolation``: 1-D table lookups (clamped, uniform grid)
- ``actuator_physics``: the actuator's constants layout, orifice law and derivatives
- ``actuator_integrators``: ROS2 (averaged solenoid) and switching-PWM sub-steps, one plant step
- ``mechanics``: converter, engine request, road load, clutch, and the RK4 step with stick/slip
- ``plant_step``: actuator then mechanics, n steps in one call

Compiled code is cached on disk (numba's ``__pycache__``); ``python -m plant_sim.warm_kernels`` compiles
everything once (the Makefile's venv step runs it).
"""
from __future__ import annotations

from pathlib import Path

from tcc_can.kernel_cache import drop_stale_kernels

_HERE = Path(__file__).parent
# numba caches each kernel by its own file: one edited kernel file makes every cached kernel of this package stale
drop_stale_kernels(_HERE / "__pycache__", [p.stem for p in _HERE.glob("*.py")], _HERE.glob("*.py"), "kernels")
