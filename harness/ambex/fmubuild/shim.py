"""Build the FMI 2.0 status shim and install it into a pythonfmu FMU.

pythonfmu 0.7.0 maps every Python exception to ``fmi2Fatal`` ("unknown
error") and drops all log messages when the importer instantiates with
``loggingOn=False``.  ``fmi2_status_shim.c`` (next to this file) wraps the
pythonfmu library: see the comment at the top of that file for the status
convention.

Typical use after ``FmuBuilder.build_FMU``::

    install_shim_into_fmu(fmu_path, model_identifier)
"""
from __future__ import annotations

import shutil
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from ..toolchain import CompileError, c_string_literal, compile_c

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


def install_shim_into_fmu(
    fmu_path: Path,
    model_identifier: str,
    libpython: str | None = None,
) -> Path:
    """Rewrite ``fmu_path`` in place so the shim fronts pythonfmu's library.

    ``binaries/linux64/<id>.so`` is renamed to ``<id>_pythonfmu.so`` and a
    freshly compiled shim becomes ``<id>.so``.  All other entries (including
    the win64 dll) are copied unchanged, in their original order.
    ``libpython`` defaults to :func:`default_libpython`.
    """
    fmu_path = Path(fmu_path)
    lib_name = f"{LINUX_BINARY_DIR}/{model_identifier}.so"
    inner_name = f"{LINUX_BINARY_DIR}/{model_identifier}_pythonfmu.so"
    if libpython is None:
        libpython = default_libpython()

    with zipfile.ZipFile(fmu_path) as zin:
        names = zin.namelist()
        if lib_name not in names:
            raise RuntimeError(f"install_shim_into_fmu: {fmu_path} has no {lib_name}")
        if inner_name in names:
            raise RuntimeError(
                f"install_shim_into_fmu: {fmu_path} already contains {inner_name} "
                "(shim installed twice?)"
            )

    with tempfile.TemporaryDirectory(prefix="ambex_shim_") as tmp:
        tmp_dir = Path(tmp)
        shim = compile_shim(tmp_dir / f"{model_identifier}.so", libpython)
        new_fmu = tmp_dir / "new.fmu"
        with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(new_fmu, "w") as zout:
            for info in zin.infolist():
                data = zin.read(info.filename)
                if info.filename != lib_name:
                    zout.writestr(info, data)
                    continue
                inner_info = zipfile.ZipInfo(inner_name, date_time=info.date_time)
                inner_info.compress_type = info.compress_type
                inner_info.external_attr = info.external_attr
                zout.writestr(inner_info, data)
                shim_info = zipfile.ZipInfo(lib_name, date_time=info.date_time)
                shim_info.compress_type = info.compress_type
                shim_info.external_attr = (0o100755 << 16)
                zout.writestr(shim_info, shim.read_bytes())
        shutil.move(str(new_fmu), str(fmu_path))
    return fmu_path
