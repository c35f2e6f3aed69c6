"""AUTOSAR E2E supervision state machine (E2E_SMCheck) on sequences of check statuses."""
import pytest

from tcc_can import e2e
from tcc_can.e2e import E2EStateMachine, E2ESupervisionParams

P = E2ESupervisionParams()  # window 6; init: 3 OK, <= 1 error; valid: >= 2 OK, <= 1 error; invalid: 4 OK, 0 errors


def run(statuses, params=P):
    sm = E2EStateMachine(params)
    return [sm.check(s) for s in statuses]


def test_start_up_needs_data_then_min_ok_state_init_good_frames():
    # AUTOSAR: the frame that leaves NODATA is not counted; INIT then needs min_ok_state_init (3) OKs
    states = run([e2e.NONEWDATA, e2e.ERROR, e2e.OK, e2e.OK, e2e.OK, e2e.OK])
    assert states == [e2e.NODATA, e2e.NODATA, e2e.INIT, e2e.INIT, e2e.INIT, e2e.VALID]


def test_init_goes_invalid_on_too_many_errors():
    assert run([e2e.OK, e2e.ERROR, e2e.ERROR]) == [e2e.INIT, e2e.INIT, e2e.INVALID]


def test_valid_survives_one_error_and_four_silent_cycles_but_not_five():
    ok4 = [e2e.OK] * 4  # VALID at the 4th
    assert run(ok4)[-1] == e2e.VALID
    assert run(ok4 + [e2e.ERROR, e2e.OK, e2e.OK])[-1] == e2e.VALID
    states = run(ok4 + [e2e.OK] * 2 + [e2e.NONEWDATA] * 5)
    assert states[6:] == [e2e.VALID] * 4 + [e2e.INVALID]  # 5 cycles = 50 ms without a good frame


def test_two_errors_in_the_window_leave_valid():
    states = run([e2e.OK] * 6 + [e2e.ERROR, e2e.OK, e2e.ERROR])
    assert states[-3:] == [e2e.VALID, e2e.VALID, e2e.INVALID]


def test_repeated_and_wrong_sequence_count_neither_ok_nor_error():
    sm = E2EStateMachine(P)
    for s in [e2e.OK] * 6 + [e2e.REPEATED, e2e.WRONGSEQUENCE]:
        sm.check(s)
    assert (sm.ok_count, sm.error_count) == (4, 0)


def test_recovery_needs_min_ok_state_invalid_and_a_clean_window():
    states = run([e2e.OK] * 4 + [e2e.ERROR, e2e.ERROR] + [e2e.OK] * 8)
    assert states[3] == e2e.VALID and states[5] == e2e.INVALID
    # the window (6) still holds an error until 6 checks after the last one; then 4 OKs are there
    assert states[6:] == [e2e.INVALID] * 5 + [e2e.VALID] * 3


def test_transitions_are_counted():
    sm = E2EStateMachine(P)
    for s in [e2e.OK] * 4 + [e2e.NONEWDATA] * 5 + [e2e.OK] * 4:
        sm.check(s)
    assert sm.state == e2e.VALID and sm.transitions == 4  # NODATA-INIT-VALID-INVALID-VALID


def test_unusable_configurations_are_refused():
    with pytest.raises(ValueError, match="min_ok_state_init \\(7\\) > window_size \\(6\\)"):
        E2EStateMachine(E2ESupervisionParams(min_ok_state_init=7))
    with pytest.raises(ValueError, match="VALID would be left at once"):
        E2EStateMachine(E2ESupervisionParams(min_ok_state_valid=4, min_ok_state_init=3))
    with pytest.raises(ValueError, match="unknown check status"):
        E2EStateMachine(P).check("FINE")
