"""Peak memory of `ambex run default` (all outputs recorded) against the run's length; prints the growth law.

    python benchmarks/bench_long_run.py [T ...]      (simulated seconds; default 1 4 16; the issue's 120 works too)

Each run is a fresh `ambex run` process; its peak RSS comes from wait4. The rows go to disk and are not kept,
so the peak should not depend on T; keeping them would cost 20,000 rows/s x (columns x 8 B).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak_rss(stop_time: float, out: Path) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "ambex.cli", "run", "default", "--stop-time", repr(stop_time),
                             "--quiet", "--out", str(out)], stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(proc.stderr.read().decode())
    width = len((out / "results.csv").open().readline().split(","))
    return usage.ru_maxrss / 1024, time.perf_counter() - t0, width


def main(lengths: list[float]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for T in lengths:
            mb, wall, width = peak_rss(T, Path(tmp) / f"run{T:g}")
            rows.append((T, mb, wall, width))
            print(f"T = {T:6g} s  peak RSS {mb:7.1f} MB  wall {wall:6.1f} s  ({width} columns)", flush=True)
    (t0, m0, _, width), (t1, m1, _, _) = rows[0], rows[-1]
    kept = (t1 - t0) / 5e-5 * width * 8 / 2**20
    print(f"growth {m1 - m0:+.1f} MB from {t0:g} s to {t1:g} s ({(m1 - m0) / (t1 - t0):+.2f} MB per simulated "
          f"second); the rows themselves would be {kept:.0f} MB ({kept / (t1 - t0):.1f} MB/s)")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [1.0, 4.0, 16.0])
