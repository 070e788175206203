"""AmbExciter.fmu: the AMB as a dynamic exciter, a sinusoidal or swept-sine vertical force on the shaft.

The commanded force F_y(t) = -(F_mean + F_amp sin(phase(t))) (down: the bottom magnets can only pull) is
shared equally by the two magnets, so no sideways force results, and each coil current comes from eq. (22)
inverted at the air gap measured now (eqs. 23-24 of dx, dy). F_amp = 0 is the paper's constant pull held
at F_mean whatever the gap does. The laws live in ambex_model.control.
"""
from ambex_fmukit import Fmi2Slave
from ambex_model.catalog import AMB_PARAMETERS
from ambex_model.control import currents_for_force, sine_sweep
from ambex_model.parameters import AMB_DEFAULTS as D0, amb_from_named

INPUTS = ("dx", "dy")


class AmbExciter(Fmi2Slave):
    model_description = ("AMB force exciter: commands F_MY = -(F_mean + F_amp sin 2 pi f t) (or a linear sweep) and "
                         "sets the two coil currents by inverting eq. (22) at the measured air gaps.")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # The AMB's own parameters, to invert its force law; they must be those of the AmbActuator it drives.
        self.parameters_from(AMB_PARAMETERS, D0)
        P = self.parameter
        P("F_mean", 60.31, "Mean downward pull (60.31 N: the paper's 1 A with the rotor centred, eq. 22)", "N",
          tunable=True, min=0.0)
        P("F_amp", 20.0, "Amplitude of the sinusoidal part of the pull (<= F_mean)", "N", tunable=True, min=0.0)
        P("f_exc", 100.0, "Excitation frequency (start frequency of a sweep)", "Hz", tunable=True, min=0.0)
        P("f_end", 100.0, "End frequency of a linear sweep; f_end = f_exc gives a sine", "Hz", tunable=True, min=0.0)
        P("t_sweep", 1.0, "Duration of the sweep from t_on", "s", tunable=True, min=0.0)
        P("t_on", 0.0, "Time from which the sinusoidal part runs (the mean pull acts from t = 0)", "s", tunable=True)
        P("i_max", 3.0, "Largest coil current the amplifier delivers", "A", tunable=True, positive=True)
        self.input("dx", 0.0, "Measured rotor-stator displacement x_s - x_p", "m", display_unit="um")
        self.input("dy", 0.0, "Measured rotor-stator displacement y_s - y_p", "m", display_unit="um")
        self.output("i1", "Coil current of magnet 1", "A", depends_on=INPUTS, getter=lambda: self._out[0])
        self.output("i2", "Coil current of magnet 2", "A", depends_on=INPUTS, getter=lambda: self._out[1])
        self.output("F_cmd", "Commanded vertical force on the shaft", "N", getter=lambda: self._out[2])
        self._amb = None
        self._out = (0.0, 0.0, 0.0)

    def initialize(self):
        if self.F_amp > self.F_mean:
            self.fail(f"F_amp = {self.F_amp!r} N is outside its allowed range: <= F_mean = {self.F_mean!r} N "
                      "(the magnets can only pull)")
        self._amb = amb_from_named({name: getattr(self, name) for name in D0})
        self._evaluate()

    def command(self, t):
        """The commanded vertical force at time t [N]."""
        return -(self.F_mean + sine_sweep(t - self.t_on, self.F_amp, self.f_exc, self.f_end, self.t_sweep))

    def _evaluate(self):
        a = self._amb
        fy = self.command(self.time)
        i1, i2, g1, g2 = currents_for_force(0.0, fy, self.dx, self.dy, a.nominal_gap_m, a.pole_area_m2,
                                            float(a.windings), a.half_pole_angle_rad, a.permeability)
        if not (g1 > 0.0 and g2 > 0.0):
            self.fail(f"dx = {self.dx!r} m, dy = {self.dy!r} m are outside their allowed range: air gaps > 0 "
                      f"(gap1 = {g1!r} m, gap2 = {g2!r} m)")
        self._out = (min(i1, self.i_max), min(i2, self.i_max), fy)

    def on_inputs_set(self):
        self._evaluate()

    def step(self, t, step_size):
        self.time = t + step_size
        self._evaluate()
