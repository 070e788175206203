"""AmbActuator.fmu: the two bottom horseshoe magnets of the AMB pulling on the shaft, eqs. (22)-(26).

Stateless and algebraic: every output follows from the inputs at the same instant (direct feedthrough).
"""
from ambex_fmukit import Fmi2Slave
from ambex_model.amb import amb_forces
from ambex_model.catalog import AMB_OUTPUTS, AMB_PARAMETERS
from ambex_model.parameters import AMB_DEFAULTS as D0, amb_from_named

INPUTS = ("i1", "i2", "dx", "dy")
OUTPUTS = ("F_MX", "F_MY", "F_M1", "F_M2", "gap1", "gap2")


class AmbActuator(Fmi2Slave):
    model_description = ("Active magnetic bearing used as a force exciter (Xu, Zhou, Jin): two bottom horseshoe "
                         "magnets at +-2 beta from the vertical, air gaps moving with the rotor; eqs. (22)-(26).")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameters_from(AMB_PARAMETERS, D0)
        self.input("i1", 0.0, "Coil current of magnet 1", "A")
        self.input("i2", 0.0, "Coil current of magnet 2", "A")
        self.input("dx", 0.0, "Rotor-stator displacement x_s - x_p", "m", display_unit="um")
        self.input("dy", 0.0, "Rotor-stator displacement y_s - y_p", "m", display_unit="um")
        depends_on = {"F_MX": INPUTS, "F_MY": INPUTS, "F_M1": ("i1", "dx", "dy"), "F_M2": ("i2", "dx", "dy"),
                      "gap1": ("dx", "dy"), "gap2": ("dx", "dy")}
        for name, what, unit, display in AMB_OUTPUTS:
            self.output(name, what, unit, depends_on=depends_on[name], display_unit=display)
        self._amb = None

    def initialize(self):
        self._amb = amb_from_named({name: getattr(self, name) for name in D0})
        self._evaluate()

    def on_inputs_set(self):
        self._evaluate()

    def on_state_restored(self):
        if self.initialized:
            self.initialize()

    def _evaluate(self):
        a = self._amb
        fx, fy, f1, f2, g1, g2 = amb_forces(self.dx, self.dy, self.i1, self.i2, a.nominal_gap_m, a.pole_area_m2,
                                            float(a.windings), a.half_pole_angle_rad, a.permeability)
        if not (g1 > 0.0 and g2 > 0.0):
            k, gap = (1, g1) if not g1 > 0.0 else (2, g2)
            self.fail(f"gap{k} = {gap!r} m is outside its allowed range: > 0 m (the rotor touches magnet {k}; "
                      f"dx = {self.dx!r} m, dy = {self.dy!r} m, nominal gap s = {a.nominal_gap_m!r} m)")
        for name, value in zip(OUTPUTS, (fx, fy, f1, f2, g1, g2)):
            if not abs(value) < 1e300:  # not finite, or about to overflow in the importer's arithmetic
                self.fail(f"{name} = {value!r} is not a finite number for i1 = {self.i1!r} A, i2 = {self.i2!r} A, "
                          f"dx = {self.dx!r} m, dy = {self.dy!r} m (gaps {g1!r}, {g2!r} m): the currents are too "
                          "large or the gaps too small for eqs. (23)-(24)")
        self.F_MX, self.F_MY, self.F_M1, self.F_M2, self.gap1, self.gap2 = fx, fy, f1, f2, g1, g2

    def step(self, t, step_size):
        pass
