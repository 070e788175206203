"""Force of the two bottom horseshoe magnets of the AMB with the gap moving with the rotor (eqs. 22-26)."""
from __future__ import annotations

import math

from ._jit import jit


@jit
def air_gaps(dx_m: float, dy_m: float, nominal_gap_m: float, beta_rad: float):
    """Air gaps of magnet 1 and 2 [m] for a rotor-stator displacement (dx, dy) [m], eqs. (23)-(24).

    Magnet 1 sits below-left of the rotor at 2 beta from the vertical, magnet 2 is its mirror image
    about the vertical axis (eq. 24 as restored in the paper notes): moving the rotor down or towards a
    magnet shrinks that magnet's gap.
    """
    c = math.cos(2.0 * beta_rad)
    s = math.sin(2.0 * beta_rad)
    return nominal_gap_m + dy_m * c + dx_m * s, nominal_gap_m + dy_m * c - dx_m * s


@jit
def magnet_force(current_a: float, gap_m: float, windings: float, pole_area_m2: float, beta_rad: float,
                 permeability: float) -> float:
    """Pull of one magnet F = mu_0 n_a^2 A i^2 cos(beta) / (4 gap^2) [N], eq. (22) (eqs. 23-24 with a moving gap)."""
    return permeability * windings * windings * pole_area_m2 * current_a * current_a * math.cos(beta_rad) / (
        4.0 * gap_m * gap_m)


@jit
def amb_forces(dx_m: float, dy_m: float, i1_a: float, i2_a: float, nominal_gap_m: float, pole_area_m2: float,
               windings: float, beta_rad: float, permeability: float):
    """(F_MX, F_MY, F_M1, F_M2, gap1, gap2) acting on the shaft [N, m], eqs. (23)-(26).

    The caller must check that both gaps are positive; a closed gap means the rotor touches the magnet.
    """
    gap1, gap2 = air_gaps(dx_m, dy_m, nominal_gap_m, beta_rad)
    f1 = magnet_force(i1_a, gap1, windings, pole_area_m2, beta_rad, permeability)
    f2 = magnet_force(i2_a, gap2, windings, pole_area_m2, beta_rad, permeability)
    s = math.sin(2.0 * beta_rad)
    c = math.cos(2.0 * beta_rad)
    return -(f1 * s - f2 * s), -(f1 * c + f2 * c), f1, f2, gap1, gap2


# Communication points are t0 + k h in floating point, and an FMU's own clock adds h step after step: a point
# meant to be the switch-on time may land an ulp or two below it. Far below any step size of interest.
SWITCH_ON_TOLERANCE_S = 1e-12


def bias_current(t_s: float, i_bias_a: float, t_on_s: float, enabled: bool) -> float:
    """Coil current [A] of the bias-current controller: both coils at i_bias (Table 2: 1 A) from t_on on,
    zero before and when disabled. The law of BiasCurrent.fmu and of the monolithic reference."""
    return float(i_bias_a) if (enabled and t_s >= t_on_s - SWITCH_ON_TOLERANCE_S) else 0.0
