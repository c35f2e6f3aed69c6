"""Command-loss plausibility (tcu_emulator.command_plausibility): the solenoid current read-back against the
commanded duty, the integrator hold it drives (tcu_emulator.controller), and the read-back on the wire
(PT_EngineTorque SolenoidCurrent, plant_sim.node). The faults-e2e figures: tests/test_faults_e2e.py."""
import math

import pytest

from plant_sim.node import CoilCurrentSense
from tcc_can import messages
from tcc_can.codec import Codec, load_database
from tcu_emulator.command_plausibility import CommandPlausibility, CommandPlausibilityParams
from tcu_emulator.controller import SlipController, SlipControllerParams

CYCLE_S = 0.01
P = CommandPlausibilityParams()  # 1 A at 100 %, 2.5 ms coil, 0.2 A tolerance, latency 2, confirm 3


def _run(check, duties_pct, read_backs_a):
    """One (duty, read-back) per cycle: check this cycle's read-back, then send this cycle's duty."""
    lost = []
    for duty, read_back in zip(duties_pct, read_backs_a):
        lost.append(check.check(read_back))
        check.commanded(duty)
    return lost


def test_the_expected_current_follows_the_coil_time_constant():
    check = CommandPlausibility(P, CYCLE_S)
    check.commanded(100.0)  # from 0 A: one cycle of 4 time constants
    check.commanded(100.0)
    first = 1.0 - math.exp(-0.01 / 0.0025)
    assert check.expected_min_A == pytest.approx(first, abs=1e-12)  # the older of the two (latency 2)
    check.commanded(100.0)
    assert check.expected_min_A == pytest.approx(1.0 - math.exp(-0.02 / 0.0025), abs=1e-12)


def test_an_applied_command_is_never_lost_even_with_its_latency():
    """0 -> 66 % with the read-back 2 cycles late (the plant applies it one cycle later, publishes after that)."""
    duties = [0.0] * 5 + [66.0] * 20
    read_backs = [0.0] * 7 + [0.66] * 18  # the current rises two cycles after the first 66 % command
    assert not any(_run(CommandPlausibility(P, CYCLE_S), duties, read_backs))


def test_a_lost_command_is_confirmed_after_three_cycles_and_cleared_at_once():
    check = CommandPlausibility(P, CYCLE_S)
    duties = [66.0] * 30
    read_backs = [0.66] * 10 + [0.0] * 10 + [0.66] * 10
    lost = _run(check, duties, read_backs)
    # cycles 0-1: the expectation still rises from 0 A; from 10 the current is gone: lost at 12 (3rd), back at 20
    assert [k for k, x in enumerate(lost) if x] == list(range(12, 20))
    assert check.summary() == {"command_loss_cycles": 8, "command_loss_entries": 1}


def test_the_tolerance_is_the_calibrations():
    duties = [50.0] * 20
    assert not any(_run(CommandPlausibility(P, CYCLE_S), duties, [0.5 - 0.19] * 20))  # a 10.5 V supply: -0.06 A
    assert any(_run(CommandPlausibility(P, CYCLE_S), duties, [0.5 - 0.21] * 20))
    assert not any(_run(CommandPlausibility(CommandPlausibilityParams(enabled=False), CYCLE_S), duties, [0.0] * 20))


def test_an_open_command_expects_no_current():
    """The TCU's own fail-safe (duty 0): no current is expected, none missing."""
    assert not any(_run(CommandPlausibility(P, CYCLE_S), [0.0] * 10, [0.0] * 10))


def test_the_integrator_holds_while_the_command_is_lost():
    params = SlipControllerParams()
    held, free = SlipController(params), SlipController(params)
    held.reset(0.3)
    free.reset(0.3)
    demand_held = held.step(80.0, 130.0, 0.2, CYCLE_S, hold_integrator=True)
    demand_free = free.step(80.0, 130.0, 0.2, CYCLE_S)
    assert held.integral_bar == 0.3
    assert free.integral_bar == pytest.approx(0.3 + 0.02 * 50.0 * 0.01, abs=1e-12)
    assert demand_held == pytest.approx(0.2 + 0.004 * 50.0 + 0.3, abs=1e-12)  # the P term still acts
    assert demand_free - demand_held == pytest.approx(0.01, abs=1e-12)


def test_the_read_back_is_a_signal_of_the_torque_frame_the_tcu_receives():
    db = load_database()
    signal = db.get_message_by_name(messages.ENGINE_TORQUE).get_signal_by_name("SolenoidCurrent")
    assert (signal.start, signal.length, signal.scale, signal.unit) == (56, 8, 0.005, "A")
    assert "TCU" in signal.receivers
    sender = Codec(db).sender(messages.ENGINE_TORQUE)
    frame = sender.build({"EngineTorqueEst": 100.0, "ThrottlePos": 35.0, "Gear": 3, "VehicleSpeed": 60.0,
                          "SolenoidCurrent": 0.66})
    assert frame.data[7] == 132  # 0.66 A / 0.005 A


def test_the_driver_stage_averages_the_switching_coil_over_a_pwm_period():
    sense = CoilCurrentSense(True, 50.0, 0.001)  # 20 samples a period
    for k in range(40):
        sense.sample(1.0 if k % 20 < 6 else 0.0)  # 30 % on, full current while on
    assert sense.current_A(0.0) == pytest.approx(0.3, abs=1e-12)
    assert CoilCurrentSense(False, 50.0, 0.001).current_A(0.42) == 0.42  # the averaged coil: its state
