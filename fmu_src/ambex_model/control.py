"""Control laws of the example AMB controllers (no FMI here).

The AMB of the paper has two bottom horseshoe magnets (Fig. 4) that can only pull. Their sum pulls the
rotor down (eq. 26), their difference pulls it sideways (eq. 25). So a controller sets the vertical pull
with the common current and steers x with the difference: i1 = i0 + ic, i2 = i0 - ic (the differential,
bias +- control current scheme), or it asks for a force and inverts eq. (22) at the gaps it measures.
"""
from __future__ import annotations

import math

from .amb import air_gaps


def differential_currents(bias_a: float, control_a: float, limit_a: float) -> tuple[float, float, float]:
    """(i1, i2, ic) [A] of the differential scheme i1 = i0 + ic, i2 = i0 - ic, with ic limited so that both coil
    currents stay within 0 <= i <= limit_a (a unipolar amplifier's range); the returned ic is the limited one.

    Limiting ic rather than each coil keeps i1 + i2 = 2 i0, so the vertical pull of the bias is kept while
    the sideways force saturates.
    """
    room = min(bias_a, limit_a - bias_a)
    ic = min(max(control_a, -room), room)
    return bias_a + ic, bias_a - ic, ic


def pd_control_current(position_m: float, velocity_m_s: float, setpoint_m: float, kp_a_m: float,
                       kd_a_s_m: float, integral_m_s: float = 0.0, ki_a_m_s: float = 0.0) -> float:
    """Control current ic = kp (x - x_ref) + kd v + ki integral(x - x_ref) dt [A].

    Positive gains push the rotor back: raising i1 (magnet 1, below-left) pulls towards -x, eq. (25).
    The integral term is zero unless ki is set (the PD controller with an optional integral part).
    """
    return kp_a_m * (position_m - setpoint_m) + kd_a_s_m * velocity_m_s + ki_a_m_s * integral_m_s


def magnet_constant(windings: float, pole_area_m2: float, beta_rad: float, permeability: float) -> float:
    """kappa = mu_0 n_a^2 A cos(beta) / 4 [N m2/A2], so that one magnet pulls F = kappa i^2 / gap^2, eq. (22)."""
    return 0.25 * permeability * windings * windings * pole_area_m2 * math.cos(beta_rad)


def current_for_pull(pull_n: float, gap_m: float, windings: float, pole_area_m2: float, beta_rad: float,
                     permeability: float) -> float:
    """The coil current i = 2 gap sqrt(F / (mu_0 n_a^2 A cos beta)) [A] for which one magnet pulls F >= 0 [N]
    across `gap_m`: eq. (22) (with the moving gap of eqs. 23-24) solved for i."""
    return gap_m * math.sqrt(pull_n / magnet_constant(windings, pole_area_m2, beta_rad, permeability))


def magnet_pulls_for_force(fx_n: float, fy_n: float, beta_rad: float) -> tuple[float, float]:
    """Pulls (F_M1, F_M2) [N] of the two magnets that make the force (fx, fy) on the shaft, eqs. (25)-(26)
    solved: F_MX = -(F_M1 - F_M2) sin 2beta, F_MY = -(F_M1 + F_M2) cos 2beta.

    A pull cannot be negative; the caller checks that both are >= 0 (fy low enough for the wanted fx).
    """
    total = -fy_n / math.cos(2.0 * beta_rad)
    difference = -fx_n / math.sin(2.0 * beta_rad)
    return 0.5 * (total + difference), 0.5 * (total - difference)


def currents_for_force(fx_n: float, fy_n: float, dx_m: float, dy_m: float, nominal_gap_m: float,
                       pole_area_m2: float, windings: float, beta_rad: float, permeability: float):
    """(i1, i2, gap1, gap2) [A, m]: the currents that make the force (fx, fy) [N] with the rotor at (dx, dy) [m],
    eq. (22) inverted at the gaps of eqs. (23)-(24). Pulls below zero (a force the magnets cannot make) are
    taken as zero."""
    gap1, gap2 = air_gaps(dx_m, dy_m, nominal_gap_m, beta_rad)
    f1, f2 = magnet_pulls_for_force(fx_n, fy_n, beta_rad)
    args = (windings, pole_area_m2, beta_rad, permeability)
    return current_for_pull(max(f1, 0.0), gap1, *args), current_for_pull(max(f2, 0.0), gap2, *args), gap1, gap2


def sine_sweep(t_s: float, amplitude: float, f_start_hz: float, f_end_hz: float, duration_s: float) -> float:
    """amplitude sin(phase(t)) of a linear sweep from f_start to f_end over `duration_s` (then f_end held);
    f_start = f_end is a sine. The phase is the integral of the instantaneous frequency, so it is continuous."""
    if t_s <= 0.0:
        return 0.0
    if f_end_hz == f_start_hz or duration_s <= 0.0:
        phase = 2.0 * math.pi * f_start_hz * t_s
    elif t_s <= duration_s:
        phase = 2.0 * math.pi * (f_start_hz * t_s + 0.5 * (f_end_hz - f_start_hz) * t_s * t_s / duration_s)
    else:
        phase = 2.0 * math.pi * (0.5 * (f_start_hz + f_end_hz) * duration_s + f_end_hz * (t_s - duration_s))
    return amplitude * math.sin(phase)
