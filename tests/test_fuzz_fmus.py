"""Fuzzing every FMU with hypothesis: random parameters, inputs, step sizes, call orders and edited states.

The programs run in a worker process per FMU (fuzz_worker.py), so that a crash of the host is seen as
such. What must hold for every program (the README's guarantees for FMUs):
- the host survives; no call returns or logs fmi2Fatal;
- a getReal that returns fmi2OK returns finite numbers only;
- a set or a state restore that is refused changes no output.
AMBEX_FUZZ_EXAMPLES sets the number of programs per FMU (default 40; benchmarks/fuzz_campaign.py runs
a longer campaign). Both builds are fuzzed (FMU_BUILDS, see conftest.py); edited states are edited in
each build's own format (fuzz_worker.edited).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

hypothesis = pytest.importorskip("hypothesis")  # a test dependency (pyproject's test extra)
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

EXAMPLES = int(os.environ.get("AMBEX_FUZZ_EXAMPLES", "40"))
WORKER = Path(__file__).with_name("fuzz_worker.py")
FMUS = ("BearingPedestal", "AmbActuator", "BiasCurrent", "Bearing", "Pedestal")
FMU_BUILDS = ("python", "native")

EXTREME_REALS = [0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 5e-324, 1e300, -1e300, 1e160, 1e-9, math.nan, math.inf,
                 -math.inf, 2.0**53, 1e-6]
EXTREME_INTS = [0, 1, -5, 2, 3, 9, 10, 200, 201, 2**31 - 1, -2**31, 10_000_000]
STEPS = [5e-5, 1e-4, 1e-3, 0.0, -1e-4, math.nan, math.inf, 1e-12, 0.5, 50.0, 1e30]


def _value(v):
    start = v.start
    if v.type == "Boolean":
        return st.booleans()
    if v.type == "Integer":
        base = int(start) if start is not None else 1
        return st.one_of(st.sampled_from(EXTREME_INTS), st.integers(min_value=base - 3, max_value=base + 3))
    base = float(start) if start not in (None, "") else 0.0
    scaled = st.floats(min_value=-4.0, max_value=4.0).map(lambda f: base * 10.0**f if base else f * 1e-3)
    return st.one_of(st.sampled_from(EXTREME_REALS), scaled, st.floats(allow_nan=True, allow_infinity=True))


def program(md):
    settable = [v for v in md.modelVariables if v.causality in ("parameter", "input")]
    names = [v.name for v in md.modelVariables if v.causality in ("parameter", "input", "output")] + ["time"]
    set_op = st.sampled_from(settable).flatmap(lambda v: _value(v).map(lambda x: ["set", v.name, x]))
    edit = st.one_of(
        st.sampled_from(names).map(lambda n: ["drop", n]),
        st.tuples(st.sampled_from(names + ["ys", "y", "yp", "out", "acc", "step", "__class__"]),
                  st.one_of(st.sampled_from(EXTREME_REALS[:10] + EXTREME_INTS), st.text(max_size=3), st.none()))
        .map(lambda kv: ["put", kv[0], kv[1]]),
        st.tuples(st.sampled_from(["ys", "y", "yp", "out", "acc"]),
                  st.lists(st.sampled_from(EXTREME_REALS[:12]), max_size=10)).map(lambda kv: ["array", *kv]),
    )
    op = st.one_of(
        set_op, set_op,
        st.sampled_from([["enter"], ["exit"], ["terminate"], ["get"], ["save"], ["get"]]),
        st.tuples(st.one_of(st.none(), st.none(), st.sampled_from([0.0, 1e-3, math.nan, math.inf, -1.0])),
                  st.sampled_from(STEPS)).map(lambda th: ["step", th[0], th[1]]),
        st.integers(0, 3).map(lambda k: ["restore", k]),
        st.tuples(st.integers(0, 3), edit).map(lambda ke: ["restore_edited", ke[0], ke[1]]),
        st.sampled_from([0.0, 1.0, -1.0, math.nan, math.inf]).map(lambda t: ["setup", t]),
    )
    # Mostly the usual order with random calls in between, so that stepping is reached often.
    prologue = st.sampled_from([[["setup", 0.0], ["enter"]], [["setup", 0.0]], []])
    middle = st.lists(op, max_size=6)
    tail = st.lists(op, max_size=10)
    return st.tuples(prologue, middle, tail).map(
        lambda p: p[0] + p[1] + [["exit"], ["get"], ["step", None, 5e-5], ["save"]] + p[2] + [["get"]])


class Worker:
    def __init__(self, path: Path):
        self.path = path
        self.proc = None

    def run(self, ops) -> list:
        if self.proc is None or self.proc.poll() is not None:
            self.proc = subprocess.Popen([sys.executable, str(WORKER), str(self.path)], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.proc.stdin.write(json.dumps(ops) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            code = self.proc.wait()
            err = self.proc.stderr.read()[-2000:]
            self.proc = None
            pytest.fail(f"the host crashed (exit status {code}) on the program {ops!r}:\n{err}")
        return json.loads(line)

    def close(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


@pytest.mark.parametrize("name", FMUS)
def test_fuzz_fmu(fmu_paths, name):
    path = fmu_paths[name]
    md = read_model_description(str(path))
    worker = Worker(path)

    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=EXAMPLES <= 40,
              suppress_health_check=list(HealthCheck))
    @given(program(md))
    def check(ops):
        results = worker.run(ops)
        assert len(results) == len(ops)
        for op, res in zip(ops, results):
            assert res["status"] != 4, f"fmi2Fatal from {op!r} in {ops!r}"
            if op[0] == "get" and res["status"] == 0:
                assert all(math.isfinite(v) for v in res["values"]), f"non-finite with fmi2OK: {res} in {ops!r}"
            assert not res.get("changed"), f"refused {op!r} changed the outputs, in {ops!r}"

    try:
        check()
    finally:
        worker.close()
