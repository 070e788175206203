"""Units the ambex FMUs declare, as FMI 2.0 UnitDefinitions: SI base-unit exponents, factor, display units."""
from __future__ import annotations

import math

# name -> (base-unit exponents, factor, {display unit: factor}); display value = factor * value.
UNITS: dict[str, tuple[dict[str, int], float, dict[str, float]]] = {
    "m": ({"m": 1}, 1.0, {"mm": 1e3, "um": 1e6}),
    "m/s": ({"m": 1, "s": -1}, 1.0, {"mm/s": 1e3}),
    "m/s2": ({"m": 1, "s": -2}, 1.0, {"g_n": 1.0 / 9.80665}),
    "m2": ({"m": 2}, 1.0, {"mm2": 1e6}),
    "s": ({"s": 1}, 1.0, {"ms": 1e3}),
    "kg": ({"kg": 1}, 1.0, {}),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0, {}),
    "N/m": ({"kg": 1, "s": -2}, 1.0, {}),
    "N.s/m": ({"kg": 1, "s": -1}, 1.0, {}),
    # Hertz stiffness: kg m^-1/2 s^-2 has a half-integer exponent, which FMI 2.0 base units cannot express.
    "N/m1.5": ({}, 1.0, {}),
    "A": ({"A": 1}, 1.0, {"mA": 1e3}),
    # Scaled units for FMUs of other makers' habits (a controller in mA and mm); ambex's own FMUs use SI.
    "mA": ({"A": 1}, 1e-3, {}),
    "mm": ({"m": 1}, 1e-3, {}),
    # Controller gains: coil current per position error, per velocity, per integrated error.
    "A/m": ({"A": 1, "m": -1}, 1.0, {"A/um": 1e-6}),
    "A.s/m": ({"A": 1, "s": 1, "m": -1}, 1.0, {}),
    "A/(m.s)": ({"A": 1, "m": -1, "s": -1}, 1.0, {}),
    "H/m": ({"kg": 1, "m": 1, "s": -2, "A": -2}, 1.0, {}),
    "rad": ({"rad": 1}, 1.0, {"deg": 180.0 / math.pi}),
    "rad/s": ({"rad": 1, "s": -1}, 1.0, {"rpm": 60.0 / (2.0 * math.pi)}),
    # rpm as its own unit so that a shaft speed parameter reads 1800 where the paper says 1800 rpm.
    "rpm": ({"rad": 1, "s": -1}, 2.0 * math.pi / 60.0, {}),
    "Hz": ({"s": -1}, 1.0, {}),
    "1": ({}, 1.0, {}),
}
