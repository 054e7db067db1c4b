"""A slave that fails on request, for the tests of what an exported slave's failures become:
``mode`` 1 raises in do_step, 2 makes a getter raise, 3 returns False from do_step, 4 logs a
warning; an instance named ``raise-in-init...`` raises in __init__; the setter of ``gain``
refuses a negative one."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class Raising(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.instance_name.startswith("raise-in-init"):
            raise RuntimeError(f"no instance {self.instance_name} today")
        self.mode = 0
        self.y = 0.0
        self.register_variable(Integer("mode", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("z", causality=Fmi2Causality.output, getter=self._z))
        self.gain = 1.0
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                    setter=self._set_gain))

    def _set_gain(self, value):
        if value < 0:
            raise ValueError(f"gain = {value}: must not be negative")
        self.gain = value

    def _z(self):
        if self.mode == 2:
            raise KeyError("z is not available in mode 2")
        return 2.0 * self.y

    def do_step(self, current_time, step_size):
        if self.mode == 1:
            raise ValueError(f"do_step failed at t = {current_time}")
        if self.mode == 3:
            return False
        if self.mode == 4:
            self.log(f"mode 4 at t = {current_time}", Fmi2Status.warning)
        self.y += step_size
        return True
