"""``hil.core.metrics``: the estimation window and every error figure, against hand-computed values."""
import math

import numpy as np
import pytest

from hil.core import metrics
from tcc_can.enums import TccMode

NAN = math.nan


def _pressure_signals() -> dict[str, np.ndarray]:
    """21 samples 0.1 s apart; inputs invalid at 0.0 and 0.1 s, no truth at 1.5 s, true pressure 0 bar
    (so the error is the estimate). Estimation start 0.2 s; window 1.2 .. 2.0 s without 1.5 s: 8 samples."""
    t = np.arange(21) * 0.1
    valid = np.ones(21)
    valid[:2] = 0.0
    truth = np.zeros(21)
    truth[15] = NAN
    est = np.array([9.0, 9.0,  # not scored: inputs invalid
                    1.0, 0.5, 0.05, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0,  # 0.2 .. 1.1 s (before the window)
                    0.1, -0.2, 0.0, 7.0, 0.05, 0.3, -0.1, 0.0, 0.1])  # 1.2 .. 2.0 s (1.5 s: no truth)
    bad = np.zeros(21)
    bad[4] = 11.0  # |error| > 10 bar at a scored sample before the window
    return {"t_s": t, "inputs_valid": valid, "pressure_true_bar": truth, "pressure_est_bar": est,
            "pressure_demand_bar": np.full(21, 3.0), "pressure_new_bar": np.full(21, 0.5),
            "pressure_absent_bar": np.full(21, NAN), "pressure_bad_bar": bad}


def test_estimators_are_found_from_their_columns():
    assert metrics.estimator_columns(_pressure_signals()) == {
        "est": "pressure_est_bar", "new": "pressure_new_bar", "absent": "pressure_absent_bar",
        "bad": "pressure_bad_bar"}  # neither the truth nor the controller's demand
    assert set(metrics.pressure_figures(_pressure_signals())) == {"est", "new", "bad"}  # absent: no value at all


def test_the_window_starts_1_s_after_the_first_valid_sample_with_truth():
    w = metrics.estimation_window(_pressure_signals())
    assert w.start_s == pytest.approx(0.2)
    assert np.flatnonzero(w.scored).tolist() == [i for i in range(2, 21) if i != 15]
    assert np.flatnonzero(w.window).tolist() == [12, 13, 14, 16, 17, 18, 19, 20]
    assert w.samples == 8 and w.hold_samples == 5  # 0.5 s of 0.1 s cycles


def test_estimator_figures_by_hand():
    f = metrics.pressure_figures(_pressure_signals())
    est = f["est"]
    # window errors 0.1, -0.2, 0, 0.05, 0.3, -0.1, 0, 0.1 bar
    squares = 0.01 + 0.04 + 0.0 + 0.0025 + 0.09 + 0.01 + 0.0 + 0.01
    assert est.samples == 8
    assert est.mse_bar2 == pytest.approx(squares / 8, rel=1e-12)
    assert est.rms_bar == pytest.approx(math.sqrt(squares / 8), rel=1e-12)
    assert est.max_abs_bar == pytest.approx(0.3)
    assert est.within_0p1 == pytest.approx(6 / 8)  # all but -0.2 and 0.3
    # within 0.1 bar for 5 scored samples in a row first from 0.8 s (0.4 .. 0.6 s is broken at 0.7 s)
    assert est.convergence_s == pytest.approx(0.6)
    assert est.diverged is False
    new = f["new"]  # a constant 0.5 bar estimate: a new column gets its figures without a code change
    assert (new.mse_bar2, new.within_0p1, new.convergence_s, new.diverged) == (pytest.approx(0.25), 0.0, None, False)
    assert f["bad"].diverged is True and f["bad"].max_abs_bar == 0.0  # 11 bar before the window still counts


def test_a_non_finite_estimate_in_the_window_is_no_number_and_diverged():
    signals = _pressure_signals()
    signals["pressure_est_bar"][16] = math.inf  # 1.6 s: was 0.05 bar, within
    f = metrics.pressure_figures(signals)["est"]
    assert f.diverged is True and not math.isfinite(f.mse_bar2) and f.within_0p1 == pytest.approx(5 / 8)


def test_no_truth_means_no_window():
    signals = _pressure_signals()
    signals["pressure_true_bar"][:] = NAN
    w = metrics.estimation_window(signals)
    assert w.start_s is None and w.samples == 0
    f = metrics.pressure_figures(signals)["est"]
    assert (f.samples, f.mse_bar2, f.rms_bar, f.within_0p1, f.convergence_s) == (0, None, None, None, None)


@pytest.mark.parametrize("within, hold, expected", [
    ([1, 1, 1], 3, 0.0),
    ([0, 1, 1, 1], 3, 1.0),  # the hold may end with the run
    ([0, 1, 1, 0, 1, 1], 3, None),
    ([1, 1], 3, None),  # shorter than the hold
])
def test_convergence_time(within, hold, expected):
    t = np.arange(len(within)) * 1.0 + 5.0
    err = np.where(np.asarray(within) > 0, 0.05, 0.5)
    assert metrics.convergence_time_s(t, err, 5.0, hold) == expected


def test_slip_figures_by_hand():
    t = np.arange(19) * 0.5  # 0 .. 9 s
    target = np.where(t < 4.5, 50.0, 80.0)  # one change, at 4.5 s
    err = np.array([0, 0, 0, 0, 4, -4, 1, 1, 1, 10, 5, 2, 100, 2, 1, 1, -2, 1, 1], dtype=float)
    mode = np.full(19, float(TccMode.SLIP_CONTROL))
    mode[12] = float(TccMode.OPEN)  # 6.0 s: not in slip control (its 100 rpm is not counted)
    s = metrics.slip_figures({"t_s": t, "target_slip_rpm": target, "slip_rpm": target + err, "mode": mode})
    # from 2 s in slip control: 4, -4, 1, 1, 1, 10, 5, 2, 2, 1, 1, -2, 1, 1
    assert s.samples == 14
    assert s.rms == pytest.approx(math.sqrt(176 / 14), rel=1e-12)
    assert s.max_abs == 10.0 and s.mean == pytest.approx(24 / 14)
    # >= 3 s after the last change: 3.0, 3.5, 4.0 s (after the start) and 7.5 .. 9 s (after 4.5 s)
    assert s.steady_samples == 7
    assert s.steady_rms == pytest.approx(math.sqrt(10 / 7), rel=1e-12) and s.steady_max_abs == 2.0


def test_float_noise_on_the_target_is_not_a_target_change():
    """A profile evaluated at sums of periods gives 119.99999999761 rpm where it means 120 (measured in
    slip-steps at 16.02 s); read back from signals.csv (6 digits) the same sample is 120: both must see one
    change, so a run scored in memory and from its file agree (a 0.1 rpm step is a change)."""
    t = np.arange(19) * 0.5
    target = np.where(t < 4.5, 50.0, 80.0)
    target[10] = 80.0 - 2.4e-9  # 5.0 s: float noise
    slip = target + 1.0
    mode = np.full(19, float(TccMode.SLIP_CONTROL))
    noisy = metrics.slip_figures({"t_s": t, "target_slip_rpm": target, "slip_rpm": slip, "mode": mode})
    clean = metrics.slip_figures({"t_s": t, "target_slip_rpm": np.round(target, 6), "slip_rpm": slip, "mode": mode})
    assert noisy.steady_samples == clean.steady_samples == 7  # 3.0-4.0 s and 7.5-9.0 s, as by hand above
    target[12:] += 0.1  # a real step of 0.1 rpm (TargetSlip's CAN resolution) at 6.0 s
    stepped = metrics.slip_figures({"t_s": t, "target_slip_rpm": target, "slip_rpm": slip, "mode": mode})
    assert stepped.steady_samples == 4  # 3.0-4.0 s and 9.0 s


def test_times_compare_with_a_tolerance():
    """Times as the cycle arithmetic gives them in memory and as signals.csv holds them (6 digits) select the
    same samples: 1 s after a start of 0.03 s is 1.03 s either way."""
    t_memory = np.cumsum(np.full(200, 0.01)) + 0.02  # 0.03, 0.04, ... by repeated addition
    t_csv = np.array([float(f"{x:.6g}") for x in t_memory])
    assert not np.array_equal(t_memory, t_csv)
    for t in (t_memory, t_csv):
        signals = {"t_s": t, "pressure_true_bar": np.zeros(200), "pressure_est_bar": np.zeros(200)}
        assert metrics.estimation_window(signals).samples == 100  # 1.03 .. 2.02 s


def test_ratio():
    assert metrics.ratio(1.0, 4.0) == 0.25
    assert metrics.ratio(1.0, 0.0) is None and metrics.ratio(None, 1.0) is None and metrics.ratio(1.0, None) is None
