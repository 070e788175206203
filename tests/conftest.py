"""Shared fixtures: the ambex FMUs built once per session, and fmpy instances with a recording logger.

Kept generic so that any test (foundation, master, SSP) can reuse it:

- ``fmu_dir``   session-scoped folder holding every FMU of ``ambex.bearing.build.FMUS`` (BearingPedestal, AmbActuator,
                BiasCurrent, Bearing, Pedestal), built with ``ambex.bearing.build.build_fmu`` (the FMUs only, not the SSP);
                a module that sets ``FMU_BUILDS = ("python", "native")`` gets its tests run against both builds
                (``fmu_build`` says which; the native one from ``build_native_fmu``), others the Python build only;
- ``python_fmu_dir``, ``native_fmu_dir``  the two builds' folders, for tests that compare them;
- ``fmu_paths`` the same as ``{model identifier: path}``;
- ``open_fmu``  a factory ``open_fmu(path, start_values=None, initialize=True, instance_name=None)`` returning
                an :class:`FmuInstance` (a fresh extraction, instantiated through ``fmpy.fmi2.FMU2Slave``
                with a :class:`LogRecorder`); every instance it made is freed at the end of the test.

pythonfmu FMUs loaded into one process share the interpreter (and ``sys.modules``); each extraction is a
new folder and a new shared library, so instances do not share FMI state.
"""
from __future__ import annotations

import itertools
import math
from ctypes import byref, c_void_p
from pathlib import Path
from typing import Iterable

import pytest

import fmpy  # noqa: E402
from fmpy import read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402,F401  (re-exported for tests)
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)


# --------------------------------------------------------------------------------------------- building
def pytest_generate_tests(metafunc):
    builds = getattr(metafunc.module, "FMU_BUILDS", None)
    if builds and "fmu_build" in metafunc.fixturenames:
        metafunc.parametrize("fmu_build", builds, scope="module")


# Module scope, not session: a session-scoped fmu_dir would keep the build of the last parametrized module
# (native) for the modules after it that do not ask for both.
@pytest.fixture(scope="module")
def fmu_build() -> str:
    """The build under test where a module does not ask for both: the Python one."""
    return "python"


@pytest.fixture(scope="session")
def python_fmu_dir(tmp_path_factory) -> Path:
    """A folder with the ambex FMUs (Python build), built once per test session with ``build_fmu``."""
    from ambex.bearing.build import FMUS, build_fmu

    out = tmp_path_factory.mktemp("ambex_fmus")
    for source in FMUS:
        path = build_fmu(source, out)
        assert path == out / f"{source.model_identifier}.fmu", path
    return out


@pytest.fixture(scope="session")
def native_fmu_dir(tmp_path_factory) -> Path:
    """A folder with the native (C) ambex FMUs, built once per test session with ``build_native_fmu``."""
    from ambex.bearing.build import NATIVE_FMUS, build_native_fmu

    out = tmp_path_factory.mktemp("ambex_native_fmus")
    for source in NATIVE_FMUS:
        path = build_native_fmu(source, out)
        assert path == out / f"{source.model_identifier}.fmu", path
    return out


@pytest.fixture(scope="module")
def fmu_dir(request, fmu_build) -> Path:
    """The folder of the build under test (see the module docstring)."""
    return request.getfixturevalue(f"{fmu_build}_fmu_dir")


@pytest.fixture(scope="module")
def fmu_paths(fmu_dir) -> dict[str, Path]:
    from ambex.bearing.build import FMUS

    return {s.model_identifier: fmu_dir / f"{s.model_identifier}.fmu" for s in FMUS}


# --------------------------------------------------------------------------------------------- logging
class LogRecorder:
    """fmi2 callbacks whose logger records (instance, status, category, message) of one FMU instance.

    fmpy's native logger proxy (``fmpy.logging.addLoggerProxy``) formats the variadic FMI message before the
    Python callback sees it, as a C importer would; but it keeps the Python logger in ONE process-wide slot,
    overwritten by every call. So all recorders share the single ctypes callback below, and each gets a
    distinct ``componentEnvironment`` that the FMU hands back with every message: messages are routed to the
    recorder of the instance that logged them even with several instances alive.
    """

    _registry: dict[int, "LogRecorder"] = {}
    _ids = itertools.count(1)
    _callback = None  # the one ctypes logger, created on first use (and kept alive)

    def __init__(self):
        cls = type(self)
        if cls._callback is None:
            cls._callback = fmi2CallbackLoggerTYPE(cls._dispatch)
        self.messages: list[tuple[str, int, str | None, str]] = []
        self.env_id = next(cls._ids)
        cls._registry[self.env_id] = self
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = cls._callback
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.callbacks.componentEnvironment = c_void_p(self.env_id)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self.callbacks))

    @classmethod
    def _dispatch(cls, env, instance_name, status, category, message):
        recorder = cls._registry.get(int(env or 0))
        record = (instance_name.decode() if instance_name else "", int(status),
                  category.decode() if category else None, message.decode(errors="replace") if message else "")
        if recorder is not None:
            recorder.messages.append(record)
        else:  # a message for no known recorder: keep it where a test can see it
            cls.unrouted.append(record)

    unrouted: list = []

    def texts(self, status: int | None = None, min_status: int | None = None) -> list[str]:
        return [m for _, s, _, m in self.messages
                if (status is None or s == status) and (min_status is None or s >= min_status)]

    def errors(self) -> list[str]:
        return self.texts(status=FMI2_ERROR)

    def clear(self) -> None:
        self.messages.clear()

    def release(self) -> None:
        """Stop routing to this recorder (after its instance was freed)."""
        type(self)._registry.pop(self.env_id, None)


# --------------------------------------------------------------------------------------------- instances
class FmuInstance:
    """One FMU instance driven through ``fmpy.fmi2.FMU2Slave``, addressed by variable name."""

    def __init__(self, path: Path, unzip_dir: Path | None = None, instance_name: str = "instance",
                 logging_on: bool = False):
        from ambex.engine.fmi import unpacked

        self.path = Path(path)
        self.md = read_model_description(str(path))
        # One unpacked copy per FMU for the whole session, as the master does: every new copy of a
        # pythonfmu library stays loaded (and starts a thread) until the process exits.
        unzip_dir = unpacked(self.path)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.vr = {name: v.valueReference for name, v in self.variables.items()}
        self.log = LogRecorder()
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(callbacks=self.log.callbacks, loggingOn=logging_on)
        self.time = 0.0
        self._open = True

    # names of the variables of one causality, in modelDescription order
    def names(self, causality: str, type_: str | None = None) -> list[str]:
        return [v.name for v in self.md.modelVariables
                if v.causality == causality and (type_ is None or v.type == type_)]

    def setup(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        self.time = start_time

    def enter_init(self) -> None:
        self.fmu.enterInitializationMode()

    def exit_init(self) -> None:
        self.fmu.exitInitializationMode()

    def initialize(self, start_values: dict | None = None, start_time: float = 0.0) -> "FmuInstance":
        self.setup(start_time)
        self.enter_init()
        if start_values:
            self.set(**start_values)
        self.exit_init()
        return self

    def set(self, **values) -> None:
        for name, value in values.items():
            t = self.variables[name].type
            vr = [self.vr[name]]
            if t == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif t == "Integer":
                self.fmu.setInteger(vr, [int(value)])
            elif t == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def get(self, name: str):
        t = self.variables[name].type
        vr = [self.vr[name]]
        if t == "Real":
            return self.fmu.getReal(vr)[0]
        if t == "Integer":
            return self.fmu.getInteger(vr)[0]
        if t == "Boolean":
            return bool(self.fmu.getBoolean(vr)[0])
        return self.fmu.getString(vr)[0]

    def get_reals(self, names: Iterable[str]) -> list[float]:
        names = list(names)
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, h: float) -> None:
        self.fmu.doStep(self.time, h)
        self.time += h

    def close(self) -> None:
        if self._open:
            self._open = False
            try:
                self.fmu.terminate()
            except Exception:  # an instance left in an error state may refuse terminate
                pass
            self.fmu.freeInstance()
            self.log.release()


@pytest.fixture
def open_fmu(tmp_path):
    """Factory for :class:`FmuInstance` objects that are freed after the test."""
    made: list[FmuInstance] = []
    counter = itertools.count()

    def factory(path: Path, start_values: dict | None = None, initialize: bool = True,
                instance_name: str | None = None, logging_on: bool = False) -> FmuInstance:
        k = next(counter)
        name = instance_name or f"{Path(path).stem}{k}"
        inst = FmuInstance(path, None, name, logging_on)
        made.append(inst)
        if initialize:
            inst.initialize(start_values)
        return inst

    yield factory
    for inst in reversed(made):
        inst.close()


def all_finite(values) -> bool:
    return all(math.isfinite(v) for v in values)
