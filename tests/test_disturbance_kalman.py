"""Disturbance-state Kalman filter against an independent solve_ivp simulation of the linear model."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tcu_design.kalman_design import design_kalman
from tcu_design.observer_design import design_observer
from tcu_emulator.disturbance_kalman import DisturbanceKalman
from tcu_emulator.observer import RobustObserver
from tcu_emulator.observer_records import ActuatorTF, MechanicalNominal, ObserverOptions, UncertaintyRanges

ACT = ActuatorTF(b1=-0.4586, b2=99.30, a1=38.18, a2=991.4, d=0.0)  # 5 Hz, 0.1 bar/%
MECH = MechanicalNominal(0.2, 8.0, 1.0, 27.5)
DT = 0.01


def _simulate(w_radps2, seconds=4.0):
    """True slip and pressure with a constant slip-row disturbance W, duty-% input v(t) held per period."""
    alpha, beta = MECH.alpha_per_s, MECH.beta_radps2_per_bar
    n = int(seconds / DT)
    k = np.arange(n)
    v = 8.0 + 4.0 * np.sin(2 * np.pi * 0.7 * k * DT) + 2.0 * np.sign(np.sin(2 * np.pi * 0.23 * k * DT))
    f = np.full(n, 140.0)
    x = np.array([5.0, 0.8, ACT.a1 * 0.8 - ACT.b1 * 8.0])
    ys, ps = [x[0]], [x[1]]
    for i in range(n - 1):
        def rhs(_t, s, vi=v[i], fi=f[i]):
            return [-alpha * s[0] - beta * s[1] + fi + w_radps2,
                    -ACT.a1 * s[1] + s[2] + ACT.b1 * vi, -ACT.a2 * s[1] + ACT.b2 * vi]
        x = solve_ivp(rhs, (0.0, DT), x, rtol=1e-10, atol=1e-12).y[:, -1]
        ys.append(x[0])
        ps.append(x[1])
    return np.array(ys), np.array(ps), v, f


def _run(est, ys, v, f, p0):
    est.reset(ys[0], p0)
    out = [p0]
    for i in range(1, len(ys)):
        out.append(est.step(ys[i], v[i], f[i]))
    return np.array(out)


def test_kalman_rejects_a_constant_slip_row_disturbance_that_biases_luenberger():
    ys, ps, v, f = _simulate(w_radps2=30.0)
    kf = DisturbanceKalman(design_kalman(ACT, MECH.alpha_per_s, MECH.beta_radps2_per_bar, DT))
    ranges = UncertaintyRanges((0.5, 2.0), (22.0, 33.0), (8.0, 10.0), 10.0, 30.0, 4.5, 100.0)
    luen = RobustObserver(design_observer(ACT, MECH, ranges, ObserverOptions()), DT, eta_override=0.0)
    e_kf = _run(kf, ys, v, f, p0=ps[0] + 1.0) - ps
    e_luen = _run(luen, ys, v, f, p0=ps[0] + 1.0) - ps
    late = slice(int(2.0 / DT), None)
    # W read as pressure by Luenberger: a standing offset; the disturbance state absorbs W. README "The observer":
    # 9e-8 bar (the Kalman's largest error after 2 s; 3e-7 before it started in the actuator's steady state) against -0.0375 bar (the Luenberger's mean), each to half a
    # unit of its last printed digit
    assert np.mean(e_luen[late]) == pytest.approx(-0.0375, abs=5e-5)
    assert np.max(np.abs(e_kf[late])) == pytest.approx(9e-8, abs=0.5e-8)
    assert kf.disturbance_radps2 == pytest.approx(30.0, abs=1e-6)


def test_kalman_design_is_stable_and_refuses_nothing_valid():
    design = design_kalman(ACT, MECH.alpha_per_s, MECH.beta_radps2_per_bar, DT)
    phi = np.array(design.phi)
    gain = np.array(design.gain).reshape(4, 1)
    closed = (np.eye(4) - gain @ np.array([[1.0, 0, 0, 0]])) @ phi
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
