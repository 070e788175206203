"""BiasCurrent.fmu: the simplest AMB controller, both coils at a constant bias current once switched on.

Users replace it with their own controller FMU; its outputs are what AmbActuator.fmu takes as inputs.
"""
from ambex_fmukit import Fmi2Slave
from ambex_model.amb import bias_current


class BiasCurrent(Fmi2Slave):
    model_description = "Constant bias current in both AMB coils from t_on on, zero when disabled."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("i_bias", 1.0, "Bias current i of both coils (Table 2)", "A", tunable=True)
        self.parameter("t_on", 0.0, "Time at which the current is switched on", "s", tunable=True)
        self.parameter("enabled", True, "Whether the coils are energized at all", type="Boolean", tunable=True)
        self.output("i1", "Coil current of magnet 1", "A", getter=self._current, variability="discrete")
        self.output("i2", "Coil current of magnet 2", "A", getter=self._current, variability="discrete")

    def _current(self):
        return bias_current(self.time, self.i_bias, self.t_on, self.enabled)

    def step(self, t, step_size):
        pass
