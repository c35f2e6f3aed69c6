"""Scenario ``wltc`` (WLTC class 3b, a driver, the TCU's shift and lock-up schedules) in lockstep: it completes
with every check passed; its figures (README "A drive cycle") pinned; the gear request acts only where a
scenario lets the TCU shift."""
import dataclasses

import can
import numpy as np
import pytest

from hil.core.checks import bench_checks, evaluate
from hil.core.config import load_bench_config
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import load_scenario, with_duration
from hil.engines.batch import BatchEngine
from hil.engines.lockstep import run_lockstep
from tcc_can import messages
from tcc_can.codec import Codec
from tcc_can.enums import TccMode


@pytest.fixture(scope="module")
def wltc_summary():
    """``hil run --lockstep --scenario wltc`` (300 s simulated, ~8 s)."""
    return run_lockstep(load_bench_config(), load_scenario("wltc"), None).summary


def test_wltc_completes_with_its_checks(wltc_summary):
    scenario = load_scenario("wltc")
    assert len(scenario.checks) == 10
    outcomes = bench_checks(wltc_summary, scenario) + [(c.describe(), evaluate(c, wltc_summary))
                                                       for c in scenario.checks]
    assert [m for _, m in outcomes if m] == []
    assert wltc_summary["status"] == "ok" and wltc_summary["frames"]["rejected"] == 0


def test_wltc_figures(wltc_summary):
    """The figures of the first 300 s as ``hil run --lockstep --scenario wltc`` gives them (README)."""
    d = wltc_summary["drive_cycle"]
    assert d["cycle"] == "wltc_class3b" and d["gears_used"] == 4 and d["gear_max"] == 4
    assert d["speed_rms_kph"] == pytest.approx(1.36, abs=0.005)
    assert d["speed_max_abs_kph"] == pytest.approx(3.78, abs=0.005)
    assert d["gear_changes"] == 26
    assert d["slip_control_share"] == pytest.approx(0.0717, abs=0.00005)
    rms = {name: f["rms"] for name, f in d["slip_control"].items()}
    assert rms["est"] == pytest.approx(0.213, abs=0.0005)
    assert rms["luen"] == pytest.approx(0.205, abs=0.0005)
    assert rms["kf"] == pytest.approx(0.258, abs=0.0005)
    assert rms["pred"] == pytest.approx(0.232, abs=0.0005)


def _command(codec: Codec, gear_request: int) -> can.Message:
    return codec.sender(messages.TCC_COMMAND).build({"TccMode": int(TccMode.OPEN), "TccDuty": 0.0,
                                                     "TargetSlip": 0.0, "GearRequest": gear_request})


@pytest.mark.parametrize("tcu_shifts, gear_after", [(False, 3), (True, 2)])
def test_the_gearbox_follows_gear_request_only_where_the_scenario_lets_the_tcu_shift(tcu_shifts, gear_after):
    cfg, codec = load_bench_config(), Codec.from_dbc()
    scenario = dataclasses.replace(load_scenario("slip-steps"), tcu_shifts=tcu_shifts)
    channel = f"gear-request-{tcu_shifts}"
    with can.Bus(interface="virtual", channel=channel) as plant_bus, \
            can.Bus(interface="virtual", channel=channel) as tcu_bus:
        node = build_plant_node(cfg, scenario, plant_bus, codec)
        node.tick(0.0)
        assert node.plant.inputs.gear == 3
        tcu_bus.send(_command(codec, 2))
        node.tick(0.01)
        assert node.plant.inputs.gear == gear_after
        tcu_bus.send(_command(codec, 0))  # no request: the gearbox keeps its gear
        node.tick(0.02)
        assert node.plant.inputs.gear == gear_after


def test_a_command_without_gear_request_is_the_old_frame():
    """GearRequest 0 (every scenario but a drive cycle's) leaves TCU_TccCommand's bytes as before (bits 48-63 0)."""
    codec = Codec.from_dbc()
    frame = _command(codec, 0)
    assert bytes(frame.data[6:]) == b"\x00\x00"
    assert _command(codec, 3).data[6] == 3


@pytest.mark.slow
def test_whole_wltc_figures():
    """``hil run --lockstep --scenario wltc --duration 1800`` (the whole cycle, ~40 s wall): the README's figures.
    Whole-run pressure RMS (open clutch included, 1.3-1.7 bar) is the model's duty-0 offset; scored in slip control
    the estimators are within 0.2 bar; the adaptive estimator diverges (it is not run for a drive cycle's
    open clutch and large slips: status AMBIGUOUS most of the cycle)."""
    summary = run_lockstep(load_bench_config(), with_duration(load_scenario("wltc"), 1800.0), None).summary
    d = summary["drive_cycle"]
    assert d["speed_rms_kph"] == pytest.approx(1.45, abs=0.005)
    assert d["speed_max_abs_kph"] == pytest.approx(4.91, abs=0.005)
    assert d["gears_used"] == 4 and d["gear_changes"] == 132
    assert d["slip_control_share"] == pytest.approx(0.364, abs=0.0005)
    rms = {name: f["rms"] for name, f in d["slip_control"].items()}
    assert rms["est"] == pytest.approx(0.162, abs=0.0005)
    assert rms["luen"] == pytest.approx(0.155, abs=0.0005)
    assert rms["kf"] == pytest.approx(0.190, abs=0.0005)
    assert rms["pred"] == pytest.approx(0.177, abs=0.0005)
    whole = {name: f["rms_bar"] for name, f in summary["pressure_error_bar"]["estimators"].items()}
    assert whole["est"] == pytest.approx(1.446, abs=0.0005) and whole["pred"] == pytest.approx(1.745, abs=0.0005)
    assert summary["pressure_error_bar"]["estimators"]["adaptive"]["diverged"] is True
    assert summary["e2e"]["failsafe_entries"] == 0 and summary["frames"]["rejected"] == 0


def test_the_batch_engine_drives_the_cycle_as_lockstep():
    """60 s of wltc (gears 1-2, the GearRequest through the batch engine's signal codec): the same signals,
    bit for bit, and the same drive_cycle figures."""
    cfg, scenario = load_bench_config(), with_duration(load_scenario("wltc"), 60.0)
    lock, batch = run_lockstep(cfg, scenario, None), BatchEngine().run(cfg, scenario)
    assert lock.summary["drive_cycle"] == batch.summary["drive_cycle"]
    assert lock.summary["drive_cycle"]["gear_changes"] >= 3
    for column, values in lock.signals.items():
        np.testing.assert_array_equal(batch.signals[column], values, err_msg=column)
