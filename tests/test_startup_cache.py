"""What start-up skips or caches: python-can's MF4 support loaded on first use (hil.core.python_can), the bench's
YAML read by libyaml under the same rules (hil.core.yaml_loader)."""
from __future__ import annotations

import importlib.util
import io
import json
import pathlib
import subprocess
import sys

import can
import pytest
import yaml

from hil.core import python_can, yaml_loader

REPOSITORY = pathlib.Path(__file__).resolve().parent.parent
# every YAML file of the repository: configs, scenarios, models, designs, batch plans, test data
REPOSITORY_YAML = sorted(p for p in REPOSITORY.rglob("*.yaml")
                         if not {".venv", "build", "runs", ".git"} & set(p.relative_to(REPOSITORY).parts))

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


# -- YAML: libyaml's parser under the bench's rules -------------------------------------------------------------
needs_libyaml = pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML built without libyaml")


def _python_load(text_or_stream):
    return yaml.load(text_or_stream, Loader=yaml_loader.BenchYamlLoader)  # noqa: S506


def _c_load(text_or_stream):
    return yaml.load(text_or_stream, Loader=yaml_loader.BenchYamlCLoader)  # noqa: S506


def test_the_repository_has_its_yaml_files():
    names = {p.name for p in REPOSITORY_YAML}
    assert {"default.yaml", "actuator_model_scheduled.yaml", "slip-steps.yaml", "wltc.yaml"} <= names
    assert len(REPOSITORY_YAML) >= 20


@needs_libyaml
@pytest.mark.parametrize("path", REPOSITORY_YAML, ids=lambda p: str(p.relative_to(REPOSITORY)))
def test_libyaml_reads_every_yaml_file_of_the_repository_as_the_python_loader(path):
    text = path.read_text(encoding="utf-8")
    expected = _python_load(text)
    got = _c_load(text)
    assert repr(got) == repr(expected)  # values, their types (1 vs 1.0, True vs 'true') and key order
    assert repr(yaml_loader.load(text)) == repr(expected)
    with open(path, encoding="utf-8") as fh:
        assert repr(yaml_loader.load(fh)) == repr(expected)


@needs_libyaml
@pytest.mark.parametrize("text", [
    "a: 1e308\nb: 1e-3\nc: 1.0e3\nd: -2.5E+2\ne: .5\nf: 3.\ng: 010\nh: 0o17\ni: 0x1F\nj: 12\n",
    "a: .inf\nb: -.inf\nc: 1_000\nd: 1:30\ne: abc\nf: true\ng: yes\nh: ~\ni: '12'\nj: 2001-12-14\n",
    "x: &x {a: 1, b: 2}\ny: {<<: *x, a: 3}\nz: [1, 2.0, [3, {k: v}]]\n",
    "", "# only a comment\n", "- 1\n- -0.0\n- +1\n",
])
def test_libyaml_resolves_numbers_and_scalars_as_the_python_loader(text):
    assert repr(_c_load(text)) == repr(_python_load(text))


@needs_libyaml
@pytest.mark.parametrize("text", [
    "a: 1\na: 2\n",  # a duplicate key: the bench's own error
    "a: [1, 2\n",  # unclosed flow sequence
    "a: b: c\n",  # mapping values not allowed here
    "a:\n\t- 1\n",  # a tab
    "tcu:\n  cycle_s: 0.01\n\x01: 1\n",  # a control character
    "? [1, 2]\n: x\n? {a: 1}\n: y\n",  # an unhashable key
])
def test_an_input_libyaml_refuses_raises_the_python_loaders_error(text, tmp_path):
    """libyaml's messages differ (no snippet, other words): each of these inputs fails in both, and ``load``
    gives PyYAML's own error, for text and for a file."""
    with pytest.raises(Exception) as from_libyaml:
        _c_load(text)
    with pytest.raises(Exception) as expected:
        _python_load(text)
    with pytest.raises(Exception) as got:
        yaml_loader.load(text)
    assert type(got.value) is type(expected.value) and str(got.value) == str(expected.value)
    assert str(from_libyaml.value) != str(expected.value)  # else this case would not test the fallback
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with open(path, encoding="utf-8") as fh, pytest.raises(Exception) as expected_from_file:
        _python_load(fh)
    with open(path, encoding="utf-8") as fh, pytest.raises(Exception) as got_from_file:
        yaml_loader.load(fh)
    assert str(got_from_file.value) == str(expected_from_file.value)
    assert f'"{path}"' in str(got_from_file.value)  # the marks name the file, as PyYAML's own loader does


def test_a_stream_that_cannot_be_read_twice_is_read_by_the_python_loader():
    class OneWayStream(io.StringIO):
        def seekable(self):
            return False

    assert yaml_loader.load(OneWayStream("a: 1e-3\n")) == {"a": 0.001}
    with pytest.raises(yaml_loader.DuplicateKeyError):
        yaml_loader.load(OneWayStream("a: 1\na: 2\n"))
