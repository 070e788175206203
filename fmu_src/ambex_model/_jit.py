"""Compile the hot loop with numba, with a persistent cache that survives FMU extraction.

numba keys its on-disk cache on the source file's path and modification time. An FMU's Python sources
are unpacked into a fresh temporary folder by most importers, so numba's own cache would never hit and
every run would pay the compile again. The locator below keys the cache on *content* instead and keeps
it under one user cache folder.

The key is the content of every module of this package, not only of the file that defines the kernel:
numba compiles the functions a kernel calls into it (`advance` carries `hertz_force` inside), so a key on
the caller's file alone served the old physics after a called function changed.

Set AMBEX_NO_JIT=1 to run the same functions as plain Python (slow, but independent of numba), and
AMBEX_CACHE_DIR to choose the cache folder (default: $XDG_CACHE_HOME/ambex or ~/.cache/ambex).
"""
from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from ambex_cache import cache_root

JIT_DISABLED = os.environ.get("AMBEX_NO_JIT", "").strip() not in ("", "0")




@functools.lru_cache(maxsize=None)
def _package_digest(package_dir: Path) -> str:
    """A digest of the package's name and of the names and contents of all its modules.

    The name counts: the cached code refers to its module by name, so two copies of the same sources
    under different names (FMU builds rename the package) must not share entries.
    """
    h = hashlib.sha256(package_dir.name.encode() + b"\0")
    for path in sorted(package_dir.glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:20]


def _install_locator() -> bool:
    """Teach numba where to cache this package's functions; False if the cache cannot be used."""
    try:
        from numba.core import caching
        caching._CacheLocator  # noqa: B018 - the base class this relies on
    except Exception:  # pragma: no cover - numba missing or changed: compile without a cache
        return False
    # One locator per process serves every copy of this package (FMU builds rename it, and each FMU
    # carries one): it recognises their folder names, registered here by each copy as it is imported.
    packages = caching.__dict__.setdefault("_ambex_package_names", set())
    packages.add(Path(__file__).resolve().parent.name)
    if getattr(caching, "_ambex_locator_installed", False):
        return True

    class _ContentKeyedLocator(caching._CacheLocator):
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            # Per folder: another copy of this package (another FMU's, another version) gets its own key.
            digest = _package_digest(Path(py_file).parent)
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
            if path.parent.name not in packages or not path.is_file():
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

    def literally(value):
        return value

    jit_inline = jit
else:
    try:
        import numba

        _CACHE = _install_locator()

        def jit(func):
            return numba.njit(cache=_CACHE, fastmath=False, error_model="numpy")(func)

        literally = numba.literally

        def jit_inline(func):
            """As `jit`, inlined by numba into every caller (so that LLVM optimizes it with the caller's code)."""
            return numba.njit(cache=_CACHE, fastmath=False, error_model="numpy", inline="always")(func)
    except ImportError:  # pragma: no cover - numba is a dependency, but the physics must not need it
        JIT_DISABLED = True

        def jit(func):
            return func

        def literally(value):
            return value

        jit_inline = jit
