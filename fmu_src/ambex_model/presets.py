"""Bearing presets: named sets of the plant's parameters, selected by the FMU parameter `bearing`.

61901 is the paper's bearing (Table 2) and the default. 6205 is the SKF 6205-2RS JEM at the drive end of
the Case Western Reserve University bearing test rig: its geometry is the CWRU data center's (9 balls,
ball diameter 0.3126 in, pitch diameter 1.537 in, contact angle 0) and its contact stiffness K_b follows
from that geometry by Hertz's point-contact theory (contact.ball_contact_stiffness). The rest of the 6205
preset is not published for the rig and is ASSUMED, chosen to be plausible for a 2 hp motor's drive end:
groove conformity 0.52 (inner and outer), steel E = 208 GPa and nu = 0.3 (AISI 52100), radial clearance
r_0 = 5 um (ISO 5753 normal group of a 25 mm bore: 5-20 um), shaft mass m_s = 5 kg (the part of the rotor
the drive-end bearing carries), bearing damping c_s = 400 N s/m, housing (pedestal) mass m_p = 10 kg on
K_p = 1e8 N/m (natural frequency 503 Hz) with c_p = 1.6e4 N s/m (damping ratio 0.25, as the paper's
pedestal has).
"""
from __future__ import annotations

from .contact import ball_contact_stiffness
from .kinematics import BEARING_GEOMETRIES
from .parameters import PLANT_DEFAULTS, ParameterError
STEEL_YOUNGS_MODULUS = 208e9  # Pa
STEEL_POISSON_RATIO = 0.3
GROOVE_CONFORMITY = 0.52

_61901_NAMES = ("n_balls", "R", "r", "d_b", "D", "alpha", "K_b", "r_0", "m_s", "c_s", "m_p", "K_p", "c_p")


def _6205() -> dict[str, float | int]:
    g = BEARING_GEOMETRIES[6205]
    d_b, pitch, outer, inner = g.ball_diameter_m, g.pitch_diameter_m, g.outer_race_radius_m, g.inner_race_radius_m
    k_b = ball_contact_stiffness(d_b, inner, outer, GROOVE_CONFORMITY, GROOVE_CONFORMITY, STEEL_YOUNGS_MODULUS,
                                 STEEL_POISSON_RATIO)
    return {"n_balls": 9, "R": outer, "r": inner, "d_b": d_b, "D": pitch, "alpha": 0.0, "K_b": k_b, "r_0": 5e-6,
            "m_s": 5.0, "c_s": 400.0, "m_p": 10.0, "K_p": 1e8, "c_p": 1.6e4}


#: Preset number (the bearing's designation) -> the parameter values it supplies.
PRESETS: dict[int, dict[str, float | int]] = {
    61901: {name: PLANT_DEFAULTS[name] for name in _61901_NAMES},
    6205: _6205(),
}
PRESET_NAMES = {61901: "61901 (the paper, Table 2)", 6205: "SKF 6205-2RS JEM (CWRU drive end)"}


def require_preset(number) -> None:
    """ParameterError (naming `bearing` and the presets) unless `number` is a preset's."""
    if number not in PRESETS:
        raise ParameterError("bearing", number, " or ".join(str(k) for k in PRESETS),
                             "the presets: " + "; ".join(f"{k} = {v}" for k, v in PRESET_NAMES.items()))


def with_preset(values: dict) -> dict:
    """`values` (every plant parameter by its FMU name) with the preset `values["bearing"]` applied.

    A preset supplies each of its parameters that is left at its start value (PLANT_DEFAULTS, the
    61901's); one set to anything else keeps that value, so a user can start from a preset and change a
    part of it. (Setting a parameter to exactly the 61901's value under another preset therefore does not
    take effect: choose a value that differs in the last digit.)
    """
    number = values.get("bearing", 61901)
    require_preset(number)
    out = dict(values)
    for name, value in PRESETS[number].items():
        if out.get(name, PLANT_DEFAULTS[name]) == PLANT_DEFAULTS[name]:
            out[name] = value
    return out
