"""Packaging: the wheel carries the code and the data; data and user files are found from any directory.

The repository keeps its data where users know it (``dbc/``, ``configs/``); pyproject.toml installs them as
the data packages ``tcc_can.dbc`` and ``hil.configs``, found with importlib.resources.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from hil import cli
from hil.core import config_loader
from hil.core.config import load_bench_config, with_overrides
from hil.core.scenario import load_scenario
from hil.core.tcu_config import load_tcu_config
from tcc_can import codec

ROOT = Path(__file__).resolve().parents[1]
CODE_PACKAGES = ("tcc_can", "plant_sim", "tcu_emulator", "tcu_design", "hil")
DATA_DIRS = {"dbc": "tcc_can/dbc", "configs": "hil/configs"}  # repository folder -> place in the wheel
SKIP = ("__pycache__", ".pyc")


def _copy_source(dest: Path) -> Path:
    """The checkout's source (no .git, .venv, runs), so a build writes nothing into the checkout."""
    ignore = shutil.ignore_patterns(".git", ".venv", "runs", "build", "*.egg-info", "__pycache__", ".pytest_cache",
                                    ".mypy_cache", ".ruff_cache", ".import_linter_cache")
    shutil.copytree(ROOT, dest, ignore=ignore)
    return dest


def _repository_files(folder: str, suffixes: tuple[str, ...]) -> list[str]:
    return sorted(str(p.relative_to(ROOT / folder)) for p in (ROOT / folder).rglob("*")
                  if p.is_file() and p.suffix in suffixes and not any(s in str(p) for s in SKIP))


@pytest.fixture(scope="module")
def wheel_names(tmp_path_factory) -> set[str]:
    tmp = tmp_path_factory.mktemp("wheel")
    src = _copy_source(tmp / "src")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(tmp / "dist")],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp / "dist").glob("tcc_hil-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        assert zf.read("tcc_can/dbc/tcc_hil.dbc") == (ROOT / "dbc" / "tcc_hil.dbc").read_bytes()
        return set(zf.namelist())


def test_wheel_holds_the_dbc_configs_scenarios_plans_and_models(wheel_names):
    expected = {"tcc_can/dbc/tcc_hil.dbc", "hil/configs/default.yaml", "hil/configs/actuator_model.yaml",
                "hil/configs/actuator_model_play.yaml", "hil/configs/batch/mu-sweep.yaml",
                "hil/configs/scenarios/slip-steps.yaml", "hil/configs/scenarios/paper-combined.yaml"}
    for folder, place in DATA_DIRS.items():
        expected |= {f"{place}/{name}" for name in _repository_files(folder, (".yaml", ".dbc", ".csv"))}
    assert len(expected) >= 14  # 1 DBC, 4 configs and models, 8 scenarios, 1 batch plan today
    assert sorted(expected - wheel_names) == []


def test_wheel_holds_every_module_of_every_package(wheel_names):
    """A package missing from pyproject.toml's list (a new sub-package) would be missing here."""
    modules = {f"{pkg}/{name}" for pkg in CODE_PACKAGES for name in _repository_files(pkg, (".py",))}
    assert len(modules) > 60
    assert sorted(modules - wheel_names) == []
    assert not {n for n in wheel_names if n.startswith(("tests/", "dbc/", "configs/", "tools/"))}


def test_wheel_holds_the_dashboard_page_and_the_vendored_uplot(wheel_names):
    web = {f"hil/web/{name}" for name in _repository_files("hil/web", (".html", ".js", ".css", ".LICENSE", ".md"))}
    assert {"hil/web/index.html", "hil/web/dashboard.js", "hil/web/uPlot.iife.min.js", "hil/web/uPlot.LICENSE"} <= web
    assert sorted(web - wheel_names) == []


def test_data_is_found_as_package_data():
    assert Path(codec.DEFAULT_DBC_PATH).read_bytes() == (ROOT / "dbc" / "tcc_hil.dbc").read_bytes()
    assert Path(config_loader.DEFAULT_CONFIG_PATH).name == "default.yaml"
    assert sorted(os.listdir(config_loader.SCENARIO_DIR)) == sorted(os.listdir(ROOT / "configs" / "scenarios"))


def test_model_file_in_a_user_config_resolves_against_that_file_then_the_package_data(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the checkout: nothing may be found relative to the working directory
    user_dir = tmp_path / "mine"
    user_dir.mkdir()
    shutil.copy(ROOT / "configs" / "actuator_model_play.yaml", user_dir / "my_model.yaml")
    own = user_dir / "own.yaml"
    own.write_text("actuator_model_file: my_model.yaml\n")
    assert load_bench_config(str(own)).actuator_model_file == str(user_dir / "my_model.yaml")
    assert load_tcu_config(str(own)).actuator_model_file == str(user_dir / "my_model.yaml")
    packaged = user_dir / "packaged.yaml"
    packaged.write_text("actuator_model_file: configs/actuator_model_play.yaml\n")
    expected = os.path.join(config_loader.CONFIG_DIR, "actuator_model_play.yaml")
    assert load_bench_config(str(packaged)).actuator_model_file == expected
    assert load_tcu_config(str(packaged)).actuator_model_file == expected
    missing = user_dir / "missing.yaml"
    missing.write_text("actuator_model_file: nowhere/model.yaml\n")  # named where the user would look
    assert load_bench_config(str(missing)).actuator_model_file == str(user_dir / "nowhere" / "model.yaml")
    default = load_bench_config()
    # the default model: scheduled by oil temperature (configs/default.yaml), a packaged file too
    assert default.actuator_model_file == os.path.join(config_loader.CONFIG_DIR, "actuator_model_scheduled.yaml")
    plan_override = with_overrides(default, {"actuator_model_file": "my_model.yaml"}, "plan", str(user_dir))
    assert plan_override.actuator_model_file == str(user_dir / "my_model.yaml")


def test_repository_paths_name_the_packaged_files_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = load_bench_config("configs/play-model.yaml")  # README's example, written from the checkout
    assert cfg.actuator_model_file == os.path.join(config_loader.CONFIG_DIR, "actuator_model_play.yaml")
    (tmp_path / "configs").mkdir()  # a user's own file of that name wins over the packaged one
    (tmp_path / "configs" / "play-model.yaml").write_text("actuator_model_file: configs/actuator_model.yaml\n")
    assert load_bench_config("configs/play-model.yaml").actuator_model_file == os.path.join(
        config_loader.CONFIG_DIR, "actuator_model.yaml")
    assert config_loader.find_file("configs/batch/mu-sweep.yaml") == os.path.join(config_loader.BATCH_DIR,
                                                                                   "mu-sweep.yaml")


def test_scenario_name_is_the_packaged_scenario_and_a_path_is_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_scenario("slip-steps").source == os.path.join(config_loader.SCENARIO_DIR, "slip-steps.yaml")
    (tmp_path / "slip-steps").write_text("name: mine\nduration_s: 2\n")  # a file of that name is the file
    assert load_scenario("slip-steps").name == "mine"
    assert load_scenario(str(tmp_path / "slip-steps")).duration_s == 2.0


def test_a_command_without_its_extra_fails_in_one_line_naming_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "can_remote", None)  # importlib.util.find_spec -> None: "not installed"
    out = tmp_path / "OUT"
    assert cli.main(["run", "--bus", "remote", "--duration", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert err.rstrip().endswith("pip install 'tcc-hil[remote]'")
    assert not out.exists() or not any(out.iterdir())  # refused before any work


def test_without_matplotlib_the_study_and_the_report_write_all_but_their_plots(tmp_path, monkeypatch, capsys):
    """A plain 'pip install .' (no [plot]) runs 'hil study paper' and 'hil report': files and figures, no png."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    out = tmp_path / "study"
    assert cli.main(["study", "paper", "--scenarios", "initial-error", "--out", str(out)]) in (0, 1)
    study = json.loads((out / "study.json").read_text())
    assert study["scenarios"]["initial-error"]["estimators"]["pred"]["samples"] > 0
    assert not (out / "study.png").exists()
    assert cli.main(["report", str(out / "initial-error")]) == 0
    assert (out / "initial-error" / "report.md").exists() and not (out / "initial-error" / "report.png").exists()
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith("note: ")]
    assert len(notes) == 2 and all(line.endswith("pip install 'tcc-hil[plot]')") for line in notes)
    assert "study.png" in notes[0] and "report.png" in notes[1]


def test_replay_of_an_mf4_log_without_asammdf_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "asammdf", None)
    log = tmp_path / "drive.mf4"
    log.write_bytes(b"MDF     4.10    ")
    assert cli.main(["replay", str(log), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.rstrip().endswith("pip install 'tcc-hil[mf4]'")


@pytest.mark.slow
def test_plain_install_in_a_fresh_venv_runs_from_any_directory(tmp_path):
    """``pip install .`` (not editable) into a new venv, then ``hil run`` from a directory with no checkout."""
    src = _copy_source(tmp_path / "src")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "-c", str(ROOT / "constraints.txt")]
    subprocess.run([*pip, str(src)], check=True, capture_output=True, timeout=600)
    shutil.rmtree(src)  # the installed copy must not lean on the source it came from
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    proc = subprocess.run([str(venv / "bin" / "hil"), "run", "--lockstep", "--duration", "5", "--out", "X"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((work / "X" / "summary.json").read_text())
    assert summary["scenario"] == "slip-steps" and summary["duration_s"] == 5.0
    assert summary["frames"]["rejected"] == 0
    # the paper study too (one scenario to keep it short; no [plot] extra here: no study.png, one note)
    proc = subprocess.run([str(venv / "bin" / "hil"), "study", "paper", "--scenarios", "initial-error", "--out", "Y"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr  # 1: the paper's acceptance targets missed (README)
    study = json.loads((work / "Y" / "study.json").read_text())
    assert study["scenarios"]["initial-error"]["convergence_s"] == pytest.approx(0.13, abs=0.005)
    assert "note: " in proc.stdout and not (work / "Y" / "study.png").exists()
