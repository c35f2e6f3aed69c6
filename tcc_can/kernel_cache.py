"""A guard for numba's on-disk kernel cache: cached kernels are dropped when any source they were built from changed.

numba keys a cached kernel by its own source file only (its modification time and size): a kernel that calls a
kernel of another file (the plant step calls the actuator's integrators; the batch engine's vehicle kernel calls
the plant's and the TCU's) keeps running its cached machine code after that other file was edited, silently
stale. :func:`drop_stale_kernels` runs when a kernel package is imported, before numba looks at the cache: it
hashes the sources the kernels are compiled from and, if the hash differs from the one stamped beside the cache,
deletes those cached kernels (they compile again, or ``make``'s warm-up does) and stamps the new hash. numba's
default cache location only (``__pycache__`` beside the source); with ``NUMBA_CACHE_DIR`` set it does nothing.
Shared by both nodes and the bench (``plant_sim.kernels``, ``tcu_emulator.kernels``, ``hil.engines``), hence here.
"""
from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path

STAMP_SUFFIX = ".sources.sha256"


def sources_digest(sources: Iterable[Path]) -> str:
    """SHA-256 over the files' names and bytes, in name order."""
    digest = hashlib.sha256()
    for path in sorted(Path(p) for p in sources):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def drop_stale_kernels(cache_dir: Path, modules: Iterable[str], sources: Iterable[Path], stamp: str) -> bool:
    """Delete numba's cache files of ``modules`` (``<module>.*.nbi``/``.nbc`` in ``cache_dir``) unless ``sources``
    hash to the digest stamped as ``stamp`` there; stamp the new digest. Returns whether anything was dropped.
    An unwritable cache directory is no error (numba then keeps nothing there either)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    digest = sources_digest(sources)
    stamp_file = Path(cache_dir) / f"{stamp}{STAMP_SUFFIX}"
    try:
        if stamp_file.read_text(encoding="ascii").strip() == digest:
            return False
    except OSError:
        pass
    dropped = False
    for module in modules:
        for path in Path(cache_dir).glob(f"{module}.*.nb[ic]"):
            try:
                path.unlink()
                dropped = True
            except OSError:
                pass
    try:
        Path(cache_dir).mkdir(parents=True, exist_ok=True)
        stamp_file.write_text(digest + "\n", encoding="ascii")
    except OSError:
        pass
    return dropped
