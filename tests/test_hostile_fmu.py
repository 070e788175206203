"""Hostile input to the five FMUs (issue 13): crafted FMU states, call orders, non-finite values, bounds.

Every refusal must be fmi2Error naming the variable and the reason, never fmi2Fatal, a crash or a
non-finite value returned with fmi2OK; a refused call must change nothing, which is shown by stepping the
refused instance next to a twin that never saw the call (two paths, bit-for-bit equal).
"""
from __future__ import annotations

import json
import math

import pytest

from conftest import all_finite
from test_fmus import expect_error

PLANT, AMB, BIAS, BEARING, PEDESTAL = "BearingPedestal", "AmbActuator", "BiasCurrent", "Bearing", "Pedestal"
H = 5e-5
RK4_REAL_AXIS_LIMIT = 2.785293563405282  # root of 1 + z/2 + z^2/6 + z^3/24 = 0: RK4 is stable on [-2.785, 0]


def stepped(open_fmu, path, n, name):
    inst = open_fmu(path, instance_name=name)
    for _ in range(n):
        inst.step(H)
    return inst


def outputs(inst):
    return inst.get_reals(inst.names("output", "Real"))


def edited_state(inst, edit):
    """The instance's serialized state, decoded, edited by `edit(doc)` and encoded again."""
    state = inst.fmu.getFMUstate()
    doc = json.loads(bytes(inst.fmu.serializeFMUstate(state)).decode())
    inst.fmu.freeFMUstate(state)
    edit(doc)
    return json.dumps(doc).encode()


def _set(key, value):
    def edit(doc):
        doc["values"][key] = value
    return edit


def _array(key, values):
    def edit(doc):
        doc["values"][key] = {"__ndarray__": values, "dtype": "float64", "shape": [len(values)]}
    return edit


CRAFTED = [  # (FMU, edit of the decoded state, pattern of the refusal)
    (BEARING, _array("ys", []), r"ys must be an array of dtype float64 and shape \(4,\)"),
    (BEARING, _array("ys", [0.0, 0.0]), r"ys must be an array .* shape \(4,\), not dtype float64, shape \(2,\)"),
    (PLANT, _array("y", [1.0] * 9), r"y must be an array .* shape \(8,\)"),
    (PLANT, _array("y", [math.nan] * 8), r"y holds values that are not finite"),
    (BEARING, _set("step", 1.0), r"unknown: step"),
    (PLANT, lambda d: d["values"].pop("K_b"), r"missing: K_b"),
    (PLANT, _set("n_balls", -5), r"n_balls = -5 is outside its allowed range: >= 3"),
    (PLANT, _set("n_balls", 2**31 - 1), r"n_balls = 2147483647 is outside its allowed range: <= 200"),
    (PLANT, _set("h_max", -1.0), r"h_max = -1\.0 s is outside its allowed range: > 0"),
    (PLANT, _set("n_balls", 9.5), r"n_balls = 9\.5 is not a Integer"),
    (PLANT, _set("R", 1e-3), r"R = 0\.001 is outside its allowed range: > r"),  # the model's joint check
    (PEDESTAL, _set("time", math.inf), r"time = inf s is not a finite number"),
    (AMB, _set("F_MX", "x"), r"F_MX = 'x' is not a Real"),
    (BIAS, _set("enabled", 1), r"enabled = 1 is not a Boolean"),
    (BIAS, lambda d: d.update(model="BearingPedestal"), r"belongs to 'BearingPedestal'"),
    (BIAS, lambda d: d.update(extra=1), r"unexpected keys \['extra'\]"),
]


@pytest.mark.parametrize("name, edit, pattern", CRAFTED, ids=[f"{c[0]}-{i}" for i, c in enumerate(CRAFTED)])
def test_crafted_state_is_refused_and_changes_nothing(fmu_paths, open_fmu, name, edit, pattern):
    victim = stepped(open_fmu, fmu_paths[name], 20, "victim")
    twin = stepped(open_fmu, fmu_paths[name], 20, "twin")
    blob = edited_state(victim, edit)
    expect_error(lambda: victim.fmu.setFMUstate(victim.fmu.deSerializeFMUstate(blob)), victim,
                 r"fmi2SetFMUstate: refused, nothing restored", pattern)
    victim.log.clear()
    for _ in range(20):
        victim.step(H)
        twin.step(H)
    assert outputs(victim) == outputs(twin)  # bit for bit: the refused state left no trace
    assert victim.log.errors() == []


def test_unreadable_state_bytes_are_refused(fmu_paths, open_fmu):
    inst = stepped(open_fmu, fmu_paths[BEARING], 5, "bearing")
    deep = b"[" * 100000 + b"]" * 100000  # deeper than the JSON reader recurses
    for blob in (b"\xff\xfe", deep, b'{"format": "ambex-fmu-state/1", "model": "Bearing", "values": '
                                   b'{"ys": {"__ndarray__": [1], "dtype": "object", "shape": [1]}}}'):
        expect_error(lambda: inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob)), inst, r"refused")
    inst.step(H)
    assert all_finite(outputs(inst))


# ============================================================================ FMI call order
def test_state_machine_is_enforced(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PEDESTAL], initialize=False, instance_name="pedestal")
    p.setup()
    expect_error(p.exit_init, p, r"fmi2ExitInitializationMode is not allowed in instantiated")
    expect_error(lambda: p.fmu.doStep(0.0, H), p, r"fmi2DoStep is not allowed in instantiated")
    p.enter_init()
    expect_error(p.enter_init, p, r"fmi2EnterInitializationMode is not allowed in initialization mode")
    expect_error(lambda: p.setup(0.0), p, r"fmi2SetupExperiment is not allowed in initialization mode")
    p.exit_init()
    expect_error(p.exit_init, p, r"fmi2ExitInitializationMode is not allowed in stepping")
    p.step(H)
    p.fmu.terminate()
    expect_error(lambda: p.fmu.doStep(p.time, H), p, r"fmi2DoStep is not allowed in terminated")
    expect_error(lambda: p.set(F_by=1.0), p, r"fmi2SetReal is not allowed after fmi2Terminate")
    assert all_finite(outputs(p))  # values can still be read after terminate


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_start_time_and_communication_point_refused(fmu_paths, open_fmu, bad):
    b = open_fmu(fmu_paths[BIAS], initialize=False, instance_name="bias")
    expect_error(lambda: b.setup(bad), b, rf"start time = {bad!r} s is outside its allowed range: a finite number")
    b.initialize()  # the refused call left the instance at t = 0, still instantiated
    expect_error(lambda: b.fmu.doStep(bad, H), b, r"communication point = .* s is outside its allowed range")
    b.step(H)
    assert b.get("i1") == 1.0  # the bias current, switched on at t_on = 0


# ============================================================================ non-finite outputs
def test_amb_huge_current_is_refused_not_an_infinite_force(fmu_paths, open_fmu):
    a = open_fmu(fmu_paths[AMB], instance_name="amb")
    a.set(i1=1.0, i2=1.0)
    before = outputs(a)
    expect_error(lambda: a.set(i1=1e160), a, r"F_M\w = .*inf.* is not a finite number for i1 = 1e\+160 A")
    assert outputs(a) == before  # the refused input was not kept


def test_amb_tiny_gap_parameter_is_refused_at_initialization(fmu_paths, open_fmu):
    a = open_fmu(fmu_paths[AMB], initialize=False, instance_name="amb")
    a.setup()
    a.enter_init()
    a.set(s=1e-300, i1=1.0)
    expect_error(a.exit_init, a, r"(F_M\w|gap\d) = .* (is not a finite number|outside its allowed range)")


def test_bearing_huge_pedestal_position_is_refused(fmu_paths, open_fmu):
    b = stepped(open_fmu, fmu_paths[BEARING], 5, "bearing")
    before = outputs(b)
    expect_error(lambda: b.set(y_p=1e300), b, r"F_bx, F_by = .* N are not finite .* y_p = 1e\+300 m")
    assert outputs(b) == before


def test_pedestal_outside_rk4_stability_is_refused_at_the_first_step(fmu_paths, open_fmu):
    """c_p = 1e7 N.s/m on m_p = 2 kg: the fast mode -c_p/m_p needs h < 2.785 m_p/c_p = 5.6e-7 s < h_max."""
    m_p, c_p = 2.0, 1e7
    p = open_fmu(fmu_paths[PEDESTAL], {"c_p": c_p}, instance_name="pedestal")
    text = expect_error(lambda: p.step(H), p, r"internal step h = 5e-06 s is outside its allowed range: <= ")
    bound = float(text.split("<= ")[1].split(" s")[0])
    assert abs(bound / (RK4_REAL_AXIS_LIMIT * m_p / c_p) - 1) < 1e-5  # c_p^2 >> 4 m_p K_p: overdamped limit
    q = open_fmu(fmu_paths[PEDESTAL], {"c_p": c_p, "h_max": 0.9 * bound}, instance_name="stable")
    for _ in range(200):
        q.step(H)
    assert all_finite(outputs(q)) and abs(q.get("y_p")) < 1e-5


def test_calculated_parameter_overflow_is_an_error_not_fatal(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    p.setup()
    p.enter_init()
    p.set(d_b=1e300, D=1e301)
    expect_error(lambda: p.get("f_BPFI"), p, r"f_BPFI")


# ============================================================================ bounds of one call
def test_ball_count_is_bounded(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    for n in (201, 10_000_000, 2**31 - 1):
        expect_error(lambda: p.set(n_balls=n), p, rf"n_balls = {n} is outside its allowed range: <= 200")
    big = open_fmu(fmu_paths[PLANT], {"n_balls": 200, "d_b": 0.25e-3}, instance_name="big")
    big.step(H)
    assert all_finite(outputs(big))


def test_internal_steps_per_do_step_are_bounded(fmu_paths, open_fmu):
    """50 s at h_max = 5e-6 s is 1e7 internal steps: refused at once instead of computing for a minute."""
    for name in (PLANT, BEARING, PEDESTAL):
        p = open_fmu(fmu_paths[name], instance_name=name)
        expect_error(lambda: p.fmu.doStep(0.0, 50.0), p,
                     r"communication step size = 50\.0 is outside its allowed range: <= 1e\+06 internal steps")
        p.step(H)  # still at t = 0 and working
        assert all_finite(outputs(p))
