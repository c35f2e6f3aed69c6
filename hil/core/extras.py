"""Optional dependencies: the pip extras of ``pyproject.toml`` and the one-line error when one is missing.

A command that cannot work without an extra (``--bus remote``, an ``.mf4`` replay) calls ``require`` before
it starts its work, so a missing package costs no run and prints ``error: ... pip install 'tcc-hil[remote]'``
instead of a traceback (``hil.cli``). A plot is an extra output, not the command's purpose: without
matplotlib the commands write their files and tables and say in one line which picture they skipped
(``plot_skipped``). The checks look the module up without importing it: a heavy package is imported
only where it is used.
"""
from __future__ import annotations

import importlib.util

DISTRIBUTION = "tcc-hil"
EXTRA_BY_MODULE = {"matplotlib": "plot", "can_remote": "remote", "asammdf": "mf4", "distributed": "dask"}


class MissingExtraError(RuntimeError):
    """An optional dependency is not installed; the message names the pip extra that brings it."""


def install_hint(module: str) -> str:
    """The pip command that installs ``module`` (a key of ``EXTRA_BY_MODULE``) with this distribution."""
    return f"pip install '{DISTRIBUTION}[{EXTRA_BY_MODULE[module]}]'"


def require(module: str, purpose: str) -> None:
    """Raise ``MissingExtraError`` (naming ``purpose`` and the extra) unless ``module`` can be imported."""
    if importlib.util.find_spec(module) is None:
        raise MissingExtraError(f"{purpose} needs {module}, which is not installed: {install_hint(module)}")


def available(module: str) -> bool:
    """True if ``module`` can be imported (looked up, not imported)."""
    return importlib.util.find_spec(module) is not None


def plot_skipped(path: str) -> str:
    """The one-line note a command prints when it writes everything but the plot ``path``."""
    return f"note: {path} not written: plots need matplotlib ({install_hint('matplotlib')})"
