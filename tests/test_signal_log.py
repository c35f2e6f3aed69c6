"""The TCU's log: named columns defined once, streamed to signals.csv (or kept in a column store), memory flat."""
import dataclasses
import math
import os

import numpy as np
import pytest

from hil.core.config import load_bench_config
from hil.core.observer_design_setup import design_estimators
from hil.core.observer_setup import build_observers
from hil.core.recorder import read_signals_csv
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.signal_log import CsvSignalSink, SignalStore
from hil.core.tcu_assembly import load_tcu_actuator_model
from hil.engines import lockstep
from hil.engines.lockstep import run_lockstep
from tcu_emulator.signal_columns import column_names, signal_columns

CFG = load_bench_config()
# signals.csv's header before the columns were named in one place (users' scripts and hil report read it)
HEADER = ("t_s,slip_rpm,target_slip_rpm,duty_pct,pressure_true_bar,pressure_est_bar,pressure_pred_bar,"
          "pressure_luen_bar,pressure_demand_bar,engine_speed_rpm,turbine_speed_rpm,engine_torque_est_nm,"
          "vehicle_speed_kph,gear,mode,inputs_valid,late,pressure_kf_bar,e2e_speeds_state,e2e_torque_state,"
          "diag_ratio,diag_state")


def test_the_columns_of_the_three_estimators_are_the_header_users_read():
    # columns are only ever added at the end (issue 11: the solenoid current read-back, command loss; issue 10:
    # the oil temperature from PT_TransStatus; issue 13: BENCH_Control's override mask)
    assert ",".join(column_names(["est", "luen", "kf"])) == (HEADER + ",solenoid_current_A,command_loss"
                                                             ",oil_temp_degC,oil_temp_from_can,control_overrides")
    assert all(c.unit for c in signal_columns(["est", "luen", "kf"]))


def test_a_further_estimator_gets_its_column_after_late():
    names = column_names(["est", "luen", "kf", "smo"])
    assert names[names.index("late") + 1:names.index("e2e_speeds_state")] == ("pressure_kf_bar", "pressure_smo_bar")
    assert column_names([])[5:8] == ("pressure_est_bar", "pressure_pred_bar", "pressure_luen_bar")  # the frame's


@pytest.mark.parametrize("names, fragment", [
    (["est", "est"], "must differ"), (["pred"], "is taken"), (["true"], "is taken"), (["Kf"], "lower-case"),
])
def test_bad_estimator_names_are_refused(names, fragment):
    with pytest.raises(ValueError, match=fragment):
        signal_columns(names)


def test_csv_sink_writes_todays_format_and_flushes_once_a_second_of_node_time(tmp_path):
    path = tmp_path / "signals.csv"
    sink = CsvSignalSink(str(path))
    sink.start(("t_s", "x_bar", "gear"))
    for k in range(150):  # 1.5 s of 10 ms rows
        sink.append((round(0.01 * k, 2), math.nan if k == 1 else 1.0 / 3.0, 3))
        if k == 99:  # t = 0.99 s: only the first row has reached the file (flushed at t = 0)
            assert path.read_text().splitlines() == ["t_s,x_bar,gear", "0,0.333333,3"]
        if k == 100:  # t = 1.00 s: a second of node time since the last flush
            assert len(path.read_text().splitlines()) == 1 + 101
    sink.close()
    lines = path.read_text().splitlines()
    assert len(lines) == 151 and lines[2] == "0.01,,3" and lines[-1] == "1.49,0.333333,3"
    assert sink.rows_written == 150


def test_column_store_returns_the_values_by_name():
    store = SignalStore()
    store.start(("t_s", "x_bar"))
    store.append((0.0, 1.5))
    store.append((0.01, math.nan))
    signals = store.signals()
    assert list(signals) == ["t_s", "x_bar"] and signals["t_s"].tolist() == [0.0, 0.01]
    assert signals["x_bar"][0] == 1.5 and np.isnan(signals["x_bar"][1]) and store.rows_written == 2


class _ZeroEstimator:
    """An estimator that says 0 bar: one more entry in the TCU's list, nothing else changes."""

    name = "zero"

    def select(self, gear):
        pass

    def reset(self, slip_radps, pressure_bar):
        pass

    def step(self, slip_radps, v, f_radps2):
        return 0.0


def test_an_added_estimator_gets_its_column_and_changes_no_other(tmp_path):
    scenario = scenario_from_mapping({"name": "more", "duration_s": 2.0}, "<test>")
    plain = run_lockstep(CFG, scenario, None)
    estimators = build_observers(CFG, design_estimators(CFG, load_tcu_actuator_model(CFG))) + [_ZeroEstimator()]
    more = run_lockstep(CFG, scenario, str(tmp_path), estimators=estimators)
    on_disk = read_signals_csv(str(tmp_path / "signals.csv"))
    # after the log-only estimates, before the reference model beside the scheduled predictor (pressure_ref_bar,
    # the default model), the status codes (adaptive_status) and the tail (9 columns)
    columns = list(plain.signals)
    assert columns[-11:-9] == ["pressure_ref_bar", "adaptive_status"]
    assert list(more.signals) == list(on_disk) == columns[:-11] + ["pressure_zero_bar"] + columns[-11:]
    started = on_disk["inputs_valid"] > 0
    assert (on_disk["pressure_zero_bar"][started] == 0.0).all()
    for name, values in plain.signals.items():  # the file holds 6 significant digits
        np.testing.assert_allclose(on_disk[name], values, rtol=5e-6, atol=1e-9, err_msg=name)


MEMORY_BOUND_BYTES = 2_000_000
PROC_STATUS, PROC_CLEAR_REFS = "/proc/self/status", "/proc/self/clear_refs"


def peak_rss_bytes() -> int:
    """The process's peak resident set since the last reset (Linux ``VmHWM``)."""
    with open(PROC_STATUS, encoding="ascii") as fh:
        fields = dict(line.split(":", 1) for line in fh)
    return int(fields["VmHWM"].split()[0]) * 1024


def reset_peak_rss() -> None:
    with open(PROC_CLEAR_REFS, "w", encoding="ascii") as fh:
        fh.write("5")  # Linux: reset VmHWM to the current resident set


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists(PROC_CLEAR_REFS), reason="needs Linux /proc/self/clear_refs (peak RSS reset)")
def test_memory_stays_flat_over_20000_lockstep_cycles(tmp_path, monkeypatch):
    """200 s of simulated time (20,000 cycles) written to a run directory: the process's peak memory over the
    second 10,000 cycles exceeds that over the first 10,000 by at most 2 MB.

    Measured as the peak resident set (Linux VmHWM, reset at each half's start), the equivalent of tracemalloc's
    peak that costs nothing: tracemalloc slows the bench 37x here (a 10-minute test). Why 2 MB: keeping rows
    adds their size each cycle, 7.2 MB over 10,000 cycles with the old 22-field tuples (measured), 1.8 MB even in
    the column store's 176 bytes; what grows by design is small and bounded: the scheduler's window of cycle
    periods (one float a cycle, kept for an hour), 0.4 MB over the second half here; file buffers are fixed
    (the CSV's, the BLF writer's 128 kB containers)."""
    peaks = {}

    class MeasuredSink(CsvSignalSink):
        def append(self, row):
            super().append(row)
            if self.rows_written == 1:  # the nodes are built: from here on, only the cycle loop runs
                reset_peak_rss()
            elif self.rows_written == 10_000:
                peaks["first_half"] = peak_rss_bytes()
                reset_peak_rss()
            elif self.rows_written == 20_000:
                peaks["second_half"] = peak_rss_bytes()

    monkeypatch.setattr(lockstep, "CsvSignalSink", MeasuredSink)
    scenario = dataclasses.replace(load_scenario("paper-combined"), duration_s=200.0)
    result = run_lockstep(CFG, scenario, str(tmp_path))
    growth = peaks["second_half"] - peaks["first_half"]
    assert growth <= MEMORY_BOUND_BYTES, f"second half peaked {growth / 1e6:.2f} MB above the first"
    with open(tmp_path / "signals.csv", encoding="utf-8") as fh:
        assert sum(1 for _ in fh) == 1 + 20_000
    assert result.summary["cycles"] == 20_000
