"""Concepts that had two or three implementations now have one; these tests check the one."""
from __future__ import annotations

import numpy as np

from ambex.bearing.reference import simulate_reference
from ambex.bearing.systems import default_system
from ambex.engine.run import run_system

H = 5e-5


def test_the_fmu_and_the_reference_switch_the_bias_current_on_at_the_same_step(fmu_dir):
    """t_on = 21 H. The BiasCurrent FMU's clock adds H step after step and reaches 0.00105 s, one ulp below
    21 * H = 0.0010500000000000002 s (the master's communication point): with an exact comparison the FMU
    switched on one step after the reference did. Both now use ambex_model.amb.bias_current."""
    t_on = 21 * H
    assert 20 * H + H < t_on  # the FMU's clock at that point, below t_on
    sim = default_system(fmu_dir)
    sim.component("BiasCurrent").parameters["t_on"] = t_on
    co = run_system(sim, stop_time=30 * H, record=["BiasCurrent.i1", "AmbActuator.F_MY"])
    first_on = int(np.argmax(co["BiasCurrent.i1"] > 0))
    assert first_on == 21 and co["BiasCurrent.i1"][21] == 1.0
    # The reference holds the current of the step's start over each step; its AMB force at row k + 1 is that
    # of the current at t_k. Without current the AMB pulls with nothing: F_MY = 0 up to row 21.
    ref = simulate_reference(sim, stop_time=30 * H, step_size=H)
    f_my = ref["AmbActuator.F_MY"]
    assert np.all(f_my[:22] == 0.0) and f_my[22] != 0.0
    # Co-simulated (Jacobi), the AMB's output at row k is computed from the current read at row k.
    assert np.all(co["AmbActuator.F_MY"][:21] == 0.0) and co["AmbActuator.F_MY"][21] != 0.0


def test_the_fmus_and_the_master_cache_in_one_folder(tmp_path, monkeypatch):
    """numba's kernels (inside the FMUs) and the native executor (in the master) follow one rule:
    $AMBEX_CACHE_DIR, else $XDG_CACHE_HOME/ambex, else ~/.cache/ambex."""
    import ambex_model._jit as jit
    from ambex.engine import native

    monkeypatch.delenv("AMBEX_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "h"))
    assert jit.cache_root() == native._cache_dir().parent == tmp_path / "h" / ".cache" / "ambex"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert jit.cache_root() == native._cache_dir().parent == tmp_path / "x" / "ambex"
    monkeypatch.setenv("AMBEX_CACHE_DIR", str(tmp_path / "a"))
    assert jit.cache_root() == native._cache_dir().parent == tmp_path / "a"


def test_the_reference_columns_carry_the_units_the_fmus_declare(fmu_paths):
    """The monolithic reference names its columns like the co-simulated system; their units come from the
    one output table (ambex_model.catalog) the FMUs are declared from, read back here from the FMUs."""
    from ambex.engine.interface import read_interface

    ref = simulate_reference(None, stop_time=2 * H, step_size=H)
    declared = {f"{c}.{v.name}": v.unit for c in ("BearingPedestal", "AmbActuator")
                for v in read_interface(fmu_paths[c]).variables.values()}
    assert ref.columns[0] == "time" and ref.units["time"] == "s"
    for column in ref.columns[1:]:
        assert ref.units[column] == declared[column], column


def test_the_one_rk4_loop_steps_the_pedestal_as_rk4s_polynomial_says():
    """The pedestal under a held force is linear, y' = A y + b: one classical RK4 step of h is exactly
    y1 = y0 + h P(hA) (A y0 + b) with P(z) = 1 + z/2 + z^2/6 + z^3/24 (to rounding). Checks the loop
    (dynamics.rk4_steps, RHS_PEDESTAL) against that closed form over 50 steps."""
    from ambex_model import split as sp

    m_p, k_p, c_p, g, f_x, f_y, h = 2.0, 1.5e7, 180.0, 9.81, 3.0, -60.0, 5e-6
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2, 0] = a[3, 1] = -k_p / m_p
    a[2, 2] = a[3, 3] = -c_p / m_p
    b = np.array([0.0, 0.0, f_x / m_p, f_y / m_p - g])
    z = h * a
    poly = np.eye(4) + z / 2 + z @ z / 6 + z @ z @ z / 24
    y_expected = np.array([1e-6, -2e-6, 0.0, 0.0])
    for _ in range(50):
        y_expected = y_expected + h * poly @ (a @ y_expected + b)
    y = np.array([1e-6, -2e-6, 0.0, 0.0])
    assert sp.advance_pedestal(y, 50, h, sp.pack_pedestal(m_p, k_p, c_p, g), f_x, f_y) == 0
    np.testing.assert_allclose(y, y_expected, rtol=1e-10, atol=1e-18)
    assert abs(y[1] - y_expected[1]) < 1e-12 * abs(y_expected[1])  # the loaded direction, moved by gravity
