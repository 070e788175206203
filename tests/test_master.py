"""The master (issue 3): accuracy against the monolithic reference, equilibria, swaps, results, errors."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ambex import IncompatibleComponent, SimulationError, load_system
from ambex.bearing.reference import rms, simulate_reference
from ambex.bearing.systems import write_default_ssp
from ambex_model.amb import magnet_force, air_gaps
from ambex_model.parameters import AMB_DEFAULTS, PLANT_DEFAULTS

from fmu_factory import CONSTANT_CURRENT, build_test_fmu

G = PLANT_DEFAULTS["g"]
M_TOTAL = PLANT_DEFAULTS["m_s"] + PLANT_DEFAULTS["m_p"]
K_P = PLANT_DEFAULTS["K_p"]


@pytest.fixture(scope="module")
def ssp(fmu_dir) -> Path:
    return write_default_ssp(fmu_dir)


@pytest.fixture(scope="module")
def reference(ssp):
    return simulate_reference(load_system(ssp).system)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_cosimulation_keeps_monolithic_accuracy(ssp, reference, algorithm):
    """Default system, 1800 rpm, l = 0.2 mm, i = 1 A, H = 5e-5 s, 1.2 s: a_y_p RMS over 0.6-1.2 s within 1 %."""
    res = load_system(ssp).run(algorithm=algorithm, record=["BearingPedestal.a_y_p"])
    assert res.completed
    assert len(res.time) == 24001
    a_cosim = res.window(0.6, 1.2)["BearingPedestal.a_y_p"]
    a_mono = reference.window(0.6, 1.2)["BearingPedestal.a_y_p"]
    rel = abs(rms(a_cosim) / rms(a_mono) - 1.0)
    print(f"{algorithm}: RMS {rms(a_cosim):.6g} vs monolithic {rms(a_mono):.6g} m/s2, "
          f"rel. difference {rel:.3%}, time-domain error {rms(a_cosim - a_mono) / rms(a_mono):.3%}")
    assert rel < 0.01


def _settled(res, column, t0=0.15, t1=0.3):
    return float(np.mean(res.window(t0, t1)[column]))


def test_pedestal_rests_where_gravity_and_amb_pull_put_it(ssp):
    """i = 0: y_p = -(m_s+m_p) g / K_p; i = 1 A: lower by the AMB's pull / K_p, the pull being eq. (26) at the gap."""
    sim = load_system(ssp)
    rec = ["BearingPedestal.y_p", "BearingPedestal.dx_sp", "BearingPedestal.dy_sp", "AmbActuator.F_MY"]
    off = sim.run(stop_time=0.3, record=rec, overrides={"BiasCurrent": {"i_bias": 0.0}})
    on = sim.run(stop_time=0.3, record=rec)
    y_off = _settled(off, "BearingPedestal.y_p")
    assert y_off == pytest.approx(-M_TOTAL * G / K_P, rel=5e-3)
    assert _settled(off, "AmbActuator.F_MY") == 0.0

    pull = _settled(on, "AmbActuator.F_MY")
    # The pull from eqs. (23)-(26) at the settled rotor-stator displacement, computed here independently.
    dx, dy = _settled(on, "BearingPedestal.dx_sp"), _settled(on, "BearingPedestal.dy_sp")
    beta = AMB_DEFAULTS["beta"]
    g1, g2 = air_gaps(dx, dy, AMB_DEFAULTS["s"], beta)
    f = [magnet_force(1.0, g, AMB_DEFAULTS["n_a"], AMB_DEFAULTS["A"], beta, AMB_DEFAULTS["mu_0"]) for g in (g1, g2)]
    assert pull == pytest.approx(-(f[0] + f[1]) * math.cos(2 * beta), rel=2e-3)
    # More than the centred-rotor value of eq. (22), 2 F cos 2beta = 60.31 N: the shaft sits low, the gap is smaller.
    assert -pull > 60.31
    y_on = _settled(on, "BearingPedestal.y_p")
    assert y_on == pytest.approx(-(M_TOTAL * G - pull) / K_P, rel=5e-3)
    assert y_off - y_on == pytest.approx(-pull / K_P, rel=2e-2)


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    out = tmp_path_factory.mktemp("controllers")
    return {
        "half": build_test_fmu(CONSTANT_CURRENT.format(name="HalfAmp", current=0.5, unit="A"), "HalfAmp", out),
        "wrong_unit": build_test_fmu(CONSTANT_CURRENT.format(name="WrongUnit", current=0.5, unit="m"), "WrongUnit",
                                     out),
    }


def test_swapped_controller_changes_the_force_as_eq22_predicts(ssp, controllers):
    sim = load_system(ssp)
    # The bias current's own parameters do not exist in the new controller and are dropped.
    assert sim.replace("BiasCurrent", controllers["half"]) == ["i_bias", "t_on"]
    res = sim.run(stop_time=0.05, record=["AmbActuator.F_M1", "AmbActuator.F_M2", "AmbActuator.gap1",
                                          "AmbActuator.gap2"])
    beta = AMB_DEFAULTS["beta"]
    # Eq. (22) with i = 0.5 A at the centred start: a quarter of the 1 A force.
    f_centred = magnet_force(0.5, AMB_DEFAULTS["s"], AMB_DEFAULTS["n_a"], AMB_DEFAULTS["A"], beta, AMB_DEFAULTS["mu_0"])
    assert res["AmbActuator.F_M1"][0] == pytest.approx(f_centred, rel=1e-12)
    assert f_centred == pytest.approx(42.648 / 4, rel=1e-4)
    expected = [magnet_force(0.5, g, AMB_DEFAULTS["n_a"], AMB_DEFAULTS["A"], beta, AMB_DEFAULTS["mu_0"])
                for g in res["AmbActuator.gap1"]]
    np.testing.assert_allclose(res["AmbActuator.F_M1"], expected, rtol=1e-12)
    assert res.metadata["components"]["BiasCurrent"]["model_name"] == "HalfAmp"


def test_replacement_that_does_not_fit_is_refused_with_the_reason(ssp, controllers, fmu_dir):
    sim = load_system(ssp)
    with pytest.raises(IncompatibleComponent, match=r"unit 'm' of BiasCurrent.i1 does not match unit 'A' of "
                                                    r"AmbActuator.i1"):
        sim.replace("BiasCurrent", controllers["wrong_unit"])
    # Missing variables and wrong causality: the plant in the controller's place.
    with pytest.raises(IncompatibleComponent) as info:
        sim.replace("BiasCurrent", fmu_dir / "BearingPedestal.fmu")
    text = str(info.value)
    assert "BiasCurrent (BearingPedestal.fmu): has no variable 'i1', which connection BiasCurrent.i1 -> " \
           "AmbActuator.i1 needs as an output" in text
    with pytest.raises(IncompatibleComponent, match=r"BearingPedestal.F_MX: causality is 'output', connection "
                                                    r"AmbActuator.F_MX -> BearingPedestal.F_MX needs an input"):
        sim.replace("BearingPedestal", fmu_dir / "AmbActuator.fmu")
    # Refused replacements leave the system as it was.
    assert sim.system.component("BiasCurrent").fmu_path.name == "BiasCurrent.fmu"


def test_error_mid_run_keeps_rows_and_marks_incomplete(ssp, controllers, tmp_path):
    sim = load_system(ssp)
    sim.replace("BiasCurrent", controllers["half"])
    sim.set("BiasCurrent.fail_at", 0.01)
    with pytest.raises(SimulationError) as info:
        sim.run(stop_time=0.05, out_dir=tmp_path, record=["BearingPedestal.a_y_p"])
    err = info.value
    assert "BiasCurrent: fmi2DoStep returned fmi2Error at t = 0.01 s" in str(err)
    assert "test failure requested by fail_at = 0.01 s" in str(err)
    rows = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    # Rows at t = 0, H, ..., 0.01 s: everything up to the step that failed.
    assert rows.shape[0] == 201 == len(err.results.time)
    assert rows[-1, 0] == pytest.approx(0.01)
    np.testing.assert_array_equal(rows, err.results.data)
    meta = json.loads((tmp_path / "results.json").read_text())
    assert meta["completed"] is False
    assert meta["error_component"] == "BiasCurrent"
    assert meta["stopped_at"] == pytest.approx(0.01)


def test_results_files_describe_the_run(ssp, tmp_path):
    sim = load_system(ssp)
    res = sim.run(stop_time=0.01, out_dir=tmp_path, decimation=4,
                  record=["BearingPedestal.a_y_p", "AmbActuator.F_MY"])
    header = (tmp_path / "results.csv").read_text().splitlines()[0]
    assert header == "time,BearingPedestal.a_y_p,AmbActuator.F_MY"
    rows = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows, res.data)  # %.17g round-trips every double
    assert rows.shape[0] == 200 // 4 + 1
    meta = json.loads((tmp_path / "results.json").read_text())
    assert meta["completed"] is True
    assert meta["units"] == {"time": "s", "BearingPedestal.a_y_p": "m/s2", "AmbActuator.F_MY": "N"}
    assert meta["algorithm"] == "jacobi" and meta["step_size"] == 5e-5 and meta["stop_time"] == 0.01
    assert set(meta["components"]) == {"BearingPedestal", "AmbActuator", "BiasCurrent"}
    assert all(len(c["guid"]) > 10 for c in meta["components"].values())
    assert meta["parameters"]["BearingPedestal"]["dent_length"] == 2e-4


def test_gauss_seidel_order_comes_from_model_structure(ssp):
    from ambex.engine.execution import Execution
    ex = Execution(load_system(ssp).system)
    try:
        # AmbActuator has direct feedthrough (declared in its ModelStructure), so it is evaluated after its sources.
        order = ex.evaluation_order
        assert order.index("AmbActuator") > order.index("BiasCurrent")
        assert order.index("AmbActuator") > order.index("BearingPedestal")
        # The plant -> AMB -> plant loop is cut at the plant, which has no direct feedthrough.
        assert ex.step_order.index("BearingPedestal") < ex.step_order.index("AmbActuator")
        assert {n: ex.has_feedthrough(n) for n in ex.names} == {"BearingPedestal": False, "AmbActuator": True,
                                                                 "BiasCurrent": False}
    finally:
        ex.terminate()


def test_cli_run_writes_results_and_reports_errors(ssp, tmp_path):
    from ambex.cli import main
    assert main(["run", str(ssp), "--stop-time", "0.005", "--out", str(tmp_path / "ok"), "--quiet",
                 "--set", "BiasCurrent.i_bias=0.5", "--record", "AmbActuator.F_M1"]) == 0
    rows = np.loadtxt(tmp_path / "ok" / "results.csv", delimiter=",", skiprows=1)
    assert rows[0, 1] == pytest.approx(42.6483 / 4, rel=1e-4)
    assert main(["run", str(ssp), "--stop-time", "0.005", "--set", "BiasCurrent.nope=1"]) == 2
    assert main(["run", str(ssp), "--stop-time", "0.005", "--set", "BearingPedestal.m_s=-1",
                 "--out", str(tmp_path / "bad")]) == 1
    meta = json.loads((tmp_path / "bad" / "results.json").read_text())
    assert meta["completed"] is False and "m_s = -1.0 kg is outside its allowed range: > 0.0 kg" in meta["error"]


def test_ctrl_c_keeps_results_marked_incomplete(ssp, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "ambex.cli", "run", str(ssp), "--stop-time", "20", "--quiet",
                             "--out", str(out), "--record", "BearingPedestal.a_y_p"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    csv = out / "results.csv"
    deadline = time.time() + 60
    while time.time() < deadline and not (csv.exists() and csv.stat().st_size > 100_000):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    meta = json.loads((out / "results.json").read_text())
    assert meta["completed"] is False and "interrupted" in meta["error"]
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape[0] == meta["rows"] > 1000
    assert np.all(np.diff(rows[:, 0]) > 0)


def test_shipped_build_is_rebuilt_when_the_sources_change(tmp_path, monkeypatch):
    """`ambex run default` / `ambex paper` never use FMUs older than fmu_src (a stale shim lost messages)."""
    from ambex.bearing import build
    out = tmp_path / "fmus"
    assert not build.is_current(out)
    build.ensure_built(out, quiet=True)
    assert build.is_current(out) and (out / "ambex.ssp").is_file()
    # the native build (issue 8) next to the Python one, with its own systems
    assert (out / "native" / "ambex.ssp").is_file() and (out / "native" / "ambex-split.ssp").is_file()
    assert len(list((out / "native").glob("*.fmu"))) == len(build.NATIVE_FMUS) == len(build.FMUS)
    stamp = (out / build.STAMP).stat().st_mtime_ns
    build.ensure_built(out, quiet=True)  # current: nothing rebuilt
    assert (out / build.STAMP).stat().st_mtime_ns == stamp
    monkeypatch.setattr(build, "source_digest", lambda: "sources edited")
    assert not build.is_current(out)


@pytest.mark.parametrize("args, message", [
    (["--stop-time", "inf"], "stop time = inf s must be finite"),
    (["--stop-time", "1e300", "--step", "1e-300"], "too many"),
    (["--stop-time", "0.01", "--decimation", "3"], "decimation = 3 does not divide the 200 steps"),
    (["--stop-time", "0.01", "--step=-5e-5"], "step size = -5e-05 s must be > 0"),
    (["--replace", "BiasCurrent=/nonexistent/ctrl.fmu"], "FMU file /nonexistent/ctrl.fmu does not exist"),
    (["--replace", "BiasCurrent=/etc/hostname"], "/etc/hostname is not a readable FMU"),
    (["--record", "BearingPedestal"], "expected Component.variable"),
    (["--record", "Nope.x"], "no component 'Nope'"),
    (["--set", "BiasCurrent.i_bias=abc"], "'abc' is not a valid Real"),
    (["--set", "BearingPedestal.n_balls=2.5"], "'2.5' is not a valid Integer"),
])
def test_cli_user_errors_exit_2_with_a_message(ssp, capsys, args, message):
    """Review finding: user errors gave Python tracebacks; they are one-line messages with exit status 2."""
    from ambex.cli import main
    assert main(["run", str(ssp), "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
