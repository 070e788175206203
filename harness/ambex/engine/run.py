"""The co-simulation run: structure + algorithm + observers, with errors and interruptions that keep results."""
from __future__ import annotations

import datetime
import math
import signal
import time as wallclock
from pathlib import Path

import numpy as np

from .algorithms import ALGORITHMS, make_algorithm
from .fmi import ComponentError
from .execution import Execution
from .observers import CsvWriter, FolderLock, Recorder, Results
from .structure import SystemStructure


# Steps the native loop runs between two returns to Python (Ctrl-C, progress, CSV rows): about 20 ms.
NATIVE_CHUNK_STEPS = 20000


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT (Ctrl-C) or SIGTERM; `signum` says which (exit status 128 + signum)."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class SimulationError(RuntimeError):
    """A run stopped early; `results` holds everything computed up to then (also written to disk)."""

    def __init__(self, message: str, results: Results, cause: Exception | None = None):
        super().__init__(message)
        self.results = results
        self.cause = cause


def _seconds(what: str, value) -> float:
    if value is None:
        raise ValueError(f"{what} is needed (the system's DefaultExperiment does not give it)")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what} = {value!r} must be a number of seconds")
    if not math.isfinite(value):
        raise ValueError(f"{what} = {value!r} s must be finite")
    return float(value)


def resolve_record(ex_components: dict, record: list[str] | None) -> dict[str, list[str]]:
    """Map "comp.var" names (None: every output of every component) to component -> variables."""
    out: dict[str, list[str]] = {n: [] for n in ex_components}
    if record is None:
        for n, comp in ex_components.items():
            out[n] = [v.name for v in comp.variables.values() if v.causality == "output"
                      and v.type in ("Real", "Integer", "Boolean")]
        return out
    for item in record:
        comp_name, _, var = item.partition(".")
        if not var:
            raise KeyError(f"cannot record {item!r}: expected Component.variable (or Component.*)")
        if comp_name not in ex_components:
            raise KeyError(f"cannot record {item!r}: no component {comp_name!r} "
                           f"(components: {', '.join(ex_components)})")
        comp = ex_components[comp_name]
        if var == "*":
            out[comp_name] += [v.name for v in comp.variables.values() if v.causality == "output"]
            continue
        comp.variable(var)  # raises KeyError naming the component
        if var not in out[comp_name]:
            out[comp_name].append(var)
    return out


def check_run_name(run_name: str) -> str:
    """`run_name` if it is a plain file name stem (the results stay in the folder chosen for them)."""
    if (not isinstance(run_name, str) or not run_name or run_name in (".", "..") or "/" in run_name
            or "\\" in run_name or "\0" in run_name or run_name.startswith(".")):
        raise ValueError(f"run name {run_name!r} must be a plain file name (no folders, not starting with '.'): "
                         "the results are written inside the output folder only")
    return run_name


def run_system(system: SystemStructure, *, stop_time: float | None = None, step_size: float | None = None,
               start_time: float | None = None, algorithm: str = "jacobi", record: list[str] | None = None,
               decimation: int = 1, out_dir: Path | None = None, run_name: str = "results",
               overrides: dict[str, dict] | None = None, progress: bool = False, native: bool = True,
               keep_rows: bool = True) -> Results:
    """Run `system` with a fixed-step algorithm and return the recorded values.

    Times default to the system's DefaultExperiment. With `out_dir`, the rows are also written to
    `<out_dir>/<run_name>.csv` as the run goes, with `<run_name>.json` beside it (updated as rows are
    flushed: "rows", "last_time"); the folder is locked for the run (FolderInUse if another run holds it).
    On an FMU error, Ctrl-C or SIGTERM the run stops, the files are completed with `"completed": false`
    and `"stopped_at"`, and SimulationError (or Interrupted, a KeyboardInterrupt) carries the results so
    far. A run that fails before its first row leaves earlier results of the same name untouched.
    `keep_rows=False` (with `out_dir`) keeps no rows in memory: memory stays bounded whatever the run's
    length, and the returned Results has the metadata but no rows (read them from the CSV). With
    `native` (default) a traceable algorithm runs its steps in the compiled executor (engine.native) when
    one can be built; the numbers are the same.
    """
    check_run_name(run_name)
    if not keep_rows and out_dir is None:
        raise ValueError("keep_rows=False needs out_dir: the rows must go somewhere")
    exp = system.experiment
    start = _seconds("start time", exp.start_time if start_time is None else start_time)
    stop = _seconds("stop time", exp.stop_time if stop_time is None else stop_time)
    h = _seconds("step size", exp.step_size if step_size is None else step_size)
    if not h > 0:
        raise ValueError(f"step size = {h!r} s must be > 0")
    if not stop > start:
        raise ValueError(f"stop time {stop!r} s must be after the start time {start!r} s")
    if isinstance(decimation, bool) or not isinstance(decimation, int) or decimation < 1:
        raise ValueError(f"decimation = {decimation!r} must be an integer >= 1")
    steps = (stop - start) / h
    if not steps < 1e12:
        raise ValueError(f"{stop - start!r} s in steps of {h!r} s is {steps:.3g} steps: too many")
    n_steps = int(round(steps))
    if abs(n_steps * h - (stop - start)) > 1e-9 * max(1.0, abs(stop)):
        raise ValueError(f"(stop - start) = {stop - start!r} s is not a whole number of steps of {h!r} s")
    if n_steps % decimation:
        raise ValueError(f"decimation = {decimation} does not divide the {n_steps} steps, so the last row would not "
                         f"be at the stop time; choose a divisor of {n_steps}")
    # A name from ALGORITHMS, or an algorithm object (e.g. coupled.Coupled(substeps=10)) for options.
    if isinstance(algorithm, str):
        algo = make_algorithm(algorithm)
    elif callable(getattr(algorithm, "step", None)):
        algo = algorithm
    else:
        raise ValueError(f"algorithm = {algorithm!r}: give a name ({', '.join(ALGORITHMS)}) or an object with "
                         "step(ex, t, h)")

    lock = FolderLock(Path(out_dir)) if out_dir is not None else None
    # From here on a signal only sets a flag, checked between steps: the FMUs run Python in this interpreter,
    # and a KeyboardInterrupt raised inside one of their calls would reach pythonfmu as fmi2Fatal.
    stop_request = _StopOnSignals()
    ex = None
    try:
        ex = Execution(system)
        ex.record = resolve_record(ex.components, record)
    except BaseException:
        if ex is not None:
            ex.terminate()
        if lock is not None:
            lock.release()
        stop_request.restore()
        raise
    metadata = {
        "system": system.name,
        "algorithm": algo.name,
        "algorithm_options": dict(getattr(algo, "options", {})),
        "step_size": h,
        "start_time": start,
        "stop_time": stop,
        "decimation": decimation,
        "step_order": ex.step_order if algo.name == "gauss-seidel" else ex.names,
        "evaluation_order": ex.evaluation_order,
        "components": {n: {"fmu": str(c.fmu_path), "model_name": c.model_name, "guid": c.guid}
                       for n, c in ex.components.items()},
        "parameters": {c.name: {**c.parameters, **(overrides or {}).get(c.name, {})} for c in system.components},
        "connections": [str(c) for c in system.connections],
        "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "completed": False,
    }
    writer = None
    bar = None
    recorder = None
    t = start
    try:
        stop_request.check()
        ex.initialize(start, stop, overrides)
        if hasattr(algo, "initialize"):
            algo.initialize(ex)
            metadata["algorithm_options"] = dict(getattr(algo, "options", {}))
        stop_request.check()
        recorder = Recorder(ex, keep=keep_rows)
        metadata["units"] = recorder.units
        if out_dir is not None:
            writer = CsvWriter(Path(out_dir) / f"{run_name}.csv", recorder.columns, metadata, lock)
            recorder.listeners.append(writer)
        bar = _progress(n_steps, progress)
        recorder.sample(start)
        tick = max(1, n_steps // 200)
        wall0 = wallclock.perf_counter()
        loop = _native_loop(ex, algo, h, recorder) if native else None
        metadata["executor"] = "native" if loop is not None else "python"
        if loop is not None:
            _run_native(loop, ex, recorder, n_steps, start, h, decimation, bar, stop_request)
        else:
            step = algo.step
            for k in range(n_steps):
                if stop_request.signum:
                    stop_request.check()
                t = start + k * h
                step(ex, t, h)
                if (k + 1) % decimation == 0:
                    recorder.sample(start + (k + 1) * h)
                if bar is not None and (k + 1) % tick == 0:
                    bar.update(tick)
        t = stop
        wall = wallclock.perf_counter() - wall0
        if bar is not None:
            bar.close()
        recorder.flush()
        metadata.update(completed=True, wall_time_s=wall, real_time_factor=(stop - start) / wall if wall else None,
                        warnings=_warnings(ex), rows=recorder.rows_recorded)
        results = Results(recorder.columns, recorder.array(), recorder.units, metadata)
        if writer is not None:
            writer.close(completed=True, wall_time_s=wall, real_time_factor=metadata["real_time_factor"],
                         warnings=metadata["warnings"])
        return results
    except (ComponentError, KeyboardInterrupt) as exc:
        interrupted = isinstance(exc, KeyboardInterrupt)
        signum = getattr(exc, "signum", signal.SIGINT)
        reason = (f"interrupted ({'Ctrl-C' if signum == signal.SIGINT else signal.Signals(signum).name})"
                  if interrupted else str(exc))
        partial = _partial(recorder, metadata, reason, t, exc)
        if writer is not None:
            writer.close(**partial.metadata)
        elif out_dir is not None:
            # Failed before the first row (e.g. a parameter refused at initialization): say so on disk too,
            # unless that would replace earlier results of the same name.
            csv = Path(out_dir) / f"{run_name}.csv"
            if not csv.exists() and not csv.with_suffix(".json").exists():
                CsvWriter(csv, ["time"], partial.metadata).close()
            else:
                partial.metadata["earlier_results_kept"] = str(csv)
        if interrupted:
            raise Interrupted(signum) from None
        raise SimulationError(reason, partial, exc) from None
    finally:
        if bar is not None:
            bar.close()
        ex.terminate()
        if writer is not None:
            writer.close()  # no-op if closed; after an unexpected exception it still completes the files
        if lock is not None:
            lock.release()
        stop_request.restore()


def _native_loop(ex: Execution, algo, h: float, recorder: Recorder):
    from . import native
    if not native.can_run(ex, algo) or not recorder.real_only:
        return None
    return native.NativeLoop(ex, algo, h, recorder.addresses())


def _run_native(loop, ex, recorder, n_steps, start, h, decimation, bar, stop_request) -> None:
    """Run in chunks of whole recorded rows, so that Ctrl-C, progress and CSV writing happen between them."""
    chunk_steps = decimation * max(1, min(2048, NATIVE_CHUNK_STEPS // decimation))
    rows = np.empty((chunk_steps // decimation + 1, recorder.width))
    k = 0
    while k < n_steps:
        stop_request.check()
        n = min(chunk_steps, n_steps - k)
        status, done, meaning = loop.run(k, n, start, h, decimation, rows)
        n_rows = (k + done) // decimation - k // decimation
        recorder.extend(rows[:n_rows])
        if bar is not None:
            bar.update(done)
        if status:
            name, function, variables, t_offset = meaning
            t = start + (k + done) * h + t_offset
            ex.component(name).check(status, function, t, variables)
        k += n


class _StopOnSignals:
    """Turns SIGINT (Ctrl-C) and SIGTERM into a flag the run checks between steps (`check`).

    The FMUs run Python in this interpreter: a KeyboardInterrupt raised inside one of their calls would
    reach pythonfmu as a Python exception (fmi2Fatal). The run stops between two steps instead, like
    Ctrl-C for SIGTERM too. A signal that came when the run could no longer stop for it (while it closed)
    is delivered again to the previous handler when this one is removed.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum = 0
        self._acted = False
        self._previous = {}
        try:
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handle)
        except ValueError:  # not the main thread: signals are not ours to handle
            self._previous = {}

    def _handle(self, signum, frame):
        self.signum = self.signum or signum

    def check(self) -> None:
        if self.signum and not self._acted:
            self._acted = True
            raise Interrupted(self.signum)

    def restore(self) -> None:
        previous, self._previous = self._previous, {}
        for s, handler in previous.items():
            signal.signal(s, handler)
        if previous and self.signum and not self._acted:
            self._acted = True
            signal.raise_signal(self.signum)


def _partial(recorder, metadata, reason, t, exc) -> Results:
    if isinstance(exc, ComponentError) and exc.time is not None:
        t = exc.time
    elif recorder is not None and recorder.rows_recorded:
        t = recorder.last_time
    metadata.update(completed=False, error=reason, stopped_at=t,
                    rows=recorder.rows_recorded if recorder is not None else 0)
    if isinstance(exc, ComponentError):
        metadata.update(error_component=exc.component, error_function=exc.function, error_variable=exc.variable)
    if recorder is None:
        return Results(["time"], np.empty((0, 1)), {"time": "s"}, metadata)
    recorder.flush()
    return Results(recorder.columns, recorder.array(), recorder.units, metadata)


def _warnings(ex: Execution) -> list[str]:
    return [f"{n}: {w}" for n, c in ex.components.items() for w in c.warnings[:20]]


def _progress(n_steps: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm
    # Shown only for runs that last longer than a couple of seconds.
    return tqdm(total=n_steps, unit="step", delay=2.0, mininterval=0.5, leave=False, dynamic_ncols=True)
