"""The command line: exit codes, one-line errors without traceback, the run-directory contract."""
import argparse
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hil.cli import COMMANDS, build_parser, main
from hil.commands.common import print_summary
from hil.core.recorder import read_signals_csv

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_lockstep_run_writes_contract_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--lockstep", "--duration", "3", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("scenario", "mode", "bus", "duration_s", "cycles", "pressure_error_bar", "slip_error_rpm",
                "timing", "frames"):
        assert key in summary
    assert summary["cycles"] == 300 and summary["duration_s"] == 3.0
    assert set(summary["timing"]["period_us"]) == {"p50", "p99", "max"}
    assert set(summary["frames"]) >= {"tx", "rx", "rejected", "rejected_by_reason"}
    signals = read_signals_csv(str(out / "signals.csv"))
    assert signals["t_s"].size == 300
    assert np.isfinite(signals["pressure_est_bar"]).all()
    assert "results in" in capsys.readouterr().out


@pytest.mark.parametrize("argv, fragment", [
    (["run", "--lockstep", "--scenario", "nope"], "scenario 'nope': no such file or name"),
    (["run", "--lockstep", "--duration", "-1"], "--duration: -1.0 s is shorter than one TCU cycle (0.01 s)"),
    (["run", "--lockstep", "--bus", "vcan0"], "--lockstep runs both nodes on the in-process lockstep bus"),
    (["run", "--bus", "kafka"], "--bus: 'kafka' is not virtual, remote or a SocketCAN channel"),
    (["run", "--bus", "remote", "--remote-url", "ws://10.0.0.1:1234", "--duration", "1"],
     "only serves on loopback"),
    (["run", "--lockstep", "--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["identify", "--play-max-pct", "-1"], "--play-max-pct needs 0..20 (% duty) and --play-step-pct > 0"),
    (["identify", "--play-max-pct", "25"], "--play-max-pct needs 0..20 (% duty) and --play-step-pct > 0"),
    (["identify", "--play-step-pct", "0"], "--play-max-pct needs 0..20 (% duty) and --play-step-pct > 0"),
    (["identify", "--play-max-pct", "4", "--static-from-staircase"], "cannot be combined with --static-from"),
])
def test_bad_input_is_one_line_exit_2(argv, fragment, capsys, tmp_path):
    code = main([*argv, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and fragment in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_config_key_names_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bench.yaml"
    bad.write_text("controller:\n  kp_bar_per_rpm: -3\n")
    assert main(["run", "--lockstep", "--config", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {bad}: controller.kp_bar_per_rpm: -3.0 outside [0.0, 1.0]\n"
    assert not (tmp_path / "r").exists()  # nothing half-written


def test_debug_shows_traceback(tmp_path):
    with pytest.raises(Exception, match="no such file or name"):
        main(["--debug", "run", "--lockstep", "--scenario", "nope", "--out", str(tmp_path / "x")])


def test_help_lists_the_exit_codes(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "exit codes:" in out and "  2    bad input" in out and "  130  interrupted" in out


def test_the_overview_names_every_command_with_its_help_and_imports_none(tmp_path):
    """``hil --help`` lists each command with its help line, and loads no command module (nor numba, scipy, the
    plant); an unknown command is refused with the list."""
    code = ("import sys; from hil.cli import main; code = main(sys.argv[1:]); "
            "print(sorted(m for m in sys.modules if m.startswith('hil.commands.') and m != 'hil.commands.common' "
            "or m.split('.')[0] in ('numba', 'scipy', 'plant_sim')))")
    proc = subprocess.run([sys.executable, "-c", code, "--help"], capture_output=True, text=True, cwd=PROJECT)
    out = proc.stdout
    assert proc.returncode == 0 and out.strip().splitlines()[-1] == "[]"
    words = " ".join(out.split())  # argparse wraps the help lines
    assert all(f"{name} {' '.join(summary.split())}" in words for name, (_, summary) in COMMANDS.items())
    proc = subprocess.run([sys.executable, "-c", code, "--help", "run"], capture_output=True, text=True, cwd=PROJECT)
    assert proc.stdout == out  # help first: the same overview, whatever follows
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "rnu"], capture_output=True, text=True, cwd=PROJECT)
    assert proc.returncode == 2 and proc.stderr.startswith("error: argument command: invalid choice: 'rnu'")
    assert all(name in proc.stderr for name in COMMANDS) and len(proc.stderr.splitlines()) == 1


def test_a_missing_interface_driver_is_the_drivers_own_error_and_exit_2(tmp_path, capsys):
    """A CAN interface whose driver is not installed (PCAN-Basic here): its own message, exit 2, no run directory
    (it used to be exit 1 and 'plant process did not come up; see plant.log')."""
    out = tmp_path / "run"
    assert main(["run", "-i", "pcan", "-c", "PCAN_USBBUS1", "--duration", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: bus pcan:PCAN_USBBUS1: cannot open: ") and "pcan" in err[-1].lower()
    assert not out.exists()


def test_the_console_summary_says_interrupted(tmp_path, capsys):
    assert main(["run", "--lockstep", "--duration", "0.5", "--out", str(tmp_path / "run")]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert capsys.readouterr().out.splitlines()[0].endswith("  status ok")
    summary["status"] = "interrupted"  # as a Ctrl-C'd real-time run records it
    print_summary(summary, "OUT")
    out = capsys.readouterr().out
    assert "status interrupted" in out and "interrupted after 50 cycles: what ran until then is kept in OUT/" in out


def test_every_flag_of_every_command_has_help_text():
    def undocumented(parser, path):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from undocumented(sub, f"{path} {name}")
            elif not action.help and not isinstance(action, argparse._HelpAction):
                yield f"{path} {'/'.join(action.option_strings) or action.dest}"

    assert list(undocumented(build_parser(), "hil")) == []
