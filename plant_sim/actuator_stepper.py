"""Fixed-step integrator of the truth actuator (``plant_sim.actuator``) for the plant loop, and its settled state.

``ActuatorStepper`` advances the 9 states (``STATE_NAMES``) by one plant step at constant duty, with the
kernels of ``plant_sim.kernels.actuator_integrators``; ``actuator_initial_state`` is a settled state at a
duty, found by simulating with the stepper. No scipy here: this module runs in the real-time plant process.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .actuator import (
    IDX_SOLENOID,
    N_STATES,
    ActuatorParams,
    actuator_output_bar,
    derived_constants,
)
from .kernels.actuator_integrators import actuator_hold, actuator_step
from .kernels.actuator_physics import TAB_A_OF_DUTY, TAB_EX_OF_A, TAB_IN_OF_A
from .kernels.interpolation import table_lookup

__all__ = ["ActuatorStepper", "actuator_initial_state"]

# ----------------------------------------------------------------------------------------------
# fixed-step integrator


class ActuatorStepper:
    """Fixed-step integrator for the plant loop (``dt_s`` = 1 ms nominal), duty held over a step.

    Averaged model (``pwm_ripple=False``): ``n_sub`` sub-steps (default 4 per ms) of the two-stage
    Rosenbrock-W method ROS2 (Verwer et al. 1999; 2nd order for any Jacobian approximation, L-stable).
    Its W matrix holds the stiff parts: the diagonal of the Jacobian for coil, armature and the four
    pressures (the modulator and solenoid chambers are very stiff), evaluated once per step, and the
    full 3x3 block of the spool (spring + inner spring + end stops, dashpot, Dahl friction stiffness
    ``|v|/z_max`` at the quasi-static spool speed), refreshed every sub-step.  Equilibria of
    ``actuator_rhs`` are fixed points and the stiff modes are damped, not ringing, so a constant duty
    gives a smooth output.  Measured against Radau (rtol 1e-8) on a 2 s duty profile: max |dP_c|
    ~0.01 bar at 4 sub-steps (error ~ h^2).

    Switching model (``pwm_ripple=True``): ``n_sub`` (default 8 per ms) semi-implicit Euler sub-steps;
    the coil is integrated exactly across the PWM switching instants.

    ``x`` (float64, units of ``STATE_NAMES``) is updated in place by ``step``; ``reset`` gives a new array.
    """

    def __init__(self, p: ActuatorParams, dt_s: float, x0: np.ndarray | None = None,
                 duty_pct: float = 60.0, n_sub: int | None = None) -> None:
        if dt_s <= 0.0:
            raise ValueError("dt_s must be positive")
        self.p = p
        self.dt_s = float(dt_s)
        c = derived_constants(p)
        self.constants = c.array  # the kernels' packed constants and PWM-average tables (read-only)
        self.tables = c.tables
        if n_sub is None:
            h_max = 1.25e-4 if p.pwm_ripple else 2.5e-4
            n_sub = max(1, int(math.ceil(self.dt_s / h_max - 1e-9)))
        self.n_sub = int(n_sub)
        self.sub_step_s = self.dt_s / self.n_sub
        self.x = np.array(x0, dtype=float) if x0 is not None else actuator_initial_state(p, duty_pct)
        if self.x.shape != (N_STATES,):
            raise ValueError(f"x0 must have {N_STATES} elements")
        self.hold(0.0, 0.0, 0)  # compiles the kernels (or loads them from numba's cache) now, not mid-run

    def reset(self, duty_pct: float) -> None:
        """Back to the settled state at ``duty_pct``."""
        self.x = actuator_initial_state(self.p, duty_pct)

    def step(self, t_s: float, duty_pct: float) -> float:
        """Advance ``self.x`` from ``t_s`` by ``dt_s`` at constant duty; return P_c [bar]."""
        return actuator_step(self.x, self.constants, self.tables, self.sub_step_s, self.n_sub, float(t_s),
                             float(duty_pct))

    def hold(self, t_s: float, duty_pct: float, n_steps: int) -> float:
        """``n_steps`` steps at one duty from ``t_s`` (time advanced by ``t += dt_s`` per step); the time after [s]."""
        return actuator_hold(self.x, self.constants, self.tables, self.sub_step_s, self.n_sub, float(t_s),
                             self.dt_s, float(duty_pct), int(n_steps))


# ----------------------------------------------------------------------------------------------
# settled state


def _guess_state(p: ActuatorParams, duty_pct: float) -> np.ndarray:
    c = derived_constants(p)
    d = min(max(duty_pct, 0.0), 100.0)
    i_a = c.i_full * d * 0.01
    a = table_lookup(c.tables[TAB_A_OF_DUTY], d * 0.01)
    pm = c.p_set - 0.1
    f_in = table_lookup(c.tables[TAB_IN_OF_A], a)
    f_ex = table_lookup(c.tables[TAB_EX_OF_A], a)
    num = (c.a_in * f_in) ** 2
    den = num + (c.a_ex * f_ex) ** 2
    ps = pm * num / den if den > 0.0 else 0.0
    return np.array([i_a, a, pm, ps, 0.0, 0.0, 0.0, 0.0, 0.0])


@functools.lru_cache(maxsize=64)
def _settled(p: ActuatorParams, duty_pct: float) -> tuple[float, ...]:
    d_below = max(duty_pct - 3.0, 0.0)
    st = ActuatorStepper(p, 1e-3, x0=_guess_state(p, d_below))
    t = st.hold(0.0, d_below, 1000)
    for k in range(1, 501):  # approach from below by a slow ramp: no overshoot, so the friction state
        st.step(t, d_below + (duty_pct - d_below) * k / 500.0)  # is that of the rising branch
        t += 1e-3
    prev = None
    for _ in range(60):  # hold until P_c and p_s move less than 1e-5 bar in 0.5 s (at most 30 s)
        t = st.hold(t, duty_pct, 500)
        now = (actuator_output_bar(st.x, p), float(st.x[IDX_SOLENOID]))
        if p.pwm_ripple:
            if t > 3.0:
                break
        elif prev is not None and max(abs(now[0] - prev[0]), abs(now[1] - prev[1])) < 1e-5:
            break
        prev = now
    return tuple(st.x.tolist())


def actuator_initial_state(p: ActuatorParams, duty_pct: float) -> np.ndarray:
    """A settled state at ``duty_pct`` [%], as a new array (units of ``STATE_NAMES``).

    Simulated with :class:`ActuatorStepper`: 1 s at 3 % below, a 0.5 s ramp, then held until P_c and
    the solenoid pressure move less than 1e-5 bar in 0.5 s (3 s with ``pwm_ripple``).  Approached from
    below, so the friction state is that of the rising branch.  Cached per (parameters, duty).
    """
    return np.array(_settled(p, float(duty_pct)))
