"""A parameter sweep: plan the cases of a design on a system, check them, run what is not done yet.

    from ambex.sweep import Design, parse_vary, run_sweep
    design = Design(tuple(parse_vary(["BiasCurrent.i_bias=0:2:5"])))
    summary = run_sweep("build/fmus/ambex.ssp", design, "out/sweep", stop_time=0.2)

The machinery is generic: any parameter of any component, any algorithm; what is computed from a case's
results is a `features` object the application passes in, with

    signals() -> list[str]        recorded columns it needs ("Comp.var")
    columns() -> dict[str, str]   the names and types ("float64", "int64", "bool", "string") it returns
    settings() -> dict            its settings (JSON; part of each case's identity)
    check(start, stop)            raise ValueError if it cannot work on such a run
    __call__(results) -> dict     the features of one case

A case is identified by a hash of the system's content, its parameters and the settings, so the same
command run again skips the cases already on disk.
"""
from __future__ import annotations

import datetime
import hashlib
import json
import math
import platform
import sys
from dataclasses import dataclass, field
from pathlib import Path

from ..engine.interface import Variable
from ..engine.simulation import Simulation, _typed, load_system
from .design import CaseFile, Design, DesignError
from .store import ResultStore, StudyConflict, type_of
from .worker import CaseJob


class SweepError(ValueError):
    """A sweep that cannot start: bad parameter, value, setting or output folder (one-line message)."""


@dataclass
class Plan:
    """The checked cases of a sweep and what identifies the study."""

    system_path: Path
    jobs: list[CaseJob]
    identity: dict
    meta: dict
    columns: dict[str, str]


@dataclass
class SweepSummary:
    out_dir: Path
    total: int
    skipped: int
    ran: int
    ok: int
    failed: int
    wall_time_s: float
    failures: list[str] = field(default_factory=list)
    todo: list[dict] = field(default_factory=list)


def system_key(sim: Simulation) -> tuple[str, dict]:
    """A hash of what the system computes (each FMU's bytes, parameters, connections, experiment), and the
    components' FMU descriptions for sweep.json."""
    components = {}
    h = hashlib.sha256()
    for comp in sim.system.components:
        digest = hashlib.sha256(comp.fmu_path.read_bytes()).hexdigest()
        desc = sim.describe(comp.name)
        components[comp.name] = {"fmu": str(comp.fmu_path), "sha256": digest, "guid": desc.guid,
                                 "model_name": desc.model_name, "generation_tool": desc.generation_tool,
                                 "model_version": desc.version,
                                 "parameters": dict(comp.parameters)}
    exp = sim.system.experiment
    h.update(json.dumps({"components": {n: {k: v for k, v in c.items() if k not in ("fmu",)}
                                        for n, c in components.items()},
                         "connections": [str(c) for c in sim.system.connections],
                         "experiment": [exp.start_time, exp.stop_time, exp.step_size]},
                        sort_keys=True).encode())
    return h.hexdigest(), components


def case_id(system_hash: str, parameters: dict, settings: dict) -> str:
    text = json.dumps({"system": system_hash, "parameters": parameters, "settings": settings}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def check_parameter(sim: Simulation, name: str) -> Variable:
    """Check that `name` ("Comp.var") can be swept, as `ambex run --set` checks it; returns its variable."""
    comp, _, var = name.partition(".")
    try:
        sim.system.component(comp)
        variable = sim.describe(comp).variable(var)
    except KeyError as exc:
        raise SweepError(exc.args[0] if exc.args else str(exc)) from None
    if variable.causality not in ("parameter", "input"):
        raise SweepError(f"{name}: causality is {variable.causality!r}, only parameters and inputs can be set"
                         + (" (it is computed by the FMU from its parameters)"
                            if variable.causality == "calculatedParameter" else ""))
    driven = [str(c) for c in sim.system.connections if c.dst == comp and c.dst_var == var]
    if driven:
        raise SweepError(f"{name}: is driven by the connection {driven[0]}, so a value set for it would be "
                         "overwritten at every step; vary the source's parameter instead")
    return variable


def typed_value(name: str, fmi_type: str, raw):
    """`raw` as the variable's type (the conversion `ambex run --set` uses); Reals must be finite."""
    try:
        value = _typed(fmi_type, raw, name)
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    if isinstance(value, float) and not math.isfinite(value):
        raise SweepError(f"{name}: {raw!r} is not a finite number")
    return value


def plan(system_path: Path | str, design: Design | CaseFile, *, stop_time: float | None = None,
         step_size: float | None = None, start_time: float | None = None, algorithm: str = "jacobi",
         record: list[str] | None = None, decimation: int = 1, features=None, series: list[str] | None = None,
         series_every: int = 1, fixed: dict | None = None) -> Plan:
    """Check everything a sweep needs before any case runs; raises SweepError with a one-line message."""
    from ..engine.algorithms import ALGORITHMS

    system_path = Path(system_path).resolve()
    try:
        sim = load_system(system_path)
    except (OSError, ValueError, KeyError) as exc:
        raise SweepError(f"cannot load the system {system_path}: {exc}") from None
    if isinstance(algorithm, str) and algorithm not in ALGORITHMS:
        raise SweepError(f"algorithm {algorithm!r}: choose one of {', '.join(sorted(ALGORITHMS))}")
    exp = sim.system.experiment
    start = exp.start_time if start_time is None else start_time
    stop = exp.stop_time if stop_time is None else stop_time
    step = exp.step_size if step_size is None else step_size
    for what, v in (("start time", start), ("stop time", stop), ("step size", step)):
        if v is None or not math.isfinite(v):
            raise SweepError(f"{what} = {v!r}: give a finite number of seconds (the system has no default)")
    if not step > 0 or not stop > start:
        raise SweepError(f"need step > 0 and stop > start (got step {step!r} s, {start!r} to {stop!r} s)")
    if isinstance(series_every, bool) or not isinstance(series_every, int) or series_every < 1:
        raise SweepError(f"series decimation = {series_every!r} must be an integer >= 1")
    if features is not None:
        try:
            features.check(start, stop)
        except ValueError as exc:
            raise SweepError(str(exc)) from None

    fixed_typed = {}
    for given, raw in (fixed or {}).items():
        try:  # a name without a component goes to every component with that parameter, as in `ambex run --set`
            qualified = sim.qualify(given)
        except KeyError as exc:
            raise SweepError(exc.args[0]) from None
        for name in qualified:
            variable = check_parameter(sim, name)
            fixed_typed[name] = typed_value(name, variable.type, raw)
            why = variable.range_error(fixed_typed[name])
            if why:
                raise SweepError(f"{name}: {why}")
    names = list(design.names if isinstance(design, CaseFile) else (s.name for s in design.specs))
    clash = sorted(set(names) & set(fixed_typed))
    if clash:
        raise SweepError(f"{', '.join(clash)}: both varied and set to one value (--set)")
    types = {n: check_parameter(sim, n).type for n in names}
    for spec in getattr(design, "specs", ()):
        if types[spec.name] in ("Integer", "Enumeration", "Boolean", "String") and not spec.is_list:
            raise SweepError(f"{spec.name} is of type {types[spec.name]}: give a list of values, not {spec.text!r}")
    try:
        raw_cases = design.cases()
    except DesignError as exc:
        raise SweepError(str(exc)) from None
    if not raw_cases:
        raise SweepError("the design has no cases")

    wanted = sorted(set((record or []) + (list(features.signals()) if features is not None else [])
                        + (series or [])))
    if record is None and features is None and not series:
        wanted = None  # every output, as `ambex run`
    for name in wanted or []:
        comp, _, var = name.partition(".")
        try:
            sim.system.component(comp)
            sim.describe(comp).variable(var)
        except KeyError as exc:
            raise SweepError(f"cannot record {name}: {exc.args[0] if exc.args else exc}") from None
    run = {"stop_time": float(stop), "step_size": float(step), "start_time": float(start),
           "algorithm": algorithm, "record": wanted, "decimation": int(decimation)}
    settings = {"run": run, "fixed": fixed_typed, "features": features.settings() if features is not None else None,
                "feature_type": _qualname(features), "series": sorted(series or []), "series_every": series_every}
    key, components = system_key(sim)
    jobs, seen = [], set()
    for raw in raw_cases:
        params = {n: typed_value(n, types[n], raw[n]) for n in names}
        cid = case_id(key, params, settings)
        if cid in seen:  # e.g. a list with a value twice, or a CSV row repeated: one case
            continue
        seen.add(cid)
        jobs.append(CaseJob(cid, str(system_path), params, run, features, tuple(sorted(series or [])),
                            series_every, fixed_typed))

    columns = {n: type_of(jobs[0].parameters[n]) for n in names}
    if features is not None:
        overlap = sorted(set(features.columns()) & set(columns))
        if overlap:
            raise SweepError(f"feature columns {overlap} clash with parameter names")
        columns.update(features.columns())
    # Where the CSV of cases lies does not make another study; its content does.
    identity = {"system": key, "design": {k: v for k, v in design.describe().items() if k != "file"},
                "settings": settings}
    meta = {
        "identity": identity,
        "system": {"path": str(system_path), "name": sim.system.name, "components": components,
                   "connections": [str(c) for c in sim.system.connections]},
        "design": design.describe(),
        "settings": settings,
        "columns": columns,
        "case_ids": [j.case_id for j in jobs],
        "versions": _versions(),
    }
    return Plan(system_path, jobs, identity, meta, columns)


def run_sweep(system_path: Path | str, design: Design | CaseFile, out_dir: Path | str, *,
              scheduler: str | None = None, workers: int | None = None, client=None, retry_failed: bool = False,
              progress: bool = True, dry_run: bool = False, **settings) -> SweepSummary:
    """Plan the sweep (see `plan` for the settings), refuse an out folder of another study, and run every
    case not yet on disk (with `retry_failed`, also those that failed) on Dask; rows are written as cases
    finish. Returns counts; the rows are in `read_results(out_dir)`. With `dry_run`, only checks and counts:
    nothing runs and nothing is written (`summary.todo` lists the cases that would run).

    The cluster: `client` (a distributed.Client of yours, left open), else the scheduler at `scheduler`,
    else a LocalCluster of `workers` processes (default one per core) started and stopped here.
    """
    import time

    from . import runner

    p = plan(system_path, design, **settings)
    store = ResultStore(out_dir, p.columns)
    try:
        store.check_folder(p.identity)
    except StudyConflict as exc:
        raise SweepError(str(exc)) from None
    if not dry_run:
        store.remove_leftovers()
    done = store.statuses()
    skip = {"ok", "failed"} if not retry_failed else {"ok"}
    todo = [j for j in p.jobs if done.get(j.case_id) not in skip]
    summary = SweepSummary(Path(out_dir), len(p.jobs), len(p.jobs) - len(todo), 0, 0, 0, 0.0,
                           todo=[j.parameters for j in todo])
    if not todo or dry_run:
        return summary
    own = client is None
    cluster = None
    if own:
        try:
            client, cluster = runner.connect(scheduler, workers)
        except runner.SchedulerUnreachable as exc:
            raise SweepError(str(exc)) from None
    if store.read_meta() is None:
        p.meta["created"] = _now()
        store.write_meta(p.meta)
    bar = _Bar(len(todo)) if progress else None
    t0 = time.perf_counter()

    def on_result(job, result):
        row = {**job.parameters, **result["row"]}
        row["finished"] = _now()
        store.write_case(row, result["series"])
        summary.ran += 1
        if row["status"] == "ok":
            summary.ok += 1
        else:
            summary.failed += 1
            if len(summary.failures) < 5:
                summary.failures.append(f"{row['case_id']}: {row.get('error')}")

    try:
        runner.run_jobs(client, todo, on_result,
                        progress=(lambda row, running: bar.update(row, running)) if bar else None)
    finally:
        if own:
            runner.close(client, cluster)
        if bar is not None:
            bar.close()
        summary.wall_time_s = time.perf_counter() - t0
    return summary


class _Bar:
    """done / failed / running / time left, on one line."""

    def __init__(self, total: int):
        from tqdm import tqdm
        self.failed = 0
        self.bar = tqdm(total=total, unit="case", dynamic_ncols=True, file=sys.stderr,
                        bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} done{postfix} [{elapsed}<{remaining}]")
        self.bar.set_postfix_str("0 failed, 0 running")

    def update(self, row: dict, running: int) -> None:
        if row.get("status") != "ok":
            self.failed += 1
        self.bar.set_postfix_str(f"{self.failed} failed, {running} running", refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def _qualname(obj) -> str | None:
    return None if obj is None else f"{type(obj).__module__}.{type(obj).__qualname__}"


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version
    out = {"python": platform.python_version()}
    for pkg in ("ambex", "fmpy", "pythonfmu", "numpy", "scipy", "dask", "distributed", "pyarrow"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out
