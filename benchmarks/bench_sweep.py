"""Throughput of `ambex sweep` on a LocalCluster: cases per minute with 1 and 2 workers, per-case overhead,
memory per worker, and what keeping the FMUs loaded between cases costs (re-instantiate vs fmi2Reset).

    python benchmarks/bench_sweep.py [--cases N] [--stop-time T]

Uses build/fmus/ambex.ssp (built if missing). Each case is the default system with its own bias current,
recording the pedestal acceleration, with the bearing features (noise 0.05 m/s2). Throughput is measured
between the first and the last case to finish (cluster start-up and the first case of each worker, which
loads the FMUs and the numba cache, excluded). The per-case overhead compares the sweep's time per case
(1 worker) with the same case run warm in this process through the public API plus its features, i.e.
what one `ambex run` of the case costs without Python start-up. The machine is shared: compare the ratios
of one run. Goals from issue 10: 2 workers >= 1.8x one; overhead <= 10 %. No asserts.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path


def jobs_for(ssp: Path, n: int, stop: float, offset: float, features):
    from ambex.sweep import Design, parse_vary, plan
    spec = "BiasCurrent.i_bias=" + ",".join(repr(offset + k / n) for k in range(n))
    return plan(ssp, Design(tuple(parse_vary([spec]))), stop_time=stop, features=features).jobs


def sweep_rate(ssp: Path, workers: int, n: int, stop: float, offset: float, features) -> dict:
    import psutil
    from ambex.sweep import runner

    jobs = jobs_for(ssp, n, stop, offset, features)
    client, cluster = runner.connect(None, workers)
    import tempfile
    from ambex.sweep import ResultStore
    tmp = tempfile.TemporaryDirectory()
    store = ResultStore(tmp.name, {"BiasCurrent.i_bias": "float64", **features.columns()})
    # Warm every worker (FMUs unpacked and loaded, numba cache read) with one case each first, and this
    # process's writer (pyarrow imported).
    warm = jobs_for(ssp, workers, stop, offset + 5.0, features)
    runner.run_jobs(client, warm, lambda job, res: store.write_case({**job.parameters, **res["row"]}))
    case_walls, case_cpus = [], []

    def on_result(job, res):
        case_walls.append(res["row"]["wall_time_s"])
        case_cpus.append(res["row"]["cpu_time_s"])
        store.write_case({**job.parameters, **res["row"]}, res["series"])  # as run_sweep does

    t0, c0 = time.perf_counter(), time.process_time()
    runner.run_jobs(client, jobs, on_result)
    total = time.perf_counter() - t0
    # This process: the local cluster's scheduler, the client and the Parquet writer.
    client_cpu = (time.process_time() - c0) / n
    tmp.cleanup()
    rss = client.run(lambda: psutil.Process().memory_info().rss)
    runner.close(client, cluster)
    return {"workers": workers, "cases": n, "wall_s": total, "cases_per_min": 60.0 * n / total,
            "mean_case_wall_s": statistics.mean(case_walls), "mean_case_cpu_s": statistics.mean(case_cpus),
            "cores_used": sum(case_cpus) / total, "client_cpu_per_case_s": client_cpu, "rss_mib": [v / 2 ** 20 for v in rss.values()]}


def warm_single(ssp: Path, stop: float, features, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time [s] of one case run warm in this process (set, run, features)."""
    from ambex.sweep.worker import prepare
    job = jobs_for(ssp, 2, stop, 0.3, features)[0]
    walls, cpus = [], []
    for _ in range(repeats + 1):
        t0, c0 = time.perf_counter(), time.process_time()
        res = prepare(job).run(**job.run)
        features(res)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls[1:]), statistics.median(cpus[1:])


def command_run(ssp: Path, stop: float) -> float:
    """Wall time [s] of `ambex run` of one case as a command (Python start-up, imports, FMU loading included)."""
    import subprocess
    import sys
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ambex.cli", "run", str(ssp), "--set", "BiasCurrent.i_bias=0.3",
                        "--stop-time", str(stop), "--record", "BearingPedestal.a_y_p", "--out", tmp, "--quiet"],
                       check=True)
        return time.perf_counter() - t0


def reset_vs_instantiate(ssp: Path, repeats: int = 30) -> dict:
    """Per FMU of the system: ms for fmi2Instantiate + setup + fmi2FreeInstance, and for fmi2Reset."""
    from ambex.engine.fmi import FmuComponent
    from ambex.engine.simulation import load_system
    out = {}
    for comp in load_system(ssp).system.components:
        c = FmuComponent(comp.name, comp.fmu_path)
        c.instantiate()
        c.terminate_and_free()
        t0 = time.perf_counter()
        for _ in range(repeats):
            c.instantiate()
            c.call("setupExperiment", 0.0, None, 0.0, 1.0)
            c.terminate_and_free()
        inst = (time.perf_counter() - t0) / repeats * 1e3
        c.instantiate()
        t0 = time.perf_counter()
        for _ in range(repeats):
            c._instance.reset()
            c.call("setupExperiment", 0.0, None, 0.0, 1.0)
        reset = (time.perf_counter() - t0) / repeats * 1e3
        c.terminate_and_free()
        out[comp.name] = (inst, reset)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--stop-time", type=float, default=0.4)
    args = ap.parse_args()

    from ambex.bearing.build import default_ssp_path
    from ambex.bearing.features import BearingFeatures
    ssp = default_ssp_path(build_if_missing=True)
    features = BearingFeatures(window_start=args.stop_time / 2, noise_rms=0.05)

    single, single_cpu = warm_single(ssp, args.stop_time, features, repeats=5)
    one = sweep_rate(ssp, 1, args.cases, args.stop_time, 0.0, features)
    two = sweep_rate(ssp, 2, args.cases, args.stop_time, 0.01, features)
    fmus = reset_vs_instantiate(ssp)
    command = command_run(ssp, args.stop_time)
    print(f"load average now: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"case: default system, {args.stop_time:g} s at H = 5e-5 s, features with noise; {args.cases} cases per sweep")
    print(f"one case, warm, in this process (set + run + features): wall {single * 1e3:.0f} ms, CPU {single_cpu * 1e3:.0f} ms")
    for r in (one, two):
        print(f"{r['workers']} worker(s): {r['cases_per_min']:.0f} cases/min ({r['wall_s']:.1f} s for {r['cases']}); "
              f"per case on its worker: wall {r['mean_case_wall_s'] * 1e3:.0f} ms, CPU {r['mean_case_cpu_s'] * 1e3:.0f} ms; "
              f"cores the workers got: {r['cores_used']:.2f}; scheduler + client + writer CPU per case "
              f"{r['client_cpu_per_case_s'] * 1e3:.0f} ms; RSS per worker "
              f"{', '.join(f'{m:.0f}' for m in r['rss_mib'])} MiB")
    print(f"speed-up 2 workers / 1 worker: {two['cases_per_min'] / one['cases_per_min']:.2f}x (goal >= 1.8x)")
    # On an idle machine with as many cores as workers, the workers share the cores with this process:
    # 2 cores give 2 / (case CPU + 2 x this process's CPU per case) cases per second.
    c_case, c_here = two["mean_case_cpu_s"], two["client_cpu_per_case_s"]
    print(f"expected on 2 idle cores from CPU times: 2 workers {2 / (c_case + 2 * c_here):.2f} cases/s against "
          f"1 worker {1 / max(c_case, one['mean_case_cpu_s']):.2f}; ratio "
          f"{(2 / (c_case + 2 * c_here)) * max(c_case, one['mean_case_cpu_s']):.2f}x")
    per_case = 60.0 / one["cases_per_min"]
    print(f"1 worker: {per_case * 1e3:.0f} ms per case in the sweep vs {single * 1e3:.0f} ms warm here: "
          f"{(per_case / single - 1) * 100:+.1f} % (goal <= 10 %); CPU per case on the worker vs here: "
          f"{(one['mean_case_cpu_s'] / single_cpu - 1) * 100:+.1f} %; sweep wall per case vs the worker's own: "
          f"{(per_case / one['mean_case_wall_s'] - 1) * 100:+.1f} %")
    print(f"`ambex run` of one case as a command (no features): {command:.2f} s")
    for name, (inst, reset) in fmus.items():
        print(f"{name}: instantiate + setup + free {inst:.2f} ms, reset + setup {reset:.2f} ms")


if __name__ == "__main__":
    main()
