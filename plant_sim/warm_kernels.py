"""Compile the plant kernels into numba's on-disk cache: ``python -m plant_sim.warm_kernels``.

The Makefile's venv step runs it after the install (through ``hil.engines.warm_kernels``, with the TCU's and the
batch engine's), so a run never pays the compile (about 5 s here);
where the cache is cold anyway (an edited kernel source), ``Plant`` and ``ActuatorStepper`` compile when
they are built, before the first cycle. Also fills the PWM-table cache for the nominal actuator. Exercises
every entry point the plant's classes call: the plant step (averaged and switching solenoid), the
actuator's step, hold and derivatives, the converter, engine, road-load and clutch functions.
"""
from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from .actuator import ActuatorParams, actuator_rhs
from .actuator_stepper import ActuatorStepper
from .clutch import ClutchParams, clutch_gain_nm_per_bar, slipping_torque_nm
from .model import Plant, PlantInputs, PlantParams, PlantParts, plant_rhs


def warm() -> None:
    """Build and step a plant with each solenoid model, and call each kernel entry point once."""
    for ripple in (False, True):
        params = PlantParams(actuator=dataclasses.replace(ActuatorParams(), pwm_ripple=ripple))
        plant = Plant(params, PlantInputs(throttle_pct=20.0, duty_pct=65.0, gear=4), 15.0)
        plant.step()
        plant.advance(0.01)
        plant.advance_tracked(0.01, np.zeros(1), 0.5)
        stepper = ActuatorStepper(params.actuator, params.step_s, x0=plant.actuator.x)
        stepper.step(0.0, 65.0)
        actuator_rhs(0.0, plant.actuator.x, 65.0, params.actuator)
        plant_rhs(0.0, plant.state_vector(), plant.inputs, params, PlantParts(params, 4))
    clutch = ClutchParams()
    slipping_torque_nm(clutch, clutch_gain_nm_per_bar(clutch), 1.0, 1.0)


def main() -> int:
    start = time.perf_counter()
    warm()
    print(f"plant kernels ready ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
