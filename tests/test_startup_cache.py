"""What start-up skips or caches: python-can's MF4 support loaded on first use (hil.core.python_can), the bench's
YAML read by libyaml under the same rules (hil.core.yaml_loader), the parsed DBC kept on disk (tcc_can.dbc_cache)."""
from __future__ import annotations

import importlib.util
import io
import json
import pathlib
import subprocess
import sys

import can
import cantools
import pytest
import yaml

from hil.core import python_can, yaml_loader
from tcc_can import codec, dbc_cache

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


# -- the parsed DBC, cached -------------------------------------------------------------------------------------
@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "tcc_hil" / "dbc"


def _parses(monkeypatch) -> list[str]:
    """Count cantools' parses of a file from here on."""
    calls: list[str] = []
    real = cantools.database.load_file

    def counted(path, *args, **kwargs):
        calls.append(str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(cantools.database, "load_file", counted)
    return calls


def _frames_of_every_message(matrix: codec.Codec) -> dict[str, tuple]:
    """Each DBC message built with E2E from values of its own (min + 3/7 of its range, per signal), its payload by
    cantools' own encode of the same values, and the frame decoded by a receiver."""
    frames = {}
    for name, spec in matrix.specs.items():
        values = {}
        for signal in spec.message.signals:
            if signal.name in (spec.crc_signal, spec.counter_signal):
                continue
            low = signal.minimum if signal.minimum is not None else 0
            high = signal.maximum if signal.maximum is not None else low + 10 * signal.scale
            values[signal.name] = low + (high - low) * 3 / 7
        frame = matrix.sender(name).build(values)
        by_cantools = spec.message.encode({**values, **{s: 0 for s in (spec.crc_signal, spec.counter_signal) if s}},
                                          scaling=True, strict=False)
        frames[name] = (bytes(frame.data), bytes(by_cantools), matrix.receiver([name]).decode(frame))
    return frames


def test_a_cache_hit_gives_the_codec_of_a_cold_parse(cache_home, monkeypatch):
    parses = _parses(monkeypatch)
    cold = codec.Codec.from_dbc()  # parsed, and stored
    assert len(parses) == 1 and len(list(cache_home.glob("*.pickle"))) == 1
    warm = codec.Codec.from_dbc()  # from the cache
    assert len(parses) == 1
    assert sorted(warm.specs) == sorted(cold.specs) and len(cold.specs) >= 8
    for name in cold.specs:
        a, b = cold.spec(name), warm.spec(name)
        assert (a.frame_id, a.message.length, a.cycle_time_ms, a.data_ids, a.crc_signal, a.counter_signal) == \
            (b.frame_id, b.message.length, b.cycle_time_ms, b.data_ids, b.crc_signal, b.counter_signal)
        assert (a.layout is None) == (b.layout is None)
        assert [(s.name, s.start, s.length, s.scale, s.offset, s.minimum, s.maximum, s.is_signed, s.choices)
                for s in a.message.signals] == [(s.name, s.start, s.length, s.scale, s.offset, s.minimum,
                                                 s.maximum, s.is_signed, s.choices) for s in b.message.signals]
    frames = _frames_of_every_message(cold)
    assert all(decoded is not None and decoded[0] == name for name, (_, _, decoded) in frames.items())
    assert sum(cold.spec(name).data_ids is not None for name in frames) >= 7  # E2E-protected messages among them
    assert _frames_of_every_message(warm) == frames
    assert warm.bitrate() == cold.bitrate() == 500_000


def test_an_edited_dbc_is_a_new_entry_and_is_parsed(cache_home, tmp_path, monkeypatch):
    original = pathlib.Path(codec.DEFAULT_DBC_PATH).read_bytes()
    edited = original.replace(b'BA_ "Baudrate" 500000;', b'BA_ "Baudrate" 250000;')
    assert edited != original
    assert dbc_cache.entry_key(edited, ".dbc") != dbc_cache.entry_key(original, ".dbc")
    assert dbc_cache.entry_key(original, ".kcd") != dbc_cache.entry_key(original, ".dbc")
    path = tmp_path / "bench.dbc"
    path.write_bytes(original)
    assert codec.Codec.from_dbc(str(path)).bitrate() == 500_000
    parses = _parses(monkeypatch)
    path.write_bytes(edited)
    assert codec.Codec.from_dbc(str(path)).bitrate() == 250_000
    assert parses == [str(path)] and len(list(cache_home.glob("*.pickle"))) == 2
    assert codec.Codec.from_dbc(str(path)).bitrate() == 250_000 and parses == [str(path)]  # now a hit


@pytest.mark.parametrize("garbage", [b"", b"not a pickle", b"\x80\x05]\x94."], ids=["empty", "text", "a list"])
def test_a_corrupt_entry_is_parsed_again_and_rewritten(cache_home, monkeypatch, garbage):
    codec.load_database()
    (entry,) = cache_home.glob("*.pickle")
    entry.write_bytes(garbage)
    parses = _parses(monkeypatch)
    database = codec.load_database()
    assert parses == [codec.DEFAULT_DBC_PATH]
    assert database.get_message_by_name("PT_Speeds").frame_id == 0x100
    assert dbc_cache.load(entry.stem) is not None  # rebuilt
    codec.load_database()
    assert len(parses) == 1


def test_an_unwritable_cache_is_no_error(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    parses = _parses(monkeypatch)
    assert codec.load_database().get_message_by_name("TCU_TccCommand").frame_id == 0x200
    assert codec.load_database() is not None and len(parses) == 2  # parsed each time: nothing is kept


def test_a_bad_dbc_is_the_same_error_with_the_cache(cache_home, tmp_path):
    missing = tmp_path / "missing.dbc"
    with pytest.raises(ValueError, match="missing.dbc: DBC file not found"):
        codec.load_database(str(missing))
    broken = tmp_path / "broken.dbc"
    broken.write_text("VERSION \"\"\nBO_ 256 Broken: 8 PLANT\n SG_ x : 0|8@1+ (1,0) [0|1] \"\" TCU\nthis is no DBC\n")
    with pytest.raises(ValueError, match="broken.dbc: cannot load DBC"):
        codec.load_database(str(broken))
    assert not list(cache_home.glob("*.pickle"))  # nothing kept of a file that does not parse


def test_model_and_design_files_read_by_libyaml_give_safe_loads_objects(tmp_path):
    """The TCU's model files and the observer design file are parsed once, by libyaml's parser under PyYAML's safe
    constructor (tcu_emulator.actuator_model.read_model_file, hil.core.observer_setup.read_design_file): the same
    objects as yaml.safe_load, to the repr."""
    import yaml

    from hil.cli import main as cli_main
    from hil.core.observer_setup import read_design_file
    from tcu_emulator.actuator_model import read_model_file

    assert cli_main(["design-observer", "--out", str(tmp_path)]) == 0
    design = tmp_path / "observer.yaml"
    assert repr(read_design_file(str(design))) == repr(yaml.safe_load(design.read_text()))
    for path in sorted((pathlib.Path(__file__).parent.parent / "configs").glob("actuator_model*.yaml")):
        assert repr(read_model_file(path)) == repr(yaml.safe_load(path.read_text())), path


def test_reading_the_config_and_serving_the_bus_load_neither_numba_nor_asammdf():
    """hil.core.tcu_config (every hil command reads it) loads no numba: the TCU's records are in
    tcu_emulator.calibration, apart from its kernels; the bench's remote server loads no asammdf (it writes no MF4)."""
    code = ("import sys\nimport hil.core.tcu_config, hil.core.remote_server, hil.commands.control\n"
            "print(sorted(m for m in ('numba', 'asammdf', 'pandas', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "[]", out.stdout
