"""The adaptive estimator against an independent solve_ivp simulation of the linear model (with the clutch's
capacity limit and damping fade): it recovers a known mu error while excited, holds it without excitation,
and says AMBIGUOUS where a mu error and an actuator gain error give the same slip."""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tcu_design.adaptive_design import AdaptiveOptions, design_adaptive
from tcu_design.observer_design import design_observer
from tcu_emulator.adaptive_estimator import AdaptiveDesign, AdaptiveEstimator, AdaptiveStatus
from tcu_emulator.observer_records import ActuatorTF, MechanicalNominal, ObserverOptions, UncertaintyRanges

ACT = ActuatorTF(b1=-0.4586, b2=99.30, a1=38.18, a2=991.4, d=0.0)  # 5 Hz, 0.1 bar/%
MECH = MechanicalNominal(0.2, 8.0, 1.0, 27.5)
RANGES = UncertaintyRanges((0.5, 2.0), (22.0, 33.0), (8.0, 10.0), 10.0, 30.0, 4.5, 100.0)
DT = 0.01
FADE_BAR = 0.2
W_RADPS2 = 20.0  # a constant slip-row disturbance (a grade the TCU does not know): the regression's bias


def _design(actuator_gain_tolerance=0.2) -> AdaptiveDesign:
    options = AdaptiveOptions(engine_inertia_kgm2=0.2, torque_error_max_nm=10.0,
                              friction_coefficient_ratio_range=(0.10 / 0.12, 0.15 / 0.12),
                              actuator_gain_tolerance=actuator_gain_tolerance)
    return design_adaptive(design_observer(ACT, MECH, RANGES, ObserverOptions()), DT, options)


def _duty_input(n_excited: int, n_held: int) -> np.ndarray:
    """v [%]: a sine and a square wave (P ~ 0.6-1.0 bar) for n_excited periods, then held at its last value."""
    k = np.arange(n_excited)
    v = 8.0 + 1.5 * np.sin(2 * np.pi * 0.7 * k * DT) + 0.75 * np.sign(np.sin(2 * np.pi * 0.23 * k * DT))
    return np.concatenate([v, np.full(n_held, v[-1])])


def _simulate(v, theta=1.0, actuator_gain=1.0, w_step_at=None, w_step_radps2=0.0):
    """True slip [rad/s] and pressure [bar]: y' = f - alpha fade(P) y - theta beta max(P, 0) + W, the actuator
    G(s) times ``actuator_gain``; f holds the slip near 15 rad/s (8-22) at the mean pressure; v held per period."""
    alpha, beta = MECH.alpha_per_s, MECH.beta_radps2_per_bar
    f = alpha * 15.0 + theta * actuator_gain * beta * 0.8 - W_RADPS2
    b1, b2 = actuator_gain * ACT.b1, actuator_gain * ACT.b2
    p0 = actuator_gain * ACT.static_gain_bar_per_pct * v[0]
    x = np.array([15.0, p0, ACT.a1 * p0 - b1 * v[0]])
    ys, ps = [x[0]], [x[1]]
    for i in range(len(v) - 1):
        w = W_RADPS2 + (w_step_radps2 if w_step_at is not None and i >= w_step_at else 0.0)

        def rhs(_t, s, vi=v[i], w=w):
            fade = min(max(s[1], 0.0) / FADE_BAR, 1.0)
            return [f - alpha * fade * s[0] - theta * beta * max(s[1], 0.0) + w,
                    -ACT.a1 * s[1] + s[2] + b1 * vi, -ACT.a2 * s[1] + b2 * vi]
        x = solve_ivp(rhs, (0.0, DT), x, rtol=1e-9, atol=1e-11).y[:, -1]
        ys.append(x[0])
        ps.append(x[1])
    return np.array(ys), np.array(ps), np.full(len(v), f)


def _run(design, ys, v, f, p0):
    est = AdaptiveEstimator(design)
    est.reset(ys[0], p0)
    out, kappa, status = [p0], [1.0], [int(est.status)]
    for i in range(1, len(ys)):
        out.append(est.step(ys[i], v[i], f[i]))
        kappa.append(est.kappa)
        status.append(int(est.status))
    return np.array(out), np.array(kappa), np.array(status), est


@pytest.fixture(scope="module")
def mu_error_run():
    """mu 0.15 against the TCU's 0.12 (theta 1.25), the actuator as identified: 15 s excited, then 10 s held with
    a step of the slip-row disturbance 3 s into the hold (what an un-gated regression would read as kappa)."""
    v = _duty_input(1500, 1000)
    ys, ps, f = _simulate(v, theta=1.25, w_step_at=1800, w_step_radps2=15.0)
    return v, ys, ps, f


def test_adaptive_recovers_a_mu_error_while_excited_and_holds_it_without(mu_error_run):
    v, ys, ps, f = mu_error_run
    design = _design(actuator_gain_tolerance=0.0)  # the actuator trusted: the whole gain error is mu
    p, kappa, status, _ = _run(design, ys, v, f, ps[0])
    assert design.mu_share == 1.0
    # after 15 s of excitation: mu / mu_nom within 0.01 of 1.25; the pressure error (last 2 s excited) is the
    # offset the constant W reads as (a constant cannot be told from a pressure offset: -W / (theta beta)), and
    # its variation about that within 0.01 bar
    assert kappa[1499] == pytest.approx(1.25, abs=0.01)
    err = p[1300:1500] - ps[1300:1500]
    assert np.mean(err) == pytest.approx(-W_RADPS2 / (1.25 * MECH.beta_radps2_per_bar), abs=0.005)
    assert np.max(np.abs(err - np.mean(err))) < 0.01
    assert status[1499] == AdaptiveStatus.ADAPTING
    # held input: the gate closes within the excitation window's few seconds, and kappa stays where it was
    # through the disturbance step at 18 s (the gate was closed: kappa moved by less than 0.002)
    closed = np.flatnonzero(status[1500:] == AdaptiveStatus.HOLDING)
    assert closed.size and 1500 + closed[0] < 1800
    assert np.all(status[1500 + closed[0]:] == AdaptiveStatus.HOLDING)
    assert np.max(np.abs(kappa[1500 + closed[0]:] - kappa[1500 + closed[0]])) < 0.002


def test_an_ungated_regression_would_not_hold(mu_error_run):
    """The same run with the gate open all the time (no excitation threshold): the disturbance step during the
    hold moves kappa off, so the gating is what holds it."""
    v, ys, ps, f = mu_error_run
    design = dataclasses.replace(_design(actuator_gain_tolerance=0.0), excitation_min_bar=0.0)
    _, kappa, _, _ = _run(design, ys, v, f, ps[0])
    assert abs(kappa[-1] - 1.25) > 0.05


def test_mu_and_an_actuator_gain_error_give_the_same_slip_and_the_status_says_so():
    """Built to be ambiguous: mu 1.2x (actuator as identified) and the actuator's gain 1.2x (mu nominal) put the same
    clutch torque on the slip; the estimator sees identical slip, so it returns identical estimates for two true
    pressures 20 % apart, and says AMBIGUOUS (with an actuator gain tolerance, both explanations are open)."""
    v = _duty_input(1500, 0)
    ys_mu, ps_mu, f = _simulate(v, theta=1.2)
    ys_g, ps_g, _ = _simulate(v, actuator_gain=1.2)
    assert np.max(np.abs(ys_mu - ys_g)) < 1e-6  # the slip cannot tell them apart
    assert np.mean(ps_g[500:] / ps_mu[500:]) == pytest.approx(1.2, abs=1e-3)
    design = _design(actuator_gain_tolerance=0.2)
    p_mu, kappa, status, est = _run(design, ys_mu, v, f, ps_mu[0])
    p_g, _, _, _ = _run(design, ys_g, v, f, ps_g[0] / 1.2)  # the TCU starts both from its model's pressure
    assert kappa[-1] == pytest.approx(1.2, abs=0.01)  # what slip identifies: the product
    assert np.max(np.abs(p_mu[100:] - p_g[100:])) < 1e-5
    assert status[-1] == AdaptiveStatus.AMBIGUOUS and np.mean(status[1000:] == AdaptiveStatus.AMBIGUOUS) == 1.0
    # the split follows the configured spreads: theta = kappa ** mu_share, 0 < mu_share < 1
    assert 0.0 < design.mu_share < 1.0 and est.theta == pytest.approx(est.kappa ** design.mu_share, rel=1e-12)
    # with the actuator trusted the same data read as mu is not ambiguous (a stated assumption, not evidence)
    _, _, status_trusted, _ = _run(_design(actuator_gain_tolerance=0.0), ys_mu, v, f, ps_mu[0])
    assert AdaptiveStatus.AMBIGUOUS not in status_trusted


def test_adaptive_design_round_trips_through_the_design_file_dict():
    design = _design()
    assert AdaptiveDesign.from_dict(design.to_dict()) == design
    with pytest.raises(ValueError, match="kappa_range"):
        AdaptiveDesign.from_dict({**design.to_dict(), "kappa_range": [1.1, 1.3]})
