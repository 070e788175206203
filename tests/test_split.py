"""The plant split at the bearing (issue 5): Bearing.fmu + Pedestal.fmu, and the "coupled" master algorithm.

Main result: the split system at H = 5e-5 s with the coupled algorithm agrees with the combined
BearingPedestal system (Jacobi, same H) on the paper's quantities; Jacobi on the split system does not.
"""
from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from ambex.bearing.build import FmuSource, build_fmu
from ambex.engine.coupled import Coupled
from ambex.diagnosis import envelope_spectrum
from ambex.engine.execution import Execution
from ambex.engine.run import run_system
from ambex.bearing.reference import rms
from ambex.engine.ssp import read_system
from ambex.bearing.systems import split_system, write_default_ssp, write_split_ssp
from ambex_model import dynamics as dyn
from ambex_model import split as sp
from ambex_model.amb import amb_forces
from ambex_model.parameters import PLANT_DEFAULTS as D0, amb_from_named, plant_from_named

# Every test here runs against the Python (pythonfmu) and the native (C) build; see conftest.py.
FMU_BUILDS = ("python", "native")

H = 5e-5
BPFI = 176.5
K_P_STIFF = 4.5e7  # the swapped-in pedestal: three times stiffer than Table 2's


@pytest.fixture(scope="module")
def ssps(fmu_dir):
    return write_default_ssp(fmu_dir), write_split_ssp(fmu_dir)


@pytest.fixture(scope="module")
def stiff_pedestal(fmu_dir, tmp_path_factory) -> Path:
    """A user's pedestal: a distinct FMU (StiffPedestal) built from Pedestal's script with another K_p default."""
    src = (Path(__file__).resolve().parents[1] / "fmu_src" / "ambex_pedestal.py").read_text()
    assert src.count('K_P_DEFAULT = D0["K_p"]') == 1 and src.count("class Pedestal(") == 1
    src = src.replace('K_P_DEFAULT = D0["K_p"]', f"K_P_DEFAULT = {K_P_STIFF!r}").replace(
        "class Pedestal(", "class StiffPedestal(")
    folder = tmp_path_factory.mktemp("user_pedestal")
    script = folder / "stiff_pedestal.py"
    script.write_text(src)
    return build_fmu(FmuSource("StiffPedestal", str(script)), folder)


@pytest.fixture(scope="module")
def paper_runs(ssps):
    """1.2 s of the paper's scenario: combined (Jacobi), split (coupled), split (Jacobi); with wall times."""
    combined, split = read_system(ssps[0]), read_system(ssps[1])
    out = {}
    for key, system, algorithm, comp in (("combined", combined, "jacobi", "BearingPedestal"),
                                         ("coupled", split, "coupled", "Pedestal"),
                                         ("naive", split, "jacobi", "Pedestal")):
        t0 = time.perf_counter()
        res = run_system(system, stop_time=1.2, step_size=H, algorithm=algorithm,
                         record=[f"{comp}.a_y_p", f"{comp}.y_p", "AmbActuator.F_MY"])
        out[key] = (res, time.perf_counter() - t0, comp)
    return out


def _bpfi_peak(a: np.ndarray) -> float:
    f, amp = envelope_spectrum(a, 1.0 / H)
    k = int(np.argmin(np.abs(f - BPFI)))
    return float(np.max(amp[k - 2:k + 3]))


def _errors(runs, key):
    ref = runs["combined"][0].window(0.6, 1.2)["BearingPedestal.a_y_p"]
    res, _, comp = runs[key]
    a = res.window(0.6, 1.2)[f"{comp}.a_y_p"]
    assert len(a) == len(ref) == 12001
    return (abs(rms(a) / rms(ref) - 1.0), abs(_bpfi_peak(a) / _bpfi_peak(ref) - 1.0), rms(a - ref) / rms(ref))


# --------------------------------------------------------------------------------------------- the FMUs
def _model_description(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _dependencies(md: ET.Element) -> dict[str, set[str]]:
    variables = md.find("ModelVariables").findall("ScalarVariable")
    out = {}
    for u in md.find("ModelStructure").find("Outputs").findall("Unknown"):
        deps = u.get("dependencies", "").split()
        out[variables[int(u.get("index")) - 1].get("name")] = {variables[int(d) - 1].get("name") for d in deps}
    return out


def test_model_structure_is_honest(fmu_dir):
    bearing = _dependencies(_model_description(fmu_dir / "Bearing.fmu"))
    assert bearing["F_bx"] == bearing["F_by"] == {"x_p", "y_p"}
    assert bearing["dx_sp"] == {"x_p"} and bearing["dy_sp"] == {"y_p"}
    assert all(bearing[n] == set() for n in ("x_s", "y_s", "v_x_s", "v_y_s"))
    pedestal = _dependencies(_model_description(fmu_dir / "Pedestal.fmu"))
    assert pedestal["a_x_p"] == {"F_bx"} and pedestal["a_y_p"] == {"F_by"}
    assert all(pedestal[n] == set() for n in ("x_p", "y_p", "v_x_p", "v_y_p"))
    for name in ("Bearing", "Pedestal"):
        md = _model_description(fmu_dir / f"{name}.fmu")
        for sv in md.find("ModelVariables").findall("ScalarVariable"):
            assert sv.get("description"), sv.get("name")
            real = sv.find("Real")
            if real is not None:
                assert real.get("unit"), sv.get("name")
        assert md.find("CoSimulation").get("canGetAndSetFMUstate") == "true"


def test_bearing_force_follows_pedestal_displacement_at_once(fmu_paths, open_fmu):
    b = open_fmu(fmu_paths["Bearing"], {"y_s0": -10e-6})
    f0 = b.get("F_by")
    assert f0 < 0.0  # the shaft below the outer race's centre presses the pedestal down
    b.set(y_p=-1e-6)  # the pedestal follows the shaft: less compression, less force, no step taken
    assert -f0 > -b.get("F_by") > 0.0
    assert b.get("dy_sp") == pytest.approx(-9e-6, abs=1e-15)
    plant = plant_from_named({})
    p, defects = dyn.pack_plant(plant)
    fx, fy = dyn.contact_forces(0.0, 0.0, -9e-6, p, defects, dyn.ball_offsets(10), np.empty(10))
    assert b.get("F_by") == pytest.approx(fy, rel=1e-12)


def test_pedestal_acceleration_feedthrough_and_equilibrium(fmu_paths, open_fmu):
    ped = open_fmu(fmu_paths["Pedestal"])
    assert ped.get("a_y_p") == pytest.approx(-D0["g"])
    ped.set(F_by=-20.0)
    assert ped.get("a_y_p") == pytest.approx(-20.0 / D0["m_p"] - D0["g"])
    assert ped.get("y_p") == 0.0  # position has no feedthrough
    for _ in range(4000):  # 0.2 s at 5e-5 s under a constant load: settles at load / K_p
        ped.step(H)
    load = 20.0 + D0["m_p"] * D0["g"]
    assert ped.get("y_p") == pytest.approx(-load / D0["K_p"], rel=1e-6)
    assert abs(ped.get("a_y_p")) < 1e-4


@pytest.mark.parametrize("name", ["Bearing", "Pedestal"])
def test_state_round_trip_bit_for_bit(fmu_paths, open_fmu, name):
    inputs = {"Bearing": lambda k: {"y_p": -6e-6 + 1e-8 * k, "v_y_p": 1e-4, "F_MY": -60.0},
              "Pedestal": lambda k: {"F_by": -70.0 + 5.0 * math.sin(k)}}[name]
    outs = {"Bearing": ["F_bx", "F_by", "y_s", "v_y_s", "dy_sp"],
            "Pedestal": ["x_p", "y_p", "v_y_p", "a_y_p"]}[name]
    a = open_fmu(fmu_paths[name])

    def record(inst, n):
        rows = []
        for k in range(n):
            inst.set(**inputs(k))
            inst.step(1e-5)
            rows.append(tuple(inst.get_reals(outs)))
        return rows

    record(a, 50)
    t1 = a.time
    state = a.fmu.getFMUstate()
    first = record(a, 30)
    assert len(set(first)) > 2
    a.fmu.setFMUstate(state)
    a.time = t1
    assert record(a, 30) == first
    blob = a.fmu.serializeFMUstate(state)
    a.fmu.freeFMUstate(state)
    b = open_fmu(fmu_paths[name])
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.time = t1
    assert record(b, 30) == first
    assert a.log.errors() == [] and b.log.errors() == []


@pytest.mark.parametrize("name, var", [("Bearing", "x_p"), ("Bearing", "v_y_p"), ("Bearing", "F_MY"),
                                       ("Pedestal", "F_by")])
def test_bad_input_is_an_error_and_the_fmu_goes_on(fmu_paths, open_fmu, name, var):
    inst = open_fmu(fmu_paths[name])
    before = inst.get_reals([v for v in inst.names("output")])
    with pytest.raises(Exception):
        inst.set(**{var: math.nan})
    assert any(var in m and "finite" in m for m in inst.log.errors())
    assert inst.get_reals(inst.names("output")) == before
    inst.step(H)  # still usable
    assert all(math.isfinite(v) for v in inst.get_reals(inst.names("output")))


def test_bad_parameter_refused(fmu_paths, open_fmu):
    ped = open_fmu(fmu_paths["Pedestal"], initialize=False)
    ped.setup()
    ped.enter_init()
    with pytest.raises(Exception):
        ped.set(K_p=-1.0)
    assert any("K_p" in m and "> 0" in m for m in ped.log.errors())


# --------------------------------------------------------------------------------------------- the master
def test_split_system_order_and_detected_group(ssps):
    ex = Execution(read_system(ssps[1]))
    try:
        ex.initialize(0.0, 0.01)
        # Pedestal motion first, then the bearing force, the AMB, and the pedestal's acceleration again.
        assert ex.evaluation_order == ["BiasCurrent", "Pedestal", "Bearing", "AmbActuator", "Pedestal"]
        algo = Coupled()
        algo.initialize(ex)
        # The AMB is algebraic (every output depends on its inputs): not grouped, though connected both ways.
        assert algo.groups == [["Bearing", "Pedestal"]]
        assert algo.options == {"substeps": 2, "hold": "mean", "group": [["Bearing", "Pedestal"]],
                                "group_source": "detected"}
        with pytest.raises(ValueError, match="Nope"):
            Coupled(group="Bearing,Nope").initialize(ex)
    finally:
        ex.terminate()


def test_split_agrees_with_combined_and_naive_does_not(paper_runs):
    """The issue's case: 1800 rpm, l = 0.2 mm, i = 1 A, H = 5e-5 s; a_y_p over 0.6-1.2 s."""
    coupled = _errors(paper_runs, "coupled")
    naive = _errors(paper_runs, "naive")
    for key, (e_rms, e_env, e_time) in (("coupled", coupled), ("naive", naive)):
        print(f"split/{key}: RMS error {e_rms:.3%}, BPFI envelope error {e_env:.3%}, "
              f"time-domain error {e_time:.3%}, wall {paper_runs[key][1]:.2f} s "
              f"(combined {paper_runs['combined'][1]:.2f} s)")
    assert coupled[0] < 0.02 and coupled[1] < 0.02
    assert coupled[2] < 0.02  # the waveform itself, not only its statistics
    # Jacobi with inputs held over 5e-5 s: clearly worse on every measure.
    assert naive[0] > 0.05 and naive[0] > 20 * coupled[0]
    assert naive[2] > 0.10 and naive[2] > 20 * coupled[2]
    assert naive[1] > 3 * coupled[1]
    meta = paper_runs["coupled"][0].metadata
    assert meta["algorithm"] == "coupled" and meta["algorithm_options"]["group"] == [["Bearing", "Pedestal"]]
    # Loose here (a shared CI machine); benchmarks/bench_split.py measures the ratio properly.
    assert paper_runs["coupled"][1] < 8 * paper_runs["combined"][1]


def test_split_static_deflection_matches_load_over_stiffness(paper_runs):
    res, _, _ = paper_runs["coupled"]
    w = res.window(0.6, 1.2)
    load = (D0["m_s"] + D0["m_p"]) * D0["g"] - float(np.mean(w["AmbActuator.F_MY"]))
    assert float(np.mean(w["Pedestal.y_p"])) == pytest.approx(-load / D0["K_p"], rel=2e-3)


def _linearised(k_p: float):
    """Static point and the 2-DOF model (shaft m_s on the bearing's linearised k_b on pedestal m_p on k_p)."""
    plant = plant_from_named({"dent_length": 0.0})
    amb = amb_from_named({})
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(plant.geometry.n_balls)
    # The contact stiffness changes as the balls roll over the load zone: average over one ball passage.
    phases = np.linspace(0.0, 2 * math.pi / p[dyn.P_OMEGA_C] / plant.geometry.n_balls, 32, endpoint=False)

    def f_by(dy):
        return float(np.mean([dyn.contact_forces(t, 0.0, dy, p, defects, balls, np.empty(10))[1] for t in phases]))

    def f_my(dy):
        return amb_forces(0.0, dy, 1.0, 1.0, amb.nominal_gap_m, amb.pole_area_m2, float(amb.windings),
                          amb.half_pole_angle_rad, amb.permeability)[1]

    m_s, m_p, g = plant.shaft_mass_kg, plant.pedestal_mass_kg, plant.gravity
    dy0 = brentq(lambda d: f_by(d) - (f_my(d) - m_s * g), -30e-6, 0.0)  # shaft: F_by = F_MY - m_s g
    e = 1e-9
    k_b = (f_by(dy0 + e) - f_by(dy0 - e)) / (2 * e)
    k_amb = -(f_my(dy0 + e) - f_my(dy0 - e)) / (2 * e)  # the AMB's negative stiffness, about -2 % of k_b
    y_p0 = (f_my(dy0) - (m_s + m_p) * g) / k_p
    # The AMB acts on the shaft only (eqs. 18-19): it softens the shaft's row of the stiffness matrix.
    stiffness = np.array([[k_b + k_amb, -(k_b + k_amb)], [-k_b, k_b + k_p]])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(np.diag([m_s, m_p]), stiffness)).real)
    return dy0, y_p0, k_b, tuple(np.sqrt(w2) / (2 * math.pi))


def _resonances(system, dy0, y_p0, stop=0.2):
    """The two peaks of the a_y_p spectrum after a 0.3 um nudge of the shaft from its rest, light damping."""
    res = run_system(system, stop_time=stop, step_size=H, algorithm="coupled", record=["Pedestal.a_y_p"],
                     overrides={"Bearing": {"dent_length": 0.0, "c_s": 5.0, "y_s0": y_p0 + dy0 + 0.3e-6},
                                "Pedestal": {"c_p": 30.0, "y_p0": y_p0}})
    a = res["Pedestal.a_y_p"]
    a = (a - a.mean()) * np.hanning(len(a))
    n = 1 << 18
    amp = np.abs(np.fft.rfft(a, n))
    f = np.fft.rfftfreq(n, H)
    peaks = [k for k in range(1, len(f) - 1) if 150 < f[k] < 3000 and amp[k - 1] < amp[k] >= amp[k + 1]]
    top = sorted(sorted(peaks, key=lambda k: amp[k])[-2:])
    return tuple(float(f[k]) for k in top)


def test_swapped_pedestal_static_deflection_and_resonance(ssps, stiff_pedestal):
    nominal = read_system(ssps[1])
    stiff = nominal.replace_component("Pedestal", stiff_pedestal)
    assert stiff.component("Pedestal").fmu_path == stiff_pedestal

    # Static deflection: the paper's run (dent, AMB, Table 2 damping) settles at load / K_p'.
    res = run_system(stiff, stop_time=0.1, step_size=H, algorithm="coupled",
                     record=["Pedestal.y_p", "AmbActuator.F_MY"])
    w = res.window(0.05, 0.1)
    load = (D0["m_s"] + D0["m_p"]) * D0["g"] - float(np.mean(w["AmbActuator.F_MY"]))
    y_static = float(np.mean(w["Pedestal.y_p"]))
    print(f"static deflection with K_p' = {K_P_STIFF:.3g} N/m: {y_static:.6g} m, load/K_p' = {-load / K_P_STIFF:.6g} m")
    assert y_static == pytest.approx(-load / K_P_STIFF, rel=5e-3)

    # Resonances: measured from the free response, predicted by the linearised 2-DOF model.
    measured, predicted = {}, {}
    for key, system, k_p in (("nominal", nominal, D0["K_p"]), ("stiff", stiff, K_P_STIFF)):
        dy0, y_p0, k_b, predicted[key] = _linearised(k_p)
        measured[key] = _resonances(system, dy0, y_p0)
        print(f"{key}: K_p = {k_p:.3g} N/m, k_b = {k_b:.4g} N/m: 2-DOF {predicted[key][0]:.1f} / "
              f"{predicted[key][1]:.1f} Hz, measured {measured[key][0]:.1f} / {measured[key][1]:.1f} Hz")
        for f_meas, f_pred in zip(measured[key], predicted[key]):
            assert f_meas == pytest.approx(f_pred, rel=0.03)
    # The shift itself, mode by mode: within 2 % of what the model predicts.
    for mode in (0, 1):
        shift_meas = measured["stiff"][mode] / measured["nominal"][mode]
        shift_pred = predicted["stiff"][mode] / predicted["nominal"][mode]
        assert shift_meas == pytest.approx(shift_pred, rel=0.02)
    assert measured["stiff"][0] > 1.3 * measured["nominal"][0]  # a clear shift, not noise
    # The pure 2-DOF formula of split.py (no AMB) agrees with the model used above to within 1.5 %.
    dy0, y_p0, k_b, _ = _linearised(K_P_STIFF)
    pure = sp.two_dof_frequencies(D0["m_s"], k_b, D0["m_p"], K_P_STIFF)
    assert np.allclose(pure, predicted["stiff"], rtol=0.015)


def test_user_pedestal_without_states_support_still_couples(ssps, stiff_pedestal):
    """The coupled algorithm uses only inputs and doStep: it never asks a group member for its FMU state (the
    Execution protocol it steps through has no state call at all, see tests/test_protocol.py)."""
    system = read_system(ssps[1]).replace_component("Pedestal", stiff_pedestal)
    ex = Execution(system)
    try:
        algo = Coupled(substeps=2)
        ex.initialize(0.0, 0.01)
        algo.initialize(ex)
        t = 0.0
        for _ in range(20):
            algo.step(ex, t, H)
            t += H
        assert all(math.isfinite(v) for v in ex.components["Pedestal"].get_values(["y_p", "a_y_p"]))
    finally:
        ex.terminate()


def test_split_system_is_the_default_scenario_cut_at_the_bearing(fmu_dir):
    """The split system must describe the same scenario as the combined one (the comparisons of this file
    rely on it): the same bearing parameters, controller and AMB, and the combined plant's connections with
    the plant's end renamed, plus the force and motion exchanged at the cut."""
    from ambex.bearing.systems import default_system
    s, d = split_system(fmu_dir), default_system(fmu_dir)
    assert s.component("Bearing").parameters == d.component("BearingPedestal").parameters
    for name in ("AmbActuator", "BiasCurrent"):
        assert s.component(name).parameters == d.component(name).parameters
    assert s.experiment == d.experiment
    renamed = {str(c).replace("BearingPedestal", "Bearing") for c in d.connections}
    cut = {str(c) for c in s.connections} - renamed
    assert renamed <= {str(c) for c in s.connections}
    assert cut == {"Bearing.F_bx -> Pedestal.F_bx", "Bearing.F_by -> Pedestal.F_by", "Pedestal.x_p -> Bearing.x_p",
                   "Pedestal.y_p -> Bearing.y_p", "Pedestal.v_x_p -> Bearing.v_x_p", "Pedestal.v_y_p -> Bearing.v_y_p"}
