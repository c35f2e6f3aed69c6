"""numba's on-disk kernel cache is dropped when a source it was built from changed (tcc_can.kernel_cache)."""
from __future__ import annotations

from pathlib import Path

from tcc_can.kernel_cache import STAMP_SUFFIX, drop_stale_kernels


def _cache(tmp_path: Path) -> tuple[Path, list[Path], list[Path]]:
    sources = [tmp_path / "a.py", tmp_path / "b.py"]
    for i, path in enumerate(sources):
        path.write_text(f"x = {i}\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    cached = [cache / "a.step-12.py311.nbi", cache / "a.step-12.py311.1.nbc", cache / "b.f-3.py311.nbi"]
    for path in cached:
        path.write_bytes(b"machine code")
    return cache, sources, cached


def test_a_changed_callee_drops_the_cached_kernels_once(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    cache, sources, cached = _cache(tmp_path)
    (cache / "other.pyc").write_bytes(b"bytecode")
    assert drop_stale_kernels(cache, ["a", "b"], sources, "kernels")  # no stamp yet: nothing is trusted
    assert not any(p.exists() for p in cached) and (cache / "other.pyc").exists()
    assert (cache / f"kernels{STAMP_SUFFIX}").exists()
    for path in cached:  # numba compiles and caches again
        path.write_bytes(b"machine code")
    assert not drop_stale_kernels(cache, ["a", "b"], sources, "kernels")  # unchanged sources: kept
    assert all(p.exists() for p in cached)
    sources[1].write_text("x = 2\n")  # b.py edited: a's kernel may inline b's
    assert drop_stale_kernels(cache, ["a"], sources, "kernels")
    assert not cached[0].exists() and not cached[1].exists() and cached[2].exists()


def test_with_numba_cache_dir_set_nothing_is_touched(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    cache, sources, cached = _cache(tmp_path)
    assert not drop_stale_kernels(cache, ["a", "b"], sources, "kernels")
    assert all(p.exists() for p in cached)


def test_the_kernel_packages_stamp_their_sources():
    """Importing the kernels leaves a stamp beside each package's cache (the guard ran)."""
    import hil.engines.vehicle_kernel as vehicle
    import plant_sim.kernels as plant
    import tcu_emulator.kernels as tcu

    for package, stamp in ((plant, "kernels"), (tcu, "kernels"), (vehicle, "vehicle_kernel")):
        assert (Path(package.__file__).parent / "__pycache__" / f"{stamp}{STAMP_SUFFIX}").exists(), package
