"""Cost of one communication step of BearingPedestal.fmu, through fmpy and without FMI.

    python benchmarks/bench_plant_dostep.py [--fmu PATH] [--steps N] [--repeats R]

Builds the FMU from the sources into a temporary folder (or uses --fmu PATH), so the figures are those of
the code as it is.
Communication step H = 5e-5 s, internal RK4 step h_max = 5e-6 s (10 RK4 steps per doStep), the paper's
defaults (dent l = 0.2 mm, 1800 rpm). Prints the median over several repetitions of
  - fmpy's FMU2Slave.doStep (Python wrapper + status check),
  - the raw ctypes function fmu._functions["fmi2DoStep"] (what a C importer pays, plus ctypes),
  - setReal(F_MX, F_MY) + doStep + getReal(a_y_p, dx_sp, dy_sp), one co-simulation step of the plant,
  - the compiled kernel `advance` for the same 10 RK4 steps, without FMI,
and the ratios. Target from the issue: <= 20 us per doStep including the FMI call. No asserts.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

H = 5e-5
H_MAX = 5e-6
TARGET_US = 20.0


def find_or_build(explicit: Path | None, tmp: Path) -> Path:
    if explicit is not None:
        return explicit
    from ambex.bearing.build import FMUS, build_fmu

    source = next(s for s in FMUS if s.model_identifier == "BearingPedestal")
    return build_fmu(source, tmp)


def median_us(func, n: int, repeats: int) -> tuple[float, list[float]]:
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        func(n)
        per_call.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(per_call), per_call


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", type=Path, default=None)
    ap.add_argument("--steps", type=int, default=4000, help="doSteps per repetition")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    with tempfile.TemporaryDirectory(prefix="ambex_bench_") as tmp:
        tmp = Path(tmp)
        path = find_or_build(args.fmu, tmp)
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        unzip = extract(str(path), unzipdir=str(tmp / "unzipped"))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="bench")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["h_max"]], [H_MAX])
        fmu.exitInitializationMode()
        t = [0.0]

        def via_fmpy(n):
            tt = t[0]
            do = fmu.doStep
            for _ in range(n):
                do(tt, H)
                tt += H
            t[0] = tt

        raw = fmu._functions["fmi2DoStep"]  # the ctypes function with its argtypes set by fmpy
        comp = fmu.component

        def via_ctypes(n):
            tt = t[0]
            for _ in range(n):
                if raw(comp, tt, H, 1) > 1:
                    raise RuntimeError(f"fmi2DoStep failed at t = {tt}")
                tt += H
            t[0] = tt

        in_vr = [vr["F_MX"], vr["F_MY"]]
        out_vr = [vr["a_y_p"], vr["dx_sp"], vr["dy_sp"]]

        def cosim_step(n):
            tt = t[0]
            for k in range(n):
                fmu.setReal(in_vr, [0.0, -60.0 - 1e-3 * (k & 7)])
                fmu.doStep(tt, H)
                fmu.getReal(out_vr)
                tt += H
            t[0] = tt

        # warm-up: compile/load the kernel, settle the caches
        via_fmpy(2000)
        results = {}
        results["fmpy FMU2Slave.doStep"] = median_us(via_fmpy, args.steps, args.repeats)
        results["raw ctypes fmi2DoStep"] = median_us(via_ctypes, args.steps, args.repeats)
        results["setReal(2) + doStep + getReal(3)"] = median_us(cosim_step, args.steps, args.repeats)
        a_y_p = fmu.getReal([vr["a_y_p"]])[0]
        fmu.terminate()
        fmu.freeInstance()

    # The same 10 RK4 steps without FMI, in this process.
    from ambex_model import dynamics as dyn
    from ambex_model.parameters import plant_from_named

    plant = plant_from_named({})
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(plant.geometry.n_balls)
    y = np.array([0.0, -7.3e-6, 0.0, -2.09e-6, 0.0, 0.0, 0.0, 0.0])
    out = np.empty(dyn.O_SIZE)
    amb = np.zeros(0)
    n_sub, h = dyn.substeps(H, H_MAX)
    tk = [0.0]

    def kernel(n):
        tt = tk[0]
        adv = dyn.advance
        for _ in range(n):
            adv(y, tt, n_sub, h, p, defects, balls, amb, 0.0, 0.0, out)
            tt += H
        tk[0] = tt

    kernel(2000)
    results["kernel advance (no FMI)"] = median_us(kernel, args.steps, args.repeats)

    print(f"BearingPedestal.fmu: {path}")
    print(f"H = {H:g} s, h_max = {H_MAX:g} s ({n_sub} RK4 steps per doStep), {args.repeats} x {args.steps} steps,"
          f" median of the repetitions; python {sys.version.split()[0]}")
    kernel_us = results["kernel advance (no FMI)"][0]
    for name, (med, runs) in results.items():
        spread = f"min {min(runs):.2f} max {max(runs):.2f}"
        print(f"  {name:36s} {med:8.2f} us/step   ({spread})   x{med / kernel_us:5.2f} of the kernel")
    dostep = results["fmpy FMU2Slave.doStep"][0]
    raw_us = results["raw ctypes fmi2DoStep"][0]
    print(f"  FMI overhead per doStep: {raw_us - kernel_us:.2f} us (raw ctypes), {dostep - kernel_us:.2f} us (fmpy)")
    verdict = "meets" if dostep <= TARGET_US else "misses"
    print(f"  target <= {TARGET_US:g} us per doStep including the FMI call: {verdict} it "
          f"(fmpy {dostep:.2f} us, raw {raw_us:.2f} us)")
    print(f"  last a_y_p = {a_y_p:.6g} m/s2 (finite: {np.isfinite(a_y_p)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
