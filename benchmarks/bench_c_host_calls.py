"""Per-call cost of the Python-built FMUs in a host that is not Python, before and after the thread-state fix.

    python benchmarks/bench_c_host_calls.py [--steps N] [--repeats R]

The host is tests/c_host/fmi2_host.c (dlopen, a Jacobi master, no Python of its own), stepping in a
second host thread as tool masters do. "before" is the status shim built with pythonfmu's own behaviour
(AMBEX_SHIM_PER_CALL_THREAD_STATE: every FMI call of a thread without a Python thread state creates one
and deletes it again); "after" is the shim as shipped (one lasting thread state per host thread).
Prints, for each, the median over the repeats of
  - a probe FMU with nothing to compute (its doStep and getReal are pure call overhead): us per FMI
    call and how many Python thread states its calls ran in;
  - the paper's system (the three FMUs of ambex.ssp, 200 steps of 50 us): ms per communication step;
and the before/after ratios. Builds everything into a temporary folder. No asserts.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from fmi2_c_host import build_host, python_env, run_host, script, unpack  # noqa: E402
from fmu_factory import THREAD_STATE_PROBE, build_test_fmu  # noqa: E402

from ambex.fmubuild.shim import compile_shim, default_libpython  # noqa: E402


def shim_variant(fmu, per_call: bool) -> None:
    compile_shim(fmu.unzip_dir / "binaries" / "linux64" / f"{fmu.model_identifier}.so", default_libpython(),
                 per_call_thread_state=per_call)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="probe FMU steps per run (default 2000)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    from ambex.bearing.build import FMUS, build_fmu
    from ambex.bearing.systems import DEFAULT_CONNECTIONS, default_system

    with tempfile.TemporaryDirectory(prefix="ambex_bench_host_") as tmp:
        tmp = Path(tmp)
        host = build_host(tmp)
        probe_fmu = build_test_fmu(THREAD_STATE_PROBE, "ThreadStateProbe", tmp / "probe")
        for source in FMUS[:3]:
            build_fmu(source, tmp / "fmus")
        system = default_system(tmp / "fmus")
        env = python_env()
        figures = {}
        for label, per_call in (("before", True), ("after", False)):
            probe = unpack("ThreadStateProbe", probe_fmu, tmp / label)
            shim_variant(probe, per_call)
            probe_script = script([probe], record=["ThreadStateProbe.thread_state_id"], stop_time=args.steps * 0.1,
                                  step_size=0.1, threads=1)
            fmus = [unpack(c.name, c.fmu_path, tmp / label) for c in system.components]
            for fmu in fmus:
                shim_variant(fmu, per_call)
            paper_script = script(fmus, starts={c.name: c.parameters for c in system.components},
                                  connections=DEFAULT_CONNECTIONS, stop_time=0.01, step_size=5e-5, threads=1)
            per_call_us, per_step_ms, states = [], [], None
            for _ in range(args.repeats):
                run = run_host(host, probe_script, env)
                seconds, calls = run.seconds_and_calls()
                per_call_us.append(1e6 * seconds / calls)
                [(_, states)] = run.records().values()
                run = run_host(host, paper_script, env)
                seconds, _ = run.seconds_and_calls()
                per_step_ms.append(1e3 * seconds / 200)
            figures[label] = (statistics.median(per_call_us), statistics.median(per_step_ms), states)
            print(f"{label:>6}: probe FMU {figures[label][0]:8.2f} us per FMI call, its {args.steps} getReal calls saw "
                  f"{states} Python thread state(s); paper system {figures[label][1]:7.3f} ms per step")
        b, a = figures["before"], figures["after"]
        print(f" ratio: per call {b[0] / a[0]:.1f}x, per step of the paper system {b[1] / a[1]:.1f}x (before / after)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
