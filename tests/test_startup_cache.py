"""What start-up skips or caches: python-can's MF4 support loaded on first use (hil.core.python_can)."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import can
import pytest

from hil.core import python_can

needs_asammdf = pytest.mark.skipif(importlib.util.find_spec("asammdf") is None,
                                   reason="the mf4 extra (asammdf) is not installed: nothing to defer")

# writes five frames to an .mf4 with python-can's Logger, reads them back with its LogReader, prints what it read
MF4_ROUND_TRIP = """
import json, sys
{first}
import can
deferred_at_start = {deferred_check}
path = sys.argv[1]
logger = can.Logger(path)
for i in range(5):
    logger.on_message_received(can.Message(timestamp=10.0 + 0.01 * i, arbitration_id=0x100 + i, is_extended_id=False,
                                           data=bytes([i, 0xA5, 255 - i]), channel=0, is_rx=i % 2 == 0))
logger.stop()
frames = [[m.arbitration_id, m.data.hex(), m.dlc, round(m.timestamp - 10.0, 6), m.is_rx, m.channel]
          for m in can.LogReader(path)]
from can.io.mf4 import STD_DTYPE
print(json.dumps({{"deferred_at_start": deferred_at_start, "frames": frames, "std_dtype": str(STD_DTYPE),
                  "writer": type(logger).__name__}}))
"""


def _run_python(code: str, *args: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@needs_asammdf
def test_the_hil_process_imports_python_can_without_asammdf_or_pandas():
    out = _run_python("import json, sys, hil.cli\n"
                      "print(json.dumps([m in sys.modules for m in ('can', 'can.io.mf4', 'asammdf', 'pandas')]))")
    assert json.loads(out) == [True, True, False, False]


@needs_asammdf
def test_deferred_mf4_writes_and_reads_frames_as_python_can_imported_as_usual(tmp_path):
    deferred = json.loads(_run_python(MF4_ROUND_TRIP.format(
        first="import hil.cli\nfrom hil.core.python_can import mf4_deferred",
        deferred_check="mf4_deferred()"), str(tmp_path / "deferred.mf4")))
    usual = json.loads(_run_python(MF4_ROUND_TRIP.format(first="", deferred_check="False"),
                                   str(tmp_path / "usual.mf4")))
    assert deferred["deferred_at_start"] is True
    assert deferred["writer"] == "MF4Writer"
    assert len(deferred["frames"]) == 5
    assert deferred["frames"][1] == [0x101, "01a5fe", 3, 0.01, False, 0]
    assert deferred["frames"] == usual["frames"]
    assert deferred["std_dtype"] == usual["std_dtype"]


@needs_asammdf
def test_a_name_that_needs_asammdf_completes_the_deferred_module_first():
    out = _run_python("import json, hil.cli, can.io.mf4 as mf4\n"
                      "from hil.core.python_can import mf4_deferred\n"
                      "before = [mf4_deferred(), mf4.asammdf is None]\n"
                      "names = mf4.ERR_DTYPE.names[:2]\n"
                      "print(json.dumps([before, [mf4_deferred(), mf4.asammdf is None], names]))")
    assert json.loads(out) == [[True, True], [False, False], ["CAN_ErrorFrame.BusChannel", "CAN_ErrorFrame.ID"]]


def test_nothing_is_deferred_once_python_can_is_imported():
    assert can.__name__ in sys.modules  # imported by this file (or earlier in the session)
    assert python_can.import_can_deferring_mf4() is False


def test_a_hidden_package_fails_to_import_as_an_absent_one():
    hidden = python_can.HiddenPackage("json")
    assert hidden.find_spec("jsonschema_x") is None
    with pytest.raises(ModuleNotFoundError) as info:
        hidden.find_spec("json.decoder")
    assert info.value.name == "json.decoder"
