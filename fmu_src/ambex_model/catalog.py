"""What each named parameter of the model is: description, unit and physical bounds (no FMI here).

One table for every FMU that declares these parameters (BearingPedestal, Bearing, Pedestal, AmbActuator),
so that they describe them identically; the defaults are PLANT_DEFAULTS / AMB_DEFAULTS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from .kinematics import fault_frequencies
from .parameters import MAX_BALLS, N_DEFECT_SLOTS, BearingGeometry, DefectKind, ParameterError, \
    defects_from_named, named_with_preset
from .presets import PRESET_NAMES, PRESETS, require_preset


@dataclass(frozen=True)
class ParameterInfo:
    name: str
    description: str
    unit: str | None = None
    display_unit: str | None = None
    type: str = "Real"
    positive: bool = False  # > 0, a bound an inclusive minimum cannot say
    min: float | None = None
    max: float | None = None
    # Refuses a value a range cannot describe (raises ParameterError), checked before min and max.
    check: Callable[[object], None] | None = None


PLANT_PARAMETERS = (
    ParameterInfo("bearing", "Bearing preset: " + "; ".join(f"{k} = {v}" for k, v in PRESET_NAMES.items())
                  + ". The preset supplies those of " + ", ".join(PRESETS[6205]) + " that this FMU declares, "
                  "wherever they are left at their start values (the 61901's); one set to another value overrides "
                  "the preset", type="Integer",
                  min=min(PRESETS), max=max(PRESETS), check=require_preset),
    ParameterInfo("n_balls", "Number of balls N (Table 2); at most MAX_BALLS: catalogue ball bearings have fewer, "
                             "and N sets the memory and time of every internal step", type="Integer", min=3,
                  max=MAX_BALLS),
    ParameterInfo("R", "Outer race radius R (Table 2)", "m", "mm", positive=True),
    ParameterInfo("r", "Inner race radius r (Table 2)", "m", "mm", positive=True),
    ParameterInfo("d_b", "Ball diameter d_b (Table 2)", "m", "mm", positive=True),
    ParameterInfo("D", "Pitch diameter D (Table 2)", "m", "mm", positive=True),
    ParameterInfo("alpha", "Contact angle alpha (Table 2); enters eq. (27) only", "rad", "deg"),
    ParameterInfo("K_b", "Hertz contact stiffness K_b, eq. (4) (Table 2)", "N/m1.5", positive=True),
    ParameterInfo("r_0", "Radial clearance r_0, eq. (1) (Table 2)", "m", "um", min=0.0),
    ParameterInfo("m_s", "Mass of shaft and inner race m_s (Table 2)", "kg", positive=True),
    ParameterInfo("c_s", "Bearing damping c_s, eqs. (18)-(19) (Table 2)", "N.s/m", min=0.0),
    ParameterInfo("m_p", "Pedestal mass m_p (Table 2)", "kg", positive=True),
    ParameterInfo("K_p", "Pedestal stiffness K_p (Table 2)", "N/m", positive=True),
    ParameterInfo("c_p", "Pedestal damping c_p (Table 2)", "N.s/m", min=0.0),
    ParameterInfo("g", "Gravitational acceleration, acting in -y", "m/s2"),
    ParameterInfo("dent_length", "Length l of the inner-race dent, eqs. (9)-(10); 0 = healthy bearing", "m", "mm",
                  min=0.0),
    ParameterInfo("dent_phase", "Angle of the dent's centre at t = 0, measured like the ball angles of eq. (2)",
                  "rad", "deg"),
    *(info for k in range(1, N_DEFECT_SLOTS + 1) for info in (
        ParameterInfo(f"defect{k}_kind", f"Kind of defect slot {k}: 0 = inner race (turns with the shaft), "
                      "1 = outer race (fixed in the pedestal, passed at BPFO), 2 = ball (on ball 1 of eq. (2), "
                      "meets both races at 2 x BSF, carried round at FTF)", type="Integer", min=0, max=2),
        ParameterInfo(f"defect{k}_length", f"Length l of defect slot {k}, depth by eq. (9), arc by eq. (10) on "
                      "the radius of the surface it is on (r, R or d_b/2); 0 = slot unused", "m", "mm", min=0.0),
        ParameterInfo(f"defect{k}_angle", f"Angle of defect slot {k} [measured like the ball angles of eq. (2), "
                      "x horizontal, y up]: outer race: the dent's centre, -pi/2 = 6 o'clock (bottom, centre of "
                      "the load zone), pi/2 = 12 o'clock; inner race: its centre at t = 0; ball: the dent's spin "
                      "angle on the ball at t = 0, 0 = facing the outer race", "rad", "deg"))),
    ParameterInfo("shaft_speed", "Shaft speed omega_s", "rpm", min=0.0),
    ParameterInfo("F_u", "Unbalance force amplitude F_u, eqs. (18)-(19) (no value in the paper)", "N"),
)

AMB_PARAMETERS = (
    ParameterInfo("s", "Nominal air gap s (Table 1)", "m", "mm", positive=True),
    ParameterInfo("A", "Pole face area A (Table 1)", "m2", positive=True),
    ParameterInfo("n_a", "Windings of a coil n_a (Table 1)", type="Integer", min=1),
    ParameterInfo("beta", "Half angle between two poles beta (Table 1)", "rad", "deg"),
    ParameterInfo("mu_0", "Vacuum permeability mu_0", "H/m", positive=True),
)

INTERNAL_STEP = ParameterInfo("h_max", "Largest internal RK4 step; a communication step is split into equal steps "
                                       "no longer than this, at most 1e6 of them (one doStep, which an importer "
                                       "cannot interrupt, then stays near 1 s)", "s", "ms", positive=True)

# Quantities that follow from the bearing's parameters: (name, description, unit, display unit).
BEARING_CHARACTERISTICS = (
    ("f_r", "Shaft rotation frequency", "Hz", None),
    ("f_BPFI", "Ball pass frequency, inner race, eq. (27)", "Hz", None),
    ("f_BPFO", "Ball pass frequency, outer race", "Hz", None),
    ("f_BSF", "Ball spin frequency", "Hz", None),
    ("f_FTF", "Fundamental train (cage) frequency", "Hz", None),
    ("f_2BSF", "Ball defect impact rate 2 x BSF (both races once per ball revolution)", "Hz", None),
    ("dent_depth", "Largest clearance increment d of the dent, eq. (9)", "m", "um"),
    ("dent_arc", "Central angle phi of the dent, eq. (10)", "rad", "deg"),
)


# What the combined plant (BearingPedestal.fmu, and the monolithic reference's columns) outputs:
# (name, description, unit, display unit), states first in the order of dynamics.N_STATES.
PLANT_OUTPUTS = (
    ("x_s", "Horizontal shaft displacement", "m", None), ("y_s", "Vertical shaft displacement", "m", None),
    ("x_p", "Horizontal pedestal displacement", "m", None), ("y_p", "Vertical pedestal displacement", "m", None),
    ("v_x_s", "Horizontal shaft velocity", "m/s", None), ("v_y_s", "Vertical shaft velocity", "m/s", None),
    ("v_x_p", "Horizontal pedestal velocity", "m/s", None), ("v_y_p", "Vertical pedestal velocity", "m/s", None),
    ("a_x_p", "Horizontal pedestal acceleration from eq. (20)", "m/s2", None),
    ("a_y_p", "Vertical pedestal acceleration from eq. (21)", "m/s2", None),
    ("F_bx", "Horizontal bearing contact force on the pedestal, eq. (16)", "N", None),
    ("F_by", "Vertical bearing contact force on the pedestal, eq. (17)", "N", None),
    ("dx_sp", "Rotor-stator displacement x_s - x_p", "m", None),
    ("dy_sp", "Rotor-stator displacement y_s - y_p", "m", None),
    # What an AMB controller's sensors see: the rotor relative to the stator, which sits on the pedestal.
    ("v_dx_sp", "Rotor-stator velocity v_x_s - v_x_p", "m/s", None),
    ("v_dy_sp", "Rotor-stator velocity v_y_s - v_y_p", "m/s", None),
)

# What the AMB (AmbActuator.fmu, and the reference's AMB columns) outputs.
AMB_OUTPUTS = (
    ("F_MX", "Horizontal magnetic force on the shaft, eq. (25)", "N", None),
    ("F_MY", "Vertical magnetic force on the shaft, eq. (26)", "N", None),
    ("F_M1", "Pull of magnet 1, eq. (23)", "N", None),
    ("F_M2", "Pull of magnet 2, eq. (24)", "N", None),
    ("gap1", "Air gap of magnet 1, eq. (23)", "m", "mm"),
    ("gap2", "Air gap of magnet 2, eq. (24)", "m", "mm"),
)


def bearing_characteristics(v: dict) -> dict[str, float]:
    """The BEARING_CHARACTERISTICS for FMU-named values `v` (preset applied); NaN where the values admit none."""
    nan = {name: math.nan for name, *_ in BEARING_CHARACTERISTICS}
    try:
        v = named_with_preset(v)
        geometry = BearingGeometry(int(v["n_balls"]), v["R"], v["r"], v["d_b"], v["D"], v["alpha"])
        f = fault_frequencies(geometry, v["shaft_speed"] / 60.0)
    except (ParameterError, ValueError, ZeroDivisionError):
        return nan
    out = {**nan, "f_r": f.shaft_hz, "f_BPFI": f.bpfi_hz, "f_BPFO": f.bpfo_hz, "f_BSF": f.bsf_hz, "f_FTF": f.ftf_hz,
           "f_2BSF": f.ball_pass_hz}
    try:
        dents = [d for d in defects_from_named({**v, **{f"defect{k}_length": 0.0 for k in range(1, N_DEFECT_SLOTS + 1)}},
                                                   geometry)
                 if d.kind == DefectKind.INNER_RACE]
    except (ParameterError, ValueError):
        return out
    out["dent_depth"], out["dent_arc"] = (dents[0].depth_m, dents[0].arc_rad) if dents else (0.0, 0.0)
    return out
