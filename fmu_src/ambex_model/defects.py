"""The localized dent as a half-sine clearance bump (eqs. 9-13)."""
from __future__ import annotations

import math

from ._jit import jit


def dent_depth(ball_radius_m: float, dent_length_m: float) -> float:
    """Largest clearance increment d = r_b - sqrt(r_b^2 - (l/2)^2) [m], eq. (9): the ball sagging into the dent."""
    return ball_radius_m - math.sqrt(ball_radius_m ** 2 - (0.5 * dent_length_m) ** 2)


def dent_arc(race_radius_m: float, dent_length_m: float) -> float:
    """Central angle phi = 2 asin(l / 2r) subtended by the dent [rad], eq. (10)."""
    return 2.0 * math.asin(dent_length_m / (2.0 * race_radius_m))


@jit
def wrap_angle(angle_rad: float) -> float:
    """The angle brought into [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@jit
def clearance_increment(offset_rad: float, depth_m: float, arc_rad: float) -> float:
    """Delta d of eq. (11) for a ball `offset_rad` away from the dent's centre [m].

    The paper writes the half sine as d sin(pi (theta - (omega_s t - phi/2)) / phi) for a ball within phi/2 of
    the dent's centre. Measured as the ball's offset from the centre, wrapped into [-pi, pi) (see
    `wrap_angle`), the test stays correct when the dent straddles 0 / 2 pi, and the half sine is
    d cos(pi offset / phi).
    """
    if arc_rad > 0.0 and abs(offset_rad) < 0.5 * arc_rad:
        return depth_m * math.cos(math.pi * offset_rad / arc_rad)
    return 0.0
