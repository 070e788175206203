"""BearingPedestal.fmu: the 4-DOF bearing-pedestal plant of eqs. (1)-(21) with localized defects.

A thin FMI wrapper: it declares the variables and calls ambex_model, where the equations live.
"""
from ambex_fmukit import Fmi2Slave  # first: it says what to install if numpy is missing

import numpy as np
from ambex_model import dynamics as dyn
from ambex_model.catalog import (BEARING_CHARACTERISTICS, INTERNAL_STEP, PLANT_OUTPUTS, PLANT_PARAMETERS,
                                 bearing_characteristics)
from ambex_model.parameters import PLANT_DEFAULTS as D0, plant_from_named

NO_AMB = np.zeros(0)


class BearingPedestal(Fmi2Slave):
    model_description = ("Ball bearing (61901 of the paper, or the preset chosen by `bearing`) on a pedestal (Xu, Zhou, "
                         "Jin): shaft and pedestal in x and y, Hertz ball contacts with clearance; eqs. (1)-(21), "
                         "RK4. Defects: the inner-race dent (dent_length, dent_phase) and up to three more of any "
                         "kind (inner race, outer race, ball), size and angle in the slots defect1..3_kind, "
                         "_length, _angle.")
    internal_state = ("y", "out")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameters_from(PLANT_PARAMETERS, D0)
        self.parameters_from((INTERNAL_STEP,), {"h_max": 5e-6})
        for name, what in (("x_s0", "Initial horizontal shaft position"), ("y_s0", "Initial vertical shaft position"),
                           ("x_p0", "Initial horizontal pedestal position"),
                           ("y_p0", "Initial vertical pedestal position")):
            self.parameter(name, 0.0, what, "m", display_unit="um")
        for name, what, unit, display in BEARING_CHARACTERISTICS:
            self.calculated(name, what, unit, lambda name=name: self._characteristics()[name], display_unit=display)

        self.input("F_MX", 0.0, "External horizontal force on the shaft (AMB), eq. (18)", "N")
        self.input("F_MY", 0.0, "External vertical force on the shaft (AMB), eq. (19)", "N")

        self.y = np.zeros(dyn.N_STATES)
        self.out = np.zeros(dyn.O_SIZE)
        getters = {**{name: (lambda k=k: self.y[k]) for k, (name, *_) in enumerate(PLANT_OUTPUTS[:dyn.N_STATES])},
                   "a_x_p": lambda: self.out[dyn.O_AXP], "a_y_p": lambda: self.out[dyn.O_AYP],
                   "F_bx": lambda: self.out[dyn.O_FBX], "F_by": lambda: self.out[dyn.O_FBY],
                   "dx_sp": lambda: self.y[0] - self.y[2], "dy_sp": lambda: self.y[1] - self.y[3],
                   "v_dx_sp": lambda: self.y[4] - self.y[6], "v_dy_sp": lambda: self.y[5] - self.y[7]}
        for name, what, unit, display in PLANT_OUTPUTS:
            self.output(name, what, unit, getter=getters[name], display_unit=display)

    def _characteristics(self) -> dict:
        return bearing_characteristics({name: getattr(self, name) for name in D0})

    def _plant(self):
        return plant_from_named({name: getattr(self, name) for name in D0})

    def initialize(self):
        self._pack()
        self.y = np.array([self.x_s0, self.y_s0, self.x_p0, self.y_p0, 0.0, 0.0, 0.0, 0.0])
        self._advance(self.time, 0, 0.0)

    def _pack(self):
        plant = self._plant()
        self._p, self._defects = dyn.pack_plant(plant)
        self._balls = dyn.ball_offsets(plant.geometry.n_balls)
        # The linear parts' stability limits (the Hertz contacts' stiffness changes with the motion), preset applied.
        pedestal = dyn.rk4_stable_step(plant.pedestal_mass_kg, plant.pedestal_stiffness, plant.pedestal_damping)
        self._h_stable = min(pedestal, dyn.rk4_stable_step(plant.shaft_mass_kg, 0.0, plant.bearing_damping))

    def on_state_restored(self):
        if self.initialized:
            self._pack()

    def _advance(self, t, n, h):
        return dyn.advance(self.y, t, n, h, self._p, self._defects, self._balls, NO_AMB,
                           self.F_MX, self.F_MY, self.out)

    def step(self, t, step_size):
        n, h = dyn.substeps(step_size, self.h_max)
        if h > self._h_stable:
            self.fail(f"internal step h = {h!r} s is outside its allowed range: <= {self._h_stable:.6g} s, where RK4 "
                      f"is stable for the pedestal (m_p, K_p, c_p) and the shaft's damping (m_s, c_s); reduce h_max "
                      f"(now {self.h_max!r} s)")
        if self._advance(t, n, h) != 0:  # the kernel leaves y as it was
            self.fail(f"the state stopped being finite between t = {t!r} s and {t + step_size!r} s; "
                      f"reduce h_max (now {self.h_max!r} s) or check the parameters")
