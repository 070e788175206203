"""PdController.fmu: an AMB position controller in the differential scheme, i1 = i0 + ic, i2 = i0 - ic.

It reads the rotor-stator displacement dx and its velocity v_dx (the AMB's position sensor) and holds the
rotor at the set-point x_ref horizontally; the bias i0 keeps the paper's vertical pull. The law lives in
ambex_model.control; the outputs follow the inputs at once (direct feedthrough), so a master that routes
the plant's outputs before the controller's reads the currents of the same instant.
"""
from ambex_fmukit import Fmi2Slave
from ambex_model.control import differential_currents, pd_control_current

INPUTS = ("dx", "v_dx")


class PdController(Fmi2Slave):
    model_description = ("PD position controller of the AMB (differential scheme i1 = i0 + ic, i2 = i0 - ic, "
                         "ic = kp (dx - x_ref) + kd v_dx [+ ki integral], limited to 0 <= i <= i_max).")
    internal_state = ("integral",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = self.parameter
        P("i0", 1.0, "Bias current of both coils (the paper's 1 A)", "A", tunable=True, min=0.0)
        P("kp", 1.0e5, "Proportional gain: control current per metre of position error", "A/m", tunable=True)
        P("kd", 60.0, "Derivative gain: control current per metre per second of rotor velocity", "A.s/m",
          tunable=True)
        P("ki", 0.0, "Integral gain (0: a pure PD controller)", "A/(m.s)", tunable=True)
        P("x_ref", 0.0, "Set-point of the horizontal rotor-stator displacement from t_ref on", "m",
          tunable=True, display_unit="um")
        P("t_ref", 0.0, "Time from which x_ref applies; before it the set-point is 0", "s", tunable=True)
        P("i_max", 2.0, "Largest coil current the amplifier delivers", "A", tunable=True, positive=True)
        self.input("dx", 0.0, "Measured rotor-stator displacement x_s - x_p", "m", display_unit="um")
        self.input("v_dx", 0.0, "Measured rotor-stator velocity d(x_s - x_p)/dt", "m/s")
        self.output("i1", "Coil current of magnet 1, i0 + ic", "A", depends_on=INPUTS, getter=lambda: self._out[0])
        self.output("i2", "Coil current of magnet 2, i0 - ic", "A", depends_on=INPUTS, getter=lambda: self._out[1])
        self.output("ic", "Control current after the limit", "A", depends_on=INPUTS, getter=lambda: self._out[2])
        self.integral = 0.0
        self._out = (0.0, 0.0, 0.0)

    def _setpoint(self, t):
        return self.x_ref if t >= self.t_ref else 0.0

    def initialize(self):
        if self.i0 > self.i_max:
            self.fail(f"i0 = {self.i0!r} A is outside its allowed range: <= i_max = {self.i_max!r} A")
        self.integral = 0.0
        self._evaluate()

    def _evaluate(self):
        wanted = pd_control_current(self.dx, self.v_dx, self._setpoint(self.time), self.kp, self.kd,
                                    self.integral, self.ki)
        self._out = differential_currents(self.i0, wanted, self.i_max)

    def on_inputs_set(self):
        self._evaluate()

    def step(self, t, step_size):
        error = self.dx - self._setpoint(t)
        wanted = pd_control_current(self.dx, self.v_dx, self._setpoint(t), self.kp, self.kd, self.integral, self.ki)
        # Conditional integration: no wind-up while the current is at its limit in the error's direction.
        saturated = self._out[2] != wanted
        if self.ki != 0.0 and (not saturated or (wanted - self._out[2]) * error < 0.0):
            self.integral += error * step_size
        self.time = t + step_size
        self._evaluate()
