"""ExampleController.fmu: an example of a controller of your own in BiasCurrent's slot (`--replace`).

The classical AMB drive of a coil pair: bias plus control current in one coil, bias minus control current
in the other (i1 = i_0 + i_c, i2 = i_0 - i_c), here with constant currents and no sensor input. It fits
wherever BiasCurrent does because it has the outputs the connections need: i1 and i2 in A.
"""
from ambex_fmukit import Fmi2Slave


class ExampleController(Fmi2Slave):
    model_description = "Example controller: constant coil currents i1 = i_0 + i_c, i2 = i_0 - i_c."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("i_0", 0.5, "Bias current of both coils", "A", tunable=True)
        self.parameter("i_c", 0.0, "Control current, added in coil 1 and subtracted in coil 2", "A", tunable=True)
        self.output("i1", "Coil current of magnet 1", "A", getter=lambda: self.i_0 + self.i_c,
                    variability="discrete")
        self.output("i2", "Coil current of magnet 2", "A", getter=lambda: self.i_0 - self.i_c,
                    variability="discrete")

    def step(self, t, step_size):
        pass
