"""Observer design and runtime (tcu_design.observer_design, .uncertainty, .observer_bounds /
tcu_emulator.observer_records, tcu_emulator.observer).

Test numbers: I_e 0.2 kg m^2, I_v 15 kg m^2 (4th gear), c 1 N m s/rad, k_c 27 N m/bar; actuator =
5 Hz, damping 0.6, 0.1 bar/% taken to discrete time (ZOH, T = 0.01 s) and back with Tustin, as the
identification chain does (hence the small negative d and the zero at +2/T).
Truth in the closed-loop tests is the linear 3-state model with the true c, k_c, I_v, discretised
exactly at 1 ms; a PI slip controller plus a multisine sets the duty at 100 Hz.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.linalg import expm as scipy_expm

from tcu_design.observer_bounds import (
    decay_rate_per_s,
    design_report,
    impulse_peak_gain,
    nominal_convergence_time_s,
    peak_pressure_gain_bar_per_radps2,
    ultimate_bounds,
)
from tcu_design.observer_design import clutch_gain_nm_per_bar, design_observer
from tcu_design.uncertainty import worst_case_uncertainty
from tcu_emulator.linalg import expm
from tcu_emulator.observer import RobustObserver, foh_matrices
from tcu_emulator.observer_records import (
    ActuatorTF,
    MechanicalNominal,
    ObserverDesign,
    ObserverDesignError,
    ObserverOptions,
    UncertaintyRanges,
    verify_design,
)

ACT = ActuatorTF(b1=-0.45859121, b2=99.29824494, a1=38.18237287, a2=991.43702116, d=-1.558776e-4)
MECH = MechanicalNominal(
    inertia_engine_kgm2=0.2, inertia_vehicle_kgm2=15.0, damping_nms_per_rad=1.0, clutch_gain_nm_per_bar=27.0
)
UNC = UncertaintyRanges(
    damping_nms_per_rad=(0.5, 2.0),
    clutch_gain_nm_per_bar=(22.0, 33.0),
    inertia_vehicle_kgm2=(13.5, 17.0),
    torque_error_max_nm=10.0,
    slip_max_radps=25.0,
    pressure_max_bar=4.0,
    vehicle_torque_max_nm=50.0,
)
DT_S = 0.01
SLIP_REF_RADPS = 12.0


@pytest.fixture(scope="module")
def design() -> ObserverDesign:
    return design_observer(ACT, MECH, UNC, ObserverOptions())


# ---------------------------------------------------------------------------------------------
# closed-loop harness


def _net_engine_torque_nm(t: float) -> float:  # T_e - T_p
    return 55.0 + 10.0 * math.sin(2 * math.pi * 0.3 * t) + 5.0 * math.sin(2 * math.pi * 1.1 * t)


def _vehicle_torque_nm(t: float) -> float:  # T_t - T_l/(r_t r_f), |.| <= 40 < 50
    return 40.0 * math.sin(2 * math.pi * 0.5 * t)


def simulate(
    estimators,
    *,
    damping=1.0,
    clutch_gain=27.0,
    inertia_vehicle=15.0,
    torque_error=lambda t: 0.0,
    pressure_offset_bar=0.0,
    duration_s=4.0,
    actuator=ACT,
    seed=1,
):
    """Closed loop at 100 Hz: at t_k the controller picks v_k from y_k, each estimator gets
    (y_k, v_k, f_k) and returns P_c(t_k) = x2 + d v_k, then the truth runs [t_k, t_k+1] with v_k."""
    rng = np.random.default_rng(seed)
    ie = MECH.inertia_engine_kgm2
    kap = 1.0 / ie + 1.0 / inertia_vehicle
    alpha, beta = damping * kap, clutch_gain * kap
    a = np.array([[-alpha, -beta, 0.0], [0.0, -actuator.a1, 1.0], [0.0, -actuator.a2, 0.0]])
    b = np.array([[-beta * actuator.d, 1.0], [actuator.b1, 0.0], [actuator.b2, 0.0]])  # inputs (v, F)
    h = 0.001
    big = np.zeros((5, 5))
    big[:3, :3], big[:3, 3:] = a * h, b * h
    e = scipy_expm(big)
    phi, gam = e[:3, :3], e[:3, 3:]
    freqs = np.array([0.3, 0.7, 1.3, 2.1, 3.1, 4.3, 5.5, 7.1])
    phases = rng.uniform(0.0, 2 * np.pi, freqs.size)

    def f_nominal(t):  # what the TCU computes from CAN: estimated torque, nominal I_v
        t_e = _net_engine_torque_nm(t) - torque_error(t)
        return t_e / ie - _vehicle_torque_nm(t) / MECH.inertia_vehicle_kgm2

    def f_true(t):
        return _net_engine_torque_nm(t) / ie - _vehicle_torque_nm(t) / inertia_vehicle

    p0 = (_net_engine_torque_nm(0.0) / ie - alpha * SLIP_REF_RADPS) / beta
    v = integ = p0 / actuator.static_gain_bar_per_pct  # the loop starts in steady state
    x2 = p0 - actuator.d * v
    x = np.array([SLIP_REF_RADPS, x2, actuator.a1 * x2 - actuator.b1 * v])
    n = int(round(duration_s / DT_S))
    out = {k: np.zeros(n) for k in ("t", "p", "y", "v", "f")}
    out["p_est"] = np.zeros((len(estimators), n))
    w_max, y_rng, p_rng = 0.0, [np.inf, -np.inf], [np.inf, -np.inf]
    an, bn = MECH.alpha_per_s, MECH.beta_radps2_per_bar
    out["x0"] = x.copy()
    for i in range(n):
        t = i * DT_S
        y, f = x[0], f_nominal(t)
        err = y - SLIP_REF_RADPS
        integ += 3.0 * err * DT_S
        v = integ + 0.5 * err + 0.8 * float(np.sin(2 * np.pi * freqs * t + phases).sum())
        p = x[1] + actuator.d * v  # pressure once the new command is applied
        if i == 0:
            for est in estimators:
                est.reset(y, p + pressure_offset_bar, v=v)
            est_p = [p + pressure_offset_bar] * len(estimators)
        else:
            est_p = [est.step(y, v, f) for est in estimators]
        out["t"][i], out["p"][i], out["y"][i], out["v"][i], out["f"][i] = t, p, y, v, f
        out["p_est"][:, i] = est_p
        for j in range(10):
            tm = t + (j + 0.5) * h
            x = phi @ x + gam @ np.array([v, f_true(tm)])
            pc = x[1] + actuator.d * v
            w = (f_true(tm) - alpha * x[0] - beta * pc) - (f_nominal(tm) - an * x[0] - bn * pc)
            w_max = max(w_max, abs(w))
            y_rng = [min(y_rng[0], x[0]), max(y_rng[1], x[0])]
            p_rng = [min(p_rng[0], pc), max(p_rng[1], pc)]
    out.update(w_max=w_max, y_range=y_rng, p_range=p_rng)
    return out


class Predictor:
    """The identified actuator model run open loop (the paper's 'pure predictor' baseline)."""

    def __init__(self, act: ActuatorTF = ACT):
        a = np.array([[-act.a1, 1.0], [-act.a2, 0.0]])
        self.phi, g0, _ = foh_matrices(a, np.array([[act.b1], [act.b2]]), DT_S)
        self.gam, self.act = g0[:, 0], act

    def reset(self, slip, pressure, v=None):
        v_ss = pressure / self.act.static_gain_bar_per_pct
        x2 = pressure - self.act.d * v_ss
        self.x = np.array([x2, self.act.a1 * x2 - self.act.b1 * v_ss])
        self.v_prev = v_ss if v is None else v

    def step(self, slip, v, f):
        self.x = self.phi @ self.x + self.gam * self.v_prev
        self.v_prev = v
        return self.x[0] + self.act.d * v


# ---------------------------------------------------------------------------------------------
# design


def test_lyapunov_equation_and_hurwitz(design):
    a22 = np.array([[-ACT.a1, 1.0], [-ACT.a2, 0.0]])
    p22, q22 = np.array(design.p22), np.array(design.q22)
    residual = np.linalg.norm(a22.T @ p22 + p22 @ a22 + q22) / np.linalg.norm(q22)
    assert residual < 1e-9
    assert np.all(np.linalg.eigvalsh(p22) > 0.0)
    ev = np.linalg.eigvals(design.a_observer)
    assert ev.real.max() < 0.0
    # reference design: a real pole near -18.9 and a pair near -22.2 +- 33.2j (rad/s)
    np.testing.assert_allclose(sorted(ev.real), [-22.156, -22.156, -18.936], atol=2e-3)
    np.testing.assert_allclose(design.gain_l, [20.0, -3.5414, -38.962], rtol=1e-4)
    print(f"\neigenvalues A-LC {np.round(design.eigenvalues, 3)}")
    print(f"eigenvalues in the boundary layer {np.round(design.eigenvalues_boundary_layer, 2)}")
    print(f"L = {np.round(design.gain_l, 4)}, p11 = {design.p11:.4e}, eta = {design.eta:.4f}")
    print(f"mu = {decay_rate_per_s(design):.3f} 1/s, bounds {design_report(design)}")


def test_cross_terms_cancel(design):
    a_l, p = design.a_observer, design.p_matrix
    m = a_l.T @ p + p @ a_l
    assert np.linalg.norm(m[0, 1:]) / np.linalg.norm(m) < 1e-12
    expected = np.zeros((3, 3))
    expected[0, 0] = -2.0 * design.p11 * (MECH.alpha_per_s + design.gain_l[0])
    expected[1:, 1:] = -np.array(design.q22)
    np.testing.assert_allclose(m, expected, rtol=1e-9, atol=1e-12 * np.abs(m).max())
    assert np.linalg.eigvalsh(0.5 * (m + m.T)).max() < 0.0


@pytest.mark.parametrize("a1, a2", [(-5.0, 900.0), (30.0, -100.0), (0.0, 900.0)])
def test_unstable_actuator_raises(a1, a2):
    with pytest.raises(ObserverDesignError, match="not Hurwitz") as exc:
        design_observer(replace(ACT, a1=a1, a2=a2), MECH, UNC, ObserverOptions())
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"options": ObserverOptions(l1_per_s=-6.0)}, "must exceed -alpha"),
        ({"mech": replace(MECH, damping_nms_per_rad=3.0)}, "outside its uncertainty range"),
        ({"options": ObserverOptions(q22=((1.0, 2.0), (2.0, 1.0)))}, "positive definite"),
    ],
)
def test_bad_design_inputs_raise(kwargs, match):
    args = {"actuator": ACT, "mech": MECH, "uncertainty": UNC, "options": ObserverOptions(), **kwargs}
    with pytest.raises(ObserverDesignError, match=match):
        design_observer(**args)


def test_options_validate():
    with pytest.raises(ObserverDesignError, match="eta_margin"):
        ObserverOptions(eta_margin=0.9)
    with pytest.raises(ObserverDesignError, match="eps_radps"):
        ObserverOptions(eps_radps=0.0)


def test_rho_is_the_corner_maximum_of_w():
    rho, terms = worst_case_uncertainty(MECH, UNC)
    ie, s_nom = 0.2, 1.0 / 15.0
    rng = np.random.default_rng(0)
    n = 200_000
    dt = rng.uniform(-10, 10, n)
    tv = rng.uniform(-50, 50, n)
    s = 1.0 / rng.uniform(13.5, 17.0, n)
    c = rng.uniform(0.5, 2.0, n)
    k = rng.uniform(22.0, 33.0, n)
    y = rng.uniform(0.0, 25.0, n)
    p = rng.uniform(0.0, 4.0, n)
    kap = 1 / ie + s
    w = (
        dt / ie
        - tv * (s - s_nom)
        + (MECH.alpha_per_s - c * kap) * y
        + (MECH.beta_radps2_per_bar - k * kap) * p
    )
    assert np.abs(w).max() <= rho * (1 + 1e-12)
    # worst corner by hand: dT = -10, c = 2, k_c = 33, I_v = 13.5 (s high), y = 25, P = 4, T_v = +50
    s_hi = 1 / 13.5
    w_corner = (
        -10 / ie
        - 50 * (s_hi - s_nom)
        + (MECH.alpha_per_s - 2.0 * (5 + s_hi)) * 25
        + (MECH.beta_radps2_per_bar - 33.0 * (5 + s_hi)) * 4
    )
    w_corner = abs(w_corner)
    assert rho == pytest.approx(w_corner, rel=1e-12)
    assert terms["torque"] == pytest.approx(50.0)
    assert terms["damping"] == pytest.approx(abs(MECH.alpha_per_s - 2.0 * (5 + 1 / 13.5)) * 25)
    assert terms["clutch_gain"] == pytest.approx(abs(MECH.beta_radps2_per_bar - 33.0 * (5 + 1 / 13.5)) * 4)
    assert rho <= terms["sum"]
    rounded = {k: round(v, 2) for k, v in terms.items()}
    print(f"\nrho = {rho:.2f} rad/s^2, terms {rounded}")


def test_clutch_gain_from_friction():
    # DESIGN.md: R_o 0.125 m, R_i 0.095 m, N_f 1: k_c 22.9..34.4 N m/bar for mu 0.10..0.15 (27 at mu ~0.118)
    assert clutch_gain_nm_per_bar(0.10, 0.125, 0.095) == pytest.approx(22.949, rel=1e-4)
    assert clutch_gain_nm_per_bar(0.15, 0.125, 0.095) == pytest.approx(34.424, rel=1e-4)


def test_design_round_trips_through_yaml(design):
    text = yaml.safe_dump(design.to_dict())
    loaded = ObserverDesign.from_dict(yaml.safe_load(text))
    assert loaded == design
    assert json.loads(json.dumps(design.to_dict()))["gain_l"] == list(design.gain_l)


@pytest.mark.parametrize(
    "key, change, match",
    [
        ("gain_l", lambda g: [g[0], g[1] * 1.01, g[2]], "differ from p11"),
        ("p22", lambda p: [[p[0][0] * 1.01, p[0][1]], p[1]], "Lyapunov residual"),
        ("gain_l", lambda g: [-10.0, g[1], g[2]], "must exceed -alpha"),
        ("eta", lambda e: 0.5 * e, "below p11"),
    ],
)
def test_tampered_design_is_rejected(design, key, change, match):
    data = design.to_dict()
    data[key] = change(data[key])
    with pytest.raises(ObserverDesignError, match=match):
        ObserverDesign.from_dict(data)


def test_missing_key_is_a_design_error(design):
    data = design.to_dict()
    del data["p22"]
    with pytest.raises(ObserverDesignError, match="p22"):
        ObserverDesign.from_dict(data)


def test_numpy_expm_matches_scipy(design):
    rng = np.random.default_rng(3)
    for m in (design.a_observer * DT_S, design.a_observer * 0.3, rng.normal(size=(7, 7)) * 4.0):
        np.testing.assert_allclose(
            expm(m), scipy_expm(m), rtol=1e-12, atol=1e-13 * np.abs(scipy_expm(m)).max()
        )


# ---------------------------------------------------------------------------------------------
# runtime


def test_reset_is_a_steady_state(design):
    obs = RobustObserver(design)
    obs.reset(10.0, pressure_bar=2.0)
    v_ss = 2.0 / ACT.static_gain_bar_per_pct
    f_ss = MECH.alpha_per_s * 10.0 + MECH.beta_radps2_per_bar * 2.0
    for _ in range(200):
        p = obs.step(10.0, v_ss, f_ss)
    assert p == pytest.approx(2.0, abs=1e-9)
    assert obs.state[0] == pytest.approx(10.0, abs=1e-9)


def _observer_ode_reference(design, eta, hold, slip0, p_init, ys, vs, fs):
    """RK45 (rtol 1e-10) of the continuous observer ODE with the runtime's input hold, per period:
    period k (t_{k-1}..t_k) sees v_{k-1}, and y, f held at sample k or interpolated k-1 -> k."""
    a, b, lv = design.a_matrix, design.b_vector, design.l_vector
    p11, eps = design.p11, design.eps_radps
    obs = RobustObserver(design, eta_override=eta)
    obs.reset(slip0, p_init, v=vs[0])
    x = np.array(obs.state)
    states = [x]
    y_prev, f_prev = slip0, fs[1]
    for k in range(1, len(ys)):
        t0 = (k - 1) * DT_S
        if hold == "linear":

            def yf(t, a0=y_prev, a1=ys[k], t0=t0):
                return a0 + (t - t0) / DT_S * (a1 - a0)

            def ff(t, a0=f_prev, a1=fs[k], t0=t0):
                return a0 + (t - t0) / DT_S * (a1 - a0)
        else:

            def yf(t, a1=ys[k]):
                return a1

            def ff(t, a1=fs[k]):
                return a1

        def rhs(t, xx, v=vs[k - 1]):
            e = yf(t) - xx[0]
            dx = a @ xx + b * v + lv * e
            dx[0] += ff(t) + eta / p11 * min(1.0, max(-1.0, e / eps))
            return dx

        sol = solve_ivp(rhs, (t0, t0 + DT_S), x, method="RK45", rtol=1e-10, atol=1e-12, max_step=1e-4)
        x = sol.y[:, -1]
        states.append(x)
        y_prev, f_prev = ys[k], fs[k]
    return np.array(states)


@pytest.mark.parametrize("hold", ["linear", "zoh"])
@pytest.mark.parametrize("robust", [True, False])
def test_runtime_step_matches_continuous_ode(design, hold, robust):
    data = simulate(
        [],
        damping=0.5,
        clutch_gain=22.0,
        inertia_vehicle=17.0,
        duration_s=1.0,
        torque_error=lambda t: 10.0 * (0.6 + 0.4 * math.sin(2 * math.pi * 0.3 * t)),
    )
    ys, vs, fs = data["y"], data["v"], data["f"]
    eta = design.eta if robust else 0.0
    # start 2 rad/s and 2.6 bar off: the slip error leaves the boundary layer (reaching phase)
    slip0, p_init = ys[0] + 2.0, data["p"][0] - 2.6
    ref = _observer_ode_reference(design, eta, hold, slip0, p_init, ys, vs, fs)
    obs = RobustObserver(design, eta_override=eta, hold=hold)
    obs.reset(slip0, p_init, v=vs[0])
    states = [np.array(obs.state)]
    for k in range(1, len(ys)):
        obs.step(ys[k], vs[k], fs[k])
        states.append(np.array(obs.state))
    diff = np.abs(np.array(states) - ref)
    print(
        f"\n{hold} eta={eta:.3f} substeps={obs.substeps}: max |dx2| {diff[:, 1].max():.2e} bar, "
        f"after 0.3 s {diff[30:, 1].max():.2e} bar, max |dx1| {diff[:, 0].max():.2e} rad/s"
    )
    if not robust:  # linear: exact discretisation of the same input hold
        assert diff[:, 1].max() < 1e-9
    else:  # dead zone held at its trapezoidal mean: measured 2.1e-4 (linear) / 1.2e-3 (zoh) bar
        assert diff[:, 1].max() < 5e-3
        assert diff[30:, 1].max() < 1e-3


@pytest.mark.parametrize("robust", [True, False])
def test_nominal_convergence_from_one_bar_off(design, robust):
    obs = RobustObserver(design, eta_override=None if robust else 0.0)
    data = simulate([obs], pressure_offset_bar=1.0, duration_s=2.0)
    err = np.abs(data["p_est"][0] - data["p"])
    t = data["t"]
    # guaranteed (Lyapunov, W = 0): |e2(t)| <= sqrt(V0 (P^-1)_22) exp(-mu t/2)
    obs0 = RobustObserver(design)
    obs0.reset(data["y"][0], data["p"][0] + 1.0, v=data["v"][0])
    e0 = data["x0"] - np.array(obs0.state)
    t_guaranteed = nominal_convergence_time_s(design, e0, 0.01)
    above = np.nonzero(err > 0.01)[0]
    t_measured = t[above[-1] + 1] if above.size else 0.0
    print(
        f"\n{'robust' if robust else 'luenberger'}: |e| < 0.01 bar from t = {t_measured:.2f} s "
        f"(guaranteed {t_guaranteed:.3f} s); residual after 1 s {err[t >= 1.0].max():.1e} bar"
    )
    assert t_guaranteed == pytest.approx(0.565, abs=0.01)
    assert err[0] == pytest.approx(1.0)
    assert err[t >= t_guaranteed].max() < 0.01
    assert err[t >= 1.0].max() < 2e-3  # sampling residual (measured 2.7e-5 robust, 4.8e-4 Luenberger)


CORNERS = [  # (c, k_c, I_v, sign of the torque error)
    (0.5, 22.0, 17.0, +1.0),
    (2.0, 33.0, 13.5, -1.0),
    (0.5, 33.0, 17.0, +1.0),
    (2.0, 22.0, 13.5, -1.0),
]


@pytest.mark.parametrize("c, k, iv, sign", CORNERS)
def test_robust_beats_luenberger_under_uncertainty(design, c, k, iv, sign):
    robust, luen = RobustObserver(design), RobustObserver(design, eta_override=0.0)
    data = simulate(
        [robust, luen],
        damping=c,
        clutch_gain=k,
        inertia_vehicle=iv,
        torque_error=lambda t: sign * 10.0 * (0.6 + 0.4 * math.sin(2 * math.pi * 0.3 * t)),
    )
    # the run stays inside the envelope the design assumed, so |W| <= rho must hold
    assert 0.0 <= data["y_range"][0] and data["y_range"][1] <= UNC.slip_max_radps
    assert 0.0 <= data["p_range"][0] and data["p_range"][1] <= UNC.pressure_max_bar
    assert data["w_max"] <= design.rho_radps2
    err = data["p_est"] - data["p"]
    mse_rob, mse_luen = np.mean(err[0] ** 2), np.mean(err[1] ** 2)
    print(
        f"\n(c={c}, k_c={k}, I_v={iv}, dT sign {sign:+.0f}) max|W| {data['w_max']:.0f} of rho "
        f"{design.rho_radps2:.0f}: MSE robust {mse_rob:.2e}, Luenberger {mse_luen:.2e} bar^2; "
        f"max |e| {np.abs(err[0]).max():.3f} / {np.abs(err[1]).max():.3f} bar"
    )
    assert mse_rob < mse_luen
    # the guaranteed bounds hold (initial error 0, so for all t)
    assert np.abs(err[0]).max() <= ultimate_bounds(design)["pressure_bar"]
    assert np.abs(err[1]).max() <= design.rho_radps2 * peak_pressure_gain_bar_per_radps2(design)


def test_actuator_model_error_tradeoff(design):
    """DESIGN.md's trade-off, in numbers: with a wrong actuator model (gain +15 %, 4.5 Hz, damping
    0.5) and exact mechanics, the Luenberger observer corrects the actuator error (beats the open-loop
    predictor) while the robust observer, whose high boundary-layer gain keeps e1 ~ 0, behaves
    like the predictor; with mechanical uncertainty added the Luenberger is worse than both."""
    wn = 2 * math.pi * 4.5
    act_true = ActuatorTF(b1=0.0, b2=0.115 * wn**2, a1=2 * 0.5 * wn, a2=wn**2, d=0.0)
    results = {}
    for label, kw in (
        ("exact mechanics", {}),
        (
            "c 0.5, k_c 22, I_v 17, dT +6..10",
            dict(
                damping=0.5,
                clutch_gain=22.0,
                inertia_vehicle=17.0,
                torque_error=lambda t: 10 * (0.6 + 0.4 * math.sin(1.885 * t)),
            ),
        ),
    ):
        est = [RobustObserver(design), RobustObserver(design, eta_override=0.0), Predictor()]
        data = simulate(est, actuator=act_true, **kw)
        err = (data["p_est"] - data["p"])[:, 50:]
        results[label] = np.mean(err**2, axis=1)
        print(
            f"\n{label}: MSE robust {results[label][0]:.3e}, Luenberger {results[label][1]:.3e}, "
            f"predictor {results[label][2]:.3e} bar^2"
        )
    rob, luen, pred = results["exact mechanics"]
    assert luen < 0.8 * pred
    assert abs(rob - pred) < 0.1 * pred
    rob, luen, pred = results["c 0.5, k_c 22, I_v 17, dT +6..10"]
    assert luen > rob and luen > pred


def test_large_boundary_layer_gain_stays_stable(design):
    tiny = replace(design, eps_radps=1e-3)  # in-layer gain ~3.6e5 1/s
    obs = RobustObserver(tiny)
    assert obs.substeps == 64
    assert obs.spectral_radius_inside < 1.0 and obs.spectral_radius_outside < 1.0
    data = simulate([obs], pressure_offset_bar=1.0, duration_s=1.5)
    err = np.abs(data["p_est"][0] - data["p"])
    assert np.all(np.isfinite(err)) and err[data["t"] >= 1.0].max() < 0.01


def test_bad_runtime_arguments(design):
    with pytest.raises(ValueError, match="eta"):
        RobustObserver(design, eta_override=-1.0)
    with pytest.raises(ValueError, match="hold"):
        RobustObserver(design, hold="foh")
    with pytest.raises(ValueError, match="dt_s"):
        RobustObserver(design, dt_s=0.0)


def test_step_does_not_allocate(design):
    obs = RobustObserver(design)
    obs.reset(10.0, 2.0)
    ys = [10.0 + 0.3 * math.sin(0.1 * i) for i in range(2000)]
    for y in ys[:100]:
        obs.step(y, 20.0, 300.0)
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    for y in ys:
        obs.step(y, 20.0, 300.0)
    after, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before <= 256 and peak - before <= 1024


def test_runtime_imports_no_scipy_and_no_plant_sim(design, tmp_path, scipy_modules_numba_loads):
    """The observer's runtime imports no plant_sim and, of scipy, only what numba's BLAS probe loads (its kernels
    are numba's): no scipy code runs in the 100 Hz task."""
    path = tmp_path / "observer.yaml"
    path.write_text(yaml.safe_dump(design.to_dict()))
    code = (
        "import sys, yaml\n"
        "from tcu_emulator.observer import RobustObserver\n"
        "from tcu_emulator.observer_records import ObserverDesign\n"
        f"d = ObserverDesign.from_dict(yaml.safe_load(open({str(path)!r})))\n"
        "o = RobustObserver(d); o.reset(10.0, 2.0); p = o.step(10.0, 20.0, 300.0)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('scipy', 'plant_sim')))\n"
        "print(repr(p))\n"
    )
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert res.returncode == 0, res.stderr
    loaded, p = res.stdout.strip().splitlines()
    assert set(eval(loaded)) <= scipy_modules_numba_loads, loaded  # a printed list of str; no plant_sim in it
    assert math.isfinite(float(p))


def test_verify_design_accepts_the_design(design):
    verify_design(design)  # raises on failure
    rep = design_report(design)
    assert rep["checks"]["lyapunov"] < 1e-12 and rep["checks"]["cross_term"] < 1e-12
    assert rep["ultimate_bound_robust"]["pressure_bar"] < rep["ultimate_bound_luenberger"]["pressure_bar"]


# ---------------------------------------------------------------------------------------------
# the full (non-block-diagonal) design and the boundary layer sized from the noise (README "The observer")

FULL = ObserverOptions(robust_design="full", dc_trust=0.1, boundary_layer="noise")  # the bench's default


@pytest.fixture(scope="module")
def full_design() -> ObserverDesign:
    return design_observer(ACT, MECH, UNC, FULL)


def test_full_design_is_walcott_zak_with_a_full_p(full_design):
    d = full_design
    p, q = d.p_matrix, d.q_matrix
    assert np.abs(p[0, 1:]).max() > 1e-3 * p[0, 0]  # not block-diagonal
    assert np.linalg.eigvalsh(p).min() > 0.0 and np.linalg.eigvalsh(0.5 * (q + q.T)).min() > 0.0  # the LMI
    # the switching term eta P^-1 C^T reaches the pressure states, along [1, -K]
    np.testing.assert_allclose(d.p11 * np.linalg.solve(p, [1.0, 0.0, 0.0]), d.switching_direction, rtol=1e-9,
                               atol=1e-12)
    assert d.switching_direction[2] < 0.0 and d.sliding_gain[0] == 0.0
    # sliding-mode pressure dynamics: s^2 + a1 s + a2 / (1 - dc_trust) (independent: the polynomial's roots)
    expected = np.sort_complex(np.roots([1.0, ACT.a1, ACT.a2 / (1.0 - 0.1)]))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(d.a22_sliding)), expected, rtol=1e-9)
    assert design_report(d)["dc_trust"] == pytest.approx(0.1, rel=1e-12)
    # boundary layer from the noise: 0.1 rpm / 2 + (10 N m / I_e) * peak gain of the linear loop to the slip
    assert d.eps_radps == pytest.approx(0.05 * 2 * math.pi / 60 + 50.0 * impulse_peak_gain(d.a_observer, 0))
    assert d.eps_radps == pytest.approx(1.504, abs=5e-4)
    # the block-diagonal design is the K = 0 case of the same construction, to the last bit
    bd = design_observer(ACT, MECH, UNC, ObserverOptions())
    assert bd.is_block_diagonal and np.array_equal(bd.p_matrix, bd.p_sliding)
    np.testing.assert_array_equal(bd.switching_direction, [1.0, 0.0, 0.0])
    loaded = ObserverDesign.from_dict(yaml.safe_load(yaml.safe_dump(d.to_dict())))
    assert loaded == d


@pytest.mark.parametrize(
    "key, change, match",
    [
        ("sliding_gain", lambda k: [k[0], -20.0], "A22 - K beta C2 are not Hurwitz"),
        ("sliding_gain", lambda k: [k[0], k[1] * 1.01], "Lyapunov residual"),
        ("p22", lambda p: [[p[0][0] * 1.01, p[0][1]], p[1]], "Lyapunov residual"),
        ("gain_l", lambda g: [g[0], g[1], g[2] * 1.01], "differ from"),
        ("gain_l", lambda g: [-10.0, g[1], g[2]], "must exceed -alpha \\+ beta k2"),
        ("eta", lambda e: 0.5 * e, "below p11"),
    ],
)
def test_full_design_stability_check_refuses_a_bad_design(full_design, key, change, match):
    data = full_design.to_dict()
    data[key] = change(data[key])
    with pytest.raises(ObserverDesignError, match=match) as exc:
        ObserverDesign.from_dict(data)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "options, match",
    [
        (dict(robust_design="full", dc_trust=1.0), "dc_trust must be in"),
        (dict(robust_design="full", band_gain_per_s=-1.0), "band_gain_per_s must be >= 0"),
        (dict(dc_trust=0.1), "need robust_design 'full'"),
        (dict(robust_design="lmi"), "robust_design must be one of"),
        (dict(boundary_layer="auto"), "boundary_layer must be one of"),
    ],
)
def test_full_design_options_refuse_in_one_line(options, match):
    with pytest.raises(ObserverDesignError, match=match) as exc:
        ObserverOptions(**options)
    assert "\n" not in str(exc.value)


def test_full_design_refuses_an_unstable_actuator():
    with pytest.raises(ObserverDesignError, match="not Hurwitz") as exc:
        design_observer(replace(ACT, a1=-5.0), MECH, UNC, FULL)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("gain", [1.15, 0.85])
def test_full_design_beats_the_predictor_with_an_actuator_gain_error(design, full_design, gain):
    """Linear model, exact mechanics, the actuator's gain 15 % off its model (constant): the block-diagonal
    observer's sliding mode leaves the pressure error open loop (the predictor's, within 5 %), the full design
    reads dc_trust = 0.1 of the slip residual as pressure: its slow error is (1 - 0.1) of the predictor's, so
    its MSE about (1 - 0.1)^2 = 0.81 of the predictor's (measured 0.78 for both signs)."""
    act_true = replace(ACT, b1=ACT.b1 * gain, b2=ACT.b2 * gain, d=ACT.d * gain)
    est = [RobustObserver(full_design), RobustObserver(design), Predictor()]
    data = simulate(est, actuator=act_true)
    err = (data["p_est"] - data["p"])[:, 50:]
    mse_full, mse_bd, mse_pred = np.mean(err**2, axis=1)
    print(f"\ngain x{gain}: MSE full {mse_full:.3e}, blockdiag {mse_bd:.3e}, predictor {mse_pred:.3e} bar^2 "
          f"(ratios {mse_full / mse_pred:.3f}, {mse_bd / mse_pred:.3f})")
    assert mse_pred > 0.04  # the gain error is there: RMS > 0.2 bar
    assert mse_full / mse_pred == pytest.approx(0.81, abs=0.05)
    assert mse_full < 0.82 * mse_pred
    assert mse_bd / mse_pred == pytest.approx(1.0, abs=0.05)


def test_full_design_converges_from_one_bar_off(full_design):
    obs = RobustObserver(full_design)
    data = simulate([obs], pressure_offset_bar=1.0, duration_s=2.0)
    err = np.abs(data["p_est"][0] - data["p"])
    t = data["t"]
    obs0 = RobustObserver(full_design)
    obs0.reset(data["y"][0], data["p"][0] + 1.0, v=data["v"][0])
    t_guaranteed = nominal_convergence_time_s(full_design, data["x0"] - np.array(obs0.state), 0.1)
    above = np.nonzero(err > 0.1)[0]
    t_measured = t[above[-1] + 1]
    print(f"\nfull: |e| < 0.1 bar from t = {t_measured:.2f} s (guaranteed {t_guaranteed:.3f} s)")
    assert err[0] == pytest.approx(1.0)
    assert t_measured == pytest.approx(0.08, abs=0.005) and t_guaranteed <= 0.3
    assert err[t >= t_guaranteed].max() < 0.1
    assert err[t >= 1.0].max() < 2e-3
