"""Every workaround ambex needs for pythonfmu 0.7.0, on the Python side (the C side is fmi2_status_shim.c).

- The status shim (``fmi2_status_shim.c``, see the comment at its top): pythonfmu maps every Python
  exception to ``fmi2Fatal`` and drops log messages unless the importer asked for debug logging; in a
  host that is not Python it needs libpython found, a Python started without aborting the host, the
  interpreter kept until process exit whatever the host unloads, and one thread state per host thread.
  :func:`install_shim_into_fmu` compiles it and puts it in front of pythonfmu's library.
- pythonfmu's win64 library cannot get the shim here: :func:`drop_unshimmed_binaries`.
- pythonfmu's double free at process exit: :func:`release_pythonfmu_libraries` (the shim does it itself).
"""
from __future__ import annotations

import sysconfig
import tempfile
import zipfile
from pathlib import Path

from ..toolchain import CompileError, c_string_literal, compile_c
from .zips import entry_like, rewrite_zip

SHIM_SOURCE = Path(__file__).with_name("fmi2_status_shim.c")
LINUX_BINARY_DIR = "binaries/linux64"


def default_libpython() -> str | None:
    """Path of the shared libpython of the running interpreter, if any.

    Uses sysconfig ``LIBDIR``/``INSTSONAME`` (e.g.
    ``/usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0``).  If the file does not
    exist at that path the bare soname is returned so the dynamic loader can
    search for it.  Returns ``None`` for a statically linked interpreter
    without a shared libpython.
    """
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    if not soname or ".so" not in str(soname):
        return None  # static libpython (e.g. "libpython3.11.a") or non-ELF platform
    soname = str(soname)
    for var in ("LIBDIR", "LIBPL"):
        libdir = sysconfig.get_config_var(var)
        if libdir:
            candidate = Path(libdir) / soname
            if candidate.is_file():
                return str(candidate)
    multiarch = sysconfig.get_config_var("MULTIARCH")
    libdir = sysconfig.get_config_var("LIBDIR")
    if libdir and multiarch:
        candidate = Path(libdir) / multiarch / soname
        if candidate.is_file():
            return str(candidate)
    if sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return soname
    return None


def fmi2_headers() -> Path:
    """The folder with the official FMI 2.0 headers (fmi2Functions.h ...), as fmpy ships them."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_shim(out_path: Path, libpython: str | None, *, per_call_thread_state: bool = False) -> Path:
    """Compile ``fmi2_status_shim.c`` into the shared library ``out_path``.

    ``libpython`` is compiled in as the fallback library dlopen()ed when the
    host process has no Python C API (``None``: no fallback, only the
    ``AMBEX_LIBPYTHON`` environment variable is consulted at run time).
    ``per_call_thread_state`` builds pythonfmu's own behaviour (a new Python
    thread state for every call from a non-Python thread), for benchmarks only.
    The shim is linked ``-z nodelete``: a host's dlclose() never unloads it.
    Raises ``RuntimeError`` (``ambex.toolchain.CompileError``) with the compiler output on failure.
    """
    defines: dict[str, str | None] = {}
    if libpython:
        defines["AMBEX_LIBPYTHON_DEFAULT"] = c_string_literal(libpython)
    if per_call_thread_state:
        defines["AMBEX_SHIM_PER_CALL_THREAD_STATE"] = None
    try:
        return compile_c([SHIM_SOURCE], out_path, include_dirs=[fmi2_headers()], defines=defines,
                         flags=["-O2", "-fvisibility=default"], link=["-Wl,-z,nodelete", "-ldl", "-lpthread"])
    except CompileError as exc:
        raise CompileError(f"compile_shim: compiling the FMI status shim failed: {exc}") from None


def model_identifier_of(fmu_path: Path) -> str:
    """The co-simulation model identifier in the modelDescription of `fmu_path`."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return root.find("CoSimulation").get("modelIdentifier")


def install_shim_into_fmu(fmu_path: Path, model_identifier: str | None = None, libpython: str | None = None) -> Path:
    """Rewrite ``fmu_path`` in place so the shim fronts pythonfmu's library.

    ``binaries/linux64/<id>.so`` is renamed to ``<id>_pythonfmu.so`` and a
    freshly compiled shim becomes ``<id>.so``.  All other entries (including
    the win64 dll) are copied unchanged, in their original order.
    ``model_identifier`` defaults to the one in the modelDescription, ``libpython`` to
    :func:`default_libpython`.
    """
    fmu_path = Path(fmu_path)
    model_identifier = model_identifier or model_identifier_of(fmu_path)
    lib_name = f"{LINUX_BINARY_DIR}/{model_identifier}.so"
    inner_name = f"{LINUX_BINARY_DIR}/{model_identifier}_pythonfmu.so"
    if libpython is None:
        libpython = default_libpython()

    with zipfile.ZipFile(fmu_path) as zin:
        names = zin.namelist()
    if lib_name not in names:
        raise RuntimeError(f"install_shim_into_fmu: {fmu_path} has no {lib_name}")
    if inner_name in names:
        raise RuntimeError(f"install_shim_into_fmu: {fmu_path} already contains {inner_name} (shim installed twice?)")

    with tempfile.TemporaryDirectory(prefix="ambex_shim_") as tmp:
        shim = compile_shim(Path(tmp) / f"{model_identifier}.so", libpython).read_bytes()

        def front(info, data):
            if info.filename != lib_name:
                return [(info, data)]
            return [(entry_like(info, inner_name), data), (entry_like(info, lib_name, mode=0o755), shim)]

        rewrite_zip(fmu_path, front)
    return fmu_path


def drop_unshimmed_binaries(fmu_path: Path) -> Path:
    """Remove pythonfmu's win64 library: without the shim it reports every error as fmi2OK."""
    return rewrite_zip(fmu_path, lambda info, data: [] if info.filename.startswith("binaries/win64/")
                       else [(info, data)])


def release_pythonfmu_libraries() -> int:
    """Clear the interpreter state of every pythonfmu library loaded in this process; returns how many.

    pythonfmu 0.7.0 frees that state twice at process exit (a C++ static destructor, then its library
    destructor on the destroyed object), which corrupts the heap. Clearing it before exit makes both
    no-ops. ambex's status shim does this itself at process exit; this covers FMUs that pythonfmu built
    without it. Call it only at exit: an instance of such an FMU that is still alive loses its Python.
    """
    import ctypes
    import os

    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return 0
    paths = {line.split(None, 5)[5] for line in maps.splitlines()
             if len(line.split(None, 5)) == 6 and "/binaries/linux64/" in line and line.rstrip().endswith(".so")}
    released = 0
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
            release = lib.finalizePythonInterpreter
        except (OSError, AttributeError):
            continue
        release()
        released += 1
    return released
