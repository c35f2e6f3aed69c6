"""BENCH_Control: live overrides of target slip, throttle, grade and gear, scripted in lockstep and sent by
``hil control`` to a running two-process bench."""
import json
import subprocess
import sys
import time

import can
import numpy as np
import pytest

from hil.cli import main
from hil.core.config import load_bench_config
from hil.core.recorder import read_signals_csv
from hil.core.scenario import scenario_from_mapping
from hil.engines.lockstep import run_lockstep
from tcc_can import messages
from tcc_can.bench_control import ControlRequest
from tcc_can.codec import Codec

SCENARIO = {"name": "control", "duration_s": 8.0, "gear": 3, "throttle_pct": 35, "target_slip_rpm": [[0, 80]],
            "control": [{"at_s": 3.0, "target_slip_rpm": 120, "throttle_pct": 45}, {"at_s": 6.0, "release": True}]}


def test_a_scripted_override_holds_until_released_and_the_profile_resumes(tmp_path):
    run_lockstep(load_bench_config(), scenario_from_mapping(SCENARIO, "<test>"), str(tmp_path))
    s = read_signals_csv(str(tmp_path / "signals.csv"))
    k = np.rint(s["t_s"] / 0.01).astype(int)
    # sent after the cycle at 3.00 s: the TCU takes it at its next cycle, 3.01 s (mask 1 target + 2 throttle)
    assert (s["target_slip_rpm"][k <= 300] == 80.0).all() and (s["control_overrides"][k <= 300] == 0).all()
    during = (k >= 301) & (k <= 600)
    assert (s["target_slip_rpm"][during] == 120.0).all() and (s["control_overrides"][during] == 3).all()
    assert (s["target_slip_rpm"][k >= 601] == 80.0).all() and (s["control_overrides"][k >= 601] == 0).all()
    assert abs(s["slip_rpm"][k == 590][0] - 120.0) < 3.0  # the slip controller follows the override
    # the plant drove with the overridden throttle: PT_EngineTorque's ThrottlePos on the wire
    codec = Codec.from_dbc()
    spec = codec.spec(messages.ENGINE_TORQUE)
    throttle = [(m.timestamp, spec.decode(m.data)["ThrottlePos"]) for m in can.BLFReader(str(tmp_path / "can.blf"))
                if m.arbitration_id == spec.frame_id]
    assert {v for t, v in throttle if 3.05 < t < 6.0} == {45.0}
    assert {v for t, v in throttle if t < 3.0 or t > 6.05} == {35.0}
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["warnings"] == [] and summary["frames"]["rejected"] == 0


@pytest.mark.parametrize("entry, message", [
    ({"at_s": 1, "target_slip_rpm": 4000}, r"control\[0\]\.target_slip_rpm: expected a number in \[-500, 3000\]"),
    ({"at_s": 1, "gear": 2.5}, r"control\[0\]\.gear: expected a gear 1..4"),
    ({"at_s": 1, "release": True, "gear": 2}, r"control\[0\]\.release: give either release or override values"),
    ({"at_s": 1}, r"control\[0\]: nothing to do"),
    ({"target_slip_rpm": 90}, r"control\[0\]\.at_s: missing"),
    ({"at_s": 1, "slip": 90}, r"control\[0\]\.slip: unknown key"),
])
def test_bad_scripted_controls_are_named(entry, message):
    with pytest.raises(ValueError, match=message):
        scenario_from_mapping({**SCENARIO, "control": [entry]}, "s.yaml")


def test_the_request_frame_states_the_whole_override_set():
    assert ControlRequest(target_slip_rpm=90.0).signal_values()["ControlOverrides"] == 1
    values = ControlRequest(throttle_pct=40.0, gear=2).signal_values()
    assert (values["ControlOverrides"], values["ControlThrottle"], values["ControlGear"]) == (2 | 8, 40.0, 2)
    assert ControlRequest(release=True).signal_values()["ControlOverrides"] == 0


def test_hil_control_refuses_bad_values_and_a_private_bus(capsys):
    assert main(["control", "--target-slip", "5000", "-i", "remote", "-c", "ws://127.0.0.1:9/"]) == 2
    assert "--target-slip: expected a number in [-500, 3000], got 5000.0" in capsys.readouterr().err
    assert main(["control", "-i", "remote", "-c", "ws://127.0.0.1:9/"]) == 2
    assert "nothing to do" in capsys.readouterr().err
    assert main(["control", "--target-slip", "90", "-i", "virtual", "-c", "x"]) == 2
    assert "in-process only" in capsys.readouterr().err


@pytest.mark.two_process
def test_hil_control_changes_the_target_slip_of_a_running_two_process_bench(tmp_path):
    pytest.importorskip("can_remote")
    out = tmp_path / "run"
    # 20 s: the override and its release (two 'hil control' start-ups and 2.5 s of waits) must land inside the run
    # on a loaded machine too (with 8 s, ~4 s of margin)
    run = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", "20", "--quiet",
                            "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = None
    give_up = time.monotonic() + 120  # start-up on a loaded machine, not a timing check
    while url is None:
        line = run.stdout.readline()
        assert line and time.monotonic() < give_up, "hil run ended before it printed its bus"
        if "python-can-remote server on " in line:
            url = line.rsplit(" ", 1)[-1].strip()
    while not (out / "tcu.started").exists():
        assert run.poll() is None and time.monotonic() < give_up
        time.sleep(0.05)
    time.sleep(1.0)
    control = subprocess.run([sys.executable, "-m", "hil.cli", "control", "-i", "remote", "-c", url,
                              "--target-slip", "90"], capture_output=True, text=True, timeout=60)
    assert control.returncode == 0 and control.stdout.startswith("control: target_slip_rpm 90 (3 BENCH_Control"), \
        control.stdout + control.stderr
    time.sleep(1.5)
    release = subprocess.run([sys.executable, "-m", "hil.cli", "control", "-i", "remote", "-c", url, "--release"],
                             capture_output=True, text=True, timeout=60)
    assert release.returncode == 0, release.stderr
    run.communicate(timeout=120)
    assert run.returncode == 0
    s = read_signals_csv(str(out / "signals.csv"))
    overridden = s["control_overrides"] == 1
    assert overridden.any() and (s["target_slip_rpm"][overridden] == 90.0).all()
    first, last = np.flatnonzero(overridden)[[0, -1]]
    assert (s["control_overrides"][:first] == 0).all() and (s["control_overrides"][last + 1:] == 0).all()
    assert last + 1 < len(s["t_s"])  # released before the end: the scenario's profile again
    assert json.loads((out / "summary.json").read_text())["frames"]["rejected"] == 0
