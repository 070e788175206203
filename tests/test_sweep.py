"""Parameter sweeps on Dask (issue 10): designs, case ids, a real LocalCluster, a real `dask scheduler` with two
`dask worker` processes, SIGKILL and resume, failed cases and --retry-failed, agreement with `ambex run`, and
the one-line refusals of bad input.

Runs are 0.1-0.3 s of simulated time: what is checked (bits, counts, ids, messages) does not need more.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ambex.bearing.features import BearingFeatures
from ambex.bearing.systems import write_default_ssp
from ambex.cli import main
from ambex.sweep import Design, parse_spec, parse_vary, read_results, read_series, run_sweep
from ambex.sweep.api import case_id

HERE = Path(__file__).parent
DASK = [sys.executable, "-m", "dask"]  # the `dask` command of this environment
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


@pytest.fixture(scope="module")
def ssp(fmu_dir) -> Path:
    return write_default_ssp(fmu_dir)


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------------------------------- designs
def test_a_counted_range_is_evenly_spaced_with_both_ends():
    assert parse_spec("A.x", "0:2:5").values == (0.0, 0.5, 1.0, 1.5, 2.0)
    assert parse_spec("A.x", "0,0.5,1").values == ("0", "0.5", "1")


def test_a_grid_is_every_combination_once():
    design = Design(tuple(parse_vary(["A.x=0:1:3", "B.y=a,b"])))
    cases = design.cases()
    assert len(cases) == 6
    assert {(c["A.x"], c["B.y"]) for c in cases} == {(x, y) for x in (0.0, 0.5, 1.0) for y in ("a", "b")}


def test_a_latin_hypercube_puts_one_sample_in_each_stratum_of_each_parameter():
    n = 16
    design = Design(tuple(parse_vary(["A.x=0:2", "B.y=uniform(10,20)"])), kind="lhs", samples=n, seed=3)
    cases = design.cases()
    for name, lo, hi in (("A.x", 0.0, 2.0), ("B.y", 10.0, 20.0)):
        strata = sorted(int((c[name] - lo) / (hi - lo) * n) for c in cases)
        assert strata == list(range(n))
    assert design.cases() == cases  # the seed makes it reproducible
    assert Design(design.specs, kind="lhs", samples=n, seed=4).cases() != cases


def test_a_case_id_changes_with_the_system_a_parameter_or_a_setting_and_with_nothing_else():
    base = case_id("sys", {"A.x": 0.1, "B.y": 2}, {"stop": 1.0})
    assert base == case_id("sys", {"B.y": 2, "A.x": 0.1}, {"stop": 1.0})
    assert base != case_id("sys2", {"A.x": 0.1, "B.y": 2}, {"stop": 1.0})
    assert base != case_id("sys", {"A.x": 0.1 + 2 ** -55, "B.y": 2}, {"stop": 1.0})  # one bit of a double
    assert base != case_id("sys", {"A.x": 0.1, "B.y": 2}, {"stop": 1.2})


def test_a_csv_of_cases_gives_one_case_per_row_typed_like_ambex_run_set(ssp, tmp_path):
    from ambex.sweep import SweepError, plan, read_case_file
    path = tmp_path / "cases.csv"
    path.write_text("BiasCurrent.i_bias,BearingPedestal.n_balls\n0.5,9\n1.5,10\n0.5,9\n")
    jobs = plan(ssp, read_case_file(path), stop_time=0.1).jobs
    assert [j.parameters for j in jobs] == [{"BiasCurrent.i_bias": 0.5, "BearingPedestal.n_balls": 9},
                                            {"BiasCurrent.i_bias": 1.5, "BearingPedestal.n_balls": 10}]
    assert isinstance(jobs[0].parameters["BearingPedestal.n_balls"], int)  # an FMI Integer stays one
    path.write_text("BiasCurrent.i_bias,BearingPedestal.n_balls\n0.5,9.5\n")
    with pytest.raises(SweepError, match="'9.5' is not a valid Integer"):
        plan(ssp, read_case_file(path), stop_time=0.1)


# ------------------------------------------------------------------------------------ a LocalCluster
CURRENTS = [0.0, 1.0, 10.0]   # 10 A pulls the rotor onto magnet 1: the AMB FMU refuses the closed gap
FEATURES = BearingFeatures(window_start=0.05, noise_rms=0.05)


@pytest.fixture(scope="module")
def client():
    """A real LocalCluster of two worker processes (as `ambex sweep` starts), shared by the tests below."""
    from ambex.sweep import runner
    c, cluster = runner.connect(None, 2)
    yield c
    runner.close(c, cluster)


@pytest.fixture(scope="module")
def local_sweep(ssp, client, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "study"
    design = Design(tuple(parse_vary(["BiasCurrent.i_bias=" + ",".join(map(str, CURRENTS))])))
    kwargs = dict(stop_time=0.1, features=FEATURES, series=["BearingPedestal.a_y_p"])
    summary = run_sweep(ssp, design, out, client=client, progress=False, **kwargs)
    return out, design, kwargs, summary


def test_a_local_cluster_sweep_records_every_case_and_the_failing_one_with_its_message(local_sweep):
    out, design, _, summary = local_sweep
    assert (summary.total, summary.ran, summary.ok, summary.failed) == (3, 3, 2, 1)
    df = read_results(out).set_index("BiasCurrent.i_bias")
    assert sorted(df.index) == CURRENTS
    assert list(df["status"]) == ["ok" if i < 10 else "failed" for i in df.index]
    err = df.loc[10.0, "error"]
    assert "AmbActuator" in err and "gap1" in err and "outside its allowed range" in err
    assert df.loc[10.0, "rms_m_s2"] != df.loc[10.0, "rms_m_s2"]  # NaN: no features for a failed case
    # 1800 rpm is the system's shaft speed: the features' f_r is 30 Hz, and the FMUs ran in worker processes.
    assert (df.loc[[0.0, 1.0], "shaft_hz"] == 30.0).all()
    assert all(w.startswith("tcp://127.0.0.1:") for w in df["worker"])
    assert (df["worker_pid"] != os.getpid()).all()
    meta = json.loads((out / "sweep.json").read_text())
    assert set(meta["system"]["components"]) == {"BearingPedestal", "AmbActuator", "BiasCurrent"}
    assert all(c["guid"] and c["sha256"] for c in meta["system"]["components"].values())
    assert sorted(meta["case_ids"]) == sorted(df["case_id"])
    import polars as pl
    assert pl.read_parquet(str(out / "cases" / "*.parquet")).height == 3


def test_a_case_of_the_sweep_equals_ambex_run_of_that_case_bit_for_bit(local_sweep, ssp, tmp_path):
    out, _, _, _ = local_sweep
    run_dir = tmp_path / "run"
    assert main(["run", str(ssp), "--set", "BiasCurrent.i_bias=1", "--stop-time", "0.1", "--record",
                 "BearingPedestal.a_y_p", "--out", str(run_dir), "--quiet"]) == 0
    data = np.loadtxt(run_dir / "results.csv", delimiter=",", skiprows=1)  # %.17g: the same doubles
    df = read_results(out).set_index("BiasCurrent.i_bias")
    series = read_series(out, df.loc[1.0, "case_id"])
    assert series["time"].dtype == np.float64
    assert np.array_equal(series["time"].to_numpy(), data[:, 0])
    assert np.array_equal(series["BearingPedestal.a_y_p"].to_numpy(), data[:, 1])
    # The same features from `ambex run`'s arrays: every number identical.
    from ambex.engine.observers import Results
    meta = json.loads((run_dir / "results.json").read_text())
    features = FEATURES(Results(["time", "BearingPedestal.a_y_p"], data, meta["units"], meta))
    for name, value in features.items():
        got = df.loc[1.0, name]
        assert got == value or (value is None and got != got), name


def test_rerunning_skips_the_done_cases_and_retry_failed_reruns_only_the_failed_one(local_sweep, ssp, client):
    out, design, kwargs, _ = local_sweep
    before = read_results(out).set_index("case_id")
    again = run_sweep(ssp, design, out, client=client, progress=False, **kwargs)
    assert (again.skipped, again.ran) == (3, 0)
    retried = run_sweep(ssp, design, out, client=client, progress=False, retry_failed=True, **kwargs)
    assert (retried.skipped, retried.ran, retried.failed) == (2, 1, 1)
    after = read_results(out).set_index("case_id")
    assert sorted(after.index) == sorted(before.index)  # each case once
    failed = before.index[before["status"] == "failed"][0]
    assert after.loc[failed, "finished"] > before.loc[failed, "finished"]
    ok = before.index[before["status"] == "ok"]
    assert (after.loc[ok, "finished"] == before.loc[ok, "finished"]).all()


def test_an_out_folder_of_another_study_is_refused_saying_what_differs(local_sweep, ssp, capsys):
    out, _, _, _ = local_sweep
    before = _snapshot(out)
    rc = main(["sweep", str(ssp), "--vary", "BiasCurrent.i_bias=0.0,1.0,10.0", "--stop-time", "0.2", "--window-start",
               "0.05", "--noise", "0.05", "--series", "BearingPedestal.a_y_p", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert "holds another study" in err and "settings" in err and "design" not in err
    assert _snapshot(out) == before


# ----------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("vary, words", [
    ("Nope.x=0,1", ["no component named 'Nope'"]),
    ("BiasCurrent.nope=0,1", ["no variable 'nope'"]),
    ("BiasCurrent.i_bias=1:1:3", ["empty or reversed range"]),
    ("BiasCurrent.i_bias=2:0:3", ["empty or reversed range"]),
    ("BiasCurrent.i_bias=0,abc", ["'abc' is not a valid Real"]),
    ("BiasCurrent.i_bias=0:x:3", ["'x' is not a number"]),
    ("BiasCurrent.i_bias=0,nan", ["not a finite number"]),
    ("BearingPedestal.f_BPFI=1,2", ["calculatedParameter"]),
    ("AmbActuator.i1=0,1", ["driven by the connection BiasCurrent.i1 -> AmbActuator.i1"]),
    ("BiasCurrent.i_bias=uniform(0,2)", ["--design lhs"]),
    ("BiasCurrent.i_bias=0,1 --signal BearingPedestal.a_z_p", ["cannot record BearingPedestal.a_z_p"]),
    ("BiasCurrent.i_bias=0,1 --set BiasCurrent.i_bias=1", ["both varied and set to one value"]),
    ("BiasCurrent.i_bias=0,1 --set bearing=1234", ["BearingPedestal.bearing: 1234 is outside the range its "
                                                   "modelDescription declares: [6205, 61901]"]),
    ("BiasCurrent.i_bias=0,1 --set nope=1", ["no component has a parameter 'nope'"]),
    ("BiasCurrent.i_bias=0,1 --window-start 0.5", ["analysis window starts at 0.5 s, outside the run"]),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(ssp, tmp_path, capsys, vary, words):
    out = tmp_path / "sw"
    vary, *more = vary.split(" ")
    rc = main(["sweep", str(ssp), "--vary", vary, *more, "--stop-time", "0.1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("ambex sweep: ")
    assert all(w in err for w in words), err
    assert not out.exists()


def test_a_dry_run_lists_the_cases_and_writes_nothing(ssp, tmp_path, capsys):
    out = tmp_path / "sw"
    assert main(["sweep", str(ssp), "--vary", "BiasCurrent.i_bias=0:1:3", "--vary", "BearingPedestal.shaft_speed=600,1800",
                 "--stop-time", "0.1", "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "6 cases: 0 already done, 6 would run" in text
    assert "BiasCurrent.i_bias=0.5, BearingPedestal.shaft_speed=1800.0" in text
    assert not out.exists()


def test_a_setting_without_a_component_goes_to_every_component_with_that_parameter(ssp, tmp_path):
    """As `ambex run --set`: bearing=6205 reaches BearingPedestal, the only component of the default system
    that declares `bearing`, and becomes part of the plan's fixed settings."""
    from ambex.sweep.api import plan
    from ambex.sweep.design import Design, parse_vary

    p = plan(ssp, Design(tuple(parse_vary(["BiasCurrent.i_bias=0,1"]))), stop_time=0.1, fixed={"bearing": "6205"})
    assert {job.fixed["BearingPedestal.bearing"] for job in p.jobs} == {6205} and len(p.jobs) == 2


def test_a_folder_that_is_not_a_sweep_is_not_touched(ssp, tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    rc = main(["sweep", str(ssp), "--vary", "BiasCurrent.i_bias=0,1", "--stop-time", "0.1", "--out", str(tmp_path),
               "--quiet"])
    assert rc == 2 and "not a sweep folder" in capsys.readouterr().err
    assert _snapshot(tmp_path) == {"notes.txt": b"mine"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_that_does_not_answer_is_reported_within_10_s(ssp, tmp_path, capsys):
    t0 = time.monotonic()
    rc = main(["sweep", str(ssp), "--vary", "BiasCurrent.i_bias=0,1", "--stop-time", "0.1", "--out",
               str(tmp_path / "sw"), "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--quiet"])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "no Dask scheduler answers at tcp://127.0.0.1:" in err
    assert elapsed < 10.0
    assert not (tmp_path / "sw").exists()


# ------------------------------------------------------------------------------ killed and resumed
def _children(pid: int) -> list[int]:
    import psutil
    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _wait_gone(pids, timeout: float) -> list[int]:
    import psutil
    deadline = time.monotonic() + timeout
    alive = list(pids)
    while alive and time.monotonic() < deadline:
        alive = [p for p in alive if psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
        time.sleep(0.1)
    return alive


def _case_files(out: Path) -> list[Path]:
    return sorted((out / "cases").glob("*.parquet")) if (out / "cases").is_dir() else []


def test_a_sweep_killed_with_sigkill_midway_resumes_and_has_every_case_exactly_once(ssp, tmp_path, capsys):
    out = tmp_path / "sw"
    n = 8
    cmd = [sys.executable, "-m", "ambex.cli", "sweep", str(ssp), "--vary", f"BiasCurrent.i_bias=0:1:{n}",
           "--stop-time", "0.3", "--no-features", "--series", "BearingPedestal.a_y_p", "--workers", "1",
           "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while len(_case_files(out)) < 3 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        workers = _children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        # The local cluster's worker processes go with the command that started them.
        assert _wait_gone(workers, 20) == []
    finally:
        if proc.poll() is None:
            proc.kill()
    first = read_results(out).set_index("case_id")
    k = len(first)
    assert 3 <= k < n
    assert not [p for p in (out / "cases").iterdir() if not p.name.startswith(".") and p.suffix != ".parquet"]
    # The same command again (in this process: it starts its own local cluster all the same).
    assert main(cmd[3:-1]) == 0
    assert f"{n} cases: {k} already done, {n - k} run now ({n - k} ok, 0 failed)" in capsys.readouterr().out
    final = read_results(out).set_index("case_id")
    assert len(final) == n and final.index.is_unique
    assert sorted(final["BiasCurrent.i_bias"]) == list(np.linspace(0, 1, n))
    assert sorted(final.index) == sorted(json.loads((out / "sweep.json").read_text())["case_ids"])
    # The cases done before the kill were not run again.
    assert (final.loc[first.index, "finished"] == first["finished"]).all()
    for cid in final.index:
        assert len(read_series(out, cid)) == int(round(0.3 / 5e-5)) + 1


# ------------------------------------------------------------- a real scheduler and two real workers
def test_a_running_scheduler_with_two_workers_survives_a_worker_killed_midway(ssp, tmp_path):
    import psutil

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([*DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0", "--no-show"], env=ENV, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    out = tmp_path / "sw"
    n = 10
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([*DASK, "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                                           "--no-dashboard"], env=ENV, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True))
        from distributed import Client
        with Client(address, timeout=30) as probe:  # both workers up before the sweep starts
            probe.wait_for_workers(2, timeout=60)
        cmd = [sys.executable, "-m", "ambex.cli", "sweep", str(ssp), "--vary", f"BiasCurrent.i_bias=0:1:{n}",
               "--stop-time", "0.2", "--no-features", "--scheduler", address, "--out", str(out), "--quiet"]
        sweep = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        killed = None
        deadline = time.monotonic() + 120
        while sweep.poll() is None and time.monotonic() < deadline:
            files = _case_files(out)
            if killed is None and len(files) >= 2:
                seen = set(read_results(out)["worker_pid"])
                if len(seen) == 2:
                    # SIGKILL the process of one worker (its nanny then starts a fresh one).
                    killed = int(sorted(seen)[0])
                    psutil.Process(killed).send_signal(signal.SIGKILL)
            time.sleep(0.05)
        stdout, stderr = sweep.communicate(timeout=60)
        assert sweep.returncode == 0, stderr
        assert killed is not None, "the sweep finished before both workers had run a case"
        # What each live worker kept loaded across its cases: one system, each of its three FMUs unpacked once.
        def _kept_loaded() -> dict:  # nested: sent to the workers by value
            import os as os_
            from ambex.engine import fmi
            from ambex.sweep import worker
            return {"pid": os_.getpid(), "systems": len(worker._SYSTEMS), "unpacked_fmus": len(fmi._UNPACKED)}

        with Client(address, timeout=10) as client:
            kept = client.run(_kept_loaded)
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs[::-1]:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    df = read_results(out)
    assert len(df) == n and df["case_id"].is_unique and (df["status"] == "ok").all()
    assert sorted(df["BiasCurrent.i_bias"]) == list(np.linspace(0, 1, n))
    assert killed in set(df["worker_pid"])     # it ran cases before it died ...
    assert len(set(df["worker_pid"])) >= 2     # ... and the others ran the rest
    runs = df["worker_pid"].value_counts()
    busy = [k for k in kept.values() if runs.get(k["pid"], 0) >= 2]
    assert busy, (kept, runs)
    assert all(k == {"pid": k["pid"], "systems": 1, "unpacked_fmus": 3} for k in busy)


def test_the_sweep_machinery_knows_nothing_about_bearings():
    from test_layout import HARNESS, _violations
    forbidden = ("ambex.bearing", "ambex.diagnosis", "ambex.hosts", "ambex_model", "ambex_fmukit")
    assert _violations(HARNESS / "sweep", forbidden) == []


# ------------------------------------------------------------------------------------ ambex study amb-gain
def test_the_gain_tables_compare_each_case_with_0_a_at_the_same_speed_and_dent():
    from ambex.bearing.study import gain_table
    rows = [{"status": "ok", "BearingPedestal.dent_length": d, "BearingPedestal.shaft_speed": n,
             "BiasCurrent.i_bias": i, "v": v}
            for d in (0.0, 2e-4) for n in (600.0, 1800.0) for i, v in ((0.0, 0.5 + n / 1e4), (1.0, 5.0 + n / 1e3))]
    df = pd.DataFrame(rows)
    currents, speeds, diff = gain_table(df, "v")[2e-4]
    assert list(currents) == [0.0, 1.0] and list(speeds) == [600.0, 1800.0]
    assert np.array_equal(diff[0], [0.0, 0.0])
    assert np.allclose(diff[1], [5.6 - 0.56, 6.8 - 0.68])
    _, _, db = gain_table(df, "v", ratio_db=True)[0.0]
    assert np.allclose(db[1], [20.0, 20.0])  # ten times the amplitude: +20 dB


def test_ambex_study_amb_gain_runs_its_grid_and_draws_the_maps(tmp_path, fmu_dir, monkeypatch):
    # The study runs the shipped default system; point it at the session's FMUs.
    from ambex.bearing import study
    monkeypatch.setattr(study, "_system", lambda arg: write_default_ssp(fmu_dir))
    out = tmp_path / "amb"
    assert main(["study", "amb-gain", "--currents", "0,1", "--speeds", "1800", "--dents", "0,0.0002",
                 "--stop-time", "0.2", "--workers", "1", "--out", str(out), "--quiet"]) == 0
    for name in ("amb_gain_indicator.png", "amb_gain_bpfi.png", "amb_gain_healthy.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    df = read_results(out / "sweep")
    assert len(df) == 4 and (df["status"] == "ok").all()
    dent = df[df["BearingPedestal.dent_length"] == 2e-4].set_index("BiasCurrent.i_bias")
    # The paper's claim at its own point: the BPFI envelope peak rises under the AMB force.
    assert dent.loc[1.0, "env_bpfi_m_s2"] > dent.loc[0.0, "env_bpfi_m_s2"]
