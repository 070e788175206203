"""One FMI 2.0 co-simulation FMU instance driven through fmpy, with fast preallocated calls.

Knows nothing about bearings. Every failing call raises ComponentError naming the component, the FMI
function, the simulation time and the FMU's own log messages.
"""
from __future__ import annotations

import atexit
import ctypes
import hashlib
import tempfile
import threading
import weakref
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy import extract
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from ..fmubuild.shim import release_pythonfmu_libraries
from .interface import FmuInterface, Variable, parse_bool, read_interface
from .signals import signals_held

STATUS = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}


class ComponentError(RuntimeError):
    """An FMU call returned fmi2Discard, fmi2Error or fmi2Fatal (or could not be made)."""

    def __init__(self, component: str, function: str, time: float | None, status: int | None,
                 messages: list[str], variable: str | None = None):
        self.component = component
        self.function = function
        self.time = time
        self.status = status
        self.messages = list(messages)
        self.variable = variable
        where = f" at t = {time:.9g} s" if time is not None else ""
        what = f" returned {STATUS.get(status, status)}" if status is not None else " failed"
        var = f" (variable {variable})" if variable else ""
        reason = "; ".join(m.strip() for m in self.messages) or "the FMU logged no reason"
        super().__init__(f"{component}: {function}{what}{where}{var}: {reason}")


_LIVE: "weakref.WeakSet[FmuComponent]" = weakref.WeakSet()
INT32 = (-2**31, 2**31 - 1)  # an FMI 2.0 Integer is a C int; ctypes would wrap larger values silently

# The callback structs handed to FMUs are kept for the life of the process (pythonfmu's library is never
# unloaded and may still hold one after its instance was freed). They share one logger, which finds the
# component by its componentEnvironment through a weak reference: a kept struct keeps no component alive.
_KEPT_CALLBACKS: list = []
_BY_ENVIRONMENT: "weakref.WeakValueDictionary[int, FmuComponent]" = weakref.WeakValueDictionary()
_NEXT_ENVIRONMENT = iter(range(1, 2**62))


def _route_log(env, instance_name, status, category, message):
    comp = _BY_ENVIRONMENT.get(env or 0)
    if comp is not None:
        comp._log(env, instance_name, status, category, message)


_LOGGER = fmi2CallbackLoggerTYPE(_route_log)

# Instances of pythonfmu FMUs that were reset (fmi2Reset) instead of freed, by (folder, GUID, instance name).
# pythonfmu 0.7.0 runs the model script anew at every fmi2Instantiate and never releases what that made
# (about 20 kB per instance); fmi2Reset makes a fresh model object from the class it has. So a run after
# the first takes its instances from here: memory stays flat over any number of runs in one process.
_RESET_POOL: dict[tuple, list] = {}
_POOL_LIMIT = 64  # instances kept in all; beyond that they are freed
_POOL_LOCK = threading.Lock()
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(fmpy.free)
_UNPACKED: dict[str, Path] = {}
_UNPACK_ROOT: tempfile.TemporaryDirectory | None = None
_UNPACK_LOCK = threading.Lock()


def unpacked(fmu_path: Path) -> Path:
    """The folder this process unpacked `fmu_path` into, unpacking it on first use.

    One folder per FMU content for the whole process, kept until it exits: every instance of the same FMU
    then uses the same shared library. (pythonfmu's library stays loaded once loaded; unpacking anew for
    each run piled up copies of it, and overwriting a loaded one crashes the host.)
    """
    global _UNPACK_ROOT
    digest = hashlib.sha256(Path(fmu_path).read_bytes()).hexdigest()
    with _UNPACK_LOCK:
        folder = _UNPACKED.get(digest)
        if folder is None:
            if _UNPACK_ROOT is None:
                _UNPACK_ROOT = tempfile.TemporaryDirectory(prefix="ambex_fmus_")
            folder = Path(_UNPACK_ROOT.name) / f"{Path(fmu_path).stem}-{digest[:16]}"
            extract(str(fmu_path), unzipdir=str(folder))
            _UNPACKED[digest] = folder
        return folder


@atexit.register
def _free_live_instances() -> None:
    # An instance still alive when the interpreter shuts down makes pythonfmu's library tear Python
    # down under its feet (heap corruption at exit); free them while Python still runs.
    for comp in list(_LIVE):
        comp.terminate_and_free()
    with _POOL_LOCK:
        pooled = [inst for entries in _RESET_POOL.values() for inst, _ in entries]
        _RESET_POOL.clear()
    for inst in pooled:
        try:
            inst.freeInstance()
        except Exception:
            pass
    release_pythonfmu_libraries()
    if _UNPACK_ROOT is not None:
        try:
            _UNPACK_ROOT.cleanup()
        except OSError:
            pass


def _pool_size() -> int:
    with _POOL_LOCK:
        return sum(len(v) for v in _RESET_POOL.values())


class FmuComponent:
    """A loaded FMU: its interface (modelDescription) and an fmpy instance."""

    def __init__(self, name: str, fmu_path: Path, interface: FmuInterface | None = None):
        self.name = name
        self.fmu_path = Path(fmu_path)
        if interface is None:
            try:
                interface = read_interface(self.fmu_path)
            except ValueError as exc:
                raise ComponentError(name, "load", None, None, [str(exc)]) from None
        self.interface = interface
        self.guid = interface.guid
        self.model_name = interface.model_name
        self.variables: dict[str, Variable] = interface.variables
        self.unzip_dir: Path | None = None  # set when instantiated
        self.messages: deque[str] = deque(maxlen=20)
        self.warnings: list[str] = []
        self._instance: FMU2Slave | None = None
        self._callbacks = None

    # ------------------------------------------------------------------ description (see self.interface)
    def variable(self, name: str) -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.name} ({self.fmu_path.name}) has no variable {name!r}") from None

    # ------------------------------------------------------------------ instance
    def _log(self, env, instance_name, status, category, message):
        # ctypes cannot read the variadic arguments, so the message arrives as the format string: the
        # ambex status shim sends the text with each '%' doubled and no arguments.
        text = message.decode("utf-8", "replace").replace("%%", "%") if message else ""
        self.messages.append(text)
        if status == 1:
            self.warnings.append(text)

    def instantiate(self) -> None:
        try:
            self.unzip_dir = unpacked(self.fmu_path)
        except Exception as exc:  # not a zip, unreadable, ...
            raise ComponentError(self.name, "unpack", None, None, [f"cannot unpack {self.fmu_path}: {exc}"]) from None
        self._pool_key = ((str(self.unzip_dir), self.guid, self.name)
                          if self.interface.generation_tool.startswith("PythonFMU") else None)
        with _POOL_LOCK:
            pooled = _RESET_POOL.get(self._pool_key) if self._pool_key else None
            inst, env = pooled.pop() if pooled else (None, None)
        if inst is None:
            cb = fmi2CallbackFunctions()
            cb.logger = _LOGGER
            cb.allocateMemory = _ALLOCATE
            cb.freeMemory = _FREE
            # Not fmpy's addLoggerProxy: it keeps one logger per process, which would send every instance's
            # messages to the last one created.
            env = next(_NEXT_ENVIRONMENT)
            cb.componentEnvironment = ctypes.c_void_p(env)
            _BY_ENVIRONMENT[env] = self
            self._callbacks = cb
            _KEPT_CALLBACKS.append(cb)
            inst = FMU2Slave(guid=self.guid, unzipDirectory=str(self.unzip_dir),
                             modelIdentifier=self.interface.model_identifier, instanceName=self.name)
            try:
                with signals_held():
                    inst.instantiate(callbacks=cb, loggingOn=False)
            except Exception as exc:
                raise ComponentError(self.name, "fmi2Instantiate", None, None, [*self.messages, str(exc)]) from None
        _BY_ENVIRONMENT[env] = self
        self._env = env
        self._instance = inst
        _LIVE.add(self)
        dll = inst.dll
        self._c = inst.component
        self._do_step = dll.fmi2DoStep
        self._get_real = dll.fmi2GetReal
        self._set_real = dll.fmi2SetReal
        self._get_integer = dll.fmi2GetInteger
        self._set_integer = dll.fmi2SetInteger
        self._get_boolean = dll.fmi2GetBoolean
        self._set_boolean = dll.fmi2SetBoolean

    def check(self, status: int, function: str, time: float | None, variable: str | None = None) -> None:
        if status > 1:
            raise ComponentError(self.name, function, time, status, list(self.messages)[-5:], variable)

    def call(self, function: str, time: float | None, *args) -> None:
        """Call an fmpy method, turning its exception into a ComponentError with the FMU's messages."""
        self.messages.clear()
        try:
            with signals_held():
                getattr(self._instance, function)(*args)
        except Exception as exc:
            status = getattr(exc, "status", None)
            raise ComponentError(self.name, "fmi2" + function[0].upper() + function[1:], time, status,
                                 list(self.messages) or [str(exc)]) from None

    def set_start_values(self, values: dict) -> None:
        """Set parameters/inputs by name, typed by the modelDescription; errors name the variable."""
        with signals_held():
            self._set_start_values(values)

    def _set_start_values(self, values: dict) -> None:
        for name, value in values.items():
            var = self.variable(name)
            self.messages.clear()
            try:
                if var.type == "Real":
                    self._instance.setReal([var.value_reference], [float(value)])
                elif var.type in ("Integer", "Enumeration"):
                    if isinstance(value, float) and not value.is_integer() or not INT32[0] <= int(value) <= INT32[1]:
                        raise ValueError(f"{name} = {value!r} is not a 32-bit integer (an FMI 2.0 Integer)")
                    self._instance.setInteger([var.value_reference], [int(value)])
                elif var.type == "Boolean":
                    self._instance.setBoolean([var.value_reference], [parse_bool(value, name)])
                elif var.type == "String":
                    self._instance.setString([var.value_reference], [str(value)])
            except (ValueError, TypeError, OverflowError) as exc:
                raise ComponentError(self.name, f"fmi2Set{var.type}", None, None, [str(exc)], name) from None
            except Exception as exc:
                raise ComponentError(self.name, f"fmi2Set{var.type}", None, getattr(exc, "status", None),
                                     list(self.messages) or [str(exc)], name) from None

    def reader(self, names: list[str]) -> "Buffer":
        return Buffer(self, names)

    def get_values(self, names: list[str], time: float | None = None) -> list:
        buf = Buffer(self, names)
        buf.read(time)
        return buf.values()

    def terminate_and_free(self) -> None:
        with signals_held():
            self._terminate_and_free()

    def _terminate_and_free(self) -> None:
        if self._instance is None:
            return
        try:
            self._instance.terminate()
        except Exception:
            pass  # an FMU in error state may refuse; freeing it is what matters
        if self._pool_key is not None and _pool_size() < _POOL_LIMIT:
            try:
                self._instance.reset()
            except Exception:
                pass
            else:
                with _POOL_LOCK:
                    _RESET_POOL.setdefault(self._pool_key, []).append((self._instance, self._env))
                self._instance = None
                return
        try:
            self._instance.freeInstance()
        except Exception:
            pass
        self._instance = None

    def native_entry_points(self) -> "NativeEntryPoints":
        """The instance handle and the addresses of its fmi2DoStep/GetReal/SetReal, for a C loop that calls
        them directly (engine.native); valid until the instance is freed."""
        if self._instance is None:
            raise RuntimeError(f"{self.name}: not instantiated")
        return NativeEntryPoints(self._c, _address(self._do_step), _address(self._get_real), _address(self._set_real))

    def do_step(self, t: float, h: float) -> None:
        self.messages.clear()
        status = self._do_step(self._c, t, h, 1)
        if status > 1:
            self.check(status, "fmi2DoStep", t)


@dataclass(frozen=True)
class NativeEntryPoints:
    component: int  # fmi2Component
    do_step: int
    get_real: int
    set_real: int


def _address(func) -> int:
    return ctypes.cast(func, ctypes.c_void_p).value


class Buffer:
    """Preallocated value references and values for repeated reads or writes of the same variables."""

    def __init__(self, component: FmuComponent, names: list[str]):
        self.component = component
        self.names = list(names)
        self.groups = []  # (type, indices into names, vr array, value array)
        for kind, ctype in (("Real", ctypes.c_double), ("Integer", ctypes.c_int), ("Boolean", ctypes.c_int)):
            idx = [i for i, n in enumerate(self.names) if _kind(component.variable(n).type) == kind]
            if idx:
                vrs = (ctypes.c_uint * len(idx))(*[component.variable(self.names[i]).value_reference for i in idx])
                vals = (ctype * len(idx))()
                self.groups.append((kind, idx, vrs, vals))
        unsupported = [n for n in self.names if _kind(component.variable(n).type) not in ("Real", "Integer", "Boolean")]
        if unsupported:
            raise ComponentError(component.name, "connect", None, None,
                                 [f"variables of type String cannot be exchanged: {', '.join(unsupported)}"])
        # Fast path: everything is Real.
        self.real_only = len(self.groups) == 1 and self.groups[0][0] == "Real"
        if self.real_only:
            _, _, self.vrs, self.vals = self.groups[0]
            self.n = len(self.names)
        self._getters = {"Real": component._get_real, "Integer": component._get_integer,
                         "Boolean": component._get_boolean}
        self._setters = {"Real": component._set_real, "Integer": component._set_integer,
                         "Boolean": component._set_boolean}

    def read(self, time: float | None) -> None:
        c = self.component
        for kind, idx, vrs, vals in self.groups:
            status = self._getters[kind](c._c, vrs, len(idx), vals)
            if status > 1:
                c.check(status, f"fmi2Get{kind}", time)

    def write(self, time: float | None) -> None:
        c = self.component
        c.messages.clear()
        for kind, idx, vrs, vals in self.groups:
            status = self._setters[kind](c._c, vrs, len(idx), vals)
            if status > 1:
                names = [self.names[i] for i in idx]
                c.check(status, f"fmi2Set{kind}", time, ", ".join(names))

    def values(self) -> list:
        out = [None] * len(self.names)
        for kind, idx, vrs, vals in self.groups:
            for j, i in enumerate(idx):
                out[i] = vals[j] if kind != "Boolean" else bool(vals[j])
        return out

    def real_view(self):
        """A numpy view (no copy) of the values of a Real-only buffer, in `names` order."""
        import numpy as np
        if not self.real_only:
            raise TypeError(f"{self.component.name}: buffer of {', '.join(self.names)} is not Real-only")
        return np.ctypeslib.as_array(self.vals)

    def address(self, name: str) -> int:
        """Memory address of `name`'s value slot (a double for Real, an int otherwise)."""
        vals, i = self.slot(name)
        return ctypes.addressof(vals) + i * ctypes.sizeof(vals._type_)

    def native_block(self) -> tuple[int, int, int]:
        """(count, address of the value references, address of the values) of a Real-only buffer, for one
        fmi2GetReal/fmi2SetReal call made from C."""
        if not self.real_only:
            raise TypeError(f"{self.component.name}: buffer of {', '.join(self.names)} is not Real-only")
        return self.n, ctypes.addressof(self.vrs), ctypes.addressof(self.vals)

    def slot(self, name: str):
        """(value array, index) holding `name`, for wiring one buffer's slot to another's."""
        i = self.names.index(name)
        for kind, idx, vrs, vals in self.groups:
            if i in idx:
                return vals, idx.index(i)
        raise KeyError(name)


def _kind(fmi_type: str) -> str:
    return "Integer" if fmi_type == "Enumeration" else fmi_type
