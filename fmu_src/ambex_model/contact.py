"""Hertz ball contact with radial clearance (eqs. 1, 4-7, 14-17)."""
from __future__ import annotations

import math

import numpy as np

from ._jit import jit


def contact_deformation(dx_m, dy_m, ball_angle_rad, clearance_m):
    """delta_i = (x_s - x_p) cos theta_i + (y_s - y_p) sin theta_i - r_a [m], eqs. (1), (16), (17).

    `clearance_m` is the actual radial clearance r_a = r_0 + Delta d (eqs. 12-13).
    """
    return dx_m * np.cos(ball_angle_rad) + dy_m * np.sin(ball_angle_rad) - clearance_m


@jit
def hertz_force(deformation_m: float, contact_stiffness: float) -> float:
    """F = gamma K_b delta^1.5 [N], eqs. (4)-(5): compression only, zero when the ball is not touching."""
    if deformation_m > 0.0:
        return contact_stiffness * deformation_m * math.sqrt(deformation_m)
    return 0.0


def bearing_forces(dx_m: float, dy_m: float, ball_angle_rad, clearance_m, contact_stiffness: float):
    """Total contact force (F_bx, F_by) [N] of all balls, eqs. (14)-(17).

    Plain numpy, written straight from the equations; the compiled kernel computes the same sum faster
    and is tested against this.
    """
    theta = np.asarray(ball_angle_rad, dtype=float)
    delta = contact_deformation(dx_m, dy_m, theta, np.asarray(clearance_m, dtype=float))
    gamma = delta > 0.0
    force = np.where(gamma, contact_stiffness * np.abs(delta) ** 1.5, 0.0)
    return float(np.sum(force * np.cos(theta))), float(np.sum(force * np.sin(theta)))
