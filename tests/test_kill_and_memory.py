"""Kills, signals and long runs (issue 13): files a reader can trust however a run ends, bounded memory.

- SIGKILL at 20 random moments of `ambex run`: every CSV loads whole with numpy.loadtxt and the JSON's row
  count and last time are the CSV's;
- SIGTERM and SIGINT: exit 143 and 130, "completed": false with the stop time, no traceback, also for
  Ctrl-C during start-up;
- 50 runs in one process: RSS grows by less than 0.02 MB per run;
- memory does not grow with the run's length (`ambex run` keeps no rows in memory).
"""
from __future__ import annotations

import fcntl
import gc
import json
import os
import random
import signal
import subprocess
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

from ambex import load_system
from ambex.bearing.systems import write_default_ssp

CHUNK_ROWS = 2048  # rows per flush (ambex.engine.observers.CHUNK_ROWS)
H_LIGHT = 1e-5


@pytest.fixture(scope="module")
def ssp(fmu_dir) -> Path:
    return write_default_ssp(fmu_dir)


@pytest.fixture(scope="module")
def light_ssp(fmu_dir, tmp_path_factory) -> Path:
    """BiasCurrent alone at H = 1e-5 s: a run that starts in a second and writes rows fast, for the many kills
    (what is tested is the writing of the results, the same for every system)."""
    from ambex.engine.ssp import write_ssp
    from ambex.engine.structure import Component, DefaultExperiment, SystemStructure
    system = SystemStructure("light", [Component("BiasCurrent", fmu_dir / "BiasCurrent.fmu", {"i_bias": 0.5})], [],
                             DefaultExperiment(0.0, 1.0, H_LIGHT))
    return write_ssp(system, tmp_path_factory.mktemp("light") / "light.ssp")


def start(ssp, out: Path, stop_time: float, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ambex.cli", "run", str(ssp), "--stop-time", str(stop_time),
                             "--quiet", "--out", str(out), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def wait_until(predicate, timeout: float, proc=None) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            return predicate()
        time.sleep(0.02)
    return False


def folder_released(out: Path, timeout: float = 60.0) -> None:
    """Wait until no process holds the folder's lock: the CSV writer of a killed run finishes after it."""
    lock = out / ".ambex.lock"
    if not lock.exists():
        return
    fd = os.open(lock, os.O_RDWR)
    try:
        def free():
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return False
            fcntl.flock(fd, fcntl.LOCK_UN)
            return True
        assert wait_until(free, timeout), f"{out} still locked {timeout} s after the run ended"
    finally:
        os.close(fd)


def strict_json(path: Path) -> dict:
    def refuse(token):
        raise AssertionError(f"{path}: non-standard JSON token {token}")
    return json.loads(path.read_text(), parse_constant=refuse)


def json_rows(out: Path) -> int:
    try:
        return strict_json(out / "results.json").get("rows") or 0
    except (OSError, ValueError, AssertionError):
        return 0


def check_files(out: Path, h: float = H_LIGHT) -> int:
    """The files of a run that ended in any way are consistent; returns the number of rows."""
    csv = out / "results.csv"
    if not csv.exists():
        assert not (out / "results.json").exists()
        return 0
    width = len(csv.read_text().split("\n", 1)[0].split(","))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "input contained no data": a run killed before its rows
        rows = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)  # every line whole
    if not (out / "results.json").exists():  # killed between writing the header and the JSON
        assert rows.shape[0] == 0
        return 0
    meta = strict_json(out / "results.json")
    assert meta["rows"] == rows.shape[0], (meta["rows"], rows.shape)
    if rows.shape[0]:
        assert rows.shape[1] == width
        assert meta["last_time"] == rows[-1, 0]
        np.testing.assert_allclose(np.diff(rows[:, 0]), h, rtol=1e-6)  # no row lost or repeated
    if not meta["completed"] and "stopped_at" in meta and rows.shape[0]:
        assert meta["stopped_at"] == rows[-1, 0]
    return rows.shape[0]


def test_sigkill_at_random_moments_leaves_whole_files(light_ssp, tmp_path):
    rng = random.Random(13)
    plans = [("start-up", rng.uniform(0.1, 2.5)) for _ in range(4)] + \
            [("writing", rng.uniform(0.0, 1.0)) for _ in range(16)]
    killed_while_writing = []
    for batch in range(0, len(plans), 4):  # four runs at a time
        runs = []
        for k, (phase, delay) in enumerate(plans[batch:batch + 4]):
            out = tmp_path / f"kill{batch + k}"
            runs.append((out, phase, delay, start(light_ssp, out, 100.0), time.monotonic()))
        for out, phase, delay, proc, t0 in runs:
            if phase == "writing":
                wait_until(lambda: json_rows(out) > 0, 120, proc)
                t0 = time.monotonic()
            time.sleep(max(0.0, t0 + delay - time.monotonic()))
            proc.kill()
        for out, phase, delay, proc, t0 in runs:
            proc.communicate(timeout=60)
            folder_released(out)
            rows = check_files(out)
            if phase == "writing":
                killed_while_writing.append(rows)
                meta = strict_json(out / "results.json")
                assert meta["completed"] is False and "killed" in meta["error"]
    # the case that matters was reached: runs killed with rows on disk, and after more than one flush
    assert min(killed_while_writing) > 0 and max(killed_while_writing) > 2 * CHUNK_ROWS, killed_while_writing


@pytest.mark.parametrize("signum, status, reason", [(signal.SIGTERM, 143, "interrupted (SIGTERM)"),
                                                    (signal.SIGINT, 130, "interrupted (Ctrl-C)")])
def test_sigterm_and_sigint_finish_cleanly(light_ssp, tmp_path, signum, status, reason):
    out = tmp_path / "run"
    proc = start(light_ssp, out, 100.0)
    assert wait_until(lambda: json_rows(out) > CHUNK_ROWS, 120, proc)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == status, err
    assert "Traceback" not in err and "atal" not in err and len(err.strip().splitlines()) == 1, err
    folder_released(out)
    rows = check_files(out)
    meta = strict_json(out / "results.json")
    assert meta["completed"] is False and meta["error"] == reason
    assert rows > CHUNK_ROWS and meta["stopped_at"] == pytest.approx((rows - 1) * H_LIGHT, rel=1e-9)


def test_ctrl_c_during_start_up_is_exit_130_without_traceback(ssp, tmp_path):
    # 10 s of simulation: still running at the last signal however fast the machine
    runs = [(delay, start(ssp, tmp_path / f"early{k}", 10.0)) for k, delay in enumerate((0.3, 0.9, 1.5, 2.5))]
    t0 = time.monotonic()
    for delay, proc in runs:
        time.sleep(max(0.0, t0 + delay - time.monotonic()))
        proc.send_signal(signal.SIGINT)
    for k, (delay, proc) in enumerate(runs):
        _, err = proc.communicate(timeout=60)
        err = err.decode()
        assert proc.returncode == 130, (delay, err)
        assert "Traceback" not in err and "atal" not in err, (delay, err)
        folder_released(tmp_path / f"early{k}")
        check_files(tmp_path / f"early{k}", 5e-5)


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_fifty_runs_in_one_process_do_not_grow_memory(ssp, tmp_path):
    sim = load_system(ssp)
    for k in range(10):  # first runs: caches, imports, the first instances
        sim.run(stop_time=0.002, out_dir=tmp_path / str(k % 2))
    gc.collect()
    before = rss_mb()
    for k in range(50):
        res = sim.run(stop_time=0.002, out_dir=tmp_path / str(k % 2))
        assert res.completed and res.data.shape[0] == 41
    gc.collect()
    growth = (rss_mb() - before) / 50
    assert growth < 0.02, f"{growth * 1000:.1f} kB per run"


def traced_peak_mb(sim, out: Path, stop_time: float, keep_rows: bool) -> float:
    """Peak of the memory Python and numpy allocate during a run (tracemalloc), above the start of the run."""
    gc.collect()
    tracemalloc.start()
    try:
        sim.run(stop_time=stop_time, out_dir=out, keep_rows=keep_rows)
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def test_memory_does_not_grow_with_the_run_length(ssp, tmp_path):
    """All outputs recorded, rows on disk only (what `ambex run` does): the peak is the same for a run five
    times longer, while the extra rows alone would take `kept` MB (the old recorder held them twice)."""
    sim = load_system(ssp)
    traced_peak_mb(sim, tmp_path / "warm", 0.05, False)
    short = traced_peak_mb(sim, tmp_path / "short", 0.2, False)
    long = traced_peak_mb(sim, tmp_path / "long", 1.0, False)
    width = len((tmp_path / "long" / "results.csv").read_text().split("\n", 1)[0].split(","))
    kept = (1.0 - 0.2) / 5e-5 * width * 8 / 2**20
    assert check_files(tmp_path / "long", 5e-5) == 20001
    assert long - short < 0.1 * kept, f"traced peak {short:.2f} MB for 0.2 s, {long:.2f} MB for 1 s; rows {kept:.2f} MB"
