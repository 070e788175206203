"""Run an SSP system with libcosim (via libcosimpy) as an independent reference master.

Recipe (libcosimpy 0.0.6 / libcosimc)::

    ex  = CosimExecution.from_ssp_file(str(ssp), step_size=<int ns>)   # .ssp, .ssd or folder
    obs = CosimObserver.create_time_series(buffer_size)                # buffered time series
    ex.add_observer(obs)
    obs.start_time_series(slave_index, value_reference, CosimVariableType.REAL)
    ex.step(n_steps)                                                   # fixed number of steps
    # read samples 0..n_steps (see _real_samples: libcosimpy's own reader drops one)

What libcosim does (checked in libcosim's sources and with stand-in FMUs):

* ``fixed_step_algorithm`` is a Jacobi-type (parallel) master: every
  simulator's ``fmi2DoStep(t, h)`` is submitted to a thread pool with the
  inputs set at the previous communication point; after *all* steps finish,
  outputs are copied to the connected inputs.  A signal passing through a
  direct-feedthrough FMU is therefore delayed by one communication step
  (``gain.y(t_k) = 3*src.y(t_{k-1})``).  Before the first step it runs N
  "iterations" (N = number of simulators) of get/transfer in initialization
  mode to propagate initial values, so a constant source is already visible
  downstream at t0.
* Times are integer nanoseconds (``cosim_time_point``/``cosim_duration``).
  ``from_ssp_file(path, step_size)`` takes the step in ns and builds a
  ``fixed_step_algorithm`` with it.  Without ``step_size`` libcosim uses the
  ``osp:FixedStepAlgorithm baseStepSize`` annotation in
  ``ssd:DefaultExperiment``; if that is absent the execution is created with a
  null algorithm and the process segfaults on the first step, so we always
  pass the step size.
* Start time comes from ``ssd:DefaultExperiment/@startTime`` (libcosimpy
  passes ``startTimeDefined=false``).  ``stopTime`` is parsed but not used by
  libcosim: the caller decides how many steps to run.
* Parameter values: only the *first* ``ssd:ParameterBinding`` of a component
  is applied, and only to variables with causality parameter or input (others
  are skipped with a log warning, not an error).
* The time-series observer records Real and Integer variables only; the
  sample at step 0 is the initialized state, then one sample per step.
"""

from __future__ import annotations

from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["run_libcosim", "LibcosimError"]

_NS = 1_000_000_000


class LibcosimError(RuntimeError):
    pass


def _lib():
    from libcosimpy._internal import libcosimc
    return libcosimc()


def _last_error() -> str:
    try:
        from libcosimpy._internal import get_last_error_message
        return get_last_error_message()
    except Exception:  # pragma: no cover
        return "(no libcosim error message)"


def _samples(observer, slave: int, vr: int, count: int, integer: bool):
    """Read ``count`` samples from step 0 with our own ctypes binding.

    libcosimpy's ``time_series_real_samples`` trims its result by counting
    zeros in the step-number array, which also counts the genuine step 0 and
    so drops the last sample; here the C function's return value is used.
    """
    from libcosimpy.CosimObserver import CosimObserver

    name = ("cosim_observer_slave_get_integer_samples" if integer
            else "cosim_observer_slave_get_real_samples")
    fn = _lib()[name]  # __getitem__ gives a fresh function object (own argtypes)
    ctype = c_int if integer else c_double
    fn.restype = c_int64
    fn.argtypes = [POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                   POINTER(ctype), POINTER(c_int64), POINTER(c_int64)]
    values = (ctype * count)()
    steps = (c_int64 * count)()
    times = (c_int64 * count)()
    n = fn(observer.ptr(), slave, vr, 0, count, values, steps, times)
    if n < 0:
        raise LibcosimError(f"reading samples of slave {slave} vr {vr} failed: {_last_error()}")
    return (np.frombuffer(values, dtype=np.int32 if integer else np.float64, count=n).copy(),
            np.frombuffer(steps, dtype=np.int64, count=n).copy(),
            np.frombuffer(times, dtype=np.int64, count=n).copy())


def _to_ns(seconds: float, what: str) -> int:
    ns = int(round(seconds * _NS))
    if ns <= 0:
        raise ValueError(f"{what} must be > 0 (and >= 1 ns), got {seconds!r}")
    if abs(ns / _NS - seconds) > 1e-6 * seconds:
        raise ValueError(f"{what} {seconds!r} s is not representable in libcosim's "
                         f"integer nanoseconds")
    return ns


def run_libcosim(ssp_path: Path | str, stop_time: float, step_size: float,
                 record: Sequence[tuple[str, str]], *,
                 log_level: str = "warning") -> dict[str, np.ndarray]:
    """Run ``ssp_path`` (``.ssp`` archive, ``.ssd`` file or folder) with libcosim's
    fixed-step (Jacobi) algorithm from the SSD's start time to ``stop_time``.

    ``record`` lists ``(component, variable)`` pairs (Real or Integer).
    Returns ``{"time": t, "comp.var": values, ...}`` with one entry per
    communication point: the initialized state at the start time and the state
    after each of the ``n = round((stop_time - start)/step_size)`` steps.
    ``log_level`` sets libcosim's global console log level (its default is debug).
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(getattr(CosimLogLevel, log_level.upper()))
    ssp_path = Path(ssp_path)
    if not ssp_path.exists():
        raise ValueError(f"SSP file not found: {ssp_path}")
    step_ns = _to_ns(step_size, "step_size")

    try:
        ex = CosimExecution.from_ssp_file(str(ssp_path), step_size=step_ns)
    except AssertionError as e:  # libcosimpy asserts on a null execution
        raise LibcosimError(f"libcosim could not load {ssp_path}: {_last_error()}") from e

    t0_ns = int(ex.status().current_time)
    span = stop_time - t0_ns / _NS
    n_steps = int(round(span / step_size))
    if n_steps < 0 or abs(n_steps * step_size - span) > 1e-9 * max(1.0, abs(span)):
        raise ValueError(f"stop_time {stop_time!r} is not start time {t0_ns / _NS!r} plus a "
                         f"whole number of steps of {step_size!r}")

    slaves = {info.name.decode(): info.index for info in ex.slave_infos()}
    variables: dict[str, dict[str, tuple[int, int]]] = {}
    for name, idx in slaves.items():
        variables[name] = {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(idx)}

    plan = []  # (key, slave, vr, type)
    for comp, var in record:
        if comp not in slaves:
            raise ValueError(f"record {comp}.{var}: no component {comp!r} in libcosim execution "
                             f"(components: {', '.join(sorted(slaves))})")
        if var not in variables[comp]:
            raise ValueError(f"record {comp}.{var}: component {comp!r} has no variable {var!r}")
        vr, vtype = variables[comp][var]
        vt = CosimVariableType(vtype)
        if vt not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
            # libcosim's time-series observer keeps Real and Integer samples only
            raise ValueError(f"record {comp}.{var}: {vt.name} variables cannot be recorded")
        plan.append((f"{comp}.{var}", slaves[comp], vr, vt))

    obs = CosimObserver.create_time_series(n_steps + 2)
    if not ex.add_observer(obs):
        raise LibcosimError(f"add_observer failed: {_last_error()}")
    for key, s, vr, vt in plan:
        if not obs.start_time_series(s, vr, vt):
            raise LibcosimError(f"cannot observe {key}: {_last_error()}")
    if n_steps > 0 and not ex.step(n_steps):
        raise LibcosimError(f"libcosim step failed: {_last_error()}")
    out: dict[str, np.ndarray] = {}
    times = t0_ns + step_ns * np.arange(n_steps + 1, dtype=np.int64)
    for key, s, vr, vt in plan:
        vals, steps, t_ns = _samples(obs, s, vr, n_steps + 1, vt == CosimVariableType.INTEGER)
        if len(vals) != n_steps + 1 or not np.array_equal(steps, np.arange(n_steps + 1)):
            raise LibcosimError(f"{key}: expected samples for steps 0..{n_steps}, got "
                                f"{len(vals)} samples (steps {steps.tolist()[:5]}...)")
        out[key] = vals.astype(np.float64) if vt == CosimVariableType.REAL else vals
        times = t_ns
    result = {"time": times.astype(np.float64) / _NS}
    result.update(out)
    del obs, ex
    return result
