"""Fixed-step integrator of the truth actuator (``plant_sim.actuator``) for the plant loop, and its settled state.

``ActuatorStepper`` advances the 9 states (``STATE_NAMES``) by one plant step at constant duty;
``actuator_initial_state`` is a settled state at a duty, found by simulating with the stepper.
No scipy here: this module runs in the real-time plant process.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .actuator import (
    IDX_SOLENOID,
    N_STATES,
    ActuatorParams,
    DerivedConstants,
    actuator_output_bar,
    armature_rate,
    derived_constants,
    internal_derivatives,
    open_fractions,
    signed_sqrt,
    signed_sqrt_slope,
    table_lookup,
)

__all__ = ["ActuatorStepper", "actuator_initial_state"]

# ----------------------------------------------------------------------------------------------
# fixed-step integrator

_GAMMA_ROS2 = 1.0 + 1.0 / math.sqrt(2.0)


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
    ~0.01 bar at 4 sub-steps (error ~ h^2), ~30 us per 1 ms step in CPython.

    Switching model (``pwm_ripple=True``): ``n_sub`` (default 8 per ms) semi-implicit Euler sub-steps;
    the coil is integrated exactly across the PWM switching instants.
    """

    def __init__(self, p: ActuatorParams, dt_s: float, x0: np.ndarray | None = None,
                 duty_pct: float = 60.0, n_sub: int | None = None) -> None:
        if dt_s <= 0.0:
            raise ValueError("dt_s must be positive")
        self.p = p
        self.dt_s = float(dt_s)
        self._c = derived_constants(p)
        if n_sub is None:
            h_max = 1.25e-4 if p.pwm_ripple else 2.5e-4
            n_sub = max(1, int(math.ceil(self.dt_s / h_max - 1e-9)))
        self.n_sub = int(n_sub)
        self._h = self.dt_s / self.n_sub
        self.x = np.array(x0, dtype=float) if x0 is not None else actuator_initial_state(p, duty_pct)
        if self.x.shape != (N_STATES,):
            raise ValueError(f"x0 must have {N_STATES} elements")

    def reset(self, duty_pct: float) -> None:
        """Back to the settled state at ``duty_pct``."""
        self.x = actuator_initial_state(self.p, duty_pct)

    def step(self, t_s: float, duty_pct: float) -> float:
        """Advance ``self.x`` from ``t_s`` by ``dt_s`` at constant duty; return P_c [bar]."""
        d = duty_pct if duty_pct > 0.0 else 0.0
        d = d if d < 100.0 else 100.0
        i_a, a, pm, ps, x_mm, v_mm, z_um, pe, pd = self.x.tolist()
        y = (i_a, a, pm, ps, x_mm * 1e-3, v_mm * 1e-3, z_um * 1e-6, pe, pd)
        if self._c.ripple:
            y = self._substeps_switching(t_s, d, y)
        else:
            y = self._substeps_ros2(t_s, d, y)
        i_a, a, pm, ps, xs, vs, z, pe, pd = y
        self.x[:] = (i_a, a, pm, ps, xs * 1e3, vs * 1e3, z * 1e6, pe, pd)
        return pe - pd

    def _substeps_ros2(self, t_s: float, d: float, y: tuple) -> tuple:
        c = self._c
        h = self._h
        g = _GAMMA_ROS2 * h
        i_a, a, pm, ps, xs, vs, z, pe, pd = y
        # --- W = I - g J (diagonal + spool block) at the start of the step, kept for its sub-steps
        t2 = c.t2
        k = c.korif
        f_in = table_lookup(c.tab_in_of_a, a)
        f_ex = table_lookup(c.tab_ex_of_a, a)
        s = (c.p_set - pm) / c.band
        if 0.0 < s < 1.0:
            jm = k * c.a_mfeed * (-signed_sqrt(c.p_line - pm, t2) / c.band
                                  - s * signed_sqrt_slope(c.p_line - pm, t2))
        elif s >= 1.0:
            jm = -k * c.a_mfeed * signed_sqrt_slope(c.p_line - pm, t2)
        elif s > -1.0:
            jm = -k * c.a_mrel * (signed_sqrt(pm, t2) / c.band - s * signed_sqrt_slope(pm, t2))
        else:
            jm = -k * c.a_mrel * signed_sqrt_slope(pm, t2)
        dsin = k * c.a_in * f_in * signed_sqrt_slope(pm - ps, t2)
        w_i = 1.0 / (1.0 + g * c.r_ohm / c.l_h)
        w_a = 1.0 / (1.0 + g / c.tau_arm)
        w_m = 1.0 / (1.0 - g * (jm - c.g_cons - dsin) / c.c_mod)
        w_s = 1.0 / (1.0 + g * (dsin + k * c.a_ex * f_ex * signed_sqrt_slope(ps, t2)) / c.c_sol)
        op = xs - c.overlap
        on = -xs - c.overlap
        xe = c.underlap - xs
        xd = c.underlap + xs
        je = k * c.width_ex * signed_sqrt_slope(pe, t2) * xe if xe > 0.0 else 0.0
        if op > 0.0:
            je += k * c.width * op * signed_sqrt_slope(c.p_line - pe, t2)
        jd = k * c.width_ex * signed_sqrt_slope(pd, t2) * xd if xd > 0.0 else 0.0
        if on > 0.0:
            jd += k * c.width * on * signed_sqrt_slope(c.p_line - pd, t2)
        w_e = 1.0 / (1.0 + g * (je + c.g_conv + c.g_eng) / c.c_eng)
        w_d = 1.0 / (1.0 + g * (jd + c.g_conv + c.g_dis) / c.c_dis)
        mass = c.mass
        g_cm = g * c.c_dash / mass
        g_zm = g / c.z_max
        gs0 = g * c.sigma0 / mass
        deriv = internal_derivatives
        t = t_s
        for _ in range(self.n_sub):
            # stage 1: W k1 = f(y)
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = deriv(c, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
            # spool block of W, refreshed every sub-step: the Dahl stiffness |v|/z_max is taken at the
            # larger of |v| and the quasi-static speed |F_drive|/c the spool reaches within ~m/c
            k_eff = c.k_spring
            if xs > c.x_spring2:
                k_eff += c.k_spring2
            if xs > c.stroke or xs < -c.stroke:
                k_eff += c.k_stop
            v_w = abs(r5 * mass / c.c_dash + vs)
            v_w = v_w if v_w > abs(vs) else abs(vs)
            alpha = 1.0 / (1.0 + g_zm * v_w)
            gz = g * (1.0 - (z if vs >= 0.0 else -z) / c.z_max)  # g * d(dz/dt)/dv
            gk = g * k_eff / mass
            gsa = gs0 * alpha
            w_v = 1.0 / (1.0 + g_cm + g * gk + gsa * gz)
            a0 = r0 * w_i
            a1 = r1 * w_a
            a2 = r2 * w_m
            a3 = r3 * w_s
            a5 = (r5 - gk * r4 - gsa * r6) * w_v
            a4 = r4 + g * a5
            a6 = alpha * (r6 + gz * a5)
            a7 = r7 * w_e
            a8 = r8 * w_d
            # stage 2: W k2 = f(y + h k1) - 2 k1
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = deriv(
                c, t + h, d, i_a + h * a0, a + h * a1, pm + h * a2, ps + h * a3, xs + h * a4, vs + h * a5,
                z + h * a6, pe + h * a7, pd + h * a8)
            r4 -= 2.0 * a4
            r5 -= 2.0 * a5
            r6 -= 2.0 * a6
            b5 = (r5 - gk * r4 - gsa * r6) * w_v
            b4 = r4 + g * b5
            b6 = alpha * (r6 + gz * b5)
            # y += h (3/2 k1 + 1/2 k2)
            i_a += h * (1.5 * a0 + 0.5 * (r0 - 2.0 * a0) * w_i)
            a += h * (1.5 * a1 + 0.5 * (r1 - 2.0 * a1) * w_a)
            pm += h * (1.5 * a2 + 0.5 * (r2 - 2.0 * a2) * w_m)
            ps += h * (1.5 * a3 + 0.5 * (r3 - 2.0 * a3) * w_s)
            xs += h * (1.5 * a4 + 0.5 * b4)
            vs += h * (1.5 * a5 + 0.5 * b5)
            z += h * (1.5 * a6 + 0.5 * b6)
            pe += h * (1.5 * a7 + 0.5 * (r7 - 2.0 * a7) * w_e)
            pd += h * (1.5 * a8 + 0.5 * (r8 - 2.0 * a8) * w_d)
            t += h
        # the mean stroke and the bristle deflection are bounded physically; keep round-off inside
        a = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
        zm = c.z_max
        z = -zm if z < -zm else (zm if z > zm else z)
        return (i_a, a, pm, ps, xs, vs, z, pe, pd)

    def _substeps_switching(self, t_s: float, d: float, y: tuple) -> tuple:
        c = self._c
        h = self._h
        t2 = c.t2
        k = c.korif
        kw = k * c.width
        kx = k * c.width_ex
        kin = k * c.a_in
        kex = k * c.a_ex
        mass = c.mass
        zmax = c.z_max
        p_line = c.p_line
        i_a, a, pm, ps, xs, vs, z, pe, pd = y
        t = t_s
        for _ in range(self.n_sub):
            i_a = _coil_pwm_exact(i_a, t, h, d, c)
            a += h * armature_rate(i_a, a, c.i_pull, c.i_drop, c.arm_rate)
            a = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
            f_in, f_ex = open_fractions(a, c.ov_in, c.ov_ex)
            t += h
            # modulator and solenoid pressures, each linearly implicit in itself
            r = internal_derivatives(c, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
            s = (c.p_set - pm) / c.band
            if 0.0 < s < 1.0:
                jm = k * c.a_mfeed * (-signed_sqrt(p_line - pm, t2) / c.band
                                      - s * signed_sqrt_slope(p_line - pm, t2))
            elif s >= 1.0:
                jm = -k * c.a_mfeed * signed_sqrt_slope(p_line - pm, t2)
            elif s > -1.0:
                jm = -k * c.a_mrel * (signed_sqrt(pm, t2) / c.band - s * signed_sqrt_slope(pm, t2))
            else:
                jm = -k * c.a_mrel * signed_sqrt_slope(pm, t2)
            dsin = kin * f_in * signed_sqrt_slope(pm - ps, t2)
            pm += h * r[2] / (1.0 - h * (jm - c.g_cons - dsin) / c.c_mod)
            ps += h * r[3] / (1.0 + h * (dsin + kex * f_ex * signed_sqrt_slope(ps, t2)) / c.c_sol)
            # spool block, linearly implicit in spring/stop, dashpot and friction stiffness
            r = internal_derivatives(c, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
            k_eff = c.k_spring
            if xs > c.x_spring2:
                k_eff += c.k_spring2
            if xs > c.stroke or xs < -c.stroke:
                k_eff += c.k_stop
            alpha = 1.0 / (1.0 + h * abs(vs) / zmax)
            hm = h / mass
            # r[5] holds the full force / mass at (x, v, z); implicit corrections for the linear terms
            dv = (r[5] * h - hm * (h * k_eff * vs + c.sigma0 * (alpha * (z + h * vs) - z))) / (
                1.0 + hm * (c.c_dash + h * k_eff + h * c.sigma0 * alpha))
            vs += dv
            xs += h * vs
            z = alpha * (z + h * vs)
            z = -zmax if z < -zmax else (zmax if z > zmax else z)
            # chamber pressures, each linearly implicit in itself
            r = internal_derivatives(c, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
            op = xs - c.overlap
            on = -xs - c.overlap
            xe = c.underlap - xs
            xd = c.underlap + xs
            je = kx * signed_sqrt_slope(pe, t2) * xe if xe > 0.0 else 0.0
            if op > 0.0:
                je += kw * op * signed_sqrt_slope(p_line - pe, t2)
            jd = kx * signed_sqrt_slope(pd, t2) * xd if xd > 0.0 else 0.0
            if on > 0.0:
                jd += kw * on * signed_sqrt_slope(p_line - pd, t2)
            pe += h * r[7] / (1.0 + h * (je + c.g_conv + c.g_eng) / c.c_eng)
            pd += h * r[8] / (1.0 + h * (jd + c.g_conv + c.g_dis) / c.c_dis)
        return (i_a, a, pm, ps, xs, vs, z, pe, pd)


def _coil_pwm_exact(i_a: float, t0: float, h: float, duty_pct: float, c: DerivedConstants) -> float:
    """Coil current after [t0, t0+h] under the on/off PWM, exact across the switching instants.

    The PWM period starts switched on; segments between switching instants are integrated exactly,
    the level of a segment is taken at its midpoint (robust against rounding at the instants).
    """
    period = 1.0 / c.carrier_hz
    on_s = duty_pct * 0.01 * period
    t_end = t0 + h
    k = math.floor(t0 / period)
    cuts = []
    while True:
        base = k * period
        for tc in (base, base + on_s):
            if t0 < tc < t_end:
                cuts.append(tc)
        if base + period >= t_end:
            break
        k += 1
    cuts.sort()
    cuts.append(t_end)
    tau = c.tau_coil
    t = t0
    for tc in cuts:
        seg = tc - t
        if seg <= 0.0:
            continue
        mid = 0.5 * (t + tc)
        ph = mid - math.floor(mid / period) * period
        target = c.i_full if ph < on_s else 0.0
        i_a = target + (i_a - target) * math.exp(-seg / tau)
        t = tc
    return i_a


# ----------------------------------------------------------------------------------------------
# settled state


def _guess_state(p: ActuatorParams, duty_pct: float) -> np.ndarray:
    c = derived_constants(p)
    d = min(max(duty_pct, 0.0), 100.0)
    i_a = c.i_full * d * 0.01
    a = table_lookup(c.tab_a_of_duty, d * 0.01)
    pm = c.p_set - 0.1
    f_in = table_lookup(c.tab_in_of_a, a)
    f_ex = table_lookup(c.tab_ex_of_a, a)
    num = (c.a_in * f_in) ** 2
    den = num + (c.a_ex * f_ex) ** 2
    ps = pm * num / den if den > 0.0 else 0.0
    return np.array([i_a, a, pm, ps, 0.0, 0.0, 0.0, 0.0, 0.0])


@functools.lru_cache(maxsize=64)
def _settled(p: ActuatorParams, duty_pct: float) -> tuple[float, ...]:
    d_below = max(duty_pct - 3.0, 0.0)
    st = ActuatorStepper(p, 1e-3, x0=_guess_state(p, d_below))
    t = 0.0
    for _ in range(1000):
        st.step(t, d_below)
        t += 1e-3
    for k in range(1, 501):  # approach from below by a slow ramp: no overshoot, so the friction state
        st.step(t, d_below + (duty_pct - d_below) * k / 500.0)  # is that of the rising branch
        t += 1e-3
    prev = None
    for _ in range(60):  # hold until P_c and p_s move less than 1e-5 bar in 0.5 s (at most 30 s)
        for _ in range(500):
            st.step(t, duty_pct)
            t += 1e-3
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
