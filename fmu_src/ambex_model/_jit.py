"""Compile the hot loop with numba, with a persistent cache that survives FMU extraction.

numba keys its on-disk cache on the source file's path and modification time. An FMU's Python sources
are unpacked into a fresh temporary folder by most importers, so numba's own cache would never hit and
every run would pay the compile again. The locator below keys the cache on the file's *content*
instead and keeps it under one user cache folder.

Set AMBEX_NO_JIT=1 to run the same functions as plain Python (slow, but independent of numba), and
AMBEX_CACHE_DIR to choose the cache folder (default: $XDG_CACHE_HOME/ambex or ~/.cache/ambex).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

JIT_DISABLED = os.environ.get("AMBEX_NO_JIT", "").strip() not in ("", "0")


def cache_root() -> Path:
    explicit = os.environ.get("AMBEX_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ambex"


def _install_locator() -> bool:
    """Teach numba where to cache this package's functions; False if the cache cannot be used."""
    try:
        from numba.core import caching
        caching._CacheLocator  # noqa: B018 - the base class this relies on
    except Exception:  # pragma: no cover - numba missing or changed: compile without a cache
        return False
    if getattr(caching, "_ambex_locator_installed", False):
        return True
    package_dir = Path(__file__).resolve().parent

    class _ContentKeyedLocator(caching._CacheLocator):
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            digest = hashlib.sha256(Path(py_file).read_bytes()).hexdigest()[:20]
            self._digest = digest
            self._cache_path = str(cache_root() / "numba" / f"{Path(py_file).stem}-{digest}")

        def ensure_cache_path(self):
            os.makedirs(self._cache_path, exist_ok=True)

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return self._digest

        def get_disambiguator(self):
            return ""

        @classmethod
        def from_function(cls, py_func, py_file):
            path = Path(py_file).resolve()
            # Only this package's files, wherever an importer unpacked them.
            if path.parent.name != package_dir.name or not path.is_file():
                return None
            try:
                self = cls(py_func, str(path))
                self.ensure_cache_path()
                probe = Path(self._cache_path) / ".write-test"
                probe.write_bytes(b"")
                probe.unlink()
            except OSError:
                return None
            return self

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
    impl._locator_classes.insert(0, _ContentKeyedLocator)
    caching._ambex_locator_installed = True
    return True


if JIT_DISABLED:
    def jit(func):
        return func
else:
    try:
        import numba

        _CACHE = _install_locator()

        def jit(func):
            return numba.njit(cache=_CACHE, fastmath=False, error_model="numpy")(func)
    except ImportError:  # pragma: no cover - numba is a dependency, but the physics must not need it
        JIT_DISABLED = True

        def jit(func):
            return func
