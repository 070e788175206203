"""The plant of eqs. (18)-(21) cut at the bearing: the shaft (eqs. 18-19) and the pedestal (eqs. 20-21) apart.

The Bearing FMU integrates the shaft with the ball contacts of eqs. (1)-(17) against a *given* pedestal
motion; the Pedestal FMU integrates the pedestal under a *given* bearing force. Both use the classical
RK4 of `dynamics.rk4_steps` on the same packed parameter vectors (`dynamics.pack_plant`), and the contact
law is `dynamics.contact_forces` itself, so the split and the combined plant share every formula (the
shaft's and the pedestal's equations of motion are in dynamics.py beside the combined ones).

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
from .dynamics import (H_FMX, H_FMY, H_LINEAR, H_MOTION, H_T0, RHS_PEDESTAL, RHS_SHAFT, contact_forces,
                       pedestal_acceleration, pedestal_position, rk4_steps, shaft_derivatives_into)

N_SHAFT = 4
N_PEDESTAL = 4
# Layout of the shaft step outputs: F_bx, F_by, and the pedestal position the contact saw at the end.
SO_FBX, SO_FBY, SO_XP, SO_YP = range(4)
SO_SIZE = 4


def pack_pedestal(m_p: float, k_p: float, c_p: float, g: float) -> np.ndarray:
    return np.array([m_p, k_p, c_p, g], dtype=float)


@jit
def advance_shaft(y, t0, n_steps, h, p, defects, balls, motion, linear, fmx, fmy, out):
    """Advance the shaft state `y` in place by `n_steps` RK4 steps of `h` from `t0`.

    The external force (fmx, fmy) is held; the pedestal follows `motion` (see the module docstring).
    On return `out` holds the end-of-interval bearing force and the pedestal position it was computed
    with. Returns 0, or 1 if the state stopped being finite (then `y` is left as it was).
    """
    held = np.empty(H_LINEAR + 1)
    held[H_FMX] = fmx
    held[H_FMY] = fmy
    held[H_T0] = t0
    held[H_MOTION:H_MOTION + 4] = motion
    held[H_LINEAR] = linear
    status = rk4_steps(RHS_SHAFT, y, t0, n_steps, h, p, defects, balls, np.empty(0), held)
    if status != 0:
        return status
    t_end = t0 + n_steps * h
    k = np.empty(N_SHAFT)
    extra = np.empty(balls.shape[1])
    fbx, fby = shaft_derivatives_into(t_end, y, t0, motion, linear, p, defects, balls, extra, fmx, fmy, k)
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
def advance_pedestal(y, n_steps, h, q, fbx, fby):
    """Advance the pedestal state `y` in place by `n_steps` RK4 steps of `h` with the force held.

    Returns 0, or 1 if the state stopped being finite (then `y` is left as it was).
    """
    held = np.empty(2)
    held[0] = fbx
    held[1] = fby
    return rk4_steps(RHS_PEDESTAL, y, 0.0, n_steps, h, q, np.empty((0, 4)), np.empty((3, 0)), np.empty(0), held)


__all__ = ["N_SHAFT", "N_PEDESTAL", "SO_FBX", "SO_FBY", "SO_XP", "SO_YP", "SO_SIZE", "pack_pedestal",
           "pedestal_position", "pedestal_acceleration", "advance_shaft", "shaft_contact", "advance_pedestal",
           "two_dof_frequencies"]


def two_dof_frequencies(m_s: float, k_b: float, m_p: float, k_p: float) -> tuple[float, float]:
    """Undamped natural frequencies [Hz] of shaft m_s on a bearing spring k_b on pedestal m_p on ground spring k_p."""
    k = np.array([[k_b, -k_b], [-k_b, k_b + k_p]])
    m = np.diag([m_s, m_p])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real)
    return tuple(float(math.sqrt(max(v, 0.0)) / (2.0 * math.pi)) for v in w2)
