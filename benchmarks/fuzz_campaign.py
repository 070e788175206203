"""A longer fuzzing campaign of the five FMUs than CI runs (tests/test_fuzz_fmus.py with more programs).

    python benchmarks/fuzz_campaign.py [PROGRAMS_PER_FMU]      (default 2000)

Random programs (parameters, inputs, step sizes, call orders, edited FMU states) run in worker processes;
the test fails, with the shrunk program, on a host crash, an fmi2Fatal, a non-finite value returned with
fmi2OK or a refused call that changed the outputs. Prints the programs run and the wall time.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
root = Path(__file__).resolve().parents[1]
t0 = time.perf_counter()
code = subprocess.call([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(root / "tests" /
                        "test_fuzz_fmus.py")], env={**os.environ, "AMBEX_FUZZ_EXAMPLES": str(n)}, cwd=root)
print(f"{5 * n} programs ({n} per FMU) in {time.perf_counter() - t0:.0f} s: "
      f"{'no failure' if code == 0 else 'FAILED (see above)'}")
sys.exit(code)
