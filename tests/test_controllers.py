"""The example controllers in the shipped system's controller slot (issue 14): PdController's closed loop against
a linearised model, AmbExciter's force against its command and eq. (22)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from ambex import load_system
from ambex.bearing.systems import write_default_ssp
from ambex_model.parameters import AMB_DEFAULTS as AMB, PLANT_DEFAULTS as PLANT

H = 5e-5  # the shipped system's communication step [s]
KAPPA = 0.25 * AMB["mu_0"] * AMB["n_a"] ** 2 * AMB["A"] * math.cos(AMB["beta"])  # F = KAPPA i^2 / gap^2, eq. (22)
S2, C2 = math.sin(2 * AMB["beta"]), math.cos(2 * AMB["beta"])


@pytest.fixture(scope="module")
def ssp(fmu_dir):
    return write_default_ssp(fmu_dir)


def _with(ssp, fmu, **values):
    sim = load_system(ssp)
    sim.replace("BiasCurrent", fmu)
    for name, value in values.items():
        comp, _, var = name.partition("__")
        sim.set(f"{comp}.{var}", value)
    return sim


# ------------------------------------------------------------------------------------------ linearised model
def _contact(dy: float, cage_phase: float):
    """Hertz contact of the balls with the rotor at (0, dy): (F_by on the pedestal [N], horizontal stiffness
    sum 1.5 K_b delta^0.5 cos^2 theta [N/m]), eqs. (1)-(5), (16)-(17), from the parameters alone."""
    theta = 2 * np.pi * np.arange(PLANT["n_balls"]) / PLANT["n_balls"] + cage_phase
    delta = np.maximum(dy * np.sin(theta) - PLANT["r_0"], 0.0)
    return (float(np.sum(PLANT["K_b"] * delta ** 1.5 * np.sin(theta))),
            float(np.sum(1.5 * PLANT["K_b"] * np.sqrt(delta) * np.cos(theta) ** 2)))


def _operating_point(i0: float, cage_phase: float):
    """Rotor-stator offset dy0 where contact, gravity and the bias pull balance, the bearing's horizontal
    stiffness there, and the AMB's current stiffness -dF_MX/dic and position stiffness dF_MX/dx (eqs. 22-25)."""
    def residual(dy):
        gap = AMB["s"] + dy * C2
        f_my = -2 * KAPPA * i0 ** 2 / gap ** 2 * C2
        return _contact(dy, cage_phase)[0] - (f_my - PLANT["m_s"] * PLANT["g"])
    dy0 = brentq(residual, -60e-6, -PLANT["r_0"])
    gap0 = AMB["s"] + dy0 * C2
    k_current = 4 * KAPPA * i0 * S2 / gap0 ** 2
    k_position = 4 * KAPPA * i0 ** 2 * S2 ** 2 / gap0 ** 3
    return dy0, _contact(dy0, cage_phase)[1], k_current, k_position


def _linear_step_response(kp, kd, ki, i0, step_m, n_steps, cage_phase=0.0):
    """dx at the communication points after a set-point step, of the horizontal shaft-pedestal model
    m_s x_s'' = F_MX - c_s x_s' - k_b (x_s - x_p), m_p x_p'' = k_b (x_s - x_p) - c_p x_p' - K_p x_p with
    F_MX = k_x dx - k_i ic held over each step (the master's zero-order hold, exact discretisation) and the
    controller's ic = kp (dx - x_ref) + kd v + ki z, z += H (dx - x_ref)."""
    _, kb, k_current, k_position = _operating_point(i0, cage_phase)
    ms, mp = PLANT["m_s"], PLANT["m_p"]
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-kb / ms, kb / ms, -PLANT["c_s"] / ms, 0],
                  [kb / mp, -(kb + PLANT["K_p"]) / mp, 0, -PLANT["c_p"] / mp]])
    m = np.zeros((5, 5))
    m[:4, :4] = a
    m[2, 4] = 1 / ms
    e = expm(m * H)
    phi, gamma = e[:4, :4], e[:4, 4]
    x, z, out = np.zeros(4), 0.0, []
    for _ in range(n_steps):
        dx, v = x[0] - x[1], x[2] - x[3]
        out.append(dx)
        ic = kp * (dx - step_m) + kd * v + ki * z
        z += H * (dx - step_m)
        x = phi @ x + gamma * (k_position * dx - k_current * ic)
    return np.array(out)


def _settling_time(response, final, band):
    outside = np.nonzero(np.abs(response - final) > band)[0]
    return (outside[-1] + 1) * H if outside.size else 0.0


PID = {"kp": 1e5, "kd": 60.0, "ki": 3e7}
STEP, T_REF = 1e-6, 0.01


def test_pd_setpoint_step_settles_as_the_linearised_model_predicts(ssp, fmu_paths):
    """Shaft at rest (balls fixed at cage phase 0): a 1 um set-point step settles into +-2 % within the settling
    time of the linearised loop, and the whole response follows it; the currents stay within 0..i_max."""
    sim = _with(ssp, fmu_paths["PdController"], BearingPedestal__shaft_speed=0.0, BearingPedestal__dent_length=0.0,
                BiasCurrent__x_ref=STEP, BiasCurrent__t_ref=T_REF, **{f"BiasCurrent__{k}": v for k, v in PID.items()})
    res = sim.run(stop_time=T_REF + 0.03, record=["BearingPedestal.dx_sp", "BiasCurrent.i1", "BiasCurrent.i2"])
    k0 = int(round(T_REF / H))
    sim_dx = res["BearingPedestal.dx_sp"][k0:]
    lin_dx = _linear_step_response(i0=1.0, step_m=STEP, n_steps=sim_dx.size, **PID)
    band = 0.02 * STEP
    t_predicted = _settling_time(lin_dx, STEP, band)
    t_simulated = _settling_time(sim_dx, STEP, band)
    print(f"settling time (2 %): linearised {t_predicted * 1e3:.2f} ms, co-simulation {t_simulated * 1e3:.2f} ms; "
          f"largest difference {np.max(np.abs(sim_dx - lin_dx)) / STEP:.2%} of the step")
    assert 0.005 < t_predicted < 0.02  # the loop is one that settles, well inside the run
    assert t_simulated <= t_predicted + H
    assert abs(t_simulated - t_predicted) <= 0.05 * t_predicted
    assert np.max(np.abs(sim_dx - lin_dx)) < 0.01 * STEP
    i1, i2 = res["BiasCurrent.i1"], res["BiasCurrent.i2"]
    assert np.all((0 <= i1) & (i1 <= 2.0) & (0 <= i2) & (i2 <= 2.0))
    np.testing.assert_allclose(i1 + i2, 2.0, rtol=1e-15)  # the differential scheme keeps the bias pull


def test_pd_holds_the_setpoint_while_the_dented_bearing_turns_and_respects_the_limit(ssp, fmu_paths):
    """1800 rpm, l = 0.2 mm: after the settling time the mean rotor position is the set-point (the integral part
    removes the offset; the dent's impacts and the balls' varying compliance make it vibrate around it). With a
    current limit below what the loop asks for, the coil currents stop exactly at it and keep i1 + i2 = 2 i0."""
    gains = {f"BiasCurrent__{k}": v for k, v in PID.items()}
    sim = _with(ssp, fmu_paths["PdController"], BiasCurrent__x_ref=STEP, BiasCurrent__t_ref=T_REF, **gains)
    res = sim.run(stop_time=T_REF + 0.06, record=["BearingPedestal.dx_sp", "BiasCurrent.i1", "BiasCurrent.i2"])
    settled = res.window(T_REF + 0.03, T_REF + 0.06)["BearingPedestal.dx_sp"]
    before = res.window(T_REF - 0.005, T_REF - H)["BearingPedestal.dx_sp"]
    print(f"mean dx {np.mean(settled) * 1e6:.4f} um (set-point 1 um), std {np.std(settled) * 1e9:.1f} nm; "
          f"before the step {np.mean(before) * 1e9:.1f} nm")
    assert abs(np.mean(settled) - STEP) < 0.02 * STEP
    assert abs(np.mean(before)) < 0.05 * STEP
    i1, i2 = res["BiasCurrent.i1"], res["BiasCurrent.i2"]
    assert np.all((0 <= i1) & (i1 <= 2.0) & (0 <= i2) & (i2 <= 2.0))

    limit = 1.05  # A: ic within +-0.05 A, while kp * step alone asks for 0.1 A
    sim.set("BiasCurrent.i_max", limit)
    res = sim.run(stop_time=T_REF + 0.02, record=["BiasCurrent.i1", "BiasCurrent.i2"])
    i1, i2 = res["BiasCurrent.i1"], res["BiasCurrent.i2"]
    assert np.max(i1) <= limit and np.max(i2) <= limit and np.min(i1) >= 0 and np.min(i2) >= 0
    assert max(np.max(i1), np.max(i2)) == limit  # the limit was reached, and held
    np.testing.assert_allclose(i1 + i2, 2.0, rtol=1e-15)


# ------------------------------------------------------------------------------------------ exciter
def test_exciter_makes_the_commanded_force_and_eq22_holds_at_every_step(ssp, fmu_paths):
    """F_MY = -(F_mean + F_amp sin 2 pi f t): its spectrum over whole periods has F_amp at f (1 %), no sideways
    force, and F_MY is eq. (22)-(26) of the recorded currents and gaps at every communication point."""
    f_exc, amp, mean = 150.0, 15.0, 50.0
    sim = _with(ssp, fmu_paths["AmbExciter"], BiasCurrent__F_amp=amp, BiasCurrent__F_mean=mean,
                BiasCurrent__f_exc=f_exc, BiasCurrent__f_end=f_exc)
    rec = ["AmbActuator.F_MY", "AmbActuator.F_MX", "AmbActuator.gap1", "AmbActuator.gap2", "BiasCurrent.i1",
           "BiasCurrent.i2"]
    res = sim.run(stop_time=0.1, record=rec)
    w = res.window(0.02, 0.1 - H / 2)  # 0.08 s: 12 whole periods of 150 Hz
    fy = w["AmbActuator.F_MY"]
    spectrum = np.fft.rfft(fy) / fy.size * 2
    freq = np.fft.rfftfreq(fy.size, H)
    k = 1 + int(np.argmax(np.abs(spectrum[1:])))
    print(f"F_MY line {abs(spectrum[k]):.6f} N at {freq[k]:.3f} Hz, mean {np.mean(fy):.6f} N")
    assert freq[k] == pytest.approx(f_exc, abs=1e-9)
    assert abs(spectrum[k]) == pytest.approx(amp, rel=0.01)
    assert np.mean(fy) == pytest.approx(-mean, rel=0.01)
    f1 = KAPPA * res["BiasCurrent.i1"] ** 2 / res["AmbActuator.gap1"] ** 2
    f2 = KAPPA * res["BiasCurrent.i2"] ** 2 / res["AmbActuator.gap2"] ** 2
    np.testing.assert_allclose(res["AmbActuator.F_MY"], -(f1 + f2) * C2, rtol=1e-12)
    np.testing.assert_allclose(res["AmbActuator.F_MX"], -(f1 - f2) * S2, rtol=0, atol=1e-12 * mean)
    assert np.ptp(res["AmbActuator.gap1"]) > 1e-7  # the gap moves, so the currents had to follow it


# ------------------------------------------------------------------------------------------ the FMUs themselves
@pytest.mark.parametrize("name", ["PdController", "AmbExciter"])
def test_controller_fmus_validate_and_declare_units_and_descriptions(fmu_paths, name):
    from fmpy.validation import validate_fmu

    from test_fmus import check_units_descriptions_and_capabilities
    assert validate_fmu(str(fmu_paths[name])) == []
    check_units_descriptions_and_capabilities(fmu_paths[name])


@pytest.mark.parametrize("name, values, variable", [
    ("PdController", {"i0": 1.5, "i_max": 1.2}, r"i0 = 1\.5 A is outside its allowed range: <= i_max = 1\.2 A"),
    ("AmbExciter", {"F_amp": 70.0, "F_mean": 60.0}, r"F_amp = 70\.0 N is outside its allowed range: <= F_mean"),
])
def test_controller_parameters_that_do_not_fit_are_errors_naming_them(fmu_paths, open_fmu, name, values, variable):
    import re

    from conftest import FMI2_ERROR, FMICallException
    inst = open_fmu(fmu_paths[name], initialize=False)
    inst.setup()
    inst.enter_init()
    inst.set(**values)
    with pytest.raises(FMICallException) as exc:
        inst.exit_init()
    assert exc.value.status == FMI2_ERROR
    assert any(re.search(variable, m) for m in inst.log.errors()), inst.log.messages


def test_pd_current_law_is_the_differential_scheme_with_the_limit_on_the_control_current():
    from ambex_model.control import differential_currents, pd_control_current
    ic = pd_control_current(2e-6, -1e-3, 1e-6, 1e5, 60.0)  # 1e5 * 1e-6 + 60 * (-1e-3) = 0.04 A
    assert ic == pytest.approx(0.04, rel=1e-12)
    assert differential_currents(1.0, ic, 2.0) == pytest.approx((1.04, 0.96, 0.04), rel=1e-12)
    assert differential_currents(1.0, 5.0, 1.3) == pytest.approx((1.3, 0.7, 0.3), rel=1e-12)  # room 0.3 A above
    assert differential_currents(0.4, -5.0, 2.0) == pytest.approx((0.0, 0.8, -0.4), abs=1e-15)  # no negative coil


def test_sweep_frequency_rises_linearly_and_its_phase_is_continuous():
    """The sweep's instantaneous frequency (from zero crossings) follows f0 + (f1 - f0) t / T, then holds f1."""
    from ambex_model.control import sine_sweep
    f0, f1, T = 20.0, 400.0, 1.0
    t = np.arange(0.0, 1.5, 2e-5)
    x = np.array([sine_sweep(v, 1.0, f0, f1, T) for v in t])
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])  # upward zero crossings, interpolated
    f_measured = 1.0 / np.diff(tc)
    f_expected = np.where(tc[:-1] < T, f0 + (f1 - f0) * (0.5 * (tc[:-1] + tc[1:])) / T, f1)
    inside = (tc[1:] < T - 0.01) | (tc[:-1] > T + 0.01)  # periods not straddling the end of the sweep
    np.testing.assert_allclose(f_measured[inside], f_expected[inside], rtol=2e-3)
    assert sine_sweep(T - 1e-12, 1.0, f0, f1, T) == pytest.approx(sine_sweep(T + 1e-12, 1.0, f0, f1, T), abs=1e-6)
