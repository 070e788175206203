"""Run an SSP (or a single FMU) with ecos 0.7.2 (the ``ecospy`` wheel): its Python API or its ``ecos`` command line.

What the wheel needs (checked with ecospy 0.7.2 on Linux):

* ``libecosc.so`` and ``binaries/ecos`` link ``libtbb.so.12`` without a run path: the ``tbb`` wheel puts it
  into ``<venv>/lib``, so the command line needs ``LD_LIBRARY_PATH=<venv>/lib`` and the Python API a
  ``libtbb.so.12`` loaded before ``import ecospy`` (done here).
* ``binaries/ecos`` is installed without its run bit (``chmod +x``, done here if the file is writable).
* A Python FMU loaded by the command line starts an embedded interpreter (the FMU's libpython) that does not
  know the virtual environment: ``PYTHONPATH`` must name the environment's site-packages for numpy and numba.

What ecos does:

* ``fixed_step_algorithm``: every instance sets its inputs, steps and reads its outputs (in parallel by
  default); then all connections are transferred and every instance sets and reads once more. A signal
  through a direct-feedthrough FMU therefore reaches the next FMU one communication step late, as in
  libcosim: the counterpart in ambex is the ``jacobi-classic`` algorithm.
* Parameter values are applied only from the ``ssv:ParameterSet`` named at ``init`` (``--parameterSet`` on
  the command line); without a name none is applied.
* The CSV writer records the initialized state, then one row per step, with 6 decimals (a displacement in
  metres of a few micrometres is 0.000001); a variable it cannot find is only a warning in its log, so the
  columns are checked here. The API runner reads the values with ``get_real`` instead, at full precision.
* The command line steps while ``t + h <= stopTime`` with ``t`` summed step by step: the stop time is passed
  half a step late so that rounding cannot drop the last step.
"""
from __future__ import annotations

import ctypes
import os
import site
import stat
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["EcosError", "EcosRun", "ecos_executable", "ecos_environment", "run_ecos_cli", "run_ecos_api",
           "read_ecos_csv"]

TBB_SONAME = "libtbb.so.12"


class EcosError(RuntimeError):
    pass


@dataclass
class EcosRun:
    """What a run of the command line left: its results, exit status and log."""

    result: dict[str, np.ndarray]
    returncode: int
    log: str


def _ecospy_dir() -> Path:
    import importlib.util
    spec = importlib.util.find_spec("ecospy")
    if spec is None or spec.origin is None:
        raise EcosError("ecospy is not installed (pip install ecospy==0.7.2 tbb)")
    return Path(spec.origin).parent


def _tbb_dir() -> Path:
    """The folder holding libtbb.so.12 (the tbb wheel installs it into the environment's lib folder)."""
    candidates = [Path(sys.prefix) / "lib", Path(sysconfig.get_config_var("LIBDIR") or sys.prefix)]
    for d in candidates:
        if (d / TBB_SONAME).exists():
            return d
    raise EcosError(f"{TBB_SONAME} not found in {', '.join(map(str, candidates))} (pip install tbb)")


def ecos_executable() -> Path:
    """``ecospy/binaries/ecos``, with its run bit set (the wheel installs it without)."""
    exe = _ecospy_dir() / "binaries" / "ecos"
    if not exe.is_file():
        raise EcosError(f"the ecos command line is missing from the ecospy wheel: {exe}")
    mode = exe.stat().st_mode
    if not mode & stat.S_IXUSR:
        try:
            exe.chmod(mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        except OSError as e:
            raise EcosError(f"{exe} is not executable and cannot be made so ({e}): chmod +x it") from e
    return exe


def _site_packages() -> list[str]:
    paths = list(site.getsitepackages())
    return [p for p in paths if Path(p).is_dir()]


def ecos_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment the ``ecos`` command line needs: tbb on LD_LIBRARY_PATH and, for Python FMUs, this
    environment's site-packages on PYTHONPATH."""
    env = dict(os.environ if base is None else base)

    def prepend(var: str, paths: list[str]) -> None:
        old = [p for p in env.get(var, "").split(os.pathsep) if p]
        env[var] = os.pathsep.join(paths + [p for p in old if p not in paths])

    prepend("LD_LIBRARY_PATH", [str(_tbb_dir())])
    prepend("PYTHONPATH", _site_packages())
    return env


def _load_ecospy():
    # libecosc.so finds libtbb.so.12 by soname once a library of that soname is loaded.
    ctypes.CDLL(str(_tbb_dir() / TBB_SONAME), mode=ctypes.RTLD_GLOBAL)
    import ecospy
    return ecospy


def _identifiers(record: Sequence[tuple[str, str]]) -> list[str]:
    return [f"{comp}::{var}" for comp, var in record]


def _n_steps(start_time: float, stop_time: float, step_size: float) -> int:
    if not step_size > 0:
        raise ValueError(f"step_size must be > 0, got {step_size!r}")
    span = stop_time - start_time
    n = int(round(span / step_size))
    if n < 1 or abs(n * step_size - span) > 1e-9 * max(1.0, abs(span)):
        raise ValueError(f"stop_time {stop_time!r} is not start time {start_time!r} plus a whole number "
                         f"(>= 1) of steps of {step_size!r}")
    return n


def read_ecos_csv(path: Path | str, record: Sequence[tuple[str, str]]) -> dict[str, np.ndarray]:
    """Read an ecos CSV file: ``{"time": t, "comp.var": values, ...}`` for the ``record`` pairs.

    The header names columns ``comp::var[TYPE]``; ecos writes Booleans as true/false.
    """
    path = Path(path)
    if not path.is_file():
        raise EcosError(f"ecos wrote no result file {path}")
    with open(path) as f:
        header = [h.strip() for h in f.readline().split(",")]
    columns = {}
    for i, h in enumerate(header):
        columns[h.split("[", 1)[0]] = i
    missing = [i for i in ["time", *_identifiers(record)] if i not in columns]
    if missing:
        raise EcosError(f"{path}: no column for {', '.join(missing)} (ecos could not find these variables)")
    wanted = [columns["time"]] + [columns[i] for i in _identifiers(record)]
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=wanted, ndmin=2,
                      converters={c: (lambda s: 1.0 if s.strip() == "true" else 0.0 if s.strip() == "false"
                                      else float(s)) for c in wanted})
    out = {"time": data[:, 0]}
    for k, (comp, var) in enumerate(record):
        out[f"{comp}.{var}"] = data[:, k + 1]
    return out


def _csv_config(record: Sequence[tuple[str, str]]) -> str:
    ns = "http://github.com/Ecos-platform/libecos/resources/schema/CsvConfig"
    by_comp: dict[str, list[str]] = {}
    for comp, var in record:
        by_comp.setdefault(comp, []).append(var)
    parts = [f'<?xml version="1.0" encoding="UTF-8"?>\n<ecos:CsvConfig xmlns:ecos="{ns}">\n  <ecos:components>']
    for comp, names in by_comp.items():
        parts.append(f'    <ecos:component name="{comp}">')
        parts += [f'      <ecos:variable name="{n}"/>' for n in names]
        parts.append("    </ecos:component>")
    parts.append("  </ecos:components>\n</ecos:CsvConfig>\n")
    return "\n".join(parts)


def run_ecos_cli(path: Path | str, stop_time: float, step_size: float, record: Sequence[tuple[str, str]], *,
                 start_time: float = 0.0, parameter_set: str | None = None, workdir: Path | str | None = None,
                 parallel: bool = True, log_level: str = "warn", timeout: float = 600.0,
                 env: dict[str, str] | None = None) -> EcosRun:
    """Run ``ecos simulate`` on an ``.ssp`` (or ``.fmu``; its component is then named ``instance``).

    ``env`` is the command line's whole environment (default: :func:`ecos_environment`); FMUs without Python
    inside need only ``LD_LIBRARY_PATH`` for tbb.

    Returns the recorded variables at every communication point (initialized state, then each step), the
    exit status and the log. Raises :class:`EcosError` if ecos fails or wrote no results for ``record``.
    """
    path = Path(path).resolve()
    if not path.exists():
        raise ValueError(f"file not found: {path}")
    n = _n_steps(start_time, stop_time, step_size)
    with tempfile.TemporaryDirectory(prefix="ambex-ecos-") as tmp:
        work = Path(workdir) if workdir is not None else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        config = work / "CsvConfig.xml"
        config.write_text(_csv_config(record))
        cmd = [str(ecos_executable()), "simulate", "--path", str(path), "--startTime", repr(start_time),
               "--stopTime", repr(start_time + (n + 0.5) * step_size), "--stepSize", repr(step_size),
               "--csvConfig", str(config), "--logLevel", log_level]
        if parameter_set is not None:
            cmd += ["--parameterSet", parameter_set]
        if not parallel:
            cmd.append("--noParallel")
        proc = subprocess.run(cmd, cwd=work, env=ecos_environment() if env is None else env, capture_output=True,
                              text=True,
                              timeout=timeout)
        log = proc.stdout + proc.stderr
        if proc.returncode != 0 or "Unhandled Exception" in log:
            raise EcosError(f"ecos simulate {path.name} failed (exit status {proc.returncode}):\n{log[-4000:]}")
        result = read_ecos_csv(work / f"{path.stem}.csv", record)
    if len(result["time"]) != n + 1:
        raise EcosError(f"ecos ran {len(result['time']) - 1} steps, expected {n}:\n{log[-2000:]}")
    return EcosRun(result, proc.returncode, log)


def run_ecos_api(ssp_path: Path | str, stop_time: float, step_size: float, record: Sequence[tuple[str, str]],
                 *, start_time: float = 0.0, parameter_set: str | None = None) -> dict[str, np.ndarray]:
    """Run an ``.ssp`` with ecos's Python API in this process (``EcosSimulation``).

    Returns the recorded variables (Real) at every communication point, read with ``get_real`` after
    initialization and after each step, at full precision (ecos's CSV writer keeps 6 decimals).
    """
    ssp_path = Path(ssp_path).resolve()
    if not ssp_path.exists():
        raise ValueError(f"file not found: {ssp_path}")
    n = _n_steps(start_time, stop_time, step_size)
    ecospy = _load_ecospy()
    ecospy.EcosLib.set_log_level("warn")
    ids = _identifiers(record)
    values = np.empty((n + 1, len(ids)))
    times = np.empty(n + 1)
    try:
        sim = ecospy.EcosSimulation(step_size=step_size, ssp_path=str(ssp_path))
    except Exception as e:
        raise EcosError(f"ecos could not load {ssp_path}: {e}") from e
    try:
        if not sim.init(start_time, parameter_set):
            raise EcosError(f"ecos could not initialize {ssp_path.name}: {ecospy.EcosLib.get_last_error()}")
        for k in range(n + 1):
            if k:
                sim.step(1)
            times[k] = sim.get_time()
            try:
                values[k] = [sim.get_real(i) for i in ids]
            except Exception as e:  # ecospy raises a bare Exception with ecos's message
                raise EcosError(f"ecos: {e}") from e
        sim.terminate()
    finally:
        sim.free()
    out = {"time": times}
    for j, (comp, var) in enumerate(record):
        out[f"{comp}.{var}"] = values[:, j]
    return out
