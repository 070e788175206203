"""Tests for the FMI 2.0 status shim (harness/ambex/fmubuild/fmi2_status_shim.c).

Its behaviour in hosts (unloading, thread states, bad environments) is tested in
test_python_runtime_in_hosts.py.

A tiny pythonfmu FMU is built from the slave below, the shim is installed
into a copy of it, and both are driven through fmpy with a recording logger
and ``loggingOn=False``.
"""
from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from ctypes import byref
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "fmu_src"))

from ambex.fmubuild.shim import (  # noqa: E402
    compile_shim,
    default_libpython,
    install_shim_into_fmu,
)
from ambex.toolchain import compile_c  # noqa: E402

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the shim is built for linux64 only"
)

MODEL_ID = "ShimProbe"
SLAVE_MODULE = "ambex_shim_probe_slave"
PERCENT_MSG = "u is 3: 100% %s %n"
SLAVE_SOURCE = textwrap.dedent(
    '''
    import math

    from pythonfmu import Fmi2Causality, Fmi2Slave, Real
    from pythonfmu.enums import Fmi2Status


    class ShimProbe(Fmi2Slave):
        """y integrates u; rejects non-finite u (set) and u > 5 (do_step)."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self._u = 0.0
            self.y = 0.0
            self.register_variable(Real("u", causality=Fmi2Causality.input,
                                        getter=lambda: self._u, setter=self._set_u))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def _set_u(self, value):
            # The ambex convention: log the error and return (never raise into pythonfmu, whose error path
            # frees the instance's Python object: a later call may crash the host).
            if not math.isfinite(value):
                self.log("u must be finite", Fmi2Status.error)
                return
            if value == -1.0:  # the legacy convention, exercised only in a subprocess below
                self.log("u = -1 is refused by raising", Fmi2Status.error)
                raise ValueError("u = -1")
            self._u = value

        def do_step(self, current_time, step_size):
            if self._u > 5:
                self.log(f"u = {self._u} exceeds 5", Fmi2Status.error)
                return False
            if self._u == 3:
                self.log(PERCENT_MSG, Fmi2Status.warning)
            if self._u == 2:
                self.log("u is two (debug message)", Fmi2Status.ok)
            self.y += self._u * step_size
            return True
    '''
).replace("PERCENT_MSG", repr(PERCENT_MSG))

# pythonfmu's C++ side locates the model class with this pattern.
PYTHONFMU_CLASS_RE = re.compile(r"^class (\w+)\(\s*Fmi2Slave\s*\)\s*:", re.MULTILINE)

LIB = f"binaries/linux64/{MODEL_ID}.so"
INNER_LIB = f"binaries/linux64/{MODEL_ID}_pythonfmu.so"


# --------------------------------------------------------------------------
# fixtures
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """(plain_fmu, shimmed_fmu) built from SLAVE_SOURCE."""
    root = tmp_path_factory.mktemp("shim_fmu")
    src = root / "src"
    src.mkdir()
    script = src / f"{SLAVE_MODULE}.py"
    script.write_text(SLAVE_SOURCE)
    # Build in a subprocess so this test process never imports the slave
    # module from the build directory.
    build = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from pythonfmu.builder import FmuBuilder; "
            "print(FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2]))",
            str(script),
            str(root / f"{MODEL_ID}.fmu"),
        ],
        capture_output=True,
        text=True,
        cwd=src,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    plain = root / f"{MODEL_ID}.fmu"
    shimmed = root / "shimmed" / f"{MODEL_ID}.fmu"
    shimmed.parent.mkdir()
    shutil.copy2(plain, shimmed)
    install_shim_into_fmu(shimmed, MODEL_ID)
    return plain, shimmed


class Recorder:
    """fmi2 callbacks with a logger recording (status, category, message)."""

    def __init__(self):
        self.messages: list[tuple[int, str | None, str]] = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        # fmpy's native proxy formats the (variadic) FMI message before the
        # Python callback sees it, like a C importer would.
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self.callbacks))

    def _log(self, env, instance_name, status, category, message):
        self.messages.append(
            (status, category.decode() if category else None, message.decode())
        )

    def texts(self, status=None):
        return [m for s, _, m in self.messages if status is None or s == status]

    def clear(self):
        self.messages.clear()


class Slave:
    def __init__(self, fmu: Path, unzip_dir: Path, logging_on=False):
        md = read_model_description(str(fmu))
        extract(str(fmu), unzipdir=str(unzip_dir))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.rec = Recorder()
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(unzip_dir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="probe",
            fmiCallLogger=None,
        )
        self.fmu.instantiate(callbacks=self.rec.callbacks, loggingOn=logging_on)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set_u(self, u):
        self.fmu.setReal([self.vr["u"]], [u])

    def y(self):
        return self.fmu.getReal([self.vr["y"]])[0]

    def step(self, h=0.1):
        self.fmu.doStep(self.t, h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture
def shim_slave(fmus, tmp_path):
    s = Slave(fmus[1], tmp_path / "unzipped")
    yield s
    s.close()


# --------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------


def test_slave_class_matches_pythonfmu_regex(fmus):
    assert PYTHONFMU_CLASS_RE.findall(SLAVE_SOURCE) == [MODEL_ID]
    md = read_model_description(str(fmus[1]))
    assert md.coSimulation.modelIdentifier == MODEL_ID


def test_fmu_layout(fmus):
    plain, shimmed = fmus
    with zipfile.ZipFile(plain) as zp, zipfile.ZipFile(shimmed) as zs:
        plain_names = zp.namelist()
        shim_names = zs.namelist()
        assert INNER_LIB not in plain_names
        assert set(shim_names) == set(plain_names) | {INNER_LIB}
        # pythonfmu's library moved unchanged; everything else untouched
        assert zs.read(INNER_LIB) == zp.read(LIB)
        for name in plain_names:
            if name != LIB:
                assert zs.read(name) == zp.read(name), name
        assert zs.read(LIB) != zp.read(LIB)
        assert f"binaries/win64/{MODEL_ID}.dll" in shim_names
    with pytest.raises(RuntimeError, match="already contains"):
        install_shim_into_fmu(shimmed, MODEL_ID)


def test_nan_input_is_error_and_instance_survives(shim_slave):
    s = shim_slave
    with pytest.raises(FMICallException) as exc:
        s.set_u(math.nan)
    assert exc.value.status == 3  # fmi2Error, not pythonfmu's fmi2Fatal
    # reached the importer although loggingOn=False
    assert "u must be finite" in s.rec.texts(status=3)
    assert s.rec.texts(status=4) == []  # wrapper's Fatal downgraded to Error

    s.rec.clear()
    s.set_u(1.5)
    s.step(0.1)
    assert s.y() == 1.5 * 0.1
    s.step(0.1)
    assert s.y() == 1.5 * 0.1 + 1.5 * 0.1
    assert s.rec.messages == []


def test_do_step_false_with_error_is_error(shim_slave):
    s = shim_slave
    s.set_u(6.0)
    with pytest.raises(FMICallException) as exc:
        s.step(0.1)
    assert exc.value.status == 3  # pythonfmu alone returns fmi2Discard
    assert "u = 6.0 exceeds 5" in s.rec.texts(status=3)
    # still usable
    s.set_u(1.0)
    s.step(0.5)
    assert s.y() == 0.5


def test_percent_in_message_arrives_intact(shim_slave):
    s = shim_slave
    s.set_u(3.0)
    s.step(0.25)  # warning -> doStep returns fmi2Warning, fmpy does not raise
    assert s.rec.messages == [(1, "logStatusWarning", PERCENT_MSG)]
    assert s.y() == 0.75


def test_debug_messages_follow_importer_logging_flag(shim_slave):
    s = shim_slave
    s.set_u(2.0)
    s.step(0.1)
    assert s.rec.messages == []  # fmi2OK message suppressed: loggingOn=False
    s.fmu.setDebugLogging(True, [])
    s.step(0.1)
    assert s.rec.texts(status=0) == ["u is two (debug message)"]
    s.rec.clear()
    s.fmu.setDebugLogging(True, ["logStatusError"])  # category filter
    s.step(0.1)
    assert s.rec.messages == []
    s.fmu.setDebugLogging(False, [])
    s.step(0.1)
    assert s.rec.messages == []
    assert s.y() == pytest.approx(0.8)


def test_instantiate_logging_on_forwards_debug_messages(fmus, tmp_path):
    s = Slave(fmus[1], tmp_path / "u", logging_on=True)
    try:
        s.set_u(2.0)
        s.step(0.1)
        assert "u is two (debug message)" in s.rec.texts(status=0)
    finally:
        s.close()


def _raw_instantiate(lib_path: Path, rec: Recorder):
    lib = ctypes.CDLL(str(lib_path))
    f = lib.fmi2Instantiate
    f.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                  ctypes.POINTER(fmi2CallbackFunctions), ctypes.c_int, ctypes.c_int]
    f.restype = ctypes.c_void_p
    return f(b"raw", 1, b"{guid}", b"file:///nonexistent", byref(rec.callbacks), 0, 0)


def test_missing_pythonfmu_library_fails_cleanly(fmus, tmp_path):
    extract(str(fmus[1]), unzipdir=str(tmp_path / "u"))
    lone = tmp_path / "lone" / "Lonely.so"
    lone.parent.mkdir()
    shutil.copy2(tmp_path / "u" / LIB, lone)
    rec = Recorder()
    assert _raw_instantiate(lone, rec) is None
    [(status, _, msg)] = rec.messages
    assert status == 4 and "Lonely_pythonfmu.so" in msg


def test_incomplete_pythonfmu_library_fails_cleanly(fmus, tmp_path):
    extract(str(fmus[1]), unzipdir=str(tmp_path / "u"))
    d = tmp_path / "partial"
    d.mkdir()
    shutil.copy2(tmp_path / "u" / LIB, d / "Partial.so")
    (d / "fake.c").write_text('const char *fmi2GetVersion(void) { return "2.0"; }\n')
    compile_c([d / "fake.c"], d / "Partial_pythonfmu.so")
    rec = Recorder()
    assert _raw_instantiate(d / "Partial.so", rec) is None
    [(status, _, msg)] = rec.messages
    assert status == 4 and "fmi2GetTypesPlatform is missing" in msg


RAISING_PROBE = textwrap.dedent(
    """
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference
    fmu = sys.argv[1]
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for call in ("raise_with_error", "raise_without_error"):
        f = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="probe")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        if call == "raise_with_error":
            status = f.dll.fmi2SetReal(f.component, (fmi2ValueReference * 1)(vr["u"]), 1, (fmi2Real * 1)(-1.0))
        else:
            status = f.dll.fmi2GetReal(f.component, (fmi2ValueReference * 1)(12345), 1, (fmi2Real * 1)())
        print(call, status, flush=True)
    # No terminate/free: after a Python exception pythonfmu 0.7.0's instance is not safe to touch.
    """
)


def test_raising_slave_maps_to_error_or_fatal(fmus, tmp_path):
    """A slave that raises (pythonfmu's own convention): with a model Error logged first the shim returns
    fmi2Error, without one pythonfmu's fmi2Fatal stands. Run in a subprocess, since such an instance may
    crash its host later."""
    script = tmp_path / "probe.py"
    script.write_text(RAISING_PROBE)
    proc = subprocess.run([sys.executable, str(script), str(fmus[1])], capture_output=True, text=True, timeout=120)
    lines = dict(line.split() for line in proc.stdout.splitlines() if line.startswith("raise_"))
    assert lines == {"raise_with_error": "3", "raise_without_error": "4"}, proc.stdout + proc.stderr


def test_normal_run_identical_to_plain_fmu(fmus, tmp_path):
    inputs = [0.5, 1.0, 2.5, -1.25, 4.0, 0.0, 1e-3, 5.0]
    results = []
    for i, fmu in enumerate(fmus):
        s = Slave(fmu, tmp_path / f"run{i}")
        ys = []
        for u in inputs:
            s.set_u(u)
            s.step(0.01)
            ys.append(s.y())
        s.close()
        results.append(ys)
    assert results[0] == results[1]
    assert results[1][-1] == pytest.approx(0.01 * sum(inputs))


def test_null_component_and_constants(fmus, tmp_path):
    extract(str(fmus[1]), unzipdir=str(tmp_path / "u"))
    lib = ctypes.CDLL(str(tmp_path / "u" / LIB))
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    lib.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0"
    assert lib.fmi2GetTypesPlatform() == b"default"
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert lib.fmi2DoStep(None, 0.0, 0.1, 1) == 3
    assert lib.fmi2Terminate(None) == 3
    assert lib.fmi2SetDebugLogging(None, 1, 0, None) == 3
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance(None)  # must not crash


def test_compile_error_is_reported(tmp_path, monkeypatch):
    import ambex.fmubuild.shim as sb

    bad = tmp_path / "broken.c"
    bad.write_text("this is not C;\n")
    monkeypatch.setattr(sb, "SHIM_SOURCE", bad)
    with pytest.raises(RuntimeError, match="compiling the FMI status shim failed"):
        compile_shim(tmp_path / "x.so", None)


def test_default_libpython_points_at_running_python():
    lib = default_libpython()
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        pytest.skip("interpreter without shared libpython")
    assert lib is not None and "libpython" in lib


# --------------------------------------------------------------------------
# non-Python host (plain C program, only libdl)
# --------------------------------------------------------------------------

C_HOST = r"""
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct { logger_t logger; void *(*alloc)(size_t, size_t);
                 void (*release)(void *); void (*step_finished)(void *, int);
                 void *env; } callbacks_t;

static void host_logger(void *env, const char *inst, int status,
                        const char *cat, const char *fmt, ...) {
    va_list ap;
    (void)env; (void)inst;
    printf("LOG %d %s: ", status, cat ? cat : "(null)");
    va_start(ap, fmt); vprintf(fmt, ap); va_end(ap);
    printf("\n"); fflush(stdout);
}

typedef void *(*inst_t)(const char *, int, const char *, const char *,
                        const callbacks_t *, int, int);
typedef int (*setup_t)(void *, int, double, double, int, double);
typedef int (*comp_t)(void *);
typedef int (*setreal_t)(void *, const unsigned *, size_t, const double *);
typedef int (*getreal_t)(void *, const unsigned *, size_t, double *);
typedef int (*dostep_t)(void *, double, double, int);
typedef void (*free_t)(void *);

#define SYM(T, name) T name = (T)dlsym(h, #name); \
    if (!name) { printf("MISSING %s\n", #name); return 2; }

int main(int argc, char **argv) {
    /* argv: shim.so guid resourceURI */
    void *h; void *c; unsigned vr_u = 0, vr_y = 1; double v, y;
    callbacks_t cb = { host_logger, calloc, free, NULL, NULL };
    if (argc < 4) return 2;
    h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { printf("DLOPEN %s\n", dlerror()); return 2; }
    SYM(inst_t, fmi2Instantiate)
    SYM(setup_t, fmi2SetupExperiment)
    SYM(comp_t, fmi2EnterInitializationMode)
    SYM(comp_t, fmi2ExitInitializationMode)
    SYM(setreal_t, fmi2SetReal)
    SYM(getreal_t, fmi2GetReal)
    SYM(dostep_t, fmi2DoStep)
    SYM(comp_t, fmi2Terminate)
    SYM(free_t, fmi2FreeInstance)
    c = fmi2Instantiate("host", 1, argv[2], argv[3], &cb, 0, 0);
    if (!c) { printf("INSTANTIATE NULL\n"); return 3; }
    printf("SETUP %d\n", fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0));
    printf("ENTER %d\n", fmi2EnterInitializationMode(c));
    printf("EXIT %d\n", fmi2ExitInitializationMode(c));
    v = 2.0; printf("SET %d\n", fmi2SetReal(c, &vr_u, 1, &v));
    printf("STEP %d\n", fmi2DoStep(c, 0.0, 0.5, 1));
    printf("GET %d\n", fmi2GetReal(c, &vr_y, 1, &y));
    printf("Y %.17g\n", y);
    v = NAN; printf("SETNAN %d\n", fmi2SetReal(c, &vr_u, 1, &v));
    v = 3.0; printf("SET3 %d\n", fmi2SetReal(c, &vr_u, 1, &v));
    printf("STEP3 %d\n", fmi2DoStep(c, 0.5, 0.5, 1));
    printf("TERM %d\n", fmi2Terminate(c));
    fmi2FreeInstance(c);
    printf("DONE\n");
    return 0;
}
"""


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    d = tmp_path_factory.mktemp("c_host")
    (d / "host.c").write_text(C_HOST)
    return compile_c([d / "host.c"], d / "host", shared=False, flags=["-O0"], link=["-ldl"])


def _host_env(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("AMBEX_LIBPYTHON", "PYTHONHOME", "PYTHONPATH", "LD_PRELOAD")}
    env.update(extra)
    return env


def _run_host(c_host, unzip_dir: Path, guid: str, env):
    return subprocess.run(
        [str(c_host), str(unzip_dir / LIB), guid, (unzip_dir / "resources").as_uri()],
        capture_output=True, text=True, env=env, timeout=120,
    )


def test_c_host_without_libpython_fails_cleanly(fmus, c_host, tmp_path):
    """Shim built without default libpython, AMBEX_LIBPYTHON unset: NULL + Fatal."""
    unzip = tmp_path / "u"
    extract(str(fmus[1]), unzipdir=str(unzip))
    compile_shim(unzip / LIB, None)  # no compiled-in default
    guid = read_model_description(str(fmus[1])).guid
    proc = _run_host(c_host, unzip, guid, _host_env())
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "INSTANTIATE NULL" in proc.stdout
    assert re.search(r"LOG 4 logStatusFatal: .*AMBEX_LIBPYTHON", proc.stdout), proc.stdout

    proc = _run_host(c_host, unzip, guid, _host_env(AMBEX_LIBPYTHON="/nonexistent/libpython.so"))
    assert proc.returncode == 3
    assert "/nonexistent/libpython.so" in proc.stdout


def test_c_host_with_libpython_runs_the_fmu(fmus, c_host, tmp_path):
    libpython = default_libpython()
    if libpython is None:
        pytest.skip("no shared libpython for this interpreter")
    unzip = tmp_path / "u"
    extract(str(fmus[1]), unzipdir=str(unzip))
    guid = read_model_description(str(fmus[1])).guid
    env = _host_env(
        AMBEX_LIBPYTHON=libpython,
        PYTHONHOME=sys.base_prefix,
        PYTHONPATH=os.pathsep.join(p for p in sys.path if p.endswith("site-packages")),
    )
    proc = _run_host(c_host, unzip, guid, env)
    # The shim starts Python itself and reports what it cannot do: a failure here is a failure.
    assert proc.returncode == 0 and "DONE" in proc.stdout, proc.stdout + proc.stderr
    out = proc.stdout
    assert "Y 1\n" in out, out
    assert "SETNAN 3" in out
    assert "LOG 3 logStatusError: u must be finite" in out
    assert "SET3 0" in out
    assert "STEP3 1" in out and f"LOG 1 logStatusWarning: {PERCENT_MSG}" in out
