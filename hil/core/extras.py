"""Optional dependencies: the pip extras of ``pyproject.toml`` and the one-line error when one is missing.

A command that needs an extra calls ``require`` before it starts its work, so a missing package costs no
run and prints ``error: ... pip install 'tcc-hil[plot]'`` instead of a traceback (``hil.cli``). The check
looks the module up without importing it: a heavy package is imported only where it is used.
"""
from __future__ import annotations

import importlib.util

DISTRIBUTION = "tcc-hil"
EXTRA_BY_MODULE = {"matplotlib": "plot", "can_remote": "remote", "asammdf": "mf4"}


class MissingExtraError(RuntimeError):
    """An optional dependency is not installed; the message names the pip extra that brings it."""


def install_hint(module: str) -> str:
    """The pip command that installs ``module`` (a key of ``EXTRA_BY_MODULE``) with this distribution."""
    return f"pip install '{DISTRIBUTION}[{EXTRA_BY_MODULE[module]}]'"


def require(module: str, purpose: str) -> None:
    """Raise ``MissingExtraError`` (naming ``purpose`` and the extra) unless ``module`` can be imported."""
    if importlib.util.find_spec(module) is None:
        raise MissingExtraError(f"{purpose} needs {module}, which is not installed: {install_hint(module)}")
