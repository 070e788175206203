"""Hostile input to the five FMUs (issue 13): crafted FMU states, call orders, non-finite values, bounds.

Every refusal must be fmi2Error naming the variable and the reason, never fmi2Fatal, a crash or a
non-finite value returned with fmi2OK; a refused call must change nothing, which is shown by stepping the
refused instance next to a twin that never saw the call (two paths, bit-for-bit equal).

Every test runs against the Python and the native (C) build. The two serialize FMU states differently
(JSON of named values; a checksummed byte layout, see fmu_src/native/ambex_fmi2.c), so crafted states are
written in each build's own format: `NativeState` reads and writes the native one, checksum included, as an
attacker who knows the format would.
"""
from __future__ import annotations

import json
import math

import pytest

from conftest import all_finite
from native_state import NativeState
from test_fmus import expect_error

PLANT, AMB, BIAS, BEARING, PEDESTAL = "BearingPedestal", "AmbActuator", "BiasCurrent", "Bearing", "Pedestal"
H = 5e-5
FMU_BUILDS = ("python", "native")
RK4_REAL_AXIS_LIMIT = 2.785293563405282  # root of 1 + z/2 + z^2/6 + z^3/24 = 0: RK4 is stable on [-2.785, 0]


def stepped(open_fmu, path, n, name):
    inst = open_fmu(path, instance_name=name)
    for _ in range(n):
        inst.step(H)
    return inst


def outputs(inst):
    return inst.get_reals(inst.names("output", "Real"))


def serialized(inst) -> bytes:
    state = inst.fmu.getFMUstate()
    blob = bytes(inst.fmu.serializeFMUstate(state))
    inst.fmu.freeFMUstate(state)
    return blob


def edited_state(inst, edit):
    """The instance's serialized state (Python build), decoded, edited by `edit(doc)` and encoded again."""
    doc = json.loads(serialized(inst).decode())
    edit(doc)
    return json.dumps(doc).encode()


def native_state(inst) -> NativeState:
    return NativeState.of(serialized(inst), inst.md)


def edited_native_state(inst, edit):
    doc = native_state(inst)
    assert doc.encode() == serialized(inst)  # the codec reads and writes the format exactly
    edit(doc)
    return doc.encode()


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




def _value(key, value):
    def edit(doc):
        doc.values[key] = value
    return edit


def _attr(key, value):
    return lambda doc: setattr(doc, key, value)


# The same refusals in the native format: a value by value reference is a double there, so a type is wrong
# when the double is not one of that type's values.
CRAFTED_NATIVE = [
    (BEARING, lambda d: setattr(d, "x", [math.nan] * len(d.x)), r"internal state holds values that are not finite"),
    (PLANT, _attr("x", [1.0, math.inf] + [0.0] * 6), r"internal state holds values that are not finite"),
    (PLANT, _value("n_balls", -5.0), r"n_balls = -5 is outside its allowed range: >= 3"),
    (PLANT, _value("n_balls", 2.0**31 - 1), r"n_balls = 2147483647 is outside its allowed range: <= 200"),
    (PLANT, _value("n_balls", 1e300), r"n_balls = 1e\+300 is not a Integer"),
    (PLANT, _value("h_max", -1.0), r"h_max = -1\.0 s is outside its allowed range: > 0"),
    (PLANT, _value("n_balls", 9.5), r"n_balls = 9\.5 is not a Integer"),
    (PLANT, _value("R", 1e-3), r"R = 0\.001 is outside its allowed range: > r"),  # the model's joint check
    (PEDESTAL, _attr("time", math.inf), r"time = inf s is not a finite number"),
    (AMB, _value("F_MX", math.nan), r"F_MX = nan is not a finite number"),
    (BIAS, _value("enabled", 0.5), r"enabled = 0\.5 is not a Boolean"),
    (BIAS, _attr("model", "BearingPedestal"), r"belongs to 'BearingPedestal'"),
]


def crafted_cases():
    return ([pytest.param("python", *c, id=f"python-{c[0]}-{i}") for i, c in enumerate(CRAFTED)]
            + [pytest.param("native", *c, id=f"native-{c[0]}-{i}") for i, c in enumerate(CRAFTED_NATIVE)])


@pytest.mark.parametrize("build, name, edit, pattern", crafted_cases())
def test_crafted_state_is_refused_and_changes_nothing(request, open_fmu, build, name, edit, pattern):
    path = request.getfixturevalue(f"{build}_fmu_dir") / f"{name}.fmu"
    victim = stepped(open_fmu, path, 20, "victim")
    twin = stepped(open_fmu, path, 20, "twin")
    blob = (edited_state if build == "python" else edited_native_state)(victim, edit)
    expect_error(lambda: victim.fmu.setFMUstate(victim.fmu.deSerializeFMUstate(blob)), victim,
                 r"fmi2(Set|DeSerialize)FMUstate: refused, nothing restored", pattern)
    victim.log.clear()
    for _ in range(20):
        victim.step(H)
        twin.step(H)
    assert outputs(victim) == outputs(twin)  # bit for bit: the refused state left no trace
    assert victim.log.errors() == []


def test_unreadable_state_bytes_are_refused(fmu_build, fmu_paths, open_fmu):
    inst = stepped(open_fmu, fmu_paths[BEARING], 5, "bearing")
    if fmu_build == "python":
        deep = b"[" * 100000 + b"]" * 100000  # deeper than the JSON reader recurses
        blobs = [(b"\xff\xfe", r"refused"), (deep, r"refused"),
                 (b'{"format": "ambex-fmu-state/1", "model": "Bearing", "values": '
                  b'{"ys": {"__ndarray__": [1], "dtype": "object", "shape": [1]}}}', r"refused")]
    else:
        good = serialized(inst)
        flipped = bytearray(good)
        flipped[len(good) // 2] ^= 0x10
        other = native_state(inst)
        other.x = other.x[:2]  # a consistent checksum, but not this model's layout
        blobs = [(b"\xff\xfe", r"not an ambex FMU state \(too short\)"),
                 (good[:-1], r"truncated"), (good + b"\0", r"truncated"),
                 (bytes(flipped), r"checksum mismatch"), (other.encode(), r"another layout")]
    for blob, pattern in blobs:
        expect_error(lambda: inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob)), inst, pattern)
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


def test_calculated_parameter_overflow_is_an_error_not_fatal(fmu_build, fmu_paths, open_fmu):
    """d_b = 1e300 m: the dent's depth on a ball of radius 5e299 m overflows (d_b^2), the frequencies need not."""
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    p.setup()
    p.enter_init()
    p.set(d_b=1e300, D=1e301)
    expect_error(lambda: p.get("dent_depth"), p, r"dent_depth")
    if fmu_build == "python":  # computes all characteristics at once, so the overflow reaches f_BPFI too
        expect_error(lambda: p.get("f_BPFI"), p, r"f_BPFI")
    else:  # BPFI = N f_s (1 + d_b/D cos alpha) / 2 with d_b/D = 0.1: finite
        f_s = p.get("shaft_speed") / 60.0
        expected = 0.5 * p.get("n_balls") * f_s * (1.0 + 0.1 * math.cos(p.get("alpha")))
        assert abs(p.get("f_BPFI") / expected - 1.0) < 1e-12


# ============================================================================ bounds of one call
def test_ball_count_is_bounded(fmu_paths, open_fmu):
    p = open_fmu(fmu_paths[PLANT], initialize=False, instance_name="plant")
    for n in (201, 10_000_000, 2**31 - 1):
        expect_error(lambda: p.set(n_balls=n), p, rf"n_balls = {n} is outside its allowed range: <= 200")
    # the other bounded Integers are refused when set too, as the modelDescription's max says
    expect_error(lambda: p.set(defect1_kind=3), p, r"defect1_kind = 3 is outside its allowed range: <= 2")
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
