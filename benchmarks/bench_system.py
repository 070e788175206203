"""Wall time of the default 3-FMU system (BearingPedestal + AmbActuator + BiasCurrent), 1.2 s at H = 5e-5 s.

    python benchmarks/bench_system.py [--repeats R] [--stop-time T]

Builds fresh FMUs and ambex.ssp into a temporary folder, warms the numba cache, then measures in the same
run (medians of R repetitions, the machine is shared and noisy: compare the ratios):
  - our master, Jacobi, recording all outputs (what `ambex run` does) and recording one variable;
  - our master, Gauss-Seidel and jacobi-classic;
  - libcosimpy (OSP libcosim) running the same ambex.ssp, recording one variable;
  - the monolithic reference (no FMU boundary);
and a per-step cost breakdown of one Jacobi communication step (which FMI calls cost what).
Targets from the issue: real-time factor >= 2 (<= 0.6 s for 1.2 s) and faster than libcosimpy. No asserts.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path


def timed(func, repeats: int) -> float:
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


def per_call_us(func, n: int = 4000) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        func()
    return (time.perf_counter() - t0) / n * 1e6


def breakdown(ssp: Path) -> list[tuple[str, float]]:
    from ambex.engine.simulation import load_system
    from ambex.engine.execution import Execution
    from ambex.engine.run import resolve_record

    ex = Execution(load_system(ssp).system)
    ex.record = resolve_record(ex.components, ["BearingPedestal.a_y_p"])
    ex.initialize(0.0, 1.2)
    rows = []
    try:
        for n, comp in ex.components.items():
            clock = [0.0]

            def step(comp=comp, clock=clock):
                comp.do_step(clock[0], 5e-5)
                clock[0] += 5e-5
            rows.append((f"{n}: doStep", per_call_us(step)))
        for n in ex.names:
            rows.append((f"{n}: getReal x{len(ex.output_buffer(n).names)}",
                         per_call_us(lambda n=n: ex.read_outputs(n, 0.0))))
            if ex.input_buffer(n) is not None:
                rows.append((f"{n}: route + setReal x{len(ex.input_buffer(n).names)}",
                             per_call_us(lambda n=n: ex.set_inputs(n, 0.0))))
    finally:
        ex.terminate()
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--stop-time", type=float, default=1.2)
    args = ap.parse_args(argv)
    from ambex.engine.simulation import load_system
    from ambex.bearing.build import build_all
    from ambex.bearing.reference import simulate_reference

    stop, h = args.stop_time, 5e-5
    with tempfile.TemporaryDirectory() as tmp:
        build_all(Path(tmp), quiet=True, reference=False)
        ssp = Path(tmp) / "ambex.ssp"
        sim = load_system(ssp)
        sim.run(stop_time=0.01)  # numba cache warm, modules imported
        results = {}
        results["ambex jacobi, all outputs"] = timed(lambda: sim.run(stop_time=stop), args.repeats)
        one = ["BearingPedestal.a_y_p"]
        for alg in ("jacobi", "gauss-seidel", "jacobi-classic"):
            results[f"ambex {alg}, 1 variable"] = timed(lambda alg=alg: sim.run(stop_time=stop, algorithm=alg,
                                                                                  record=one), args.repeats)
        results["monolithic reference (no FMI)"] = timed(lambda: simulate_reference(sim.system, stop_time=stop),
                                                         args.repeats)
        try:
            from ambex.hosts.libcosim import run_libcosim
            results["libcosimpy (libcosim), 1 variable"] = timed(
                lambda: run_libcosim(ssp, stop, h, [("BearingPedestal", "a_y_p")]), args.repeats)
        except ImportError as exc:
            print(f"libcosimpy not available: {exc}", file=sys.stderr)
        print(f"default system, {stop:g} s at H = {h:g} s ({round(stop / h)} steps), median of {args.repeats}:")
        for name, wall in results.items():
            print(f"  {name:38s} {wall:7.3f} s   real-time factor {stop / wall:5.2f}   "
                  f"{wall / round(stop / h) * 1e6:6.1f} us/step")
        ours = results["ambex jacobi, 1 variable"]
        if "libcosimpy (libcosim), 1 variable" in results:
            print(f"  libcosimpy / ambex jacobi: {results['libcosimpy (libcosim), 1 variable'] / ours:.2f}x")
        print(f"  ambex jacobi / monolithic: {ours / results['monolithic reference (no FMI)']:.2f}x")
        print("one Jacobi step, cost per call (us):")
        total = 0.0
        for name, us in breakdown(ssp):
            total += us
            print(f"  {name:40s} {us:6.2f}")
        print(f"  {'sum':40s} {total:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
