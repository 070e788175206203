"""BearingPedestal.fmu: the 4-DOF bearing-pedestal plant of eqs. (1)-(21) with an inner-race dent.

A thin FMI wrapper: it declares the variables and calls ambex_model, where the equations live.
"""
import math

import numpy as np

from ambex_fmukit import Fmi2Slave
from ambex_model import dynamics as dyn
from ambex_model.defects import dent_arc, dent_depth
from ambex_model.kinematics import fault_frequencies
from ambex_model.parameters import PLANT_DEFAULTS as D0, BearingGeometry, plant_from_named

NO_AMB = np.zeros(0)


class BearingPedestal(Fmi2Slave):
    model_description = ("Ball bearing 61901 on a pedestal (Xu, Zhou, Jin): shaft and pedestal in x and y, "
                         "Hertz ball contacts with clearance, inner-race dent; eqs. (1)-(21), RK4.")
    internal_state = ("y", "out")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = self.parameter
        P("n_balls", D0["n_balls"], "Number of balls N (Table 2)", type="Integer", min=3)
        P("R", D0["R"], "Outer race radius R (Table 2)", "m", display_unit="mm", positive=True)
        P("r", D0["r"], "Inner race radius r (Table 2)", "m", display_unit="mm", positive=True)
        P("d_b", D0["d_b"], "Ball diameter d_b (Table 2)", "m", display_unit="mm", positive=True)
        P("D", D0["D"], "Pitch diameter D (Table 2)", "m", display_unit="mm", positive=True)
        P("alpha", D0["alpha"], "Contact angle alpha (Table 2); enters eq. (27) only", "rad", display_unit="deg")
        P("K_b", D0["K_b"], "Hertz contact stiffness K_b, eq. (4) (Table 2)", "N/m1.5", positive=True)
        P("r_0", D0["r_0"], "Radial clearance r_0, eq. (1) (Table 2)", "m", display_unit="um", min=0.0)
        P("m_s", D0["m_s"], "Mass of shaft and inner race m_s (Table 2)", "kg", positive=True)
        P("c_s", D0["c_s"], "Bearing damping c_s, eqs. (18)-(19) (Table 2)", "N.s/m", min=0.0)
        P("m_p", D0["m_p"], "Pedestal mass m_p (Table 2)", "kg", positive=True)
        P("K_p", D0["K_p"], "Pedestal stiffness K_p (Table 2)", "N/m", positive=True)
        P("c_p", D0["c_p"], "Pedestal damping c_p (Table 2)", "N.s/m", min=0.0)
        P("g", D0["g"], "Gravitational acceleration, acting in -y", "m/s2")
        P("dent_length", D0["dent_length"], "Length l of the inner-race dent, eqs. (9)-(10); 0 = healthy bearing", "m",
          display_unit="mm", min=0.0)
        P("dent_phase", D0["dent_phase"], "Angle of the dent's centre at t = 0, measured like the ball angles of eq. (2)",
          "rad", display_unit="deg")
        P("shaft_speed", D0["shaft_speed"], "Shaft speed omega_s", "rpm", min=0.0)
        P("F_u", D0["F_u"], "Unbalance force amplitude F_u, eqs. (18)-(19) (no value in the paper)", "N")
        P("h_max", 5e-6, "Largest internal RK4 step; a communication step is split into equal steps no longer "
          "than this", "s", display_unit="ms", positive=True)
        for name, what in (("x_s0", "Initial horizontal shaft position"), ("y_s0", "Initial vertical shaft position"),
                           ("x_p0", "Initial horizontal pedestal position"),
                           ("y_p0", "Initial vertical pedestal position")):
            P(name, 0.0, what, "m", display_unit="um")

        C = self.calculated
        C("f_r", "Shaft rotation frequency", "Hz", lambda: self.shaft_speed / 60.0)
        C("f_BPFI", "Ball pass frequency, inner race, eq. (27)", "Hz", lambda: self._frequencies().bpfi_hz)
        C("f_BPFO", "Ball pass frequency, outer race", "Hz", lambda: self._frequencies().bpfo_hz)
        C("f_BSF", "Ball spin frequency", "Hz", lambda: self._frequencies().bsf_hz)
        C("f_FTF", "Fundamental train (cage) frequency", "Hz", lambda: self._frequencies().ftf_hz)
        C("dent_depth", "Largest clearance increment d of the dent, eq. (9)", "m",
          lambda: self._dent()[0], display_unit="um")
        C("dent_arc", "Central angle phi of the dent, eq. (10)", "rad", lambda: self._dent()[1], display_unit="deg")

        self.input("F_MX", 0.0, "External horizontal force on the shaft (AMB), eq. (18)", "N")
        self.input("F_MY", 0.0, "External vertical force on the shaft (AMB), eq. (19)", "N")

        self.y = np.zeros(dyn.N_STATES)
        self.out = np.zeros(dyn.O_SIZE)
        self._substep_for = None  # the communication step the cached split below is for
        O = self.output
        for k, (name, what, unit) in enumerate((
                ("x_s", "Horizontal shaft displacement", "m"), ("y_s", "Vertical shaft displacement", "m"),
                ("x_p", "Horizontal pedestal displacement", "m"), ("y_p", "Vertical pedestal displacement", "m"),
                ("v_x_s", "Horizontal shaft velocity", "m/s"), ("v_y_s", "Vertical shaft velocity", "m/s"),
                ("v_x_p", "Horizontal pedestal velocity", "m/s"), ("v_y_p", "Vertical pedestal velocity", "m/s"))):
            O(name, what, unit, getter=lambda k=k: self.y[k])
        O("a_x_p", "Horizontal pedestal acceleration from eq. (20)", "m/s2", getter=lambda: self.out[dyn.O_AXP])
        O("a_y_p", "Vertical pedestal acceleration from eq. (21)", "m/s2", getter=lambda: self.out[dyn.O_AYP])
        O("F_bx", "Horizontal bearing contact force on the pedestal, eq. (16)", "N",
          getter=lambda: self.out[dyn.O_FBX])
        O("F_by", "Vertical bearing contact force on the pedestal, eq. (17)", "N",
          getter=lambda: self.out[dyn.O_FBY])
        O("dx_sp", "Rotor-stator displacement x_s - x_p", "m", getter=lambda: self.y[0] - self.y[2])
        O("dy_sp", "Rotor-stator displacement y_s - y_p", "m", getter=lambda: self.y[1] - self.y[3])

    def _geometry(self) -> BearingGeometry:
        return BearingGeometry(self.n_balls, self.R, self.r, self.d_b, self.D, self.alpha)

    def _frequencies(self):
        return fault_frequencies(self._geometry(), self.shaft_speed / 60.0)

    def _dent(self):
        l = self.dent_length
        if l >= self.d_b or l >= 2.0 * self.r:
            return math.nan, math.nan
        return dent_depth(0.5 * self.d_b, l), dent_arc(self.r, l)

    def _plant(self):
        return plant_from_named({name: getattr(self, name) for name in D0})

    def initialize(self):
        self._pack()
        self.y = np.array([self.x_s0, self.y_s0, self.x_p0, self.y_p0, 0.0, 0.0, 0.0, 0.0])
        self._advance(self.time, 0, 0.0)

    def on_set(self, names):
        if not self.initialized:
            # Outputs read during initialization follow the start values set so far.
            try:
                self.initialize()
            except Exception:
                pass  # reported when initialization ends

    def _pack(self):
        plant = self._plant()
        self._p, self._defects = dyn.pack_plant(plant)
        self._balls = dyn.ball_offsets(plant.geometry.n_balls)

    def on_state_restored(self):
        if self.initialized:
            self._pack()

    def _advance(self, t, n, h):
        return dyn.advance(self.y, t, n, h, self._p, self._defects, self._balls, NO_AMB,
                           self.F_MX, self.F_MY, self.out)

    def step(self, t, step_size):
        if step_size != self._substep_for:
            self._substeps = dyn.substeps(step_size, self.h_max)
            self._substep_for = step_size
        n, h = self._substeps
        if self._advance(t, n, h) != 0:  # the kernel leaves y as it was
            self.fail(f"the state stopped being finite between t = {t!r} s and {t + step_size!r} s; "
                      f"reduce h_max (now {self.h_max!r} s) or check the parameters")
