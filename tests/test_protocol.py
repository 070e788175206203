"""The protocol between Execution and the algorithms, the native tracer and the observers (execution.py)."""
from __future__ import annotations

import ctypes
import subprocess
from collections import Counter

import numpy as np
import pytest

from ambex.bearing.systems import default_system, split_system
from ambex.engine import native, run
from ambex.engine.algorithms import Jacobi, make_algorithm
from ambex.engine.execution import Execution, ExecutionProtocol
from ambex.engine.run import run_system

H = 5e-5


@pytest.fixture(scope="module")
def split_execution(fmu_dir):
    ex = Execution(split_system(fmu_dir))
    ex.initialize(0.0, 0.01)
    yield ex
    ex.terminate()


def _fmi_calls_per_step(ex: Execution, algorithm) -> Counter:
    if hasattr(algorithm, "initialize"):
        algorithm.initialize(ex)
    loop = native.NativeLoop(ex, algorithm, H, [])
    return Counter((name, what) for name, what, _, _ in loop.meaning if what.startswith("fmi2"))


def test_the_tracer_offers_the_protocol_and_nothing_else(split_execution):
    tracer = native._Tracer(split_execution)
    for name in ExecutionProtocol.STRUCTURE + ExecutionProtocol.PRIMITIVES:
        assert hasattr(tracer, name), name
    # Structure queries answer as the Execution does.
    assert tracer.evaluation == split_execution.evaluation
    assert tracer.feeds_directly("Bearing", {"Bearing", "Pedestal"}) is True
    assert tracer.feeds_directly("Pedestal", {"Bearing", "Pedestal"}) is False
    with pytest.raises(native.UntracedCall, match=r"Execution\.components while its step was traced"):
        tracer.components  # noqa: B018


def test_an_untraced_call_is_refused_loudly_and_makes_no_fmi_call(fmu_dir):
    class Sneaky(Jacobi):
        """Steps through the FmuComponents directly: a real doStep while tracing, if it were allowed."""

        def step(self, ex, t, h):
            for n in ex.names:
                ex.components[n].do_step(t, h)
            ex.refresh(t + h)

    with pytest.raises(native.UntracedCall, match="traceable = False"):
        run_system(default_system(fmu_dir), stop_time=0.001, algorithm=Sneaky(), record=["BiasCurrent.i1"])
    # The same algorithm, untraced, is a valid Python-loop algorithm and gives Jacobi's numbers.
    Sneaky.traceable = False
    res = run_system(default_system(fmu_dir), stop_time=0.001, algorithm=Sneaky(),
                     record=["BearingPedestal.a_y_p"])
    ref = run_system(default_system(fmu_dir), stop_time=0.001, record=["BearingPedestal.a_y_p"])
    assert res.metadata["executor"] == "python"
    np.testing.assert_array_equal(res.data, ref.data)


def test_a_component_listed_twice_gets_its_inputs_once_per_step(split_execution):
    """The split plant's loop is cut at Pedestal: it is read first (its motion does not depend on the force)
    and evaluated again after Bearing. Its inputs are set only at the second listing: one fmi2SetReal per
    communication step under Jacobi (two before the protocol), and one fewer per step under every algorithm."""
    ex = split_execution
    assert ex.evaluation_order == ["BiasCurrent", "Pedestal", "Bearing", "AmbActuator", "Pedestal"]
    assert [e.set_inputs for e in ex.evaluation] == [False, False, True, True, True]
    jacobi = _fmi_calls_per_step(ex, make_algorithm("jacobi"))
    assert jacobi[("Pedestal", "fmi2SetReal")] == 1
    assert jacobi[("Pedestal", "fmi2DoStep")] == 1
    # Every component: one doStep and at most one input write per Jacobi step.
    assert all(jacobi[(n, "fmi2DoStep")] == 1 for n in ex.names)
    assert all(jacobi[(n, "fmi2SetReal")] <= 2 for n in ex.names)
    # Gauss-Seidel: once before Pedestal's step (Bearing already stepped), once at the end of the step.
    assert _fmi_calls_per_step(ex, make_algorithm("gauss-seidel"))[("Pedestal", "fmi2SetReal")] == 2
    # Coupled, 2 substeps: a held input before each of its 2 inner steps, one at the inner point, one at the end.
    assert _fmi_calls_per_step(ex, make_algorithm("coupled"))[("Pedestal", "fmi2SetReal")] == 4


def test_native_loop_agrees_with_python_over_many_chunks_with_decimation(fmu_dir, monkeypatch):
    """Chunks of 18 steps (6 rows of decimation 3) over 210 steps: 11 full chunks and a partial one, so rows
    are handed over at chunk ends that are and are not multiples of the recorder's own chunks."""
    assert native.library() is not None, native.library_error()
    monkeypatch.setattr(run, "NATIVE_CHUNK_STEPS", 20)
    rec = ["Pedestal.a_y_p", "Bearing.F_by", "AmbActuator.F_MY", "BiasCurrent.i1"]
    fast = run_system(split_system(fmu_dir), stop_time=210 * H, algorithm="coupled", record=rec, decimation=3)
    slow = run_system(split_system(fmu_dir), stop_time=210 * H, algorithm="coupled", record=rec, decimation=3,
                      native=False)
    assert fast.metadata["executor"] == "native" and slow.metadata["executor"] == "python"
    assert fast.data.shape == (71, 5)
    np.testing.assert_allclose(fast.time, np.arange(71) * 3 * H, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(fast.data, slow.data)


def test_an_op_layout_that_differs_from_the_declaration_is_refused_at_load(tmp_path):
    """An executor built from a C struct with one more field is refused before it runs anything."""
    source = native.SOURCE.read_text()
    edited = source.replace("    int n;                   /* number of values (get/set) */",
                            "    int n;\n    int spare;", 1)
    assert edited != source
    c_file = tmp_path / "executor.c"
    c_file.write_text(edited)
    lib_path = tmp_path / "executor.so"
    subprocess.run(["cc", "-O0", "-shared", "-fPIC", "-o", str(lib_path), str(c_file)], check=True)
    lib = ctypes.CDLL(str(lib_path))
    lib.ambex_op_layout.restype = ctypes.c_int
    lib.ambex_op_layout.argtypes = [ctypes.POINTER(ctypes.c_size_t), ctypes.c_int]
    with pytest.raises(RuntimeError, match="does not match"):
        native.check_layout(lib)
    native.check_layout(native.library())  # the shipped source matches its declaration
