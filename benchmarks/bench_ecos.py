"""The same run of ambex.ssp in the `ecos` command line and in ecos's Python API (ecospy 0.7.2).

    python benchmarks/bench_ecos.py [--repeats R] [--stop-time T]

Builds fresh FMUs and ambex.ssp into a temporary folder, warms the numba cache, then runs each host R times
in a fresh process (medians; the machine is shared and noisy: compare the ratios), recording a_y_p to
ecos's CSV writer in both:
  - whole process: from starting the process to its exit (loading, initialization, stepping, unloading);
  - stepping: the API's step call timed inside the process; the command line's own figure
    ("simulated T s in W s" in its log, from its first step to its last).
Goal from issue 9: the command line within 1.5x of the API (it was 12x while every FMI call from a thread
Python did not know created a new thread state). No asserts.
"""
from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RECORD = [("BearingPedestal", "a_y_p")]

API_CHILD = """
import sys, tempfile, time
from pathlib import Path
from ambex.engine.ssp import PARAMETER_SET
from ambex.hosts.ecos import _load_ecospy, read_ecos_csv
ssp, stop, h = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
ecospy = _load_ecospy()
ecospy.EcosLib.set_log_level("warn")
with tempfile.TemporaryDirectory() as tmp:
    sim = ecospy.EcosSimulation(step_size=h, ssp_path=ssp)
    sim.add_csv_writer(str(Path(tmp) / "r.csv"), identifiers=["BearingPedestal::a_y_p"])
    sim.init(0.0, PARAMETER_SET)
    t0 = time.perf_counter()
    sim.step(round(stop / h))
    print(f"STEPPING {time.perf_counter() - t0:.6f}")
    sim.terminate()
    sim.free()
    assert len(read_ecos_csv(Path(tmp) / "r.csv", [("BearingPedestal", "a_y_p")])["time"]) == round(stop / h) + 1
"""

def api_run(ssp: Path, stop: float, h: float) -> tuple[float, float]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", API_CHILD, str(ssp), repr(stop), repr(h)], capture_output=True,
                          text=True, check=True)
    wall = time.perf_counter() - t0
    return wall, float(re.search(r"STEPPING ([\d.]+)", proc.stdout).group(1))


def cli_run(ssp: Path, stop: float, h: float) -> tuple[float, float]:
    from ambex.engine.ssp import PARAMETER_SET
    from ambex.hosts.ecos import run_ecos_cli

    t0 = time.perf_counter()
    run = run_ecos_cli(ssp, stop, h, RECORD, parameter_set=PARAMETER_SET, log_level="info")
    wall = time.perf_counter() - t0
    stepping = re.findall(r"simulated [\d.]+s in ([\d.]+)s", run.log)
    return wall, float(stepping[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--stop-time", type=float, default=0.6)
    args = ap.parse_args(argv)
    from ambex.bearing.build import build_all
    from ambex.engine.simulation import load_system

    stop, h = args.stop_time, 5e-5
    with tempfile.TemporaryDirectory() as tmp:
        build_all(Path(tmp), quiet=True)
        ssp = Path(tmp) / "ambex.ssp"
        load_system(ssp).run(stop_time=0.01)  # numba cache warm
        rows = {}
        for name, run in (("ecos Python API", api_run), ("ecos command line", cli_run)):
            samples = [run(ssp, stop, h) for _ in range(args.repeats)]
            rows[name] = (statistics.median(s[0] for s in samples), statistics.median(s[1] for s in samples))
        n = round(stop / h)
        print(f"ambex.ssp, {stop:g} s at H = {h:g} s ({n} steps), median of {args.repeats}:")
        print(f"  {'':20s} {'whole process':>14s} {'stepping':>10s} {'us/step':>8s}")
        for name, (wall, stepping) in rows.items():
            print(f"  {name:20s} {wall:12.3f} s {stepping:8.3f} s {stepping / n * 1e6:8.1f}")
        (wa, sa), (wc, sc) = rows["ecos Python API"], rows["ecos command line"]
        print(f"  command line / API: whole process {wc / wa:.2f}x, stepping {sc / sa:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
