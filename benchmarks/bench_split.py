"""Wall time of the split plant (Bearing.fmu + Pedestal.fmu, "coupled" algorithm) against the combined plant
(BearingPedestal.fmu, Jacobi): the paper's 1.2 s at H = 5e-5 s, both measured in this run.

    python benchmarks/bench_split.py [--fmus DIR] [--repeat N] [--substeps M]

Builds the FMUs into a temporary folder unless --fmus names a folder holding them. Target: ratio <= 5.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    from ambex.bearing.build import FMUS, build_fmu
    from ambex.engine.coupled import Coupled
    from ambex.diagnosis import envelope_spectrum
    from ambex.engine.run import run_system
    from ambex.bearing.reference import rms
    from ambex.bearing.systems import default_system, split_system

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", type=Path, help="folder with the built FMUs (default: build them now)")
    parser.add_argument("--repeat", type=int, default=2, help="runs of each system; the fastest counts")
    parser.add_argument("--substeps", type=int, default=2, help="inner steps per outer step of the coupled group")
    args = parser.parse_args(argv)

    tmp = None
    fmu_dir = args.fmus
    if fmu_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="ambex_bench_")
        fmu_dir = Path(tmp.name)
        for source in FMUS:
            build_fmu(source, fmu_dir)
    h = 5e-5
    cases = (("combined (jacobi)", default_system(fmu_dir), lambda: "jacobi", "BearingPedestal.a_y_p"),
             (f"split (coupled, {args.substeps} substeps)", split_system(fmu_dir),
              lambda: Coupled(substeps=args.substeps), "Pedestal.a_y_p"))
    walls, signals = {}, {}
    for label, system, algorithm, column in cases:
        best = float("inf")
        for _ in range(max(1, args.repeat)):
            t0 = time.perf_counter()
            res = run_system(system, stop_time=1.2, step_size=h, algorithm=algorithm(), record=[column])
            best = min(best, time.perf_counter() - t0)
        walls[label] = best
        signals[label] = res.window(0.6, 1.2)[column]
        print(f"{label:34s} {best:7.2f} s wall for 1.2 s simulated")
    (ref_label, ref), (split_label, a) = signals.items()

    def peak(x):
        f, amp = envelope_spectrum(x, 1.0 / h)
        k = int(np.argmin(np.abs(f - 176.5)))
        return float(np.max(amp[k - 2:k + 3]))

    ratio = walls[split_label] / walls[ref_label]
    print(f"ratio split / combined: {ratio:.2f} (target <= 5)")
    print(f"a_y_p over 0.6-1.2 s: RMS error {abs(rms(a) / rms(ref) - 1):.3%}, BPFI envelope error "
          f"{abs(peak(a) / peak(ref) - 1):.3%}, time-domain error {rms(a - ref) / rms(ref):.3%}")
    if tmp is not None:
        tmp.cleanup()
    return 0 if ratio <= 5.0 else 1


if __name__ == "__main__":
    sys.exit(main())
