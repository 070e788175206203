"""Parameter sets of the model, with the paper's values (Tables 1 and 2) as defaults, and their checks.

Every check raises :class:`ParameterError` naming the parameter, its value and the allowed range, so
that an FMU can hand the message to the importer unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

MU_0 = 4e-7 * math.pi  # vacuum permeability [H/m]
STANDARD_GRAVITY = 9.81  # [m/s2]


class ParameterError(ValueError):
    """A parameter or input outside its physical range."""

    def __init__(self, name: str, value, allowed: str, why: str = ""):
        self.name = name
        self.value = value
        self.allowed = allowed
        text = f"{name} = {value!r} is outside its allowed range: {allowed}"
        if why:
            text += f" ({why})"
        super().__init__(text)


def require(ok: bool, name: str, value, allowed: str, why: str = "") -> None:
    if not ok:
        raise ParameterError(name, value, allowed, why)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def require_finite(name: str, value) -> None:
    require(_finite(value), name, value, "a finite number")


def require_positive(name: str, value, unit: str = "") -> None:
    require(_finite(value) and value > 0, name, value, f"> 0 {unit}".strip())


def require_non_negative(name: str, value, unit: str = "") -> None:
    require(_finite(value) and value >= 0, name, value, f">= 0 {unit}".strip())


# The paper's values (Tables 1 and 2) under the names the FMUs use for them; the single source of the
# defaults of the dataclasses below, of the FMUs' start values and of the monolithic reference.
PLANT_DEFAULTS: dict[str, float | int] = {
    "n_balls": 10, "R": 10.59e-3, "r": 7.41e-3, "d_b": 3.18e-3, "D": 18e-3, "alpha": 0.0,
    "K_b": 2.14e9, "r_0": 3e-6, "m_s": 1.2, "c_s": 200.0, "m_p": 2.0, "K_p": 1.5e7, "c_p": 3000.0,
    "g": STANDARD_GRAVITY, "dent_length": 0.2e-3, "dent_phase": 0.0, "shaft_speed": 1800.0, "F_u": 0.0,
    "bearing": 61901,
}
# Further defects besides the inner-race dent (dent_length, dent_phase): a fixed number of slots, each a
# kind (DefectKind), a length l [m] (0 = slot unused) and an angle [rad]; see `defects_from_named`.
N_DEFECT_SLOTS = 3
DEFECT_SLOT_NAMES = tuple(f"defect{k}_{what}" for k in range(1, N_DEFECT_SLOTS + 1)
                          for what in ("kind", "length", "angle"))
for _k in range(1, N_DEFECT_SLOTS + 1):
    PLANT_DEFAULTS.update({f"defect{_k}_kind": 1, f"defect{_k}_length": 0.0, f"defect{_k}_angle": -0.5 * math.pi})
AMB_DEFAULTS: dict[str, float | int] = {
    "s": 0.28e-3, "A": 2.0e-4, "n_a": 240, "beta": math.radians(22.5), "mu_0": MU_0,
}
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm

# Catalogue radial ball bearings have well under 100 balls. N sizes the per-ball arrays and the work of
# every internal RK4 step (about 1.1 us per step at N = 10, 11 us at N = 200, measured), so this bound
# keeps one step's memory and time bounded; 2**31 - 1 balls would ask for 16 GiB.
MAX_BALLS = 200


class DefectKind(IntEnum):
    """Where a localized defect sits; the value is what the compiled kernel sees."""

    INNER_RACE = 0  # turns with the shaft (eq. 11)
    OUTER_RACE = 1  # fixed in the pedestal
    BALL = 2  # on one ball, spinning with it and carried round by the cage


@dataclass(frozen=True)
class Defect:
    """A localized dent: a half-sine clearance bump of depth `depth_m` over the arc `arc_rad` (eqs. 9-13).

    For a race defect `phase_rad` is the angle of the dent's centre at t = 0, measured like the ball angles
    of eq. (2) (x horizontal, y up: -pi/2 is 6 o'clock, the bottom of the outer race). For a ball defect on
    ball 1 of eq. (2), `arc_rad` is measured on the ball and `phase_rad` is the dent's angle on the ball at
    t = 0 from the outward radial direction (0: the dent faces the outer race).
    """

    kind: DefectKind
    depth_m: float
    arc_rad: float
    phase_rad: float = 0.0


@dataclass(frozen=True)
class BearingGeometry:
    """Geometry of a deep-groove ball bearing; defaults: the paper's 61901 (Table 2)."""

    n_balls: int = PLANT_DEFAULTS["n_balls"]
    outer_race_radius_m: float = PLANT_DEFAULTS["R"]
    inner_race_radius_m: float = PLANT_DEFAULTS["r"]
    ball_diameter_m: float = PLANT_DEFAULTS["d_b"]
    pitch_diameter_m: float = PLANT_DEFAULTS["D"]
    contact_angle_rad: float = PLANT_DEFAULTS["alpha"]

    def check(self) -> None:
        require(isinstance(self.n_balls, int) and self.n_balls >= 3, "n_balls", self.n_balls,
                "an integer >= 3", "fewer balls cannot carry a radial load in every direction")
        require(self.n_balls <= MAX_BALLS, "n_balls", self.n_balls, f"<= {MAX_BALLS}",
                "no catalogue ball bearing has more; the bound keeps one step's memory and time bounded")
        require_positive("R", self.outer_race_radius_m, "m")
        require_positive("r", self.inner_race_radius_m, "m")
        require(self.outer_race_radius_m > self.inner_race_radius_m, "R", self.outer_race_radius_m,
                f"> r = {self.inner_race_radius_m!r} m", "the outer race must enclose the inner race")
        require_positive("d_b", self.ball_diameter_m, "m")
        require_positive("D", self.pitch_diameter_m, "m")
        require(self.ball_diameter_m < self.pitch_diameter_m, "d_b", self.ball_diameter_m,
                f"< D = {self.pitch_diameter_m!r} m")
        require(_finite(self.contact_angle_rad) and 0 <= self.contact_angle_rad < math.pi / 2,
                "alpha", self.contact_angle_rad, "0 <= alpha < pi/2 rad (the value is in radians)")


@dataclass(frozen=True)
class PlantParameters:
    """The 4-DOF bearing-pedestal plant (eqs. 1-21); defaults from Table 2.

    The unbalance force F_u has no value in the paper and defaults to 0.
    """

    geometry: BearingGeometry = field(default_factory=BearingGeometry)
    contact_stiffness: float = PLANT_DEFAULTS["K_b"]  # [N/m^1.5]
    radial_clearance_m: float = PLANT_DEFAULTS["r_0"]
    shaft_mass_kg: float = PLANT_DEFAULTS["m_s"]
    bearing_damping: float = PLANT_DEFAULTS["c_s"]  # [N s/m]
    pedestal_mass_kg: float = PLANT_DEFAULTS["m_p"]
    pedestal_stiffness: float = PLANT_DEFAULTS["K_p"]  # [N/m]
    pedestal_damping: float = PLANT_DEFAULTS["c_p"]  # [N s/m]
    gravity: float = PLANT_DEFAULTS["g"]  # [m/s2]
    shaft_speed_rad_s: float = PLANT_DEFAULTS["shaft_speed"] * RPM
    unbalance_force_n: float = PLANT_DEFAULTS["F_u"]
    defects: tuple[Defect, ...] = ()

    def check(self) -> None:
        self.geometry.check()
        require_positive("K_b", self.contact_stiffness, "N/m^1.5")
        require(_finite(self.radial_clearance_m) and 0 <= self.radial_clearance_m < self.geometry.ball_diameter_m,
                "r_0", self.radial_clearance_m, f"0 <= r_0 < d_b = {self.geometry.ball_diameter_m!r} m")
        require_positive("m_s", self.shaft_mass_kg, "kg")
        require_non_negative("c_s", self.bearing_damping, "N s/m")
        require_positive("m_p", self.pedestal_mass_kg, "kg")
        require_positive("K_p", self.pedestal_stiffness, "N/m")
        require_non_negative("c_p", self.pedestal_damping, "N s/m")
        require_finite("g", self.gravity)
        require_non_negative("shaft speed", self.shaft_speed_rad_s, "rad/s")
        require_finite("F_u", self.unbalance_force_n)
        for k, d in enumerate(self.defects):
            require(isinstance(d.kind, DefectKind), f"defect[{k}].kind", d.kind, "a DefectKind")
            require_non_negative(f"defect[{k}].depth", d.depth_m, "m")
            widest = math.pi if d.kind == DefectKind.BALL else 2 * math.pi / self.geometry.n_balls
            require(_finite(d.arc_rad) and 0 <= d.arc_rad < widest, f"defect[{k}].arc", d.arc_rad,
                    f"0 <= arc < {widest:.6g} rad", "a dent wider than the ball spacing (on a race) or than half "
                    "the ball is not a localized defect")
            require_finite(f"defect[{k}].phase", d.phase_rad)


@dataclass(frozen=True)
class AmbParameters:
    """The two bottom horseshoe magnets of the AMB (eqs. 22-26); defaults from Table 1."""

    nominal_gap_m: float = AMB_DEFAULTS["s"]
    pole_area_m2: float = AMB_DEFAULTS["A"]
    windings: int = AMB_DEFAULTS["n_a"]
    half_pole_angle_rad: float = AMB_DEFAULTS["beta"]
    permeability: float = AMB_DEFAULTS["mu_0"]  # [H/m]

    def check(self) -> None:
        require_positive("s", self.nominal_gap_m, "m")
        require_positive("A", self.pole_area_m2, "m2")
        require(isinstance(self.windings, int) and self.windings >= 1, "n_a", self.windings, "an integer >= 1")
        require(_finite(self.half_pole_angle_rad) and 0 < self.half_pole_angle_rad < math.pi / 4, "beta",
                self.half_pole_angle_rad, "0 < beta < pi/4 rad (the value is in radians; 22.5 deg = 0.392699 rad)")
        require_positive("mu_0", self.permeability, "H/m")


def _defect(kind: DefectKind, length_m: float, angle_rad: float, geometry: BearingGeometry, name: str) -> Defect:
    """A dent of length l: depth d by eq. (9) and arc phi by eq. (10) on the surface it sits on.

    Eq. (9) is the ball sagging into the dent, d = r_b - sqrt(r_b^2 - (l/2)^2); the paper neglects the
    race's own curvature over the dent next to the ball's, and so does every kind here, a ball dent
    included (the race then bridges the dent's chord). Eq. (10), phi = 2 asin(l / 2 rho), is taken with
    the radius rho of the surface the dent is on: r (inner race), R (outer race) or r_b (ball).
    """
    from .defects import dent_arc, dent_depth

    r_b = 0.5 * geometry.ball_diameter_m
    radius = {DefectKind.INNER_RACE: geometry.inner_race_radius_m, DefectKind.OUTER_RACE: geometry.outer_race_radius_m,
              DefectKind.BALL: r_b}[kind]
    require(_finite(length_m) and 0 <= length_m < geometry.ball_diameter_m, f"{name}_length" if name else "dent_length",
            length_m, f"0 <= {name + '_length' if name else 'dent_length'} < d_b = {geometry.ball_diameter_m!r} m",
            "a dent longer than the ball diameter has no bottom the ball can reach, eq. (9)")
    require(length_m < 2 * radius, f"{name}_length" if name else "dent_length", length_m,
            f"< 2 x {radius!r} m", "eq. (10)")
    require_finite(f"{name}_angle" if name else "dent_phase", angle_rad)
    return Defect(kind, dent_depth(r_b, length_m), dent_arc(radius, length_m), angle_rad)


def defects_from_named(v: dict, geometry: BearingGeometry) -> tuple[Defect, ...]:
    """The defects the named values describe: the inner-race dent (dent_length, dent_phase), then every
    defect slot k with defect<k>_length > 0 (kind defect<k>_kind, angle defect<k>_angle)."""
    defects = []
    length = v["dent_length"]
    dent = _defect(DefectKind.INNER_RACE, length, v["dent_phase"], geometry, "")
    if length > 0:
        defects.append(dent)
    for k in range(1, N_DEFECT_SLOTS + 1):
        name = f"defect{k}"
        kind = v[f"{name}_kind"]
        require(kind in tuple(int(x) for x in DefectKind), f"{name}_kind", kind,
                "0 (inner race), 1 (outer race) or 2 (ball)")
        d = _defect(DefectKind(int(kind)), v[f"{name}_length"], v[f"{name}_angle"], geometry, name)
        if v[f"{name}_length"] > 0:
            defects.append(d)
    return tuple(defects)


def named_with_preset(values: dict) -> dict:
    """The FMU-named values with the bearing preset applied (see presets.with_preset), missing ones defaulted."""
    from .presets import with_preset

    return with_preset({**PLANT_DEFAULTS, **values})


def plant_from_named(values: dict) -> PlantParameters:
    """PlantParameters from the FMU's parameter names (missing ones take PLANT_DEFAULTS), checked.

    The `bearing` preset supplies the values of the parameters it defines that are left at their start
    values. A positive `dent_length` l becomes one inner-race dent of depth d (eq. 9) and arc phi (eq. 10)
    centred at `dent_phase` at t = 0; each used defect slot adds one more defect (`defects_from_named`).
    """
    v = named_with_preset(values)
    geometry = BearingGeometry(int(v["n_balls"]), v["R"], v["r"], v["d_b"], v["D"], v["alpha"])
    geometry.check()
    defects = defects_from_named(v, geometry)
    require(_finite(v["shaft_speed"]) and v["shaft_speed"] >= 0, "shaft_speed", v["shaft_speed"], ">= 0 rpm")
    plant = PlantParameters(geometry, v["K_b"], v["r_0"], v["m_s"], v["c_s"], v["m_p"], v["K_p"], v["c_p"], v["g"],
                            v["shaft_speed"] * RPM, v["F_u"], defects)
    plant.check()
    return plant


def amb_from_named(values: dict) -> AmbParameters:
    """AmbParameters from the FMU's parameter names (missing ones take AMB_DEFAULTS), checked."""
    v = {**AMB_DEFAULTS, **values}
    amb = AmbParameters(v["s"], v["A"], int(v["n_a"]), v["beta"], v["mu_0"])
    amb.check()
    return amb
