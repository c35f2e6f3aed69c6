"""On-disk cache of parsed CAN databases, so a process start does not parse a DBC it parsed before.

cantools parses the bench's DBC in ~4 ms, twice per process (``tcc_can.enums`` and the codec), in every
process of a run; the parsed ``cantools.database.can.Database`` unpickles in ~0.4 ms. Entries live in
``$XDG_CACHE_HOME/tcc_hil/dbc/`` (default ``~/.cache/tcc_hil/dbc``), one ``<key>.pickle`` each. The key
(``entry_key``) is a SHA-256 of a format version, cantools' and Python's versions, the file's suffix (cantools
picks the format by it) and the file's bytes: an edited DBC, another cantools or Python is a new entry.
``load`` returns None for a missing, unreadable or corrupt entry (the caller parses the file, as without a
cache); ``store`` writes atomically and gives up silently on an unwritable cache. The pickle is read only
from the user's own cache folder, as numba's cache is.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path

import cantools

FORMAT_VERSION = 1
KIND = "dbc"
MAX_ENTRIES = 16  # older entries are removed beyond this (each edit of a DBC makes one)


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/tcc_hil/dbc``, or ``~/.cache/tcc_hil/dbc`` where XDG_CACHE_HOME is unset or empty."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "tcc_hil" / KIND


def entry_key(dbc_bytes: bytes, suffix: str) -> str:
    """Hex digest naming the entry of a database file's bytes (``suffix``: the file's, e.g. ``.dbc``)."""
    digest = hashlib.sha256()
    digest.update(f"{KIND}\0{FORMAT_VERSION}\0{cantools.__version__}\0{sys.version}\0{suffix.lower()}\0".encode())
    digest.update(dbc_bytes)
    return digest.hexdigest()


def load(key: str) -> cantools.database.can.Database | None:
    """The database of entry ``key``; None if it is missing, unreadable or not a pickled CAN database."""
    try:
        with open(cache_dir() / f"{key}.pickle", "rb") as fh:
            database = pickle.load(fh)  # noqa: S301  # our own entry, in the user's cache folder
    except Exception:  # a corrupt entry fails in many ways (truncated, another class, garbage): parse instead
        return None
    return database if isinstance(database, cantools.database.can.Database) else None


def store(key: str, database: cantools.database.can.Database) -> bool:
    """Write an entry atomically (temporary file, then rename); False if the cache cannot be written."""
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{key}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(database, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, folder / f"{key}.pickle")
        except BaseException:
            os.unlink(tmp)
            raise
        _prune(folder)
    except (OSError, pickle.PicklingError):
        return False
    return True


def _prune(folder: Path) -> None:
    try:  # another process may prune at the same time: what it removed is gone either way
        entries = sorted(folder.glob("*.pickle"), key=lambda p: p.stat().st_mtime, reverse=True)
        for old in entries[MAX_ENTRIES:]:
            old.unlink(missing_ok=True)
    except OSError:
        pass
