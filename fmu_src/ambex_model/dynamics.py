"""Equations of motion of the 4-DOF bearing-pedestal system (eqs. 18-21) and their fixed-step RK4 solution.

State vector y = [x_s, y_s, x_p, y_p, vx_s, vy_s, vx_p, vy_p] in m and m/s, x horizontal, y up.
The compiled functions take the model as a flat float64 vector (see `pack_plant`) so that one call
advances a whole communication step without crossing back into Python.

The same equations cut at the bearing (split.py) are here too: the shaft alone (eqs. 18-19) against a given
pedestal motion, and the pedestal alone (eqs. 20-21) under a given bearing force. All three systems are
integrated by the one RK4 loop `rk4_steps`. numba cannot cache a function that takes another function as
an argument (the argument's type is the function object, new in every process) nor a closure over one, so
the loop selects the right-hand side by an integer (RHS_PLANT, RHS_SHAFT, RHS_PEDESTAL) through `_rhs`,
and every right-hand side takes the same arguments, its held inputs packed into one vector. `literally`
compiles one loop per integer, without the other branches, and the right-hand sides are inlined by numba
(`jit_inline`), as the three loops had them. Measured against the three separate loops (CPU time, 10 RK4
steps, two series of interleaved runs, min of 4 each): the same numbers bit for bit; plant 6.7 -> 6.5-7.0 us,
with the AMB law 6.7-7.6 -> 7.1-8.7 us, shaft 6.7-7.0 -> 6.4-7.3 us, pedestal 1.3 -> 1.55 us (without the
inlining: 1.45x slower). The first
compilation of the three kernels takes 14 s instead of 8 s of CPU (once per source version: cached). Inlining
contact_forces as well would make the kernel 1.5x faster than the three loops (LLVM then shares the sines and
cosines of stages 2 and 3, both at t + h/2) but its first compilation 4x slower (32 s): not done.
"""
from __future__ import annotations

import cmath
import functools
import math

import numpy as np

from ._jit import jit, jit_inline, literally
from .amb import amb_forces
from .contact import hertz_force
from .defects import clearance_increment, wrap_angle
from .kinematics import ball_spin_speed, cage_speed
from .parameters import AmbParameters, ParameterError, PlantParameters

N_STATES = 8

# Layout of the packed plant vector.
P_N_BALLS, P_K_B, P_R0, P_MS, P_CS, P_MP, P_KP, P_CP, P_G, P_OMEGA_S, P_OMEGA_C, P_FU, P_OMEGA_B = range(13)
P_SIZE = 13
# Layout of a packed defect row; D_KIND holds the DefectKind value.
D_KIND, D_PHASE, D_ARC, D_DEPTH = range(4)
KIND_INNER, KIND_OUTER, KIND_BALL = 0.0, 1.0, 2.0
# Layout of the packed AMB vector: gap, area, windings, beta, mu_0, i1, i2.
A_S, A_AREA, A_WINDINGS, A_BETA, A_MU0, A_I1, A_I2 = range(7)
# Layout of the per-step outputs: a_x_p, a_y_p, F_bx, F_by, F_MX, F_MY.
O_AXP, O_AYP, O_FBX, O_FBY, O_FMX, O_FMY = range(6)
O_SIZE = 6
# Layout of the packed pedestal vector (the pedestal alone, split.py).
Q_MP, Q_KP, Q_CP, Q_G = range(4)
# Which right-hand side rk4_steps integrates, and the held inputs each takes (the vector `held`):
RHS_PLANT = 0  # y of N_STATES; held = [F_MX, F_MY] (held force) or [F_MX, F_MY, *packed AMB] (AMB law)
RHS_SHAFT = 1  # y = [x_s, y_s, vx_s, vy_s]; held = [F_MX, F_MY, t0, x_p, y_p, vx_p, vy_p, linear]
RHS_PEDESTAL = 2  # y = [x_p, y_p, vx_p, vy_p], p the packed pedestal; held = [F_bx, F_by]
H_FMX, H_FMY, H_T0, H_MOTION, H_LINEAR = 0, 1, 2, 3, 7


def pack_plant(p: PlantParameters) -> tuple[np.ndarray, np.ndarray]:
    """The plant as the flat vectors the kernel reads: (parameters, defects with one row per defect)."""
    g = p.geometry
    vec = np.zeros(P_SIZE)
    vec[P_N_BALLS] = g.n_balls
    vec[P_K_B] = p.contact_stiffness
    vec[P_R0] = p.radial_clearance_m
    vec[P_MS] = p.shaft_mass_kg
    vec[P_CS] = p.bearing_damping
    vec[P_MP] = p.pedestal_mass_kg
    vec[P_KP] = p.pedestal_stiffness
    vec[P_CP] = p.pedestal_damping
    vec[P_G] = p.gravity
    vec[P_OMEGA_S] = p.shaft_speed_rad_s
    vec[P_OMEGA_C] = cage_speed(p.shaft_speed_rad_s, g.inner_race_radius_m, g.outer_race_radius_m)
    vec[P_FU] = p.unbalance_force_n
    vec[P_OMEGA_B] = ball_spin_speed(vec[P_OMEGA_C], g.outer_race_radius_m, g.ball_diameter_m)
    defects = np.zeros((len(p.defects), 4))
    for k, d in enumerate(p.defects):
        defects[k] = (int(d.kind), d.phase_rad, d.arc_rad, d.depth_m)
    return vec, defects


def pack_amb(a: AmbParameters, i1_a: float, i2_a: float) -> np.ndarray:
    return np.array([a.nominal_gap_m, a.pole_area_m2, float(a.windings), a.half_pole_angle_rad, a.permeability,
                     i1_a, i2_a])


def ball_offsets(n_balls: int) -> np.ndarray:
    """The balls' fixed spacing 2 pi (i-1)/N of eq. (2) as rows (angle, cos, sin), computed once per model."""
    phase = 2.0 * np.pi * np.arange(n_balls) / n_balls
    return np.vstack((phase, np.cos(phase), np.sin(phase)))


@jit
def contact_forces(t, dx, dy, p, defects, balls, extra):
    """(F_bx, F_by) [N] on the pedestal from all balls at time t, eqs. (2), (11)-(17).

    Each defect adds its clearance increment (eq. 11) to the balls it is under:
    - inner race: the dent's centre turns with the shaft, phase + omega_s t (eq. 11 as in the paper);
    - outer race: the dent's centre stays at `phase` (the race is fixed), so every ball passes it (BPFO);
    - ball: the dent is on ball 1 at spin angle phase + omega_b t in the cage frame (0 = facing the outer
      race); it opens that ball's clearance when it faces the outer race (spin angle 0) and the inner race
      (spin angle pi), both by the half sine of eq. (11) over the arc it subtends on the ball (2 x BSF).
    The ball angle theta_i = omega_c t + offset_i is rotated from one sin/cos of omega_c t rather than
    evaluated ball by ball, and each race dent's position relative to the cage is wrapped once rather than
    once per ball: the same numbers to rounding, several times cheaper. `extra` is scratch space of
    one float per ball for the clearance increments.
    """
    omega_c_t = p[P_OMEGA_C] * t
    ct = math.cos(omega_c_t)
    st = math.sin(omega_c_t)
    n_balls = balls.shape[1]
    for i in range(n_balls):
        extra[i] = 0.0
    for k in range(defects.shape[0]):
        kind = defects[k, D_KIND]
        if kind == KIND_BALL:
            spin = defects[k, D_PHASE] + p[P_OMEGA_B] * t
            inc = max(clearance_increment(wrap_angle(spin), defects[k, D_DEPTH], defects[k, D_ARC]),
                      clearance_increment(wrap_angle(spin - math.pi), defects[k, D_DEPTH], defects[k, D_ARC]))
            if inc > extra[0]:
                extra[0] = inc
            continue
        centre = defects[k, D_PHASE]
        if kind == KIND_INNER:  # the dent turns with the shaft
            centre += p[P_OMEGA_S] * t
        offset0 = wrap_angle(omega_c_t - centre)
        for i in range(n_balls):
            offset = offset0 + balls[0, i]
            if offset >= math.pi:
                offset -= 2.0 * math.pi
            inc = clearance_increment(offset, defects[k, D_DEPTH], defects[k, D_ARC])
            if inc > extra[i]:  # overlapping dents: the deeper one sets the clearance
                extra[i] = inc
    k_b = p[P_K_B]
    r0 = p[P_R0]
    fx = 0.0
    fy = 0.0
    for i in range(n_balls):
        cos_th = ct * balls[1, i] - st * balls[2, i]
        sin_th = st * balls[1, i] + ct * balls[2, i]
        f = hertz_force(dx * cos_th + dy * sin_th - r0 - extra[i], k_b)
        fx += f * cos_th
        fy += f * sin_th
    return fx, fy


@jit_inline
def derivatives_into(t, y, p, defects, balls, extra, fmx, fmy, dydt):
    """dy/dt of eqs. (18)-(21) written into `dydt`; returns (F_bx, F_by)."""
    fbx, fby = contact_forces(t, y[0] - y[2], y[1] - y[3], p, defects, balls, extra)
    ms = p[P_MS]
    mp = p[P_MP]
    wt = p[P_OMEGA_S] * t
    dydt[0] = y[4]
    dydt[1] = y[5]
    dydt[2] = y[6]
    dydt[3] = y[7]
    dydt[4] = (p[P_FU] * math.cos(wt) + fmx - p[P_CS] * y[4] - fbx) / ms
    dydt[5] = (p[P_FU] * math.sin(wt) - ms * p[P_G] + fmy - p[P_CS] * y[5] - fby) / ms
    dydt[6] = (fbx - p[P_CP] * y[6] - p[P_KP] * y[2]) / mp
    dydt[7] = (fby - p[P_CP] * y[7] - p[P_KP] * y[3] - mp * p[P_G]) / mp
    return fbx, fby


@jit
def _external_force(y, amb, fmx_held, fmy_held):
    """The shaft's external force: held inputs, or the AMB law of eqs. (23)-(26) on the current state."""
    if amb.shape[0] == 0:
        return fmx_held, fmy_held, 1.0, 1.0
    fx, fy, f1, f2, g1, g2 = amb_forces(y[0] - y[2], y[1] - y[3], amb[A_I1], amb[A_I2], amb[A_S], amb[A_AREA],
                                        amb[A_WINDINGS], amb[A_BETA], amb[A_MU0])
    return fx, fy, g1, g2


@jit
def pedestal_position(t, t0, motion, linear):
    """(x_p, y_p) at t from the pedestal motion [x_p, y_p, vx_p, vy_p] at t0: a first-order hold when `linear`
    is 1 (the velocity input is consistent with the displacement input), a zero-order hold when 0."""
    tau = (t - t0) * linear
    return motion[0] + motion[2] * tau, motion[1] + motion[3] * tau


@jit_inline
def shaft_derivatives_into(t, y, t0, motion, linear, p, defects, balls, extra, fmx, fmy, dydt):
    """d/dt [x_s, y_s, vx_s, vy_s] of eqs. (18)-(19) against the given pedestal motion; returns (F_bx, F_by)."""
    xp, yp = pedestal_position(t, t0, motion, linear)
    fbx, fby = contact_forces(t, y[0] - xp, y[1] - yp, p, defects, balls, extra)
    ms = p[P_MS]
    wt = p[P_OMEGA_S] * t
    dydt[0] = y[2]
    dydt[1] = y[3]
    dydt[2] = (p[P_FU] * math.cos(wt) + fmx - p[P_CS] * y[2] - fbx) / ms
    dydt[3] = (p[P_FU] * math.sin(wt) - ms * p[P_G] + fmy - p[P_CS] * y[3] - fby) / ms
    return fbx, fby


@jit
def pedestal_acceleration(y, q, fbx, fby):
    """(a_x_p, a_y_p) of eqs. (20)-(21) for the pedestal state `y` and the bearing force (fbx, fby)."""
    mp = q[Q_MP]
    return ((fbx - q[Q_CP] * y[2] - q[Q_KP] * y[0]) / mp,
            (fby - q[Q_CP] * y[3] - q[Q_KP] * y[1] - mp * q[Q_G]) / mp)


@jit
def pedestal_derivatives_into(y, q, fbx, fby, dydt):
    """d/dt [x_p, y_p, vx_p, vy_p] of eqs. (20)-(21) under the bearing force (fbx, fby)."""
    dydt[0] = y[2]
    dydt[1] = y[3]
    dydt[2], dydt[3] = pedestal_acceleration(y, q, fbx, fby)


@jit_inline
def _rhs(kind, t, y, p, defects, balls, extra, amb, held, dydt):
    """The right-hand side `kind` (RHS_*) into `dydt`; returns (F_bx, F_by, status), status 2 if an AMB air gap
    is closed (RHS_PLANT with the AMB law), else 0."""
    if kind == RHS_PLANT:
        fx, fy, g1, g2 = _external_force(y, amb, held[H_FMX], held[H_FMY])
        fbx, fby = derivatives_into(t, y, p, defects, balls, extra, fx, fy, dydt)
        return fbx, fby, 2 if (g1 <= 0.0 or g2 <= 0.0) else 0
    if kind == RHS_SHAFT:
        fbx, fby = shaft_derivatives_into(t, y, held[H_T0], held[H_MOTION:H_MOTION + 4], held[H_LINEAR], p, defects,
                                          balls, extra, held[H_FMX], held[H_FMY], dydt)
        return fbx, fby, 0
    pedestal_derivatives_into(y, p, held[0], held[1], dydt)
    return held[0], held[1], 0


@jit
def rk4_stage(y, k, ch, out):
    """out = y + ch k: the argument of the next RK4 stage (ch = h/2 or h)."""
    for j in range(y.shape[0]):
        out[j] = y[j] + ch * k[j]


@jit
def rk4_combine(y, k1, k2, k3, k4, h) -> bool:
    """y += h/6 (k1 + 2 k2 + 2 k3 + k4) in place; False if the result is not finite."""
    finite = True
    for j in range(y.shape[0]):
        y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if not math.isfinite(y[j]):
            finite = False
    return finite


@jit
def rk4_steps(kind, y, t0, n_steps, h, p, defects, balls, amb, held):
    """Advance `y` in place by `n_steps` classical RK4 steps of `h` from `t0`, of the right-hand side `kind`
    (RHS_*) with the inputs `held` constant over the interval.

    Returns 0; or 1 if the state stopped being finite, 2 if the right-hand side refused the state at the start
    of a step (an AMB air gap closed): then `y` is left as it was on entry.
    """
    literally(kind)  # one compiled loop per right-hand side, the other branches of _rhs pruned
    n = y.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    extra = np.empty(balls.shape[1])
    y0 = y.copy()
    for step in range(n_steps):
        t = t0 + step * h
        _, _, status = _rhs(kind, t, y, p, defects, balls, extra, amb, held, k1)
        if status != 0:
            y[:] = y0
            return status
        rk4_stage(y, k1, 0.5 * h, tmp)
        _rhs(kind, t + 0.5 * h, tmp, p, defects, balls, extra, amb, held, k2)
        rk4_stage(y, k2, 0.5 * h, tmp)
        _rhs(kind, t + 0.5 * h, tmp, p, defects, balls, extra, amb, held, k3)
        rk4_stage(y, k3, h, tmp)
        _rhs(kind, t + h, tmp, p, defects, balls, extra, amb, held, k4)
        if not rk4_combine(y, k1, k2, k3, k4, h):
            y[:] = y0  # leave the caller's state as it was
            return 1
    return 0


@jit
def advance(y, t0, n_steps, h, p, defects, balls, amb, fmx, fmy, out):
    """Advance the state `y` in place by `n_steps` classical RK4 steps of `h` from `t0`.

    With an empty `amb` the external shaft force (fmx, fmy) is held constant over the interval (what a
    co-simulation input is); with a packed AMB vector it is recomputed from the state at every stage (the
    monolithic model). On return `out` holds the end-of-interval pedestal accelerations from the
    equations of motion, the bearing forces and the external force. Returns 0, or 1 if the state stopped
    being finite, or 2 if an AMB air gap closed.
    """
    held = np.empty(2)
    held[H_FMX] = fmx
    held[H_FMY] = fmy
    status = rk4_steps(RHS_PLANT, y, t0, n_steps, h, p, defects, balls, amb, held)
    if status != 0:
        return status
    t_end = t0 + n_steps * h
    k = np.empty(y.shape[0])
    extra = np.empty(balls.shape[1])
    fx, fy, g1, g2 = _external_force(y, amb, fmx, fmy)
    fbx, fby = derivatives_into(t_end, y, p, defects, balls, extra, fx, fy, k)
    out[O_AXP] = k[6]
    out[O_AYP] = k[7]
    out[O_FBX] = fbx
    out[O_FBY] = fby
    out[O_FMX] = fx
    out[O_FMY] = fy
    if g1 <= 0.0 or g2 <= 0.0:
        return 2
    return 0


def derivatives(t: float, y, params: PlantParameters, fmx: float = 0.0, fmy: float = 0.0) -> np.ndarray:
    """dy/dt of eqs. (18)-(21) for one state, as a convenience for analysis and tests."""
    p, defects = pack_plant(params)
    balls = ball_offsets(params.geometry.n_balls)
    dydt = np.empty(N_STATES)
    derivatives_into(float(t), np.asarray(y, dtype=float), p, defects, balls, np.empty(balls.shape[1]), float(fmx),
                     float(fmy), dydt)
    return dydt


def static_pedestal_deflection(params: PlantParameters, external_fy_n: float = 0.0) -> float:
    """Pedestal's vertical rest position y_p = (F_MY - (m_s + m_p) g) / K_p [m], from eqs. (19) + (21) at rest."""
    return (external_fy_n - (params.shaft_mass_kg + params.pedestal_mass_kg) * params.gravity) / params.pedestal_stiffness


# Internal RK4 steps per communication step. An FMI 2.0 importer cannot interrupt a doStep, so one call is
# kept to about 1 s with the paper's 10 balls (1.1 us per internal step, measured; 11 us at MAX_BALLS).
# With the default h_max = 5e-6 s that is a communication step of 5 s, 1e5 times the default H.
MAX_SUBSTEPS = 1_000_000


@functools.lru_cache(maxsize=64)  # called every communication step with the same few arguments
def substeps(step_size_s: float, max_internal_step_s: float) -> tuple[int, float]:
    """Number of RK4 steps and their length so that they tile the step exactly and none exceeds the maximum."""
    ratio = step_size_s / max_internal_step_s * (1.0 - 1e-12)
    if not ratio <= MAX_SUBSTEPS:
        raise ParameterError("communication step size", step_size_s,
                             f"<= {MAX_SUBSTEPS:.0e} internal steps of h_max = {max_internal_step_s!r} s, i.e. "
                             f"<= {MAX_SUBSTEPS * max_internal_step_s:.6g} s")
    n = max(1, math.ceil(ratio))
    return n, step_size_s / n


def rk4_amplification(z: complex) -> complex:
    """RK4's growth factor per step for dy/dt = lambda y, z = lambda h: the Taylor polynomial of exp(z) to z**4."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def rk4_stable_step(mass_kg: float, stiffness_n_per_m: float, damping_n_s_per_m: float) -> float:
    """Largest internal step [s] for which RK4 does not amplify the modes of m x'' + c x' + k x = 0.

    The modes are lambda = (-c +- sqrt(c**2 - 4 m k)) / (2 m); a step h is stable while
    |R(lambda h)| <= 1 for both (R: `rk4_amplification`). An overdamped mode (c**2 >> 4 m k) has
    lambda ~ -c/m, so the bound tends to 2.785 m/c; an undamped one to 2 sqrt(2) sqrt(m/k). Infinite
    if neither mode moves (k = c = 0).
    """
    root = cmath.sqrt(damping_n_s_per_m ** 2 - 4.0 * mass_kg * stiffness_n_per_m)
    modes = [l for l in ((-damping_n_s_per_m + root) / (2.0 * mass_kg), (-damping_n_s_per_m - root) / (2.0 * mass_kg))
             if abs(l) > 0.0]
    if not modes:
        return math.inf

    def stable(h: float) -> bool:
        return all(abs(rk4_amplification(l * h)) <= 1.0 + 1e-12 for l in modes)
    hi = 4.0 / max(abs(l) for l in modes)  # beyond |z| = 3 RK4 is unstable in every direction
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo
