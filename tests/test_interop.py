"""The shipped ambex.ssp runs unchanged in libcosim (Open Simulation Platform) and agrees with our master."""
from __future__ import annotations

import numpy as np
import pytest

from ambex import load_system
from ambex.bearing.reference import rms
from ambex.bearing.systems import write_default_ssp

libcosimpy = pytest.importorskip("libcosimpy", reason="libcosimpy (pip install libcosimpy) is needed for interop")

# The shipped system of both builds (issue 8: the native FMUs in libcosim).
FMU_BUILDS = ("python", "native")

RECORD = [("BearingPedestal", "a_y_p"), ("BearingPedestal", "y_p"), ("AmbActuator", "F_MY")]


@pytest.fixture(scope="module")
def runs(fmu_dir):
    from ambex.hosts.libcosim import run_libcosim

    ssp = write_default_ssp(fmu_dir)
    lc = run_libcosim(ssp, 1.2, 5e-5, RECORD)
    sim = load_system(ssp)
    rec = [f"{c}.{v}" for c, v in RECORD]
    return lc, sim.run(algorithm="jacobi-classic", record=rec), sim.run(algorithm="jacobi", record=rec)


def _window(t, x, t0=0.6):
    return x[t >= t0 - 1e-9]


def test_libcosim_runs_ambex_ssp_and_agrees_with_our_jacobi(runs):
    """libcosim's fixed_step_algorithm is the textbook Jacobi: our jacobi-classic is the same algorithm."""
    lc, classic, _ = runs
    assert len(lc["time"]) == len(classic.time) == 24001
    np.testing.assert_allclose(lc["time"], classic.time, rtol=0, atol=1e-12)
    a_lc = _window(lc["time"], lc["BearingPedestal.a_y_p"])
    a_us = classic.window(0.6, 1.2)["BearingPedestal.a_y_p"]
    rel = abs(rms(a_lc) / rms(a_us) - 1)
    td = rms(a_lc - a_us) / rms(a_us)
    print(f"libcosim vs jacobi-classic: RMS rel. difference {rel:.2e}, time-domain error {td:.2e}")
    assert rel < 1e-3
    assert td < 1e-3
    np.testing.assert_allclose(lc["AmbActuator.F_MY"], classic["AmbActuator.F_MY"], rtol=1e-6)


def test_feedthrough_resolving_jacobi_differs_from_libcosim_by_the_one_step_lag(runs):
    """Our default Jacobi evaluates the AMB (direct feedthrough) at the new time before routing; libcosim's
    routes its output of the old inputs. The difference is the one-step lag, visible sample by sample."""
    lc, _, ours = runs
    f_lc, f_us = lc["AmbActuator.F_MY"], ours["AmbActuator.F_MY"]
    # At t = H libcosim still shows the force of the initial gap, ours the force of the gap at t = H.
    assert f_lc[1] == pytest.approx(f_lc[0], rel=1e-12)
    assert f_us[1] != pytest.approx(f_us[0], rel=1e-9)
    a_lc = _window(lc["time"], lc["BearingPedestal.a_y_p"])
    a_us = ours.window(0.6, 1.2)["BearingPedestal.a_y_p"]
    assert abs(rms(a_lc) / rms(a_us) - 1) < 0.01
