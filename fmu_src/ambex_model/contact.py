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


# ---------------------------------------------------------------------------------------------------------------
# Contact stiffness K_b of eq. (4) from the bearing's geometry: Hertz's theory of elliptical point contact as
# T. A. Harris and M. N. Kotzalas, Rolling Bearing Analysis (5th ed., 2007), Essential Concepts, ch. 6
# ("Contact stress and deformation": curvature sum and difference, the ellipticity equation, the dimensionless
# deformation delta*) and ch. 7 ("Distributions of internal loading": a ball between two races as two contacts
# in series, K = (K_i^(-2/3) + K_o^(-2/3))^(-3/2)) give them.

def complete_elliptic_integrals(m: float) -> tuple[float, float]:
    """(K(m), E(m)), complete elliptic integrals of the first and second kind with parameter m = e^2 < 1.

    By the arithmetic-geometric mean: K = pi / (2 AGM(1, sqrt(1 - m))), E = K (1 - sum 2^(n-1) c_n^2)
    (Abramowitz & Stegun 17.6), to full double precision in a handful of iterations.
    """
    a, b = 1.0, math.sqrt(1.0 - m)
    c2_sum, power = 0.5 * m, 0.5  # the n = 0 term: 2^-1 c_0^2 with c_0^2 = m
    while abs(a - b) > 1e-15 * a:
        c = 0.5 * (a - b)
        a, b = 0.5 * (a + b), math.sqrt(a * b)
        power *= 2.0
        c2_sum += power * c * c
    k = math.pi / (2.0 * a)
    return k, k * (1.0 - c2_sum)


def ellipticity(curvature_difference: float) -> float:
    """kappa = a/b of the contact ellipse that solves F(rho) = ((kappa^2 + 1) E - 2 K) / ((kappa^2 - 1) E).

    K, E with parameter 1 - 1/kappa^2; found by bisection on kappa in (1, 1000), F increasing in kappa.
    """
    def f_of(kappa):
        k, e = complete_elliptic_integrals(1.0 - 1.0 / (kappa * kappa))
        return ((kappa * kappa + 1.0) * e - 2.0 * k) / ((kappa * kappa - 1.0) * e)

    lo, hi = 1.0 + 1e-9, 1000.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f_of(mid) < curvature_difference:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def point_contact_stiffness(ball_diameter_m: float, rolling_curvature_1_m: float, groove_radius_m: float,
                            youngs_modulus_pa: float, poisson_ratio: float) -> float:
    """K [N/m^1.5] of Q = K delta^1.5 for a ball on a race (both of one steel), Hertz point contact.

    Curvatures (1/m, convex > 0): the ball's 2/d_b in both planes; the race's `rolling_curvature_1_m` in
    the rolling plane (1/r for the inner race, -1/R for the outer race) and -1/`groove_radius_m` across
    the groove. With the curvature sum S and difference F(rho) = (rho_II1 - rho_II2) / S,
    delta = delta*/2 (3 Q / (2 S) 2 (1 - nu^2) / E)^(2/3) S and delta* = 2 K/pi (pi / (2 kappa^2 E))^(1/3).
    """
    curvature_sum = 4.0 / ball_diameter_m + rolling_curvature_1_m - 1.0 / groove_radius_m
    difference = (rolling_curvature_1_m + 1.0 / groove_radius_m) / curvature_sum
    kappa = ellipticity(difference)
    k, e = complete_elliptic_integrals(1.0 - 1.0 / (kappa * kappa))
    delta_star = 2.0 * k / math.pi * (math.pi / (2.0 * kappa * kappa * e)) ** (1.0 / 3.0)
    compliance = 2.0 * (1.0 - poisson_ratio ** 2) / youngs_modulus_pa
    coefficient = 0.5 * delta_star * curvature_sum * (1.5 / curvature_sum * compliance) ** (2.0 / 3.0)
    return coefficient ** -1.5


def ball_contact_stiffness(ball_diameter_m: float, inner_race_radius_m: float, outer_race_radius_m: float,
                           inner_conformity: float, outer_conformity: float, youngs_modulus_pa: float,
                           poisson_ratio: float) -> float:
    """K_b of eq. (4) [N/m^1.5]: the inner and the outer contact of one ball in series.

    The deformations add at equal load, delta = (Q/K_i)^(2/3) + (Q/K_o)^(2/3), hence
    K_b = (K_i^(-2/3) + K_o^(-2/3))^(-3/2). Conformity f = groove radius / d_b.
    """
    k_i = point_contact_stiffness(ball_diameter_m, 1.0 / inner_race_radius_m, inner_conformity * ball_diameter_m,
                                  youngs_modulus_pa, poisson_ratio)
    k_o = point_contact_stiffness(ball_diameter_m, -1.0 / outer_race_radius_m, outer_conformity * ball_diameter_m,
                                  youngs_modulus_pa, poisson_ratio)
    return (k_i ** (-2.0 / 3.0) + k_o ** (-2.0 / 3.0)) ** -1.5
