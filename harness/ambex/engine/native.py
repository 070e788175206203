"""The master's inner loop in C (native/executor.c): the same algorithm, without Python between FMI calls.

An algorithm marked `traceable` is run once against a recording stand-in of the Execution; the calls it
makes (doStep, getReal, routing + setReal, in order) become an Op array that `ambex_run` repeats. So the
Python `step` stays the only definition of the algorithm, and both paths produce the same numbers
(tests/test_native.py checks bit for bit). The executor is compiled with the system C compiler on first
use into the ambex cache; without a compiler the master simply stays in Python.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..toolchain import compile_c
from .execution import Execution

OP_DO_STEP, OP_GET_REAL, OP_SET_REAL, OP_COPY, OP_MEAN = range(5)
SOURCE = Path(__file__).with_name("native") / "executor.c"


class Op(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("n", ctypes.c_int), ("fn", ctypes.c_void_p), ("component", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("values", ctypes.c_void_p), ("src", ctypes.c_void_p),
                ("dst", ctypes.c_void_p), ("src2", ctypes.c_void_p), ("t_offset", ctypes.c_double),
                ("step", ctypes.c_double)]


_LIB = None
_LIB_ERROR: str | None = None


def _cache_dir() -> Path:
    explicit = os.environ.get("AMBEX_CACHE_DIR")
    base = Path(explicit) if explicit else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ambex"
    return base / "native"


def library():
    """The compiled executor, or None (with the reason in `library_error()`)."""
    global _LIB, _LIB_ERROR
    if _LIB is not None or _LIB_ERROR is not None:
        return _LIB
    if os.environ.get("AMBEX_NO_NATIVE", "").strip() not in ("", "0"):
        _LIB_ERROR = "disabled by AMBEX_NO_NATIVE"
        return None
    try:
        code = SOURCE.read_bytes()
        digest = hashlib.sha256(code).hexdigest()[:16]
        target = _cache_dir() / f"ambex_executor-{digest}.so"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
                out = compile_c([SOURCE], Path(tmp) / target.name)
                os.replace(out, target)  # atomic: concurrent first uses do not see a half-written file
        lib = ctypes.CDLL(str(target))
        lib.ambex_run.restype = ctypes.c_int
        lib.ambex_run.argtypes = [ctypes.POINTER(Op), ctypes.c_int, ctypes.c_long, ctypes.c_long, ctypes.c_double,
                                  ctypes.c_double, ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, ctypes.c_int,
                                  ctypes.c_void_p, ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_int)]
        _LIB = lib
    except (OSError, RuntimeError) as exc:
        _LIB_ERROR = str(exc)
        warnings.warn(f"ambex: the native executor is not available ({exc}); the master runs in Python")
    return _LIB


def library_error() -> str | None:
    return _LIB_ERROR


class _TracedComponent:
    def __init__(self, name: str, trace: list):
        self.name = name
        self._trace = trace

    def do_step(self, t: float, h: float) -> None:
        self._trace.append(("step", self.name, t, h))


class _Tracer:
    """Stands in for an Execution while an algorithm's step runs, recording what it calls."""

    def __init__(self, ex: Execution):
        self._ex = ex
        self.execution = ex
        self.trace: list[tuple] = []
        self.n_scratch = 0
        self.components = {n: _TracedComponent(n, self.trace) for n in ex.names}

    def __getattr__(self, name):  # orders, sources, feedthrough, routes, ... as the Execution has them
        return getattr(self._ex, name)

    def set_inputs(self, name: str, t: float) -> None:
        self.trace.append(("set", name, t))

    def read_outputs(self, name: str, t: float) -> None:
        self.trace.append(("get", name, t))

    def refresh(self, t: float, read: bool = True) -> None:
        Execution.refresh(self, t, read)

    def take(self, routes) -> list[int]:
        """Scratch slots that will hold the sources' values at this point of the step."""
        slots = list(range(self.n_scratch, self.n_scratch + len(routes)))
        self.n_scratch += len(routes)
        self.trace.append(("take", routes, slots))
        return slots

    def set_inputs_held(self, name, routes, start, mean, t) -> None:
        self.trace.append(("held", name, routes, start, mean, t))


def _address(func) -> int:
    return ctypes.cast(func, ctypes.c_void_p).value


class NativeLoop:
    """One traced communication step of `algorithm` on `ex`, ready to be repeated by ambex_run."""

    def __init__(self, ex: Execution, algorithm, h: float, record_slots: list[tuple[object, int]]):
        tracer = _Tracer(ex)
        algorithm.step(tracer, 0.0, h)
        self.scratch = (ctypes.c_double * max(1, tracer.n_scratch))()
        ops = []
        # Per op: component, FMI function, variables, time of the call after the communication point.
        self.meaning: list[tuple[str, str, str | None, float]] = []
        for entry in tracer.trace:
            kind = entry[0]
            if kind == "take":
                for r, slot in zip(entry[1], entry[2]):
                    ops.append(Op(OP_COPY, 0, None, None, None, None, _slot(r.src_vals, r.src_index),
                                  _slot(self.scratch, slot), None, 0.0, 0.0))
                    self.meaning.append(("", "hold", None, 0.0))
                continue
            name = entry[1]
            comp = ex.components[name]
            if kind == "held":
                _, _, routes, slots, mean, t_call = entry
                for r, slot in zip(routes, slots):
                    src, dst = _slot(r.src_vals, r.src_index), _slot(r.dst_vals, r.dst_index)
                    if mean:
                        ops.append(Op(OP_MEAN, 0, None, None, None, None, _slot(self.scratch, slot), dst, src,
                                      0.0, 0.0))
                    else:
                        ops.append(Op(OP_COPY, 0, None, None, None, None, src, dst, None, 0.0, 0.0))
                    self.meaning.append((name, "hold", None, t_call))
                buf = ex.inputs[name]
                ops.append(Op(OP_SET_REAL, buf.n, _address(comp._set_real), comp._c, ctypes.addressof(buf.vrs),
                              ctypes.addressof(buf.vals), None, None, None, 0.0, 0.0))
                self.meaning.append((name, "fmi2SetReal", ", ".join(buf.names), t_call))
            elif kind == "step":
                ops.append(Op(OP_DO_STEP, 0, _address(comp._do_step), comp._c, None, None, None, None, None,
                              entry[2], entry[3]))
                self.meaning.append((name, "fmi2DoStep", None, entry[2]))
            elif kind == "get":
                buf = ex.outputs[name]
                if buf is None:
                    continue
                ops.append(Op(OP_GET_REAL, buf.n, _address(comp._get_real), comp._c, ctypes.addressof(buf.vrs),
                              ctypes.addressof(buf.vals), None, None, None, 0.0, 0.0))
                self.meaning.append((name, "fmi2GetReal", None, entry[2]))
            elif kind == "set":
                routes = ex.routes[name]
                if not routes:
                    continue
                for r in routes:
                    ops.append(Op(OP_COPY, 0, None, None, None, None, _slot(r.src_vals, r.src_index),
                                  _slot(r.dst_vals, r.dst_index), None, 0.0, 0.0))
                    self.meaning.append((name, "route", None, entry[2]))
                buf = ex.inputs[name]
                ops.append(Op(OP_SET_REAL, buf.n, _address(comp._set_real), comp._c, ctypes.addressof(buf.vrs),
                              ctypes.addressof(buf.vals), None, None, None, 0.0, 0.0))
                self.meaning.append((name, "fmi2SetReal", ", ".join(buf.names), entry[2]))
        self.ops = (Op * len(ops))(*ops)
        self.n_ops = len(ops)
        self.record = (ctypes.c_void_p * max(1, len(record_slots)))(*[_slot(v, i) for v, i in record_slots])
        self.n_record = len(record_slots)
        self._lib = library()

    def run(self, first_step: int, n_steps: int, t0: float, h: float, decimation: int, rows: np.ndarray):
        """Run n_steps; returns (status, steps_done, failed op meaning or None)."""
        done = ctypes.c_long(0)
        failed = ctypes.c_int(-1)
        status = self._lib.ambex_run(self.ops, self.n_ops, first_step, n_steps, t0, h, self.record, self.n_record,
                                     decimation, rows.ctypes.data, ctypes.byref(done), ctypes.byref(failed))
        meaning = self.meaning[failed.value] if status else None
        return status, done.value, meaning


def _slot(values, index: int) -> int:
    return ctypes.addressof(values) + index * ctypes.sizeof(ctypes.c_double)


def can_run(ex: Execution, algorithm) -> bool:
    """Whether this algorithm on this system can use the native loop (Real-only buffers, traceable)."""
    if not getattr(algorithm, "traceable", False) or library() is None:
        return False
    buffers = [b for b in list(ex.outputs.values()) + list(ex.inputs.values()) if b is not None]
    return all(b.real_only for b in buffers)
