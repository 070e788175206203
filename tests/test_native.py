"""The compiled inner loop (ambex.engine.native) gives the same numbers as the Python master, and the same errors."""
from __future__ import annotations

import numpy as np
import pytest

from ambex import SimulationError, load_system
from ambex.engine import native
from ambex.engine.run import run_system
from ambex.bearing.systems import write_default_ssp

from fmu_factory import CONSTANT_CURRENT, build_test_fmu

RECORD = ["BearingPedestal.a_y_p", "BearingPedestal.dy_sp", "AmbActuator.F_MY", "BiasCurrent.i1"]


@pytest.fixture(scope="module")
def system(fmu_dir):
    # CI has a C compiler (see COMMON.md): an executor that does not build is a failure, not a skip.
    assert native.library() is not None, f"no native executor: {native.library_error()}"
    return load_system(write_default_ssp(fmu_dir)).system


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "jacobi-classic"])
def test_native_and_python_loops_agree_bit_for_bit(system, algorithm):
    fast = run_system(system, stop_time=0.048, algorithm=algorithm, record=RECORD, decimation=3)
    slow = run_system(system, stop_time=0.048, algorithm=algorithm, record=RECORD, decimation=3, native=False)
    assert fast.metadata["executor"] == "native" and slow.metadata["executor"] == "python"
    assert fast.data.shape == slow.data.shape == (960 // 3 + 1, 1 + len(RECORD))
    np.testing.assert_array_equal(fast.data, slow.data)


def test_coupled_split_system_agrees_bit_for_bit(fmu_dir):
    """The multirate algorithm's inner steps and trapezoidal holds, traced and repeated in C."""
    from ambex.bearing.systems import write_split_ssp
    split = load_system(write_split_ssp(fmu_dir)).system
    rec = ["Pedestal.a_y_p", "Bearing.F_by", "AmbActuator.F_MY"]
    fast = run_system(split, stop_time=0.02, algorithm="coupled", record=rec)
    slow = run_system(split, stop_time=0.02, algorithm="coupled", record=rec, native=False)
    assert fast.metadata["executor"] == "native" and slow.metadata["executor"] == "python"
    np.testing.assert_array_equal(fast.data, slow.data)


def test_untraceable_algorithm_stays_in_python(system):
    from ambex.engine.algorithms import Jacobi

    class Stepwise(Jacobi):
        traceable = False  # e.g. an algorithm whose calls depend on the values it sees

    fast = run_system(system, stop_time=0.005, algorithm=Stepwise(), record=RECORD)
    assert fast.metadata["executor"] == "python"
    np.testing.assert_array_equal(fast.data, run_system(system, stop_time=0.005, record=RECORD).data)


@pytest.mark.parametrize("use_native", [True, False])
def test_error_mid_run_is_the_same_in_both_loops(system, tmp_path, use_native):
    from ambex.engine.simulation import Simulation
    sim = Simulation(system)
    sim.replace("BiasCurrent", build_test_fmu(CONSTANT_CURRENT.format(name="Failing", current=1.0, unit="A"),
                                              "Failing", tmp_path))
    sim.set("BiasCurrent.fail_at", 0.003)
    with pytest.raises(SimulationError) as info:
        run_system(sim.system, stop_time=0.01, record=RECORD, native=use_native, out_dir=tmp_path / "out")
    err = info.value
    assert str(err).startswith("BiasCurrent: fmi2DoStep returned fmi2Error at t = 0.003 s: ")
    assert "test failure requested by fail_at = 0.003 s" in str(err)
    assert err.results.metadata["executor"] == ("native" if use_native else "python")
    assert len(err.results.time) == 61  # t = 0 ... 0.003 s
    rows = np.loadtxt(tmp_path / "out" / "results.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows, err.results.data)


@pytest.mark.parametrize("use_native", [True, False])
def test_refused_input_is_reported_at_the_time_of_the_call(system, use_native):
    """A 12 um nominal gap closes after the first step: the AMB refuses its inputs of t = H, in both loops."""
    from ambex.engine.simulation import Simulation
    sim = Simulation(system)
    sim.set("AmbActuator.s", 1.2e-5)
    with pytest.raises(SimulationError) as info:
        run_system(sim.system, stop_time=0.01, record=RECORD, native=use_native)
    assert str(info.value).startswith("AmbActuator: fmi2SetReal returned fmi2Error at t = 5e-05 s "
                                      "(variable i1, i2, dx, dy): AmbActuator: gap1 = ")
    assert info.value.results.metadata["stopped_at"] == pytest.approx(5e-5)


def test_pythonfmu_state_is_released_before_exit(system):
    """pythonfmu 0.7.0 frees its interpreter state twice at process exit (valgrind: invalid read in
    finalizePythonInterpreter of a block freed by its static destructor), which corrupted the heap of
    about one process in ten. The shim and ambex.engine.fmi clear that state from an earlier exit
    handler; calling the release with the libraries loaded and instances alive is harmless."""
    from ambex.engine.fmi import release_pythonfmu_libraries
    from ambex.engine.execution import Execution
    ex = Execution(system)
    ex.initialize(0.0, 0.01)
    try:
        assert release_pythonfmu_libraries() >= 3  # the three FMUs' pythonfmu libraries
        ex.components["BearingPedestal"].do_step(0.0, 5e-5)  # live instances keep their own reference
    finally:
        ex.terminate()
    assert release_pythonfmu_libraries() >= 3  # idempotent
    res = run_system(system, stop_time=0.001, record=RECORD)  # and the FMUs still instantiate afterwards
    assert res.completed
