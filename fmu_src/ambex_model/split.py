"""The plant of eqs. (18)-(21) cut at the bearing: the shaft (eqs. 18-19) and the pedestal (eqs. 20-21) apart.

The Bearing FMU integrates the shaft with the ball contacts of eqs. (1)-(17) against a *given* pedestal
motion; the Pedestal FMU integrates the pedestal under a *given* bearing force. Both use the classical
RK4 of `dynamics.advance` on the same packed parameter vectors (`dynamics.pack_plant`), and the contact
law is `dynamics.contact_forces` itself, so the split and the combined plant share every formula.

Pedestal motion seen by the shaft. Over one communication step starting at t0 the pedestal position is
taken as x_p(t) = x_p(t0) + v_p(t0) (t - t0) when `linear` is 1 (the velocity input is a consistent
first-order hold of the displacement input), or held at x_p(t0) when `linear` is 0 (zero-order hold).

Shaft state:    ys = [x_s, y_s, vx_s, vy_s]   (m, m/s)
Pedestal motion at t0: motion = [x_p, y_p, vx_p, vy_p]
Pedestal state: yp = [x_p, y_p, vx_p, vy_p]   (m, m/s)
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from .dynamics import P_CS, P_FU, P_G, P_MS, P_OMEGA_S, contact_forces, rk4_combine, rk4_stage

N_SHAFT = 4
N_PEDESTAL = 4
# Layout of the shaft step outputs: F_bx, F_by, and the pedestal position the contact saw at the end.
SO_FBX, SO_FBY, SO_XP, SO_YP = range(4)
SO_SIZE = 4
# Layout of the packed pedestal vector.
Q_MP, Q_KP, Q_CP, Q_G = range(4)


def pack_pedestal(m_p: float, k_p: float, c_p: float, g: float) -> np.ndarray:
    return np.array([m_p, k_p, c_p, g], dtype=float)


@jit
def pedestal_position(t, t0, motion, linear):
    """(x_p, y_p) at t from the motion at t0, eq. header above."""
    tau = (t - t0) * linear
    return motion[0] + motion[2] * tau, motion[1] + motion[3] * tau


@jit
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
def advance_shaft(y, t0, n_steps, h, p, defects, balls, motion, linear, fmx, fmy, out):
    """Advance the shaft state `y` in place by `n_steps` RK4 steps of `h` from `t0`.

    The external force (fmx, fmy) is held; the pedestal follows `motion` (see the module docstring).
    On return `out` holds the end-of-interval bearing force and the pedestal position it was computed
    with. Returns 0, or 1 if the state stopped being finite (then `y` is left as it was).
    """
    n = N_SHAFT
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    extra = np.empty(balls.shape[1])
    y0 = y.copy()
    for step in range(n_steps):
        t = t0 + step * h
        shaft_derivatives_into(t, y, t0, motion, linear, p, defects, balls, extra, fmx, fmy, k1)
        rk4_stage(y, k1, 0.5 * h, tmp)
        shaft_derivatives_into(t + 0.5 * h, tmp, t0, motion, linear, p, defects, balls, extra, fmx, fmy, k2)
        rk4_stage(y, k2, 0.5 * h, tmp)
        shaft_derivatives_into(t + 0.5 * h, tmp, t0, motion, linear, p, defects, balls, extra, fmx, fmy, k3)
        rk4_stage(y, k3, h, tmp)
        shaft_derivatives_into(t + h, tmp, t0, motion, linear, p, defects, balls, extra, fmx, fmy, k4)
        if not rk4_combine(y, k1, k2, k3, k4, h):
            y[:] = y0
            return 1
    t_end = t0 + n_steps * h
    fbx, fby = shaft_derivatives_into(t_end, y, t0, motion, linear, p, defects, balls, extra, fmx, fmy, k1)
    xp, yp = pedestal_position(t_end, t0, motion, linear)
    out[SO_FBX] = fbx
    out[SO_FBY] = fby
    out[SO_XP] = xp
    out[SO_YP] = yp
    return 0


@jit
def shaft_contact(t, y, xp, yp, p, defects, balls):
    """(F_bx, F_by) on the pedestal for the shaft state `y` and the pedestal at (xp, yp), at time t."""
    extra = np.empty(balls.shape[1])
    return contact_forces(t, y[0] - xp, y[1] - yp, p, defects, balls, extra)


@jit
def pedestal_derivatives_into(y, q, fbx, fby, dydt):
    """d/dt [x_p, y_p, vx_p, vy_p] of eqs. (20)-(21) under the bearing force (fbx, fby)."""
    mp = q[Q_MP]
    dydt[0] = y[2]
    dydt[1] = y[3]
    dydt[2] = (fbx - q[Q_CP] * y[2] - q[Q_KP] * y[0]) / mp
    dydt[3] = (fby - q[Q_CP] * y[3] - q[Q_KP] * y[1] - mp * q[Q_G]) / mp


@jit
def pedestal_acceleration(y, q, fbx, fby):
    """(a_x_p, a_y_p) of eqs. (20)-(21) for the state `y` and the bearing force (fbx, fby)."""
    mp = q[Q_MP]
    return ((fbx - q[Q_CP] * y[2] - q[Q_KP] * y[0]) / mp,
            (fby - q[Q_CP] * y[3] - q[Q_KP] * y[1] - mp * q[Q_G]) / mp)


@jit
def advance_pedestal(y, n_steps, h, q, fbx, fby):
    """Advance the pedestal state `y` in place by `n_steps` RK4 steps of `h` with the force held.

    Returns 0, or 1 if the state stopped being finite (then `y` is left as it was).
    """
    n = N_PEDESTAL
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    y0 = y.copy()
    for step in range(n_steps):
        pedestal_derivatives_into(y, q, fbx, fby, k1)
        rk4_stage(y, k1, 0.5 * h, tmp)
        pedestal_derivatives_into(tmp, q, fbx, fby, k2)
        rk4_stage(y, k2, 0.5 * h, tmp)
        pedestal_derivatives_into(tmp, q, fbx, fby, k3)
        rk4_stage(y, k3, h, tmp)
        pedestal_derivatives_into(tmp, q, fbx, fby, k4)
        if not rk4_combine(y, k1, k2, k3, k4, h):
            y[:] = y0
            return 1
    return 0


def two_dof_frequencies(m_s: float, k_b: float, m_p: float, k_p: float) -> tuple[float, float]:
    """Undamped natural frequencies [Hz] of shaft m_s on a bearing spring k_b on pedestal m_p on ground spring k_p."""
    k = np.array([[k_b, -k_b], [-k_b, k_b + k_p]])
    m = np.diag([m_s, m_p])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real)
    return tuple(float(math.sqrt(max(v, 0.0)) / (2.0 * math.pi)) for v in w2)
