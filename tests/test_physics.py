"""The physics of ambex_model against the paper's equations, without FMI.

Every expected number is either stated by the paper (Xu, Zhou, Jin; see /work/shared/paper) or computed in
the test from the equation, written out independently of the implementation.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import ambex_model as am
from ambex_model import dynamics as dyn
from ambex_model.amb import air_gaps, amb_forces, magnet_force
from ambex_model.contact import bearing_forces, hertz_force
from ambex_model.defects import clearance_increment, dent_arc, dent_depth, wrap_angle
from ambex_model.kinematics import ball_angles, cage_speed, fault_frequencies
from ambex_model.parameters import (AmbParameters, BearingGeometry, Defect, DefectKind, MU_0, ParameterError,
                                    PlantParameters)

# Table 2 of the paper, in SI units, written out here rather than taken from the defaults under test.
N_BALLS = 10
R_OUT = 10.59e-3
R_IN = 7.41e-3
D_BALL = 3.18e-3
D_PITCH = 18e-3
K_B = 2.14e9
R_0 = 3e-6
SHAFT_HZ = 1800.0 / 60.0
OMEGA_S = 2.0 * math.pi * SHAFT_HZ
DENT_L = 0.2e-3
# Table 1
GAP_S = 0.28e-3
AREA = 2.0e-4
WINDINGS = 240
BETA = math.radians(22.5)


def rel(a, b):
    return abs(a - b) / abs(b)


# ============================================================================ defaults = the paper's tables
def test_defaults_are_the_papers_tables():
    g = BearingGeometry()
    assert (g.n_balls, g.outer_race_radius_m, g.inner_race_radius_m, g.ball_diameter_m, g.pitch_diameter_m,
            g.contact_angle_rad) == (N_BALLS, R_OUT, R_IN, D_BALL, D_PITCH, 0.0)
    p = PlantParameters()
    assert (p.contact_stiffness, p.radial_clearance_m, p.shaft_mass_kg, p.bearing_damping, p.pedestal_mass_kg,
            p.pedestal_stiffness, p.pedestal_damping) == (K_B, R_0, 1.2, 200.0, 2.0, 1.5e7, 3000.0)
    assert p.shaft_speed_rad_s == pytest.approx(OMEGA_S, rel=1e-15)
    a = AmbParameters()
    assert (a.nominal_gap_m, a.pole_area_m2, a.windings) == (GAP_S, AREA, WINDINGS)
    assert a.half_pole_angle_rad == pytest.approx(BETA, rel=1e-15)
    assert MU_0 == pytest.approx(4e-7 * math.pi, rel=1e-15)


# ============================================================================ kinematics, eqs. (2), (3), (27)
def expected_frequencies(f_s, n=N_BALLS, d=D_BALL, pitch=D_PITCH, alpha=0.0):
    """The standard characteristic frequencies (e.g. Randall & Antoni 2011), written out here."""
    q = d / pitch * math.cos(alpha)
    return dict(bpfi=n * f_s / 2 * (1 + q), bpfo=n * f_s / 2 * (1 - q),
                bsf=pitch * f_s / (2 * d) * (1 - q * q), ftf=f_s / 2 * (1 - q))


def test_bpfi_eq27_is_the_papers_176_5_hz():
    ff = fault_frequencies(BearingGeometry(), SHAFT_HZ)
    assert ff.shaft_hz == SHAFT_HZ
    assert rel(ff.bpfi_hz, 176.5) < 1e-9  # the number printed in section III.B


def test_bpfo_bsf_ftf_standard_formulas():
    ff = fault_frequencies(BearingGeometry(), SHAFT_HZ)
    e = expected_frequencies(SHAFT_HZ)
    assert rel(ff.bpfo_hz, e["bpfo"]) < 1e-12 and rel(ff.bpfo_hz, 123.5) < 1e-12
    assert rel(ff.ftf_hz, e["ftf"]) < 1e-12 and rel(ff.ftf_hz, 12.35) < 1e-12
    assert rel(ff.bsf_hz, e["bsf"]) < 1e-12 and rel(ff.bsf_hz, 82.2556603773585) < 1e-12
    # BPFI + BPFO = N f_s for any geometry
    assert rel(ff.bpfi_hz + ff.bpfo_hz, N_BALLS * SHAFT_HZ) < 1e-12


def test_fault_frequencies_with_a_contact_angle():
    alpha = math.radians(15.0)
    g = BearingGeometry(contact_angle_rad=alpha)
    ff = fault_frequencies(g, 25.0)
    e = expected_frequencies(25.0, alpha=alpha)
    for key in e:
        assert rel(getattr(ff, f"{key}_hz"), e[key]) < 1e-12, key


def test_cage_speed_eq3():
    omega_c = cage_speed(OMEGA_S, R_IN, R_OUT)
    assert rel(omega_c, OMEGA_S * R_IN / (R_OUT + R_IN)) < 1e-15
    # outer race fixed, no slip: the cage turns slower than the shaft, in the same sense
    assert 0 < omega_c < OMEGA_S


def test_ball_angles_eq2():
    omega_c = cage_speed(OMEGA_S, R_IN, R_OUT)
    t = np.array([0.0, 1e-3, 0.37, 1.2])
    theta = ball_angles(t, omega_c, N_BALLS)
    assert theta.shape == (4, N_BALLS)
    for a, tk in enumerate(t):
        for i in range(1, N_BALLS + 1):  # the paper counts balls from 1
            assert theta[a, i - 1] == pytest.approx(omega_c * tk + 2 * math.pi / N_BALLS * (i - 1), rel=1e-15,
                                                    abs=1e-15)
    assert ball_angles(0.5, omega_c, 7).shape == (7,)


def test_kinematics_consistent_with_bpfi_for_this_geometry():
    """N (omega_s - omega_c) / 2pi = BPFI here.

    A point of the inner race passes a ball at the relative speed omega_s - omega_c, so an inner-race dent meets
    N balls per relative revolution: N (omega_s - omega_c)/2pi = N f_s R/(R + r) by eq. (3). Eq. (27) gives
    N f_s (1 + d_b/D)/2 = N f_s (D + d_b)/(2D). The two agree exactly when (D + d_b)/(2D) = R/(R + r), which
    holds for Table 2 because R + r = 18 mm = D and R - r = 3.18 mm = d_b (so D + d_b = 2R). Likewise the cage
    frequency omega_c/2pi equals the FTF because 2r = D - d_b.
    """
    assert rel(R_OUT + R_IN, D_PITCH) < 1e-12 and rel(R_OUT - R_IN, D_BALL) < 1e-12
    omega_c = cage_speed(OMEGA_S, R_IN, R_OUT)
    ff = fault_frequencies(BearingGeometry(), SHAFT_HZ)
    assert rel(N_BALLS * (OMEGA_S - omega_c) / (2 * math.pi), ff.bpfi_hz) < 1e-12
    assert rel(omega_c / (2 * math.pi), ff.ftf_hz) < 1e-12
    assert rel(N_BALLS * omega_c / (2 * math.pi), ff.bpfo_hz) < 1e-12


# ============================================================================ dent, eqs. (9)-(11)
PHI = 2 * math.asin(0.1 / 7.41)  # eq. (10) with l/2 = 0.1 mm, r = 7.41 mm
# eq. (9) with r_b = 1.59 mm, l/2 = 0.1 mm, r_b - sqrt(r_b^2 - a^2) written without its cancellation (3.148 um;
# the paper: "0 to 3e-3 mm")
DEPTH = (DENT_L / 2) ** 2 / (D_BALL / 2 + math.sqrt((D_BALL / 2) ** 2 - (DENT_L / 2) ** 2))


def test_dent_depth_eq9():
    d = dent_depth(D_BALL / 2, DENT_L)
    # the same quantity without the cancellation of eq. (9): r_b - sqrt(r_b^2 - a^2) = a^2 / (r_b + sqrt(...))
    assert rel(d, DEPTH) < 1e-9
    assert d == pytest.approx(3.15e-6, abs=0.005e-6)  # "about 3e-3 mm"
    assert dent_depth(D_BALL / 2, 0.0) == 0.0


def test_dent_arc_eq10():
    assert rel(dent_arc(R_IN, DENT_L), PHI) < 1e-12
    assert dent_arc(R_IN, 0.0) == 0.0
    # the arc is narrower than the ball spacing, so at most one ball is in the dent at a time
    assert PHI < 2 * math.pi / N_BALLS


def paper_clearance(theta, centre, d, phi):
    """Eq. (11) as printed, with the wrap-around at 0/2pi handled by the interval test itself."""
    th = np.mod(theta, 2 * np.pi)
    lo = np.mod(centre - phi / 2, 2 * np.pi)
    hi = np.mod(centre + phi / 2, 2 * np.pi)
    inside = (lo < th) & (th < hi) if lo < hi else (th > lo) | (th < hi)
    return np.where(inside, d * np.sin(np.pi * np.mod(th - lo, 2 * np.pi) / phi), 0.0)


def test_clearance_increment_shape_eq11():
    d, phi = DEPTH, PHI
    assert clearance_increment(0.0, d, phi) == d  # the centre: the full depth
    for u in (phi / 2, -phi / 2, 0.6 * phi, -phi, 1.0, -3.0):
        assert clearance_increment(u, d, phi) == 0.0, u  # at and beyond the edges
    for u in np.linspace(-0.499, 0.499, 41) * phi:
        expected = d * math.sin(math.pi * (u + phi / 2) / phi)  # eq. (11) with theta - (w_s t - phi/2) = u + phi/2
        assert clearance_increment(u, d, phi) == pytest.approx(expected, rel=1e-12, abs=1e-22)
    assert clearance_increment(phi / 4, d, phi) == pytest.approx(d / math.sqrt(2), rel=1e-12)
    assert clearance_increment(0.0, d, 0.0) == 0.0  # healthy: no arc, no increment


def test_wrap_angle():
    for a, expected in ((0.0, 0.0), (math.pi, -math.pi), (-math.pi, -math.pi), (3 * math.pi / 2, -math.pi / 2),
                        (-3 * math.pi / 2, math.pi / 2), (2 * math.pi + 0.1, 0.1), (-1e-3, -1e-3)):
        assert wrap_angle(a) == pytest.approx(expected, abs=1e-12), a


def one_ball_state(theta0, r0, extra_m):
    """A shaft displacement along ball 0 (angle theta0) pressing that ball by extra_m beyond r0."""
    rho = r0 + extra_m
    return rho * math.cos(theta0), rho * math.sin(theta0)


def test_dent_across_zero_in_kernel():
    """Dent centre at 2pi - phi/4, ball 0 at +phi/8: the ball is 3phi/8 past the centre across 0/2pi.

    Eq. (11) read literally (lower bound 2pi - 3phi/4 > upper bound phi/4 after the modulo) would say "outside";
    the correct increment is d cos(pi (3phi/8)/phi).
    """
    # A clearance of 20 um keeps the neighbours at +-36 deg clear: (r0 + d + 0.5 um) cos 36 deg < r0.
    r0 = 20e-6
    omega_s = PlantParameters().shaft_speed_rad_s
    omega_c = cage_speed(omega_s, R_IN, R_OUT)
    t = PHI / 8 / omega_c  # ball 0 at +phi/8
    phase = 2 * math.pi - PHI / 4 - omega_s * t  # dent centre at 2pi - phi/4 at that time
    plant = PlantParameters(radial_clearance_m=r0, defects=(Defect(DefectKind.INNER_RACE, DEPTH, PHI, phase),))
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(N_BALLS)
    inc = DEPTH * math.cos(math.pi * (3 * PHI / 8) / PHI)
    assert inc > 0.3 * DEPTH
    assert paper_clearance(np.array([PHI / 8]), 2 * math.pi - PHI / 4, DEPTH, PHI)[0] == pytest.approx(inc, rel=1e-9)
    extra = 0.5e-6
    assert (r0 + inc + extra) * math.cos(2 * math.pi / N_BALLS - PHI / 8) < r0
    dx, dy = one_ball_state(PHI / 8, r0, inc + extra)
    fx, fy = dyn.contact_forces(t, dx, dy, p, defects, balls, np.empty(N_BALLS))
    f = K_B * extra ** 1.5
    assert rel(fx, f * math.cos(PHI / 8)) < 1e-9
    assert rel(fy, f * math.sin(PHI / 8)) < 1e-9
    # without the dent the ball would be pressed by inc more
    p0, d0 = dyn.pack_plant(PlantParameters(radial_clearance_m=r0))
    fx0, _ = dyn.contact_forces(t, dx, dy, p0, d0, balls, np.empty(N_BALLS))
    assert rel(fx0, K_B * (extra + inc) ** 1.5 * math.cos(PHI / 8)) < 1e-9


# ============================================================================ Hertz contact, eqs. (1), (4)-(7)
def test_hertz_force_eq4_5():
    for delta in (1e-9, 1e-7, 2.5e-6):
        assert rel(hertz_force(delta, K_B), K_B * delta ** 1.5) < 1e-14
    assert hertz_force(0.0, K_B) == 0.0
    assert hertz_force(-1e-6, K_B) == 0.0


def test_one_ball_loaded_kernel_and_reference():
    """Only ball 0 (angle 0 at t = 0) touches: F = K_b delta^1.5 along the ball, and nothing else."""
    plant = PlantParameters()
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(N_BALLS)
    delta = 0.6e-6  # (r0 + delta) cos 36 deg = 2.91 um < r0: the neighbours stay clear
    assert (R_0 + delta) * math.cos(2 * math.pi / N_BALLS) < R_0
    fx, fy = dyn.contact_forces(0.0, R_0 + delta, 0.0, p, defects, balls, np.empty(N_BALLS))
    assert rel(fx, K_B * delta ** 1.5) < 1e-12
    assert abs(fy) < 1e-12 * fx
    theta = ball_angles(0.0, cage_speed(OMEGA_S, R_IN, R_OUT), N_BALLS)
    rx, ry = bearing_forces(R_0 + delta, 0.0, theta, np.full(N_BALLS, R_0), K_B)
    assert rel(rx, K_B * delta ** 1.5) < 1e-12 and abs(ry) < 1e-12 * rx
    # inside the clearance nothing touches
    assert dyn.contact_forces(0.0, 0.9 * R_0, 0.0, p, defects, balls, np.empty(N_BALLS)) == (0.0, 0.0)


# ============================================================================ kernel vs a plain implementation
def reference_forces(t, dx, dy, plant: PlantParameters):
    """Eqs. (2), (3), (11)-(17) written straight out with numpy and the paper's form of eq. (11)."""
    g = plant.geometry
    theta = ball_angles(t, cage_speed(plant.shaft_speed_rad_s, g.inner_race_radius_m, g.outer_race_radius_m),
                        g.n_balls)
    inc = np.zeros(g.n_balls)
    for dfc in plant.defects:
        centre = dfc.phase_rad + (plant.shaft_speed_rad_s * t if dfc.kind == DefectKind.INNER_RACE else 0.0)
        inc = np.maximum(inc, paper_clearance(theta, centre, dfc.depth_m, dfc.arc_rad))
    return bearing_forces(dx, dy, theta, plant.radial_clearance_m + inc, plant.contact_stiffness)


def dent_plant(phase):
    return PlantParameters(defects=(Defect(DefectKind.INNER_RACE, DEPTH, PHI, phase),))


def times_with_ball_in_dent(rng, plant, n):
    """(time, ball angle) at which some ball sits at a random offset inside the dent."""
    omega_s = plant.shaft_speed_rad_s
    omega_c = cage_speed(omega_s, R_IN, R_OUT)
    phase = plant.defects[0].phase_rad
    period = 2 * math.pi / (omega_s - omega_c)  # one relative revolution of dent vs cage
    out = []
    for _ in range(n):
        u = rng.uniform(-0.45, 0.45) * PHI
        i = rng.integers(N_BALLS)
        # omega_c t + 2 pi i / N = phase + omega_s t + u  (mod 2 pi)
        t = (2 * math.pi * i / N_BALLS - phase - u) / (omega_s - omega_c)
        t = t % period + period * rng.integers(0, 30)
        out.append((t, omega_c * t + 2 * math.pi * i / N_BALLS))
    return out


def test_contact_forces_kernel_matches_reference():
    rng = np.random.default_rng(20240601)
    balls = dyn.ball_offsets(N_BALLS)
    extra = np.empty(N_BALLS)
    n_dent_mattered = 0
    n_cases = 0
    for phase in (0.0, 1.3, 2 * math.pi - PHI / 3, -0.7, 5.9):
        plant = dent_plant(phase)
        p, defects = dyn.pack_plant(plant)
        p0, d0 = dyn.pack_plant(PlantParameters())
        # random times with random directions, and times with a ball in the dent and the shaft pushed roughly
        # towards that ball
        cases = [(t, rng.uniform(0, 2 * math.pi), False) for t in rng.uniform(0.0, 1.2, 20)]
        cases += [(t, ball + rng.uniform(-0.4, 0.4), True) for t, ball in times_with_ball_in_dent(rng, plant, 20)]
        for t, ang, in_dent in cases:
            # a shaft displacement of 5..15 um: several balls loaded
            rho = rng.uniform(5e-6, 15e-6)
            dx, dy = rho * math.cos(ang), rho * math.sin(ang)
            kx, ky = dyn.contact_forces(t, dx, dy, p, defects, balls, extra)
            rx, ry = reference_forces(t, dx, dy, plant)
            norm = math.hypot(rx, ry)
            assert norm > 0
            assert math.hypot(kx - rx, ky - ry) <= 1e-9 * norm, (phase, t)
            hx, hy = dyn.contact_forces(t, dx, dy, p0, d0, balls, extra)
            if in_dent:
                n_cases += 1
                if math.hypot(hx - kx, hy - ky) > 1e-3 * norm:
                    n_dent_mattered += 1
    # every constructed case has a loaded ball in the dent: the comparison covered the dent for real
    assert n_dent_mattered == n_cases == 100


def reference_rhs(t, y, plant: PlantParameters, fmx, fmy):
    """Eqs. (18)-(21) in the paper's form."""
    fbx, fby = reference_forces(t, y[0] - y[2], y[1] - y[3], plant)
    ms, mp, cs, cp, kp, g = (plant.shaft_mass_kg, plant.pedestal_mass_kg, plant.bearing_damping,
                             plant.pedestal_damping, plant.pedestal_stiffness, plant.gravity)
    fu, ws = plant.unbalance_force_n, plant.shaft_speed_rad_s
    return np.array([
        y[4], y[5], y[6], y[7],
        (fu * math.cos(ws * t) + fmx - cs * y[4] - fbx) / ms,
        (fu * math.sin(ws * t) - ms * g + fmy - cs * y[5] - fby) / ms,
        (fbx - cp * y[6] - kp * y[2]) / mp,
        (fby - cp * y[7] - kp * y[3] - mp * g) / mp,
    ]), fbx, fby


def reference_rk4(y, t0, n, h, plant, fmx, fmy):
    y = np.array(y, dtype=float)
    for k in range(n):
        t = t0 + k * h
        k1 = reference_rhs(t, y, plant, fmx, fmy)[0]
        k2 = reference_rhs(t + h / 2, y + h / 2 * k1, plant, fmx, fmy)[0]
        k3 = reference_rhs(t + h / 2, y + h / 2 * k2, plant, fmx, fmy)[0]
        k4 = reference_rhs(t + h, y + h * k3, plant, fmx, fmy)[0]
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_derivatives_match_reference():
    rng = np.random.default_rng(7)
    plant = PlantParameters(unbalance_force_n=3.0, defects=(Defect(DefectKind.INNER_RACE, DEPTH, PHI, 0.4),))
    for t in list(rng.uniform(0, 1.2, 10)) + [t for t, _ in times_with_ball_in_dent(rng, plant, 10)]:
        y = np.concatenate([rng.uniform(-12e-6, 12e-6, 4), rng.uniform(-1e-3, 1e-3, 4)])
        fmx, fmy = rng.uniform(-80, 80, 2)
        got = dyn.derivatives(t, y, plant, fmx, fmy)
        ref = reference_rhs(t, y, plant, fmx, fmy)[0]
        for block in (slice(0, 4), slice(4, 6), slice(6, 8)):
            assert np.max(np.abs(got[block] - ref[block])) <= 1e-9 * np.max(np.abs(ref[block])), (t, block)


def test_advance_matches_reference_rk4():
    """The compiled RK4 over 300 steps through the dent equals a plain numpy RK4 of eqs. (18)-(21)."""
    rng = np.random.default_rng(11)
    plant = PlantParameters(unbalance_force_n=2.0, defects=(Defect(DefectKind.INNER_RACE, DEPTH, PHI, 2.0),))
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(N_BALLS)
    # start just before a ball enters the dent so that the interval crosses it
    t0 = times_with_ball_in_dent(rng, plant, 1)[0][0] - 0.5e-3
    y0 = np.array([1.5e-6, -8e-6, 0.3e-6, -2.1e-6, 2e-4, -1e-4, 5e-5, 1e-4])
    n, h = 300, 5e-6
    fmx, fmy = 4.0, -60.0
    y = y0.copy()
    out = np.empty(dyn.O_SIZE)
    status = dyn.advance(y, t0, n, h, p, defects, balls, np.zeros(0), fmx, fmy, out)
    assert status == 0
    ref = reference_rk4(y0, t0, n, h, plant, fmx, fmy)
    for block in (slice(0, 4), slice(4, 8)):
        assert np.max(np.abs(y[block] - ref[block])) <= 1e-9 * np.max(np.abs(ref[block]))
    assert not np.array_equal(y, y0)
    dydt, fbx, fby = reference_rhs(t0 + n * h, ref, plant, fmx, fmy)
    assert rel(out[dyn.O_AXP], dydt[6]) < 1e-8 and rel(out[dyn.O_AYP], dydt[7]) < 1e-8
    assert rel(out[dyn.O_FBX], fbx) < 1e-8 and rel(out[dyn.O_FBY], fby) < 1e-8
    assert (out[dyn.O_FMX], out[dyn.O_FMY]) == (fmx, fmy)
    # the dent mattered over this interval: without it the end state differs
    y_h = y0.copy()
    p0, d0 = dyn.pack_plant(PlantParameters(unbalance_force_n=2.0))
    dyn.advance(y_h, t0, n, h, p0, d0, balls, np.zeros(0), fmx, fmy, np.empty(dyn.O_SIZE))
    assert np.max(np.abs(y_h[4:] - y[4:])) > 1e-4 * np.max(np.abs(y[4:]))


def test_advance_with_amb_matches_reference():
    """The monolithic mode: the AMB law recomputed at every stage from the state, eqs. (23)-(26)."""
    plant = PlantParameters(defects=(Defect(DefectKind.INNER_RACE, DEPTH, PHI, 0.0),))
    amb_p = AmbParameters()
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(N_BALLS)
    amb = dyn.pack_amb(amb_p, 1.0, 1.0)
    y0 = np.array([0.5e-6, -9e-6, 0.0, -2.1e-6, 0.0, 0.0, 0.0, 0.0])
    n, h = 200, 5e-6
    y = y0.copy()
    out = np.empty(dyn.O_SIZE)
    assert dyn.advance(y, 0.0, n, h, p, defects, balls, amb, 0.0, 0.0, out) == 0

    def amb_force(state):
        fx, fy, *_ = amb_forces(state[0] - state[2], state[1] - state[3], 1.0, 1.0, GAP_S, AREA, float(WINDINGS),
                                BETA, MU_0)
        return fx, fy

    yr = y0.copy()
    for k in range(n):
        t = k * h
        def f(tt, s):
            return reference_rhs(tt, s, plant, *amb_force(s))[0]
        k1 = f(t, yr)
        k2 = f(t + h / 2, yr + h / 2 * k1)
        k3 = f(t + h / 2, yr + h / 2 * k2)
        k4 = f(t + h, yr + h * k3)
        yr = yr + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    for block in (slice(0, 4), slice(4, 8)):
        assert np.max(np.abs(y[block] - yr[block])) <= 1e-9 * np.max(np.abs(yr[block]))
    fx, fy = amb_force(yr)
    assert rel(out[dyn.O_FMY], fy) < 1e-9 and out[dyn.O_FMY] < -60.0  # rotor below centre: more pull


def test_advance_refuses_closed_gap_and_keeps_state():
    plant = PlantParameters()
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(N_BALLS)
    amb = dyn.pack_amb(AmbParameters(), 1.0, 1.0)
    y0 = np.array([0.0, -0.5e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # gap = s - 0.5 mm cos 45 < 0
    y = y0.copy()
    assert dyn.advance(y, 0.0, 3, 5e-6, p, defects, balls, amb, 0.0, 0.0, np.empty(dyn.O_SIZE)) == 2
    assert np.array_equal(y, y0)


def test_advance_reports_non_finite_and_keeps_state():
    plant = PlantParameters()
    p, defects = dyn.pack_plant(plant)
    balls = dyn.ball_offsets(N_BALLS)
    y0 = np.array([0.0, -1e-5, 0.0, 0.0, 0.0, math.inf, 0.0, 0.0])
    y = y0.copy()
    assert dyn.advance(y, 0.0, 2, 5e-6, p, defects, balls, np.zeros(0), 0.0, 0.0, np.empty(dyn.O_SIZE)) == 1
    assert np.array_equal(y, y0)


def test_substeps_tile_the_step():
    assert dyn.substeps(5e-5, 5e-6) == (10, 5e-6)  # 5e-5 / 5e-6 is 10.000000000000002 in floating point
    n, h = dyn.substeps(1e-4, 3e-5)
    assert n == 4 and h == 2.5e-5
    assert dyn.substeps(1e-6, 5e-6) == (1, 1e-6)
    for step, hmax in ((1e-4, 2.5e-6), (3.7e-4, 5e-6), (5e-5, 7e-6)):
        n, h = dyn.substeps(step, hmax)
        assert h <= hmax and (n - 1) * hmax < step and n * h == pytest.approx(step, rel=1e-15)


def test_static_pedestal_deflection():
    plant = PlantParameters()
    assert rel(dyn.static_pedestal_deflection(plant), -(1.2 + 2.0) * 9.81 / 1.5e7) < 1e-15
    assert rel(dyn.static_pedestal_deflection(plant, -60.0), -((1.2 + 2.0) * 9.81 + 60.0) / 1.5e7) < 1e-15


# ============================================================================ AMB, eqs. (22)-(26)
F_22 = MU_0 * WINDINGS ** 2 * AREA * 1.0 ** 2 * math.cos(BETA) / (4 * GAP_S ** 2)  # eq. (22), i = 1 A


def test_magnet_force_eq22():
    assert F_22 == pytest.approx(42.648, abs=5e-4)
    assert rel(magnet_force(1.0, GAP_S, WINDINGS, AREA, BETA, MU_0), F_22) < 1e-14
    assert rel(magnet_force(2.0, GAP_S / 2, WINDINGS, AREA, BETA, MU_0), 16 * F_22) < 1e-14  # ~ i^2 / gap^2


def test_amb_forces_centred_eq26():
    fx, fy, f1, f2, g1, g2 = amb_forces(0.0, 0.0, 1.0, 1.0, GAP_S, AREA, WINDINGS, BETA, MU_0)
    assert (g1, g2) == (GAP_S, GAP_S)
    assert rel(f1, F_22) < 1e-14 and f1 == f2
    assert fx == 0.0
    assert rel(fy, -2 * F_22 * math.cos(2 * BETA)) < 1e-14 and fy == pytest.approx(-60.314, abs=5e-4)


def test_air_gaps_eq23_24():
    c, s2 = math.cos(2 * BETA), math.sin(2 * BETA)
    g1, g2 = air_gaps(7e-6, -11e-6, GAP_S, BETA)
    assert rel(g1, GAP_S - 11e-6 * c + 7e-6 * s2) < 1e-14
    assert rel(g2, GAP_S - 11e-6 * c - 7e-6 * s2) < 1e-14


def test_parameter_errors_name_the_value_and_range():
    with pytest.raises(ParameterError, match=r"R = 0\.007 is outside its allowed range: > r = 0\.00741 m"):
        BearingGeometry(outer_race_radius_m=7e-3).check()
    with pytest.raises(ParameterError, match=r"n_balls = 2 is outside its allowed range: an integer >= 3"):
        BearingGeometry(n_balls=2).check()
    with pytest.raises(ParameterError, match=r"m_s = 0\.0 is outside its allowed range: > 0 kg"):
        PlantParameters(shaft_mass_kg=0.0).check()
    with pytest.raises(ParameterError, match=r"s = -1e-05 is outside its allowed range: > 0 m"):
        AmbParameters(nominal_gap_m=-1e-5).check()
    with pytest.raises(ParameterError, match=r"defect\[0\]\.arc"):
        PlantParameters(defects=(Defect(DefectKind.INNER_RACE, DEPTH, 1.0),)).check()
    PlantParameters(defects=(Defect(DefectKind.INNER_RACE, DEPTH, PHI),)).check()
    AmbParameters().check()


# ============================================================================ uncompiled path and numba cache
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402

KERNEL_RUN = textwrap.dedent("""
    import json, math, sys, types
    import numpy as np
    from ambex_model import dynamics as dyn
    from ambex_model.parameters import Defect, DefectKind, PlantParameters

    def run():
        phi = 2 * math.asin(0.1 / 7.41)
        plant = PlantParameters(unbalance_force_n=1.5, defects=(Defect(DefectKind.INNER_RACE, 3.1477699546e-6, phi, 0.3),))
        p, defects = dyn.pack_plant(plant)
        balls = dyn.ball_offsets(10)
        y = np.array([1e-6, -8e-6, 0.2e-6, -2.1e-6, 1e-4, -2e-4, 3e-5, 1e-4])
        out = np.empty(dyn.O_SIZE)
        status = dyn.advance(y, 0.0123, 400, 5e-6, p, defects, balls, np.zeros(0), 2.0, -60.0, out)
        return status, [float(v) for v in y], [float(v) for v in out]
""")


def _env(**extra):
    env = dict(os.environ)
    env.pop("AMBEX_NO_JIT", None)
    env.update(extra)
    return env


def test_uncompiled_path_gives_the_same_numbers():
    """AMBEX_NO_JIT=1 runs the same functions as plain Python: same operations, same numbers."""
    script = KERNEL_RUN + textwrap.dedent("""
        assert isinstance(dyn.advance, types.FunctionType), type(dyn.advance)
        assert isinstance(dyn.contact_forces, types.FunctionType)
        assert "numba" not in sys.modules, "numba was imported"
        print(json.dumps(run()))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          env=_env(AMBEX_NO_JIT="1"))
    assert proc.returncode == 0, proc.stderr
    status_py, y_py, out_py = json.loads(proc.stdout)
    if not hasattr(dyn.advance, "py_func"):
        pytest.skip("this test process runs uncompiled itself (AMBEX_NO_JIT set)")
    namespace: dict = {}
    exec(KERNEL_RUN, namespace)
    status_jit, y_jit, out_jit = namespace["run"]()
    assert status_py == status_jit == 0
    for a, b in zip(y_py + out_py, y_jit + out_jit):
        assert abs(a - b) <= 1e-12 * abs(b), (a, b)
    n_equal = sum(a == b for a, b in zip(y_py + out_py, y_jit + out_jit))
    print(f"uncompiled vs compiled: {n_equal} of {len(y_py) + len(out_py)} numbers bit-identical")


def test_numba_cache_is_written_and_reused(tmp_path):
    """AMBEX_CACHE_DIR holds numba's cache (.nbi index, .nbc code); a second process loads it."""
    cache = tmp_path / "cache"
    script = KERNEL_RUN + textwrap.dedent("""
        import time
        t = time.perf_counter()
        run()
        first = time.perf_counter() - t
        stats = dyn.advance.stats
        print(json.dumps({"first_call_s": first, "hits": sum(stats.cache_hits.values()),
                          "misses": sum(stats.cache_misses.values()), "cache_path": stats.cache_path}))
    """)
    env = _env(AMBEX_CACHE_DIR=str(cache))
    results = []
    for _ in range(2):
        proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env)
        assert proc.returncode == 0, proc.stderr
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    cold, warm = results
    files = list(cache.rglob("*"))
    assert any(f.suffix == ".nbi" for f in files) and any(f.suffix == ".nbc" for f in files), files
    # the cache sits in the content-keyed folder under AMBEX_CACHE_DIR, not next to the sources
    assert cold["cache_path"].startswith(str(cache))
    assert any(f.name.startswith("dynamics.advance") for f in files)
    assert cold["misses"] >= 1 and cold["hits"] == 0
    assert warm["hits"] >= 1 and warm["misses"] == 0
    print(f"numba cache: first call {cold['first_call_s']:.2f} s cold, {warm['first_call_s']:.3f} s from the cache")
    assert warm["first_call_s"] < cold["first_call_s"]
