"""Write tests/data/plant_reference.npz: the plant stepped open loop, the oracle of the plant kernels.

Generated with the pure-Python plant of commit aa9dc2c23299ac4577fb10078e57f550c6770ecf (before the numba
kernels, issue 12); tests/test_plant_kernels.py checks that the plant of today gives the same numbers,
compiled and with ``NUMBA_DISABLE_JIT=1``. Run from the repository root::

    .venv/bin/python tests/data/make_plant_reference.py

Four cases, 5 s each: oil at 80 degC (the reference) and 20 degC, the averaged and the switching
(``pwm_ripple``) solenoid. The open-loop profile (``inputs_at``) covers: the clutch open (duty 0 %), the fill
(step to 70 %), slip, lock-up (95 %), break-away (55 %), a shift 4 -> 3 while slipping, a sine around 66 %,
and coast (throttle 0: the turbine drives the engine). Every 10 ms (and at t = 0) the file holds the time,
w_e, w_t, T_e, locked, lock events, P_c and the 9 actuator states, as float64.
"""
from __future__ import annotations

import dataclasses
import math
import os
import sys

import numpy as np

from plant_sim.actuator import ActuatorParams
from plant_sim.model import Plant, PlantInputs, PlantParams

DURATION_S = 5.0
RECORD_EVERY_STEPS = 10
CASES = (("avg_80C", 80.0, False), ("avg_20C", 20.0, False), ("ripple_80C", 80.0, True),
         ("ripple_20C", 20.0, True))
COLUMNS = ("t_s", "w_e_radps", "w_t_radps", "t_e_nm", "locked", "lock_events", "pressure_bar",
           "coil_current_A", "armature_pos", "modulator_pressure_bar", "solenoid_pressure_bar",
           "spool_position_mm", "spool_velocity_mm_s", "friction_state_um", "engage_pressure_bar",
           "disengage_pressure_bar")
OUT_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "plant_reference.npz")


def inputs_at(t_s: float) -> tuple[float, float, float, int]:
    """(throttle %, duty %, grade %, gear) of the open-loop profile at time ``t_s`` (s)."""
    throttle, grade, gear = 30.0, 0.0, 4
    if t_s < 0.5:
        duty = 0.0                      # open: the converter alone
    elif t_s < 1.5:
        duty = 70.0                     # fill, then slip
    elif t_s < 3.0:
        duty = 95.0                     # lock-up
    elif t_s < 3.5:
        duty = 55.0                     # break-away
    else:
        duty = 66.0 + 2.5 * math.sin(2.0 * math.pi * 2.0 * t_s)  # slipping, around the 5 Hz actuator
        gear = 3                        # shift while slipping
        grade = 2.0
    if t_s >= 4.3:
        throttle = 0.0                  # coast: the turbine drives the engine
    return throttle, duty, grade, gear


def plant_params(oil_temp_degC: float, pwm_ripple: bool) -> PlantParams:
    actuator = dataclasses.replace(ActuatorParams(), oil_temp_degC=oil_temp_degC, pwm_ripple=pwm_ripple)
    return PlantParams(actuator=actuator)


def _row(plant: Plant) -> list[float]:
    return [plant.t_s, plant.w_e, plant.w_t, plant.t_e, float(plant.locked), float(plant.lock_events),
            plant.pressure_bar, *(float(v) for v in plant.actuator.x)]


def run_case(oil_temp_degC: float, pwm_ripple: bool, duration_s: float = DURATION_S) -> np.ndarray:
    """Rows of ``COLUMNS`` every 10 ms from t = 0 to ``duration_s`` (s) of the open-loop profile."""
    params = plant_params(oil_temp_degC, pwm_ripple)
    throttle, duty, grade, gear = inputs_at(0.0)
    plant = Plant(params, PlantInputs(throttle, duty, grade, gear), 70.0 / 3.6, 100.0)
    rows = [_row(plant)]
    n_steps = int(round(duration_s / params.step_s))
    for k in range(n_steps):
        throttle, duty, grade, gear = inputs_at(k * params.step_s)
        plant.inputs.throttle_pct, plant.inputs.duty_pct, plant.inputs.grade_pct = throttle, duty, grade
        plant.set_gear(gear)
        plant.step()
        if (k + 1) % RECORD_EVERY_STEPS == 0:
            rows.append(_row(plant))
    return np.array(rows, dtype=np.float64)


def main(argv: list[str] | None = None) -> int:
    out = argv[0] if argv else OUT_PATH
    arrays = {name: run_case(temp, ripple) for name, temp, ripple in CASES}
    np.savez_compressed(out, columns=np.array(COLUMNS), **arrays)
    for name, rows in arrays.items():
        locked_s = rows[:, 4].sum() * RECORD_EVERY_STEPS * 1e-3
        print(f"{name}: {len(rows)} rows, P_c {rows[:, 6].min():.3f}..{rows[:, 6].max():.3f} bar, "
              f"locked ~{locked_s:.2f} s, lock events {int(rows[-1, 5])}")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
