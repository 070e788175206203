"""Bearing.fmu: the shaft (eqs. 18-19) in the ball bearing 61901 (or a preset) with localized defects (eqs. 1-17).

The plant of BearingPedestal.fmu cut at the bearing: this FMU takes the pedestal's motion as inputs and
returns the contact force on the pedestal, so that a pedestal model of the user's own (Pedestal.fmu or,
say, an FE model of the housing) can be coupled to it. A thin FMI wrapper; the equations live in
ambex_model.split and ambex_model.dynamics.

Over a communication step from t0 the pedestal position is taken as x_p(t0) + v_p(t0) (t - t0) when
`pedestal_linear` is true (default: the velocity inputs make a first-order hold of the displacement
inputs), else held at x_p(t0). The contact force outputs follow the displacement inputs at once (direct
feedthrough, declared in the ModelStructure).
"""
from ambex_fmukit import Fmi2Slave  # first: it says what to install if numpy is missing

import numpy as np
from ambex_model import dynamics as dyn
from ambex_model import split as sp
from ambex_model.catalog import BEARING_CHARACTERISTICS, INTERNAL_STEP, PLANT_PARAMETERS, bearing_characteristics
from ambex_model.parameters import DEFECT_SLOT_NAMES, PLANT_DEFAULTS as D0, plant_from_named

# The plant parameters this FMU owns; the pedestal's (m_p, K_p, c_p) belong to the Pedestal FMU.
OWN = ("bearing", "n_balls", "R", "r", "d_b", "D", "alpha", "K_b", "r_0", "m_s", "c_s", "g", "dent_length",
       "dent_phase", *DEFECT_SLOT_NAMES, "shaft_speed", "F_u")


class Bearing(Fmi2Slave):
    model_description = ("Shaft in the ball bearing 61901 (Xu, Zhou, Jin; or the preset chosen by `bearing`) with "
                         "Hertz ball contacts, clearance and localized defects (the inner-race dent and up to three "
                         "more of any kind in the slots defect1..3), against a given pedestal motion; eqs. (1)-(19), "
                         "RK4. Couple it to Pedestal.fmu (give it the same `bearing`) or a pedestal model of your "
                         "own (the preset's m_p, K_p, c_p are the pedestal's: set them there).")
    internal_state = ("ys", "out")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameters_from(PLANT_PARAMETERS, D0, OWN)
        self.parameters_from((INTERNAL_STEP,), {"h_max": 5e-6})
        P = self.parameter
        P("pedestal_linear", True, "Whether the pedestal moves on with its velocity input over a communication step "
          "(first-order hold of x_p, y_p); false holds the displacement inputs constant", type="Boolean")
        P("x_s0", 0.0, "Initial horizontal shaft position", "m", display_unit="um")
        P("y_s0", 0.0, "Initial vertical shaft position", "m", display_unit="um")

        for name, what, unit, display in BEARING_CHARACTERISTICS:
            self.calculated(name, what, unit, lambda name=name: self._characteristics()[name], display_unit=display)

        I = self.input
        I("x_p", 0.0, "Horizontal pedestal (outer race) displacement", "m", display_unit="um")
        I("y_p", 0.0, "Vertical pedestal (outer race) displacement", "m", display_unit="um")
        I("v_x_p", 0.0, "Horizontal pedestal velocity", "m/s")
        I("v_y_p", 0.0, "Vertical pedestal velocity", "m/s")
        I("F_MX", 0.0, "External horizontal force on the shaft (AMB), eq. (18)", "N")
        I("F_MY", 0.0, "External vertical force on the shaft (AMB), eq. (19)", "N")

        self.ys = np.zeros(sp.N_SHAFT)
        self.out = np.zeros(sp.SO_SIZE)  # F_bx, F_by and the pedestal position they were computed with
        self._motion = np.zeros(4)
        O = self.output
        O("F_bx", "Horizontal bearing contact force on the pedestal, eq. (16)", "N", depends_on=("x_p", "y_p"),
          getter=lambda: self.out[sp.SO_FBX])
        O("F_by", "Vertical bearing contact force on the pedestal, eq. (17)", "N", depends_on=("x_p", "y_p"),
          getter=lambda: self.out[sp.SO_FBY])
        for k, (name, what, unit) in enumerate((
                ("x_s", "Horizontal shaft displacement", "m"), ("y_s", "Vertical shaft displacement", "m"),
                ("v_x_s", "Horizontal shaft velocity", "m/s"), ("v_y_s", "Vertical shaft velocity", "m/s"))):
            O(name, what, unit, getter=lambda k=k: self.ys[k])
        O("dx_sp", "Rotor-stator displacement x_s - x_p", "m", depends_on=("x_p",),
          getter=lambda: self.ys[0] - self.out[sp.SO_XP])
        O("dy_sp", "Rotor-stator displacement y_s - y_p", "m", depends_on=("y_p",),
          getter=lambda: self.ys[1] - self.out[sp.SO_YP])
        # What an AMB controller's sensors see: the rotor relative to the stator, which sits on the pedestal.
        O("v_dx_sp", "Rotor-stator velocity v_x_s - v_x_p", "m/s", depends_on=("v_x_p",),
          getter=lambda: self.ys[2] - self.v_x_p)
        O("v_dy_sp", "Rotor-stator velocity v_y_s - v_y_p", "m/s", depends_on=("v_y_p",),
          getter=lambda: self.ys[3] - self.v_y_p)

    def _characteristics(self) -> dict:
        return bearing_characteristics({**D0, **{name: getattr(self, name) for name in OWN}})

    def _pack(self):
        plant = plant_from_named({name: getattr(self, name) for name in OWN})
        self._p, self._defects = dyn.pack_plant(plant)
        self._balls = dyn.ball_offsets(plant.geometry.n_balls)
        self._shaft = plant.shaft_mass_kg, plant.bearing_damping  # preset applied
        self._h_stable = dyn.rk4_stable_step(self._shaft[0], 0.0, self._shaft[1])

    def initialize(self):
        self._pack()
        self.ys = np.array([self.x_s0, self.y_s0, 0.0, 0.0])
        self._contact()

    def _contact(self):
        """Outputs at the current time from the state and the displacement inputs (direct feedthrough)."""
        fbx, fby = sp.shaft_contact(self.time, self.ys, self.x_p, self.y_p, self._p, self._defects, self._balls)
        if not (abs(fbx) + abs(fby)) < 1e300:
            self.fail(f"F_bx, F_by = {fbx!r}, {fby!r} N are not finite for the pedestal at x_p = {self.x_p!r} m, "
                      f"y_p = {self.y_p!r} m (shaft at {self.ys[0]!r}, {self.ys[1]!r} m): check the inputs")
        self.out[:] = (fbx, fby, self.x_p, self.y_p)

    def on_set(self, names):
        if self.initialized and ("x_p" in names or "y_p" in names):
            self._contact()

    def on_state_restored(self):
        if self.initialized:
            self._pack()

    def step(self, t, step_size):
        n, h = dyn.substeps(step_size, self.h_max)
        if h > self._h_stable:
            m_s, c_s = self._shaft
            self.fail(f"internal step h = {h!r} s is outside its allowed range: <= {self._h_stable:.6g} s, where RK4 "
                      f"is stable for the shaft's damping (m_s = {m_s!r} kg, c_s = {c_s!r} N.s/m); "
                      f"reduce h_max (now {self.h_max!r} s)")
        m = self._motion
        m[0], m[1], m[2], m[3] = self.x_p, self.y_p, self.v_x_p, self.v_y_p
        status = sp.advance_shaft(self.ys, t, n, h, self._p, self._defects, self._balls, m,
                                  1.0 if self.pedestal_linear else 0.0, self.F_MX, self.F_MY, self.out)
        if status == 0 and not abs(self.out[0]) + abs(self.out[1]) < 1e300:  # finite state, overflowing force
            self.fail(f"F_bx, F_by = {self.out[0]!r}, {self.out[1]!r} N are not finite at t = {t + step_size!r} s "
                      f"for the pedestal at x_p = {self.x_p!r} m, y_p = {self.y_p!r} m: check the inputs")
        if status != 0:  # the kernel leaves the state as it was
            self.fail(f"the state stopped being finite between t = {t!r} s and {t + step_size!r} s; "
                      f"reduce h_max (now {self.h_max!r} s) or the communication step, or check the inputs "
                      f"(x_p = {self.x_p!r} m, y_p = {self.y_p!r} m)")
