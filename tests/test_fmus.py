"""The three built ambex FMUs (BearingPedestal, AmbActuator, BiasCurrent) driven through fmpy.

Expected numbers come from the paper's equations, computed here; see test_physics.py for the pure functions.
Every instance is made by the `open_fmu` fixture of conftest.py (a fresh extraction, an fmpy FMU2Slave and a
recording logger) or by fmpy.simulate_fmu.
"""
from __future__ import annotations

import math
import re
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from ambex.bearing.build import FMUS
from conftest import FMI2_ERROR, FMI2_FATAL, all_finite

# Every test here runs against the Python (pythonfmu) and the native (C) build; see conftest.py.
FMU_BUILDS = ("python", "native")

# Table 2 / Table 1, written out here
M_S, M_P, K_P, G = 1.2, 2.0, 1.5e7, 9.81
F_S = 30.0
D_BALL, D_PITCH, R_IN = 3.18e-3, 18e-3, 7.41e-3
GAP_S, AREA, WINDINGS, BETA, MU_0 = 0.28e-3, 2.0e-4, 240, math.radians(22.5), 4e-7 * math.pi
C2B, S2B = math.cos(2 * BETA), math.sin(2 * BETA)

PLANT, AMB, BIAS = "BearingPedestal", "AmbActuator", "BiasCurrent"
AMB_OUTPUTS = ["F_MX", "F_MY", "F_M1", "F_M2", "gap1", "gap2"]


def rel(a, b):
    return abs(a - b) / abs(b)


def magnet(i, gap):
    """Eq. (22) with the moving gap of eqs. (23)-(24)."""
    return MU_0 * WINDINGS ** 2 * AREA * i ** 2 * math.cos(BETA) / (4 * gap ** 2)


def expect_error(call, inst, *patterns):
    """`call` must fail with fmi2Error (not Fatal) and log an Error naming what `patterns` say."""
    inst.log.clear()
    with pytest.raises(FMICallException) as exc:
        call()
    assert exc.value.status == FMI2_ERROR, (exc.value, inst.log.messages)
    errors = inst.log.errors()
    assert errors, inst.log.messages
    text = "\n".join(errors)
    for p in patterns:
        assert re.search(p, text), (p, text)
    assert not inst.log.texts(min_status=4), inst.log.messages  # nothing Fatal
    return text


# ============================================================================ modelDescription
def xml_root(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("name", [s.model_identifier for s in FMUS])
def test_validate_fmu_finds_no_problems(fmu_paths, name):
    assert validate_fmu(str(fmu_paths[name])) == []


@pytest.mark.parametrize("name", [s.model_identifier for s in FMUS])
def test_units_descriptions_and_capabilities(fmu_paths, name):
    root = xml_root(fmu_paths[name])
    units = {u.get("name"): u for u in root.iter("Unit")}
    assert units, "no UnitDefinitions"
    variables = list(root.find("ModelVariables"))
    assert variables
    for sv in variables:
        assert (sv.get("description") or "").strip(), sv.get("name")
        real = sv.find("Real")
        if real is None:
            continue
        unit = real.get("unit")
        assert unit in units, (sv.get("name"), unit)
        display = real.get("displayUnit")
        if display:
            assert display in {d.get("name") for d in units[unit].iter("DisplayUnit")}, (sv.get("name"), display)
    # every declared unit is used, and fmpy reads the same units
    used = {sv.find("Real").get("unit") for sv in variables if sv.find("Real") is not None}
    assert used == set(units)
    md = read_model_description(str(fmu_paths[name]))
    assert {u.name for u in md.unitDefinitions} == set(units)
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"
    de = root.find("DefaultExperiment")
    assert de is not None and float(de.get("stopTime")) > float(de.get("startTime", "0")) and float(de.get("stepSize")) > 0


def _structure(path):
    root = xml_root(path)
    variables = list(root.find("ModelVariables"))
    name_of = {i + 1: sv.get("name") for i, sv in enumerate(variables)}
    causality = {sv.get("name"): sv.get("causality") for sv in variables}
    outputs = {}
    for u in root.find("ModelStructure").find("Outputs"):
        assert "dependencies" in u.attrib, "dependencies must be given explicitly"
        deps = u.get("dependencies").split()
        outputs[name_of[int(u.get("index"))]] = {name_of[int(d)] for d in deps}
        kinds = u.get("dependenciesKind", "").split()
        assert len(kinds) == len(deps)
    initial = root.find("ModelStructure").find("InitialUnknowns")
    initial_names = {name_of[int(u.get("index"))] for u in initial} if initial is not None else set()
    return causality, outputs, initial_names


def test_model_structure_amb_feedthrough(fmu_paths):
    causality, outputs, initial = _structure(fmu_paths[AMB])
    assert set(outputs) == {n for n, c in causality.items() if c == "output"} == set(AMB_OUTPUTS)
    everything = {"i1", "i2", "dx", "dy"}
    assert outputs["F_MX"] == everything and outputs["F_MY"] == everything
    assert outputs["F_M1"] == {"i1", "dx", "dy"} and outputs["F_M2"] == {"i2", "dx", "dy"}
    assert outputs["gap1"] == {"dx", "dy"} and outputs["gap2"] == {"dx", "dy"}
    assert set(AMB_OUTPUTS) <= initial


@pytest.mark.parametrize("name", [PLANT, BIAS])
def test_model_structure_no_feedthrough(fmu_paths, name):
    causality, outputs, initial = _structure(fmu_paths[name])
    assert set(outputs) == {n for n, c in causality.items() if c == "output"}
    assert outputs and all(deps == set() for deps in outputs.values()), outputs
    # InitialUnknowns: every output and every calculated parameter (FMI 2.0, 2.2.8)
    assert initial == {n for n, c in causality.items() if c in ("output", "calculatedParameter")}


# ============================================================================ calculated parameters
def test_plant_calculated_parameters(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT])
    q = D_BALL / D_PITCH
    assert rel(p.get("f_r"), F_S) < 1e-12
    assert rel(p.get("f_BPFI"), 176.5) < 1e-9  # eq. (27), the paper's number
    assert rel(p.get("f_BPFO"), 10 * F_S / 2 * (1 - q)) < 1e-12
    assert rel(p.get("f_BSF"), D_PITCH * F_S / (2 * D_BALL) * (1 - q * q)) < 1e-12
    assert rel(p.get("f_FTF"), F_S / 2 * (1 - q)) < 1e-12
    r_b, a = D_BALL / 2, 0.1e-3
    assert rel(p.get("dent_depth"), a * a / (r_b + math.sqrt(r_b * r_b - a * a))) < 1e-9  # eq. (9): 3.1478 um
    assert rel(p.get("dent_arc"), 2 * math.asin(0.1 / 7.41)) < 1e-12  # eq. (10)


def test_plant_calculated_parameters_follow_parameters(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT], {"shaft_speed": 1200.0, "dent_length": 0.1e-3})
    assert rel(p.get("f_BPFI"), 10 * 20.0 / 2 * (1 + D_BALL / D_PITCH)) < 1e-12
    r_b, a = D_BALL / 2, 0.05e-3
    assert rel(p.get("dent_depth"), r_b - math.sqrt(r_b * r_b - a * a)) < 1e-9
    assert rel(p.get("dent_arc"), 2 * math.asin(0.05 / 7.41)) < 1e-12


# ============================================================================ AMB alone
@pytest.fixture
def amb(fmu_paths, open_fmu):
    a = open_fmu(fmu_paths[AMB], instance_name="amb")
    a.set(i1=1.0, i2=1.0)
    return a


def amb_out(a):
    return dict(zip(AMB_OUTPUTS, a.get_reals(AMB_OUTPUTS)))


def test_amb_centred_eq22_26(amb):
    o = amb_out(amb)
    f = magnet(1.0, GAP_S)
    assert f == pytest.approx(42.648, abs=5e-4)
    assert rel(o["F_M1"], f) < 1e-12 and rel(o["F_M2"], f) < 1e-12
    assert rel(o["F_MY"], -2 * f * C2B) < 1e-12 and o["F_MY"] == pytest.approx(-60.31, abs=5e-3)
    assert o["F_MX"] == 0.0
    assert o["gap1"] == GAP_S and o["gap2"] == GAP_S
    amb.step(1e-4)  # stateless: a step changes nothing
    assert amb_out(amb) == o


def test_amb_rotor_down_pulls_harder(amb):
    f0 = amb_out(amb)["F_MY"]
    dy = -20e-6
    amb.set(dy=dy)
    o = amb_out(amb)
    gap = GAP_S + dy * C2B  # eq. (23)/(24) with dx = 0
    assert rel(o["gap1"], gap) < 1e-12 and rel(o["gap2"], gap) < 1e-12
    assert rel(o["F_M1"], magnet(1.0, gap)) < 1e-12
    assert rel(o["F_MY"], -2 * magnet(1.0, gap) * C2B) < 1e-12
    assert o["F_MY"] < f0 < 0  # more pull downwards
    assert abs(o["F_MX"]) < 1e-12


def test_amb_negative_stiffness_vertical(amb):
    """F_MY = -(F1 + F2) cos 2b, F_i ~ 1/gap_i^2, gap_i = s + dy cos 2b (+-dx sin 2b):
    dF_i/ddy = -2 F_i cos 2b / gap_i, so dF_MY/ddy = 2 (F1 + F2) cos^2 2b / s at the centre (> 0: a
    negative stiffness, the force grows in the direction of the displacement)."""
    h = 1e-8
    amb.set(dy=h)
    up = amb_out(amb)["F_MY"]
    amb.set(dy=-h)
    down = amb_out(amb)["F_MY"]
    fd = (up - down) / (2 * h)
    f = magnet(1.0, GAP_S)
    analytic = 2 * (2 * f) * C2B ** 2 / GAP_S
    assert analytic == pytest.approx(3.0463e5, rel=1e-4)
    assert rel(fd, analytic) < 1e-6  # central difference: truncation ~ (h/s)^2, rounding ~ 1e-16 F / h


def test_amb_horizontal_displacement_pulls_further(amb):
    """dx > 0 opens gap 1 and closes gap 2 (magnet 2 sits below-right), so F_MX = (F2 - F1) sin 2b > 0: the
    rotor is pulled further the way it moved; dF_MX/ddx = 2 (F1 + F2) sin^2 2b / s at the centre."""
    dx = 10e-6
    amb.set(dx=dx)
    o = amb_out(amb)
    g1, g2 = GAP_S + dx * S2B, GAP_S - dx * S2B
    assert rel(o["gap1"], g1) < 1e-12 and rel(o["gap2"], g2) < 1e-12
    f1, f2 = magnet(1.0, g1), magnet(1.0, g2)
    assert rel(o["F_MX"], (f2 - f1) * S2B) < 1e-9
    assert o["F_MX"] > 0
    assert rel(o["F_MY"], -(f1 + f2) * C2B) < 1e-12
    h = 1e-8
    amb.set(dx=h)
    right = amb_out(amb)["F_MX"]
    amb.set(dx=-h)
    left = amb_out(amb)["F_MX"]
    assert rel((right - left) / (2 * h), 2 * (2 * magnet(1.0, GAP_S)) * S2B ** 2 / GAP_S) < 1e-6


def test_amb_currents_enter_squared(amb):
    amb.set(i1=2.0, i2=0.5)
    o = amb_out(amb)
    assert rel(o["F_M1"], 4 * magnet(1.0, GAP_S)) < 1e-12 and rel(o["F_M2"], magnet(0.5, GAP_S)) < 1e-12
    assert rel(o["F_MX"], -(o["F_M1"] - o["F_M2"]) * S2B) < 1e-12  # eq. (25)


# ============================================================================ plant alone
def plant_run(path, stop, start_values, input=None, output=("y_p", "F_by", "a_y_p")):
    return simulate_fmu(str(path), stop_time=stop, step_size=1e-4, output_interval=1e-4,
                        start_values=start_values, input=input, output=list(output))


def test_plant_equilibrium_without_force(fmu_paths):
    """Averaged over time, eqs. (19) + (21) at a bounded steady motion give K_p <y_p> = -(m_s + m_p) g and
    <F_by> = -m_s g, whatever the varying ball stiffness does."""
    r = plant_run(fmu_paths[PLANT], 0.5, {"dent_length": 0.0})
    late = r["time"] >= 0.3
    y_eq = -(M_S + M_P) * G / K_P
    err_y = rel(r["y_p"][late].mean(), y_eq)
    err_f = rel(r["F_by"][late].mean(), -M_S * G)
    print(f"healthy, no force: y_p error {err_y:.2e}, F_by error {err_f:.2e}")
    assert err_y < 5e-3
    assert err_f < 5e-3
    assert all_finite(r["a_y_p"])


def test_plant_equilibrium_with_input_table(fmu_paths):
    """F_MY = -60 N as an fmpy input table: y_p = -((m_s + m_p) g + 60)/K_p, F_by = -m_s g - 60 N."""
    table = np.array([(0.0, -60.0), (0.5, -60.0)], dtype=[("time", np.float64), ("F_MY", np.float64)])
    r = plant_run(fmu_paths[PLANT], 0.5, {"dent_length": 0.0}, input=table)
    late = r["time"] >= 0.3
    y_eq = -((M_S + M_P) * G + 60.0) / K_P
    err_y = rel(r["y_p"][late].mean(), y_eq)
    err_f = rel(r["F_by"][late].mean(), -M_S * G - 60.0)
    print(f"healthy, F_MY = -60 N: y_p error {err_y:.2e}, F_by error {err_f:.2e}")
    assert err_y < 5e-3
    assert err_f < 5e-3
    # the input really arrived: without it the mean is 60/(3.2 g + 60) = 66 % smaller
    assert r["y_p"][late].mean() < -((M_S + M_P) * G + 30.0) / K_P


def _max_diff_ratios(runs, key):
    diffs = [float(np.max(np.abs(runs[k][key] - runs[k + 1][key]))) for k in range(len(runs) - 1)]
    return diffs, [diffs[k] / diffs[k + 1] for k in range(len(diffs) - 1)]


H_MAX = (2e-5, 1e-5, 5e-6, 2.5e-6)


def test_rk4_fourth_order_on_a_smooth_problem(fmu_paths):
    """Shaft at rest (no ball motion), F_MY = -60 N, started 10 % off the equilibrium: the four lower balls
    stay in contact and the others clear, so the right-hand side is smooth and classical RK4's global error
    goes as h^4: halving h_max divides successive differences by 16. Measured: 15.9, 16.0, 16.0."""
    from scipy.optimize import brentq

    from ambex_model import PlantParameters
    from ambex_model import dynamics as dyn

    plant = PlantParameters(shaft_speed_rad_s=0.0)
    p, d = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(10)
    load = M_S * G + 60.0
    dy_eq = brentq(lambda dy: dyn.contact_forces(0.0, 0.0, dy, p, d, balls, np.empty(10))[1] + load, -1e-4, 0.0)
    yp_eq = -((M_S + M_P) * G + 60.0) / K_P
    start = {"shaft_speed": 0.0, "dent_length": 0.0, "F_MY": -60.0, "y_p0": yp_eq, "y_s0": yp_eq + 1.1 * dy_eq}
    runs = [simulate_fmu(str(fmu_paths[PLANT]), stop_time=0.01, step_size=1e-4, output_interval=1e-4,
                         start_values={**start, "h_max": h}, output=["a_y_p", "dy_sp"]) for h in H_MAX]
    # the contact set stayed the same: balls at 216/324 deg (|sin| = 0.588) stay pressed
    assert np.all(-runs[-1]["dy_sp"] * math.sin(math.radians(36)) > 3e-6)
    diffs, ratios = _max_diff_ratios(runs, "a_y_p")
    print("smooth: max |a_y_p| differences", diffs, "ratios", ratios)
    for r in ratios:
        assert 12.0 < r < 20.0, ratios  # 16 for fourth order


def test_rk4_convergence_with_the_dent(fmu_paths):
    """The default run (dent, 1800 rpm) through 0.05 s: successive differences shrink, but only by ~4 per
    halving. The half-sine clearance of eq. (11) starts and ends with a nonzero slope (d pi/phi), so the
    contact force has a kink in time at the dent edges and fixed-step RK4 drops to second order there
    (error ~ jump * h^2 per crossing); the Hertz onset delta^1.5 of balls entering the load zone adds more
    such points. Measured ratios of max |a_y_p| differences: 4.61, 4.04, 3.45 (the end values alone
    scatter, 11.4 / 0.46 / 3.7, because the error oscillates in sign)."""
    runs = [simulate_fmu(str(fmu_paths[PLANT]), stop_time=0.05, step_size=1e-4, output_interval=1e-4,
                         start_values={"h_max": h}, output=["a_y_p"]) for h in H_MAX]
    diffs, ratios = _max_diff_ratios(runs, "a_y_p")
    end = [abs(runs[k]["a_y_p"][-1] - runs[k + 1]["a_y_p"][-1]) for k in range(len(runs) - 1)]
    print("dent: max |a_y_p| differences", diffs, "ratios", ratios, "end differences", end)
    assert diffs[0] > diffs[1] > diffs[2] > 0
    for r in ratios:
        assert 3.0 < r < 8.0, ratios  # second order: 4
    # the differences are small against the signal itself
    assert diffs[-1] < 1e-3 * np.max(np.abs(runs[-1]["a_y_p"]))


# ============================================================================ defaults
@pytest.mark.parametrize("name", [PLANT, AMB, BIAS])
def test_runs_standalone_with_defaults(fmu_paths, name):
    r = simulate_fmu(str(fmu_paths[name]))
    md = read_model_description(str(fmu_paths[name]))
    assert r["time"][-1] == pytest.approx(float(md.defaultExperiment.stopTime))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert set(outputs) <= set(r.dtype.names)
    for n in outputs:
        assert np.all(np.isfinite(r[n])), n
    if name == PLANT:
        assert np.std(r["a_y_p"][r["time"] > 0.6]) > 0  # the dent excites the pedestal
    if name == BIAS:
        assert np.all(r["i1"] == 1.0) and np.all(r["i2"] == 1.0)  # Table 2: i = 1 A


# ============================================================================ FMU state
def plant_case():
    outs = ["x_s", "y_s", "x_p", "y_p", "v_x_s", "v_y_s", "v_x_p", "v_y_p", "a_x_p", "a_y_p", "F_bx", "F_by"]
    return PLANT, {}, 1e-4, 200, 50, lambda k: {"F_MY": -60.0 + 10.0 * math.sin(0.3 * k)}, outs, \
        {"dent_length": 0.0, "h_max": 1e-5, "m_s": 1.5}


def amb_case():
    return AMB, {}, 1e-3, 5, 20, lambda k: {"i1": 1.0 + 0.01 * k, "i2": 1.0, "dx": 1e-6 * k, "dy": -2e-6 * k}, \
        AMB_OUTPUTS, {"s": 0.3e-3}


def bias_case():
    return BIAS, {"t_on": 0.0125}, 1e-3, 10, 10, lambda k: {"i_bias": 1.0 + 0.1 * k}, ["i1", "i2"], \
        {"t_on": 1.0}


CASES = {PLANT: plant_case, AMB: amb_case, BIAS: bias_case}


def _record(inst, schedule, n, h, outs):
    rows = [tuple(inst.get_reals(outs))]
    for k in range(n):
        inst.set(**schedule(k))
        inst.step(h)
        rows.append(tuple(inst.get_reals(outs)))
    return rows


@pytest.mark.parametrize("name", [PLANT, AMB, BIAS])
def test_state_round_trip_bit_for_bit(fmu_paths, open_fmu, name):
    _, start, h, n1, n2, schedule, outs, other_start = CASES[name]()
    a = open_fmu(fmu_paths[name], start)
    for k in range(n1):
        a.step(h)
    t1 = a.time
    state = a.fmu.getFMUstate()
    first = _record(a, schedule, n2, h, outs)
    assert len(set(first)) > 2  # the outputs change over the recorded steps
    a.fmu.setFMUstate(state)
    a.time = t1
    again = _record(a, schedule, n2, h, outs)
    assert again == first  # ==, bit for bit

    # serialized, restored into a fresh instance initialized with different parameters
    blob = a.fmu.serializeFMUstate(state)
    a.fmu.freeFMUstate(state)
    b = open_fmu(fmu_paths[name], other_start)
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.time = t1
    fresh = _record(b, schedule, n2, h, outs)
    assert fresh == first
    assert a.log.errors() == [] and b.log.errors() == []


def test_state_of_another_fmu_is_refused(fmu_paths, open_fmu):
    plant = open_fmu(fmu_paths[PLANT], instance_name="plant")
    amb = open_fmu(fmu_paths[AMB], instance_name="amb")
    amb.set(i1=1.0, i2=1.0, dy=-10e-6)
    before = amb_out(amb)
    plant.step(1e-4)
    state = plant.fmu.getFMUstate()
    blob = plant.fmu.serializeFMUstate(state)
    expect_error(lambda: amb.fmu.setFMUstate(amb.fmu.deSerializeFMUstate(blob)), amb,
                 r"belongs to 'BearingPedestal', not 'AmbActuator'")
    expect_error(lambda: amb.fmu.setFMUstate(state), amb, r"belongs to 'BearingPedestal'")
    expect_error(lambda: amb.fmu.setFMUstate(amb.fmu.deSerializeFMUstate(b"not a state")), amb,
                 r"not an ambex FMU state")
    plant.fmu.freeFMUstate(state)
    assert amb_out(amb) == before  # refused: nothing changed
    amb.step(1e-3)
    assert amb_out(amb) == before


# ============================================================================ bad input
@pytest.mark.parametrize("var, value, pattern", [
    ("m_s", 0.0, r"m_s = 0\.0 kg is outside its allowed range: > 0(\.0)? kg"),
    ("m_s", -1.2, r"m_s = -1\.2 kg is outside its allowed range: > 0"),
    ("K_p", 0.0, r"K_p = 0\.0 N/m is outside its allowed range: > 0"),
    ("K_p", -1.5e7, r"K_p = -15000000\.0 N/m is outside its allowed range: > 0"),
    ("h_max", 0.0, r"h_max = 0\.0 s is outside its allowed range: > 0"),
    ("h_max", -5e-6, r"h_max = -5e-06 s is outside its allowed range: > 0"),
    ("n_balls", 2, r"n_balls = 2 is outside its allowed range: >= 3"),
    ("dent_length", -1e-4, r"dent_length = -0\.0001 m is outside its allowed range: >= 0"),
    ("g", math.nan, r"g = nan m/s2 is outside its allowed range: a finite number"),
])
def test_plant_bad_parameter_refused_on_set(fmu_paths, open_fmu, var, value, pattern):
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    p.setup()
    p.enter_init()
    before = p.get(var)
    expect_error(lambda: p.set(**{var: value}), p, pattern, r"^plant: ")
    assert p.get(var) == before  # the refused value was not kept
    p.exit_init()  # the defaults are still good
    p.step(1e-4)
    assert all_finite(p.get_reals(["y_p", "a_y_p"]))


@pytest.mark.parametrize("values, pattern", [
    ({"dent_length": 3.18e-3}, r"dent_length = 0\.00318 is outside its allowed range: 0 <= dent_length < d_b = 0\.00318 m"),
    ({"dent_length": 5e-3}, r"dent_length = 0\.005 is outside its allowed range: 0 <= dent_length < d_b"),
    ({"R": 7.0e-3}, r"R = 0\.007 is outside its allowed range: > r = 0\.00741 m"),
    ({"R": 7.41e-3}, r"R = 0\.00741 is outside its allowed range: > r = 0\.00741 m"),
])
def test_plant_bad_combination_refused_at_exit_initialization(fmu_paths, open_fmu, values, pattern):
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    p.setup()
    p.enter_init()
    p.set(**values)  # each value alone is in range
    expect_error(p.exit_init, p, pattern, r"exitInitializationMode")
    expect_error(lambda: p.step(1e-4), p, r"doStep before initialization ended")


def test_amb_bad_gap_parameter(fmu_paths, open_fmu):
    a = open_fmu(fmu_paths[AMB], initialize=False, instance_name="amb")
    a.setup()
    a.enter_init()
    for s in (0.0, -0.28e-3):
        expect_error(lambda: a.set(s=s), a, rf"s = {s!r} m is outside its allowed range: > 0")
    assert a.get("s") == GAP_S
    a.exit_init()


@pytest.mark.parametrize("name, var, good", [(PLANT, "F_MY", -60.0), (PLANT, "F_MX", 3.0), (AMB, "i1", 1.0),
                                            (AMB, "dx", 5e-6), (AMB, "dy", -5e-6)])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_refused_and_fmu_still_works(fmu_paths, open_fmu, name, var, good, bad):
    inst = open_fmu(fmu_paths[name], instance_name="inst")
    if name == AMB:
        inst.set(i1=1.0, i2=1.0)
    inst.set(**{var: good})
    inst.step(1e-4)
    outs = [n for n in inst.names("output") if inst.variables[n].type == "Real"]
    before = inst.get_reals(outs)
    unit = inst.variables[var].unit
    expect_error(lambda: inst.set(**{var: bad}), inst,
                 rf"^inst: {var} = {re.escape(repr(bad))} {re.escape(unit)} is outside its allowed range: a finite number")
    assert inst.get(var) == good  # the previous value was kept
    if name == AMB:
        assert inst.get_reals(outs) == before  # and so were the outputs
    inst.set(**{var: good})
    inst.step(1e-4)
    assert all_finite(inst.get_reals(outs))


def test_amb_gap_closing_refused(fmu_paths, open_fmu):
    a = open_fmu(fmu_paths[AMB], instance_name="amb")
    a.set(i1=1.0, i2=1.0)
    # dy = -0.3 mm does NOT close the 0.28 mm gap: the gaps lie at 2 beta = 45 deg, gap = s + dy cos 45 > 0
    a.set(dy=-0.3e-3)
    assert rel(a.get("gap1"), GAP_S - 0.3e-3 * C2B) < 1e-12 and a.get("gap1") == pytest.approx(6.787e-5, rel=1e-3)
    before = amb_out(a)
    # dy < -s / cos 2beta = -0.396 mm closes both
    expect_error(lambda: a.set(dy=-0.4e-3), a, r"gap1 = -2\.84\d*e-06 m is outside its allowed range: > 0 m",
                 r"rotor touches magnet 1")
    assert a.get("dy") == -0.3e-3 and amb_out(a) == before
    # dx alone closes gap 2 only: gap2 = s - dx sin 2beta
    a.set(dy=0.0)
    expect_error(lambda: a.set(dx=0.4e-3), a, r"gap2 = -2\.84\d*e-06 m is outside its allowed range: > 0 m")
    assert a.get("dx") == 0.0
    a.set(dx=1e-6)
    a.step(1e-3)
    assert all_finite(amb_out(a).values())
    assert rel(amb_out(a)["gap2"], GAP_S - 1e-6 * S2B) < 1e-12


def test_fixed_parameter_after_initialization_refused(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT], instance_name="plant")
    expect_error(lambda: p.set(m_s=2.0), p, r"m_s is a fixed parameter and can only be set before initialization")
    assert p.get("m_s") == M_S
    a = open_fmu(fmu_paths[AMB], instance_name="amb")
    expect_error(lambda: a.set(s=0.3e-3), a, r"s is a fixed parameter")
    expect_error(lambda: a.set(n_a=100), a, r"n_a is a fixed parameter")
    # a tunable parameter can change: BiasCurrent's i_bias
    b = open_fmu(fmu_paths[BIAS], instance_name="bias")
    b.set(i_bias=2.5)
    b.step(1e-3)
    assert b.get("i1") == 2.5 and b.get("i2") == 2.5
    b.set(enabled=False)
    assert b.get("i1") == 0.0


def test_outputs_cannot_be_set_and_time_must_match(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT], instance_name="plant")
    expect_error(lambda: p.set(y_p=1.0), p, r"y_p is a output and cannot be set|y_p is an? output")
    expect_error(lambda: p.fmu.doStep(0.5, 1e-4), p, r"doStep at t = 0\.5 s, but the FMU is at t = 0\.0 s")
    expect_error(lambda: p.fmu.doStep(0.0, 0.0), p, r"communication step size = 0\.0 s is outside its allowed range")
    p.step(1e-4)
    assert all_finite(p.get_reals(["y_p", "a_y_p"]))


def test_many_refused_calls_on_one_instance(fmu_paths, open_fmu):
    """pythonfmu 0.7.0 released the instance on every Python exception (use after free by the third one);
    the FMUs must log and return instead. Fifty refusals in a row, then normal work."""
    a = open_fmu(fmu_paths[AMB], instance_name="amb")
    a.set(i1=1.0, i2=1.0)
    for k in range(50):
        with pytest.raises(FMICallException) as exc:
            a.set(dx=math.nan if k % 2 else 1.0)  # 1 m: closes gap 2
        assert exc.value.status == FMI2_ERROR
    assert len(a.log.errors()) == 50
    a.set(dx=0.0)
    a.step(1e-3)
    assert rel(amb_out(a)["F_MY"], -2 * magnet(1.0, GAP_S) * C2B) < 1e-12


def test_huge_step_is_an_error_not_a_crash_or_a_hang(fmu_paths, open_fmu):
    """A step that would need more than 1e6 internal RK4 steps is refused with the range (review finding)."""
    p = open_fmu(fmu_paths[PLANT], instance_name="plant")
    expect_error(lambda: p.fmu.doStep(0.0, 1e30), p,
                 r"communication step size = 1e\+30 is outside its allowed range: <= 1e\+06 internal steps")
    assert p.log.texts(status=FMI2_FATAL) == []  # an error, not an internal error
    p.step(1e-4)  # the FMU is still at t = 0 and works
    assert all_finite(p.get_reals(["y_p", "a_y_p"]))


def test_state_saved_in_initialization_mode_restores_into_a_running_instance(fmu_paths, open_fmu):
    """The mode is not part of the FMU state: restoring an initialization-mode state rewinds the values,
    it does not undo exitInitializationMode (review finding: the instance refused every step after)."""
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    p.setup()
    p.enter_init()
    s0 = p.fmu.getFMUstate()
    p.exit_init()
    p.step(1e-4)
    first = p.get_reals(["y_s", "a_y_p"])
    p.fmu.setFMUstate(s0)
    p.time = 0.0
    p.step(1e-4)
    assert p.get_reals(["y_s", "a_y_p"]) == first
    expect_error(lambda: p.set(K_b=1e9), p, r"K_b is a fixed parameter and can only be set before initialization")
