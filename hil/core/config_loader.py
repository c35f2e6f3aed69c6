"""Configuration files: YAML -> frozen dataclasses, checked key by key.

Every parameter dataclass of the bench (plant, TCU, scenario, run) is filled here by ``build``: an unknown
key, a wrong type or a value outside the field's ``metadata`` range raises ``ConfigError`` whose message
names the file and the dotted key. Precedence: dataclass defaults < YAML < CLI flags (applied by the CLI).
"""
from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import math
import os
import typing

import yaml

from hil.core import yaml_loader

# The repository's configs/ is installed as the data package ``hil.configs`` (pyproject.toml: package-dir),
# so these are the checkout's files in an editable install and the wheel's copies in any other.
CONFIG_DIR = str(importlib.resources.files("hil.configs"))  # a directory: installed as files (pip)
SCENARIO_DIR = os.path.join(CONFIG_DIR, "scenarios")
BATCH_DIR = os.path.join(CONFIG_DIR, "batch")
DEFAULT_CONFIG_PATH = os.path.join(CONFIG_DIR, "default.yaml")
PACKAGE_DATA_ROOT = os.path.dirname(CONFIG_DIR)  # where "configs/..." (a path as the repository writes it) lies
FILE_KEYS = ("actuator_model_file",)  # top-level config keys that name a file


class ConfigError(ValueError):
    """A bad configuration value; the message is one line naming file and key."""


def checked_time_s(value, where: str) -> float:
    """A scenario time (s): a finite number >= 0 (not a bool); else ``ConfigError`` naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ConfigError(f"{where}: expected a time >= 0 s, got {value!r}")
    return float(value)


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value, tp, where: str, source: str):
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: {where}: expected a mapping, got {type(value).__name__}")
        return build(tp, value, source, where)
    if origin is typing.Union or origin is getattr(__import__("types"), "UnionType", None):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], where, source)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{source}: {where}: expected a list, got {type(value).__name__}")
        item_args = typing.get_args(tp) or (float, ...)
        if item_args[-1] is Ellipsis:  # tuple[X, ...]: any length
            item_types = [item_args[0]] * len(value)
        else:  # tuple[X, Y]: exactly that many, e.g. a [low, high] range
            if len(value) != len(item_args):
                raise ConfigError(f"{source}: {where}: expected a list of {len(item_args)} values, got {len(value)}")
            item_types = list(item_args)
        return tuple(_convert(v, item_type, f"{where}[{i}]", source)
                     for i, (v, item_type) in enumerate(zip(value, item_types)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: {where}: expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: {where}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{source}: {where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{source}: {where}: must be finite, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: {where}: expected a string, got {value!r}")
        return value
    if tp is typing.Any:
        return value
    raise ConfigError(f"{source}: {where}: unsupported type {_type_name(tp)}")


@functools.cache
def _type_hints(cls) -> dict:
    """``typing.get_type_hints`` of a config dataclass, resolved once per class (~0.3 ms each; a Monte Carlo car
    builds its plant's config from a dozen)."""
    return typing.get_type_hints(cls)


def build(cls, mapping: dict | None, source: str, prefix: str = "", base=None):
    """Instantiate dataclass ``cls`` from ``mapping`` (over ``base`` or the defaults), checking every key."""
    mapping = mapping or {}
    if not isinstance(mapping, dict):
        raise ConfigError(f"{source}: {prefix or 'top level'}: expected a mapping")
    hints = _type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    start = base if base is not None else cls()
    values = {}
    for key, value in mapping.items():
        where = f"{prefix}.{key}" if prefix else str(key)
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(f"{source}: {where}: unknown key (known: {known})")
        tp = hints[key]
        if dataclasses.is_dataclass(tp) and isinstance(value, dict):
            converted = build(tp, value, source, where, getattr(start, key))
        else:
            converted = _convert(value, tp, where, source)
        meta = fields[key].metadata
        if isinstance(converted, (int, float)) and not isinstance(converted, bool):
            lo, hi = meta.get("min"), meta.get("max")
            if (lo is not None and converted < lo) or (hi is not None and converted > hi):
                raise ConfigError(f"{source}: {where}: {converted!r} outside [{lo}, {hi}]")
        values[key] = converted
    try:
        return dataclasses.replace(start, **values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: {prefix or 'top level'}: {exc}") from None


def read_yaml(path: str) -> dict:
    """Read a YAML mapping (``hil.core.yaml_loader``: YAML 1.2 numbers, duplicate keys refused); a missing,
    unreadable or undecodable file, bad syntax or a key given twice is a one-line ``ConfigError`` naming
    the file (and the line where YAML knows it)."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml_loader.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a YAML file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte 0x{exc.object[exc.start]:02x} at offset "
                          f"{exc.start}): is it a YAML file?") from None
    except yaml.reader.ReaderError as exc:  # a control character: binary data in a text file
        raise ConfigError(f"{path}: not a YAML text file (character #x{exc.character:04x} at offset "
                          f"{exc.position})") from None
    except yaml_loader.DuplicateKeyError as exc:
        line = f"line {exc.problem_mark.line + 1}: " if exc.problem_mark is not None else ""
        raise ConfigError(f"{path}: {line}{exc.problem} (a key may be given once per mapping)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ConfigError(f"{path}:{line} invalid YAML: {problem}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return data


def resolve_path(path: str, relative_to: str) -> str:
    """A file named in a config file: absolute as given; relative, against ``relative_to`` (that file's
    directory) where it exists there, else the packaged copy of that repository path (``configs/X`` is the
    installed ``configs/X``) where that exists, else against ``relative_to`` (so an error names it)."""
    if not path or os.path.isabs(path):
        return path
    candidate = os.path.join(os.path.abspath(relative_to), path)
    packaged = os.path.join(PACKAGE_DATA_ROOT, path)
    return packaged if not os.path.exists(candidate) and os.path.exists(packaged) else candidate


def find_file(path: str) -> str:
    """A file the user names (``--config``, a batch plan): ``path`` where it exists, else the packaged copy
    of that repository path (``configs/play-model.yaml``) where that exists, else ``path`` unchanged."""
    packaged = os.path.join(PACKAGE_DATA_ROOT, path)
    return packaged if not os.path.exists(path) and not os.path.isabs(path) and os.path.exists(packaged) else path


def resolve_file_keys(data: dict, relative_to: str) -> dict:
    """``data`` (a config mapping) with the files it names (``FILE_KEYS``) resolved by ``resolve_path``."""
    return {key: resolve_path(value, relative_to) if key in FILE_KEYS and isinstance(value, str) else value
            for key, value in data.items()}


def read_config_file(path: str) -> dict:
    """A config file's mapping (``path`` found by ``find_file``), the files it names resolved against its
    own directory, then the package data."""
    found = find_file(path)
    return resolve_file_keys(read_yaml(found), os.path.dirname(os.path.abspath(found)))
