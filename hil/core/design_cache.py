"""The observer designs of an unchanged model and config, cached on disk, so a start-up skips scipy and the design.

A run of the bench's own process (lockstep, the studies) and ``hil run``'s parent design the TCU's observers,
Kalman filters and adaptive estimators from the actuator model file and the configured ranges (~50 ms, and
~0.1-0.2 s to import scipy). The result depends only on those inputs and on the design code, so it is kept in
``$XDG_CACHE_HOME/tcc_hil/designs`` (else ``~/.cache/tcc_hil/designs``) under a key that changes when any of them does: the
model file's bytes, the config's ``tcu``, ``calibration``, ``observer`` and ``adaptive`` sections, the source of
the design code (``tcu_design`` and the modules the designs are made and stored with) and ``FORMAT_VERSION``.
A hit reads JSON (the designs round-trip exactly: ``repr`` floats) and imports no scipy; a missing, corrupt or
unreadable entry is designed anew, and an unwritable cache is no error (the designs are just not kept).
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import importlib.util
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from hil.core.observer_setup import EstimatorDesigns
from hil.core.tcu_config import TcuSideConfig
from tcu_emulator.actuator_model import IdentifiedActuator
from tcu_emulator.adaptive_estimator import AdaptiveDesign
from tcu_emulator.disturbance_kalman import KalmanDesign
from tcu_emulator.observer_records import ObserverDesign

FORMAT_VERSION = 1
CACHE_SUBDIR = "tcc_hil"
MAX_ENTRIES = 64  # older entries are removed beyond this (a design sweep makes one per design point)
# the code a design comes from: a change in any of these files makes a new key
DESIGN_PACKAGES = ("tcu_design",)
DESIGN_MODULES = ("hil.core.observer_design_setup", "tcu_emulator.observer_records", "tcu_emulator.actuator_model",
                  "tcu_emulator.adaptive_estimator", "tcu_emulator.disturbance_kalman", "tcu_emulator.linalg")
ESTIMATORS, TCU_FILE = "estimators", "tcu-file"  # the two kinds of entry


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/tcc_hil/designs``, or ``~/.cache/tcc_hil/designs`` where XDG_CACHE_HOME is unset or
    empty (a folder of its own: the pruning of old entries touches nothing else)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / CACHE_SUBDIR / "designs"


def _source_files() -> list[str]:
    files = []
    for package in DESIGN_PACKAGES:
        spec = importlib.util.find_spec(package)  # found, not imported (no scipy)
        for folder in (spec.submodule_search_locations or []) if spec else []:
            files += sorted(str(p) for p in Path(folder).rglob("*.py"))
    for module in DESIGN_MODULES:
        spec = importlib.util.find_spec(module)
        if spec is not None and spec.origin:
            files.append(spec.origin)
    return files


def design_key(cfg: TcuSideConfig, kind: str) -> str:
    """The cache key of ``kind``'s designs for ``cfg`` (hex SHA-256); OSError if the model file cannot be read."""
    digest = hashlib.sha256(f"{FORMAT_VERSION}\0{kind}\0".encode())
    digest.update(Path(cfg.actuator_model_file).read_bytes())
    for section in (cfg.tcu, cfg.calibration, cfg.observer, cfg.adaptive):
        digest.update(repr(section).encode())
    for path in _source_files():
        digest.update(path.rsplit(os.sep, 2)[-1].encode())
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def _entry_path(cfg: TcuSideConfig, kind: str, suffix: str) -> Path | None:
    try:
        return cache_dir() / f"{kind}-{design_key(cfg, kind)}{suffix}"
    except OSError:  # no model file: the design itself reports it
        return None


def _read(path: Path | None) -> str | None:
    if path is None:
        return None
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def _store(path: Path | None, text: str) -> None:
    """Write ``text`` to the entry atomically (a concurrent reader sees the old entry or the new one); a cache
    that cannot be written is skipped silently."""
    if path is None:
        return
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
        tmp = None
        entries = sorted((p for p in path.parent.iterdir() if p.is_file() and not p.name.startswith(".")),
                         key=lambda p: p.stat().st_mtime)
        for old in entries[:-MAX_ENTRIES]:
            old.unlink()
    except OSError:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


# -- the designs of the bench's own process ----------------------------------------------------------------
def designs_to_data(designs: EstimatorDesigns) -> dict[str, Any]:
    """``designs`` as plain JSON data."""
    return {"observers": {str(g): d.to_dict() for g, d in designs.observers.items()},
            "kalman": {str(g): dataclasses.asdict(k) for g, k in designs.kalman.items()},
            "adaptive": {str(g): a.to_dict() for g, a in designs.adaptive.items()},
            "luenberger": {str(g): d.to_dict() for g, d in designs.luenberger.items()}}


def designs_from_data(data: dict[str, Any]) -> EstimatorDesigns:
    """The inverse of ``designs_to_data`` (every observer design re-checked; KeyError/TypeError/ValueError if
    the data is not such a record)."""
    def kalman(k: dict) -> KalmanDesign:
        return KalmanDesign(tuple(map(tuple, k["phi"])), tuple(map(tuple, k["gamma"])), tuple(k["gain"]),
                            k["d"], k["beta"], k["dt_s"])

    return EstimatorDesigns({int(g): ObserverDesign.from_dict(d) for g, d in data["observers"].items()},
                            {int(g): kalman(k) for g, k in data["kalman"].items()},
                            {int(g): AdaptiveDesign.from_dict(a) for g, a in data["adaptive"].items()},
                            luenberger={int(g): ObserverDesign.from_dict(d) for g, d in data["luenberger"].items()})


def design_estimators_now(cfg: TcuSideConfig, model: IdentifiedActuator | None) -> EstimatorDesigns:
    """The designs made now, not cached (a model that is not the config's file, or a cache miss)."""
    # scipy (tcu_design) is heavy to import (~0.1-0.2 s): imported only when a design is really made
    from hil.core.observer_design_setup import design_estimators

    return design_estimators(cfg, model)


def cached_design_estimators(cfg: TcuSideConfig, model: IdentifiedActuator | None) -> EstimatorDesigns:
    """``observer_design_setup.design_estimators(cfg, model)`` for the model of ``cfg.actuator_model_file``
    (``model`` must be that file's), from the cache when an entry for these inputs is there, else designed
    and stored."""
    path = _entry_path(cfg, ESTIMATORS, ".json")
    text = _read(path)
    if text is not None:
        try:
            return designs_from_data(json.loads(text))
        except (ValueError, KeyError, TypeError, AttributeError):  # corrupt or foreign: design anew
            pass
    designs = design_estimators_now(cfg, model)
    _store(path, json.dumps(designs_to_data(designs)))
    return designs


# -- the design file of a real-time run's TCU process -------------------------------------------------
def write_tcu_design_file(cfg: TcuSideConfig, model_loader, path: str) -> None:
    """Write the design file ``hil tcu`` reads (``observer_design_setup.write_designs(path,
    design_all_gears(cfg, model), cfg)``, the model from ``model_loader(cfg)``) from the cache when it holds
    one for these inputs, else design it and keep a copy."""
    entry = _entry_path(cfg, TCU_FILE, ".yaml")
    text = _read(entry)
    if text is None or not (text.startswith("gears:") and "\nkalman:" in text and text.endswith("\n")):
        # scipy (tcu_design) is heavy to import (~0.1-0.2 s): imported only when a design is really made
        from hil.core.observer_design_setup import design_all_gears, write_designs

        write_designs(path, design_all_gears(cfg, model_loader(cfg)), cfg)
        _store(entry, Path(path).read_text(encoding="utf-8"))
        return
    Path(path).write_text(text, encoding="utf-8")
