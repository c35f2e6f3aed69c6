"""Gear scheduling: one observer design per gear, chosen by the gear on CAN, estimate carried across."""
import pytest

from hil.core.config import load_bench_config
from hil.core.observer_design_setup import design_estimators
from hil.core.observer_setup import build_observers
from hil.core.tcu_assembly import load_tcu_actuator_model

CFG = load_bench_config()


def test_designs_follow_the_gear_and_keep_the_estimate():
    robust, luen, kalman, *_ = build_observers(CFG, design_estimators(CFG, load_tcu_actuator_model(CFG)))
    inertias = [robust.by_gear[g].design.mech.inertia_vehicle_kgm2 for g in (1, 2, 3, 4)]
    assert inertias == pytest.approx(list(CFG.calibration.vehicle_inertia_by_gear_kgm2))
    robust.select(3)
    robust.reset(6.0, 0.8)
    for _ in range(20):
        robust.step(6.0, 3.0, 0.0)
    before = robust.state
    robust.select(4)
    assert robust.gear == 4 and robust.switches == 2  # 1 -> 3 -> 4
    assert robust.state == before  # the new gear's observer continues from the same estimate
    robust.select(9)  # a gear without a design keeps the current one
    assert robust.gear == 4
    assert all(luen.by_gear[g].eta == 0.0 < robust.by_gear[g].eta for g in (1, 2, 3, 4))  # Luenberger: eta = 0


def test_kalman_is_scheduled_too_and_carries_its_state():
    _, _, kalman, *_ = build_observers(CFG, design_estimators(CFG, load_tcu_actuator_model(CFG)))
    kalman.select(2)
    kalman.reset(5.0, 0.5)
    for _ in range(10):
        kalman.step(5.0, 2.0, 50.0)
    before = list(kalman.current.x)
    kalman.select(3)
    assert kalman.current.x == before
    assert kalman.by_gear[1].design.beta > kalman.by_gear[4].design.beta  # beta = k_c (1/I_e + 1/I_v)
