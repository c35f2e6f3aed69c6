"""On-disk cache of computed tables (float arrays), so a start-up does not rebuild what it built before.

Where: ``$XDG_CACHE_HOME/tcc_hil/<kind>/`` (default ``~/.cache/tcc_hil``), one ``<key>.npz`` per entry.
The key (``key``) is a SHA-256 of the kind, a format version, the source text of the module that builds
the tables, numpy's version and the exact bits of every input (``float.hex``): a change of any of them is
a new entry. ``load`` returns None for a missing, unreadable or malformed entry (wrong names, lengths,
non-finite values) and ``store`` writes atomically and gives up silently on an unwritable cache: the
caller then builds the tables itself, as without a cache.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["cache_dir", "key", "load", "store"]


def cache_dir(kind: str) -> Path:
    """The folder of one kind of entry (not created here)."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "tcc_hil" / kind


def _exact(value) -> str:
    if isinstance(value, bool):  # before int: bool is an int
        return repr(value)
    if isinstance(value, int | float):
        return float(value).hex()
    raise TypeError(f"cache key input must be a number, not {type(value).__name__}")


def key(kind: str, format_version: int, builder_file: str, inputs: Sequence) -> str:
    """Hex digest naming an entry: kind, format version, the builder's source, numpy's version, inputs."""
    digest = hashlib.sha256()
    digest.update(f"{kind}\0{format_version}\0{np.__version__}\0".encode())
    digest.update(Path(builder_file).read_bytes())
    digest.update("\0".join(_exact(v) for v in inputs).encode())
    return digest.hexdigest()


def load(kind: str, entry_key: str, names: Sequence[str], lengths: Sequence[int]) -> tuple[np.ndarray, ...] | None:
    """The arrays ``names`` of an entry, each 1-D float64 of its length and finite; None if not so."""
    path = cache_dir(kind) / f"{entry_key}.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = tuple(np.array(data[name], dtype=np.float64) for name in names)
    except Exception:  # a corrupt entry can fail in many ways (zip, npy header, missing name): build instead
        return None
    for array, n in zip(arrays, lengths):
        if array.shape != (n,) or not np.all(np.isfinite(array)):
            return None
    return arrays


def store(kind: str, entry_key: str, arrays: Mapping[str, Any]) -> bool:
    """Write an entry (name -> float array) atomically (temporary file, then rename); False if the cache
    cannot be written."""
    folder = cache_dir(kind)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{entry_key}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)
            os.replace(tmp, folder / f"{entry_key}.npz")
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        return False
    return True
