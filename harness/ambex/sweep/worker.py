"""One case of a sweep, as it runs on a Dask worker: set the parameters, co-simulate, compute the features.

The worker process keeps what is expensive to load: the system (read once per process) and, through the
engine's FMI layer, each FMU unpacked once with its shared library and the Python modules it runs. A case
then only instantiates the FMUs afresh (fmi2Instantiate ... fmi2FreeInstance, a few milliseconds, see
benchmarks/bench_sweep.py), which gives every case the same clean start as `ambex run`.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..engine.run import SimulationError
from ..engine.simulation import Simulation, load_system

# FMUs built with pythonfmu run Python in the worker's interpreter; two cases at once in one process
# (a worker started with several threads) would share it. One case at a time per process.
_LOCK = threading.Lock()
_SYSTEMS: dict[tuple, Simulation] = {}


@dataclass(frozen=True)
class CaseJob:
    """Everything a worker needs for one case (pickled to it)."""

    case_id: str
    system_path: str
    parameters: dict                     # "Comp.var" -> typed value, set like `ambex run --set`
    run: dict                            # keyword arguments of Simulation.run
    features: object | None = None       # callable(Results) -> dict, or None
    series: tuple[str, ...] = ()         # recorded columns to return (besides time)
    series_every: int = 1                # every N-th recorded row
    fixed: dict = field(default_factory=dict)   # "Comp.var" -> value, the same for every case


def system(path: str) -> Simulation:
    """The system at `path`, read once per process (again if the file changed)."""
    st = os.stat(path)
    key = (path, st.st_mtime_ns, st.st_size)
    sim = _SYSTEMS.get(key)
    if sim is None:
        sim = load_system(Path(path))
        _SYSTEMS[key] = sim
    return sim


def prepare(job: CaseJob) -> Simulation:
    """A fresh Simulation of the job's system with its fixed and varied parameters set."""
    sim = Simulation(system(job.system_path).system)
    for name, value in {**job.fixed, **job.parameters}.items():
        sim.set(name, value)
    return sim


def execute(job: CaseJob) -> dict:
    """Run one case; never raises for a case that fails: the row says status "failed" and why."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    row = {"case_id": job.case_id, "worker_pid": os.getpid(), "worker": _worker_name()}
    series = None
    with _LOCK:
        try:
            res = prepare(job).run(**job.run)
            row["simulation_wall_time_s"] = res.metadata.get("wall_time_s")
            if job.features is not None:
                try:
                    row.update(job.features(res))
                except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
                    raise _FeatureError(f"features: {type(exc).__name__}: {exc}") from None
            if job.series:
                step = job.series_every
                series = {"time": res.time[::step], **{c: res[c][::step] for c in job.series}}
            row.update(status="ok", error=None)
        except SimulationError as exc:
            row.update(status="failed", error=str(exc))
        except _FeatureError as exc:
            row.update(status="failed", error=str(exc))
        except Exception as exc:  # noqa: BLE001 - a bad case must not stop the sweep
            row.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    # CPU time of the whole worker process over the case: wall / CPU > 1 means the machine was busy.
    row["cpu_time_s"] = time.process_time() - cpu0
    return {"row": row, "series": series}


class _FeatureError(RuntimeError):
    pass


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"local-{os.getpid()}"
