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

from ambex_cache import cache_root

from ..toolchain import compile_c
from .execution import Execution, ExecutionProtocol

OP_DO_STEP, OP_GET_REAL, OP_SET_REAL, OP_COPY, OP_MEAN = range(5)
SOURCE = Path(__file__).with_name("native") / "executor.c"


class Op(ctypes.Structure):
    """One entry of the trace, laid out as `Op` in executor.c (checked against the compiled library at load)."""

    _fields_ = [("kind", ctypes.c_int), ("n", ctypes.c_int), ("fn", ctypes.c_void_p), ("component", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("values", ctypes.c_void_p), ("src", ctypes.c_void_p),
                ("dst", ctypes.c_void_p), ("src2", ctypes.c_void_p), ("t_offset", ctypes.c_double),
                ("step", ctypes.c_double)]


class UntracedCall(RuntimeError):
    """An algorithm used, while being traced, something the native loop cannot repeat."""


_LIB = None
_LIB_ERROR: str | None = None


def _cache_dir() -> Path:
    return cache_root() / "native"


def check_layout(lib) -> None:
    """Refuse a compiled executor whose Op differs from the ctypes `Op` in size or field offsets."""
    n = len(Op._fields_)
    got = (ctypes.c_size_t * (n + 1))()
    count = lib.ambex_op_layout(got, n + 1)
    expected = [ctypes.sizeof(Op)] + [getattr(Op, name).offset for name, _ in Op._fields_]
    if count != n + 1 or list(got) != expected:
        raise RuntimeError(f"executor.c's Op layout {list(got)[:count]} (size, then field offsets) does not match "
                           f"native.Op's {expected}")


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
        lib.ambex_op_layout.restype = ctypes.c_int
        lib.ambex_op_layout.argtypes = [ctypes.POINTER(ctypes.c_size_t), ctypes.c_int]
        check_layout(lib)
        _LIB = lib
    except (OSError, RuntimeError) as exc:
        _LIB_ERROR = str(exc)
        warnings.warn(f"ambex: the native executor is not available ({exc}); the master runs in Python")
    return _LIB


def library_error() -> str | None:
    return _LIB_ERROR


class _Tracer(ExecutionProtocol):
    """Stands in for an Execution while an algorithm's step runs: answers the protocol's structure queries
    as the Execution does, records its primitives, and refuses everything else (see execution.py)."""

    def __init__(self, ex: Execution):
        self._ex = ex
        self.trace: list[tuple] = []
        self.n_scratch = 0
        for name in self.STRUCTURE:
            value = getattr(ex, name)
            object.__setattr__(self, name, value)  # bound methods and values of the real Execution

    def __getattr__(self, name):
        raise UntracedCall(
            f"native loop: the algorithm used Execution.{name} while its step was traced; only the protocol's "
            f"structure queries ({', '.join(self.STRUCTURE)}) and primitives ({', '.join(self.PRIMITIVES)}) can "
            "be repeated in C. Use those, or mark the algorithm traceable = False to run it in Python")

    def do_step(self, name: str, t: float, h: float) -> None:
        self.trace.append(("step", name, t, h))

    def set_inputs(self, name: str, t: float) -> None:
        self.trace.append(("set", name, t))

    def read_outputs(self, name: str, t: float) -> None:
        self.trace.append(("get", name, t))

    def take(self, routes) -> list[int]:
        """Scratch slots that will hold the sources' values at this point of the step."""
        slots = list(range(self.n_scratch, self.n_scratch + len(routes)))
        self.n_scratch += len(routes)
        self.trace.append(("take", routes, slots))
        return slots

    def set_inputs_held(self, name, routes, start, mean, t) -> None:
        self.trace.append(("held", name, routes, start, mean, t))


class NativeLoop:
    """One traced communication step of `algorithm` on `ex`, ready to be repeated by ambex_run."""

    def __init__(self, ex: Execution, algorithm, h: float, record_addresses: list[int]):
        tracer = _Tracer(ex)
        algorithm.step(tracer, 0.0, h)
        self.scratch = (ctypes.c_double * max(1, tracer.n_scratch))()
        scratch = ctypes.addressof(self.scratch)
        size = ctypes.sizeof(ctypes.c_double)
        ops = []
        # Per op: component, FMI function, variables, time of the call after the communication point.
        self.meaning: list[tuple[str, str, str | None, float]] = []

        def copy(src: int, dst: int, name: str, what: str, t_call: float) -> None:
            ops.append(Op(OP_COPY, 0, None, None, None, None, src, dst, None, 0.0, 0.0))
            self.meaning.append((name, what, None, t_call))

        def set_real(name: str, t_call: float) -> None:
            buf = ex.input_buffer(name)
            fmi = ex.component(name).native_entry_points()
            n, vr, values = buf.native_block()
            ops.append(Op(OP_SET_REAL, n, fmi.set_real, fmi.component, vr, values, None, None, None, 0.0, 0.0))
            self.meaning.append((name, "fmi2SetReal", ", ".join(buf.names), t_call))

        for entry in tracer.trace:
            kind = entry[0]
            if kind == "take":
                for r, slot in zip(entry[1], entry[2]):
                    copy(r.source_address(), scratch + slot * size, "", "hold", 0.0)
            elif kind == "held":
                _, name, routes, slots, mean, t_call = entry
                for r, slot in zip(routes, slots):
                    if mean:
                        ops.append(Op(OP_MEAN, 0, None, None, None, None, scratch + slot * size,
                                      r.destination_address(), r.source_address(), 0.0, 0.0))
                        self.meaning.append((name, "hold", None, t_call))
                    else:
                        copy(r.source_address(), r.destination_address(), name, "hold", t_call)
                set_real(name, t_call)
            elif kind == "step":
                _, name, t_call, step = entry
                fmi = ex.component(name).native_entry_points()
                ops.append(Op(OP_DO_STEP, 0, fmi.do_step, fmi.component, None, None, None, None, None, t_call, step))
                self.meaning.append((name, "fmi2DoStep", None, t_call))
            elif kind == "get":
                _, name, t_call = entry
                buf = ex.output_buffer(name)
                if buf is None:
                    continue
                fmi = ex.component(name).native_entry_points()
                n, vr, values = buf.native_block()
                ops.append(Op(OP_GET_REAL, n, fmi.get_real, fmi.component, vr, values, None, None, None, 0.0, 0.0))
                self.meaning.append((name, "fmi2GetReal", None, t_call))
            elif kind == "set":
                _, name, t_call = entry
                routes = ex.routes_into(name)
                if not routes:
                    continue
                for r in routes:
                    copy(r.source_address(), r.destination_address(), name, "route", t_call)
                set_real(name, t_call)
        self.ops = (Op * len(ops))(*ops)
        self.n_ops = len(ops)
        self.record = (ctypes.c_void_p * max(1, len(record_addresses)))(*record_addresses)
        self.n_record = len(record_addresses)
        self._lib = library()

    def run(self, first_step: int, n_steps: int, t0: float, h: float, decimation: int, rows: np.ndarray):
        """Run n_steps; returns (status, steps_done, failed op meaning or None)."""
        done = ctypes.c_long(0)
        failed = ctypes.c_int(-1)
        status = self._lib.ambex_run(self.ops, self.n_ops, first_step, n_steps, t0, h, self.record, self.n_record,
                                     decimation, rows.ctypes.data, ctypes.byref(done), ctypes.byref(failed))
        meaning = self.meaning[failed.value] if status else None
        return status, done.value, meaning


def can_run(ex: Execution, algorithm) -> bool:
    """Whether this algorithm on this system can use the native loop (Real-only buffers, traceable)."""
    if not getattr(algorithm, "traceable", False) or library() is None:
        return False
    return all(b.real_only for b in ex.buffers())
