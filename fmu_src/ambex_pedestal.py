"""Pedestal.fmu: the bearing pedestal of eqs. (20)-(21), a 2-DOF mass on springs and dampers under gravity.

The parameter `bearing` chooses the preset (ambex_model.presets) whose pedestal (m_p, K_p, c_p) this is,
by the rule of presets.with_preset: a value the user set wins. Set the same `bearing` as on Bearing.fmu.

The counterpart of Bearing.fmu: the bearing force comes in, the pedestal's motion goes out. Replace it
by a pedestal (housing) model of your own with the same inputs and outputs. A thin FMI wrapper; the
equations live in ambex_model.split.
"""
import math

from ambex_fmukit import Fmi2Slave  # first: it says what to install if numpy is missing

import numpy as np
from ambex_model import dynamics as dyn
from ambex_model import split as sp
from ambex_model.catalog import INTERNAL_STEP, PLANT_PARAMETERS
from ambex_model.parameters import PLANT_DEFAULTS as D0, ParameterError
from ambex_model.presets import with_preset

# N/m; one line, so that a variant with another stiffness is easy to derive. Such a variant's start value
# differs from the 61901's, so the preset leaves it alone (with_preset's rule) and gives m_p, c_p only.
K_P_DEFAULT = D0["K_p"]


class Pedestal(Fmi2Slave):
    model_description = ("Bearing pedestal (Xu, Zhou, Jin): mass m_p on stiffness K_p and damping c_p in x and y, "
                         "gravity in -y, driven by the bearing force; eqs. (20)-(21), RK4. `bearing` chooses the "
                         "preset's pedestal (61901 of the paper or 6205 of the CWRU rig): set it as on Bearing.fmu; "
                         "m_p, K_p, c_p set to other values than their start values override the preset.")
    internal_state = ("yp", "acc")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameters_from(PLANT_PARAMETERS, {**D0, "K_p": K_P_DEFAULT}, ("bearing", "m_p", "K_p", "c_p", "g"))
        self.parameters_from((INTERNAL_STEP,), {"h_max": 5e-6})
        P = self.parameter
        P("x_p0", 0.0, "Initial horizontal pedestal position", "m", display_unit="um")
        P("y_p0", 0.0, "Initial vertical pedestal position", "m", display_unit="um")
        self.calculated("f_n", "Natural frequency sqrt(K_p/m_p)/(2 pi) of the pedestal alone, with the preset's "
                               "m_p, K_p", "Hz", self._natural_frequency)

        self.input("F_bx", 0.0, "Horizontal bearing force on the pedestal, eq. (20)", "N")
        self.input("F_by", 0.0, "Vertical bearing force on the pedestal, eq. (21)", "N")

        self.yp = np.zeros(sp.N_PEDESTAL)
        self.acc = np.zeros(2)
        O = self.output
        for k, (name, what, unit) in enumerate((
                ("x_p", "Horizontal pedestal displacement", "m"), ("y_p", "Vertical pedestal displacement", "m"),
                ("v_x_p", "Horizontal pedestal velocity", "m/s"), ("v_y_p", "Vertical pedestal velocity", "m/s"))):
            O(name, what, unit, getter=lambda k=k: self.yp[k])
        O("a_x_p", "Horizontal pedestal acceleration (F_bx - c_p v_x_p - K_p x_p)/m_p, eq. (20)", "m/s2",
          depends_on=("F_bx",), getter=lambda: self.acc[0])
        O("a_y_p", "Vertical pedestal acceleration (F_by - c_p v_y_p - K_p y_p)/m_p - g, eq. (21)", "m/s2",
          depends_on=("F_by",), getter=lambda: self.acc[1])

    def _pedestal(self) -> tuple[float, float, float]:
        """m_p [kg], K_p [N/m], c_p [N s/m] with the preset `bearing` applied (ParameterError if it is none)."""
        v = with_preset({"bearing": self.bearing, "m_p": self.m_p, "K_p": self.K_p, "c_p": self.c_p})
        return v["m_p"], v["K_p"], v["c_p"]

    def _natural_frequency(self) -> float:
        try:
            m_p, k_p, _ = self._pedestal()
        except ParameterError:
            return math.nan
        return math.sqrt(k_p / m_p) / (2.0 * math.pi)

    def _pack(self):
        self._mass_stiffness_damping = self._pedestal()
        self._q = sp.pack_pedestal(*self._mass_stiffness_damping, self.g)
        self._h_stable = dyn.rk4_stable_step(*self._mass_stiffness_damping)

    def initialize(self):
        if not math.isfinite(self.g):
            self.fail(f"g = {self.g!r} m/s2 is outside its allowed range: a finite number")
        self._pack()
        self.yp = np.array([self.x_p0, self.y_p0, 0.0, 0.0])
        self._accelerate()

    def _accelerate(self):
        self.acc[0], self.acc[1] = sp.pedestal_acceleration(self.yp, self._q, self.F_bx, self.F_by)

    def on_set(self, names):
        if self.initialized:
            self._accelerate()

    def on_state_restored(self):
        if self.initialized:
            self._pack()

    def step(self, t, step_size):
        n, h = dyn.substeps(step_size, self.h_max)
        if h > self._h_stable:  # RK4 would amplify the pedestal's motion: numbers, not physics
            m_p, k_p, c_p = self._mass_stiffness_damping
            self.fail(f"internal step h = {h!r} s is outside its allowed range: <= {self._h_stable:.6g} s, where RK4 "
                      f"is stable for m_p = {m_p!r} kg, K_p = {k_p!r} N/m, c_p = {c_p!r} N.s/m; "
                      f"reduce h_max (now {self.h_max!r} s)")
        if sp.advance_pedestal(self.yp, n, h, self._q, self.F_bx, self.F_by) != 0:
            self.fail(f"the state stopped being finite between t = {t!r} s and {t + step_size!r} s; "
                      f"check the inputs (F_bx = {self.F_bx!r} N, F_by = {self.F_by!r} N)")
        self._accelerate()
