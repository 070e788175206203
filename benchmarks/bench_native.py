"""The native (C) FMUs against the Python (pythonfmu) ones: the default system, 1.2 s at H = 5e-5 s.

    python benchmarks/bench_native.py [--repeats R] [--stop-time T]

Builds both builds into a temporary folder, then measures in the same run (medians of R repetitions; the
machine is shared and noisy, so compare ratios within one run):
  - the ambex master (jacobi, native inner loop) on each build, recording one variable and all outputs;
  - libcosimpy (OSP libcosim) on each build's ambex.ssp, recording one variable;
  - the monolithic reference kernel (no FMU boundary);
  - the cost of each FMI call of one communication step, called through ctypes on the FMU's library
    (minus the cost of a ctypes call that does nothing, fmi2GetTypesPlatform).
Goals of issue 8: real-time factor >= 10 with the native FMUs in the ambex master, and co-simulation <= 1.3x
the monolithic kernel. No asserts.
"""
from __future__ import annotations

import argparse
import ctypes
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


def per_call_us(func, n: int) -> float:
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            func()
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def fmi_call_costs(folder: Path, n: int) -> list[tuple[str, float]]:
    """us per call of the FMI functions one Jacobi step uses (and the FMU-state ones) for one build."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from ambex.engine.fmi import unpacked

    rows = []
    fmus = {}
    for name in ("BearingPedestal", "AmbActuator", "BiasCurrent"):
        path = folder / f"{name}.fmu"
        md = read_model_description(str(path))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unpacked(path)), modelIdentifier=name, instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmus[name] = (fmu, {v.name: v.valueReference for v in md.modelVariables}, md)
    try:
        base = per_call_us(lambda: fmus["BiasCurrent"][0].dll.fmi2GetTypesPlatform(), n)
        rows.append(("ctypes call overhead (subtracted below)", base))
        for name, (fmu, vr, md) in fmus.items():
            dll, c = fmu.dll, fmu.component
            dll.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            clock = [0.0]

            def step(dll=dll, c=c, clock=clock):
                dll.fmi2DoStep(c, clock[0], 5e-5, 1)
                clock[0] += 5e-5
            rows.append((f"{name}: fmi2DoStep(H = 5e-5 s)", per_call_us(step, n) - base))
            outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
            ins = [v.valueReference for v in md.modelVariables if v.causality == "input"]
            for label, refs in ((f"fmi2GetReal x{len(outs)}", outs), ("fmi2GetReal x1", outs[:1])):
                vrs = (ctypes.c_uint * len(refs))(*refs)
                vals = (ctypes.c_double * len(refs))()
                rows.append((f"{name}: {label}", per_call_us(lambda: dll.fmi2GetReal(c, vrs, len(refs), vals), n) - base))
            if ins:
                vrs = (ctypes.c_uint * len(ins))(*ins)
                vals = (ctypes.c_double * len(ins))()
                dll.fmi2GetReal(c, vrs, len(ins), vals)
                rows.append((f"{name}: fmi2SetReal x{len(ins)}",
                             per_call_us(lambda: dll.fmi2SetReal(c, vrs, len(ins), vals), n) - base))
            state = ctypes.c_void_p()
            dll.fmi2GetFMUstate(c, ctypes.byref(state))
            rows.append((f"{name}: fmi2GetFMUstate (reusing the state)",
                         per_call_us(lambda: dll.fmi2GetFMUstate(c, ctypes.byref(state)), n // 10) - base))
            rows.append((f"{name}: fmi2SetFMUstate",
                         per_call_us(lambda: dll.fmi2SetFMUstate(c, state), n // 10) - base))
            size = ctypes.c_size_t()
            dll.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size))
            buf = (ctypes.c_char * size.value)()
            rows.append((f"{name}: fmi2SerializeFMUstate ({size.value} bytes)",
                         per_call_us(lambda: dll.fmi2SerializeFMUstate(c, state, buf, size), n // 10) - base))
            dll.fmi2FreeFMUstate(c, ctypes.byref(state))
    finally:
        for fmu, _, _ in fmus.values():
            fmu.terminate()
            fmu.freeInstance()
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--stop-time", type=float, default=1.2)
    ap.add_argument("--calls", type=int, default=3000, help="calls per FMI-call measurement")
    args = ap.parse_args(argv)
    from ambex.bearing.build import build_all, build_dir
    from ambex.bearing.reference import simulate_reference
    from ambex.engine.simulation import load_system

    stop, h = args.stop_time, 5e-5
    n_steps = round(stop / h)
    with tempfile.TemporaryDirectory() as tmp:
        build_all(Path(tmp), quiet=True, reference=False)
        folders = {b: build_dir(b, Path(tmp)) for b in ("python", "native")}
        results = {}
        one = ["BearingPedestal.a_y_p"]
        for build, folder in folders.items():
            sim = load_system(folder / "ambex.ssp")
            sim.run(stop_time=0.01)  # modules imported, numba cache warm
            results[f"ambex master, {build} FMUs, 1 variable"] = timed(lambda: sim.run(stop_time=stop, record=one),
                                                                        args.repeats)
            results[f"ambex master, {build} FMUs, all outputs"] = timed(lambda: sim.run(stop_time=stop), args.repeats)
        system = load_system(folders["native"] / "ambex.ssp").system
        simulate_reference(system, stop_time=0.01)
        results["monolithic reference kernel (no FMI)"] = timed(lambda: simulate_reference(system, stop_time=stop),
                                                                args.repeats)
        try:
            from ambex.hosts.libcosim import run_libcosim
            for build, folder in folders.items():
                results[f"libcosimpy, {build} FMUs, 1 variable"] = timed(
                    lambda folder=folder: run_libcosim(folder / "ambex.ssp", stop, h, [("BearingPedestal", "a_y_p")]),
                    args.repeats)
        except ImportError as exc:
            print(f"libcosimpy not available: {exc}", file=sys.stderr)

        print(f"default system, {stop:g} s at H = {h:g} s ({n_steps} steps), median of {args.repeats}:")
        for name, wall in results.items():
            print(f"  {name:44s} {wall:7.3f} s   real-time factor {stop / wall:6.2f}   "
                  f"{wall / n_steps * 1e6:6.1f} us/step")
        mono = results["monolithic reference kernel (no FMI)"]
        for build in ("python", "native"):
            print(f"  ambex master {build} / monolithic: {results[f'ambex master, {build} FMUs, 1 variable'] / mono:.2f}x")
        print(f"  python / native in the ambex master: "
              f"{results['ambex master, python FMUs, 1 variable'] / results['ambex master, native FMUs, 1 variable']:.1f}x")
        if "libcosimpy, native FMUs, 1 variable" in results:
            print(f"  python / native in libcosimpy: "
                  f"{results['libcosimpy, python FMUs, 1 variable'] / results['libcosimpy, native FMUs, 1 variable']:.1f}x")
        for build, folder in folders.items():
            print(f"FMI calls, {build} build (us per call, ctypes overhead subtracted):")
            for name, us in fmi_call_costs(folder, args.calls):
                print(f"  {name:50s} {us:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
