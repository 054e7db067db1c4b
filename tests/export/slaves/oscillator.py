"""A damped oscillator written from pythonfmu's documented API (Fmi2Slave, register_variable,
do_step): x'' = -k x - c x' + F, explicit semi-implicit Euler in sub-steps; Integer, Boolean and
String variables beside the Reals. A step that leaves |x| <= x_max is refused (do_step returns
False)."""
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class Oscillator(Fmi2Slave):

    author = "helifmu tests"
    description = "Damped oscillator x'' = -k x - c x' + F"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 4.0
        self.c = 0.5
        self.F = 0.0
        self.x = 1.0
        self.v = 0.0
        self.substeps = 10
        self.steps = 0
        self.moving = True
        self.label = "oscillator"
        self.x_max = 1e3
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                    description="Stiffness"))
        self.register_variable(Real("c", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="Damping"))
        self.register_variable(Integer("substeps", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(String("label", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.tunable))
        self.register_variable(Real("F", causality=Fmi2Causality.input, description="Force"))
        self.register_variable(Real("x", causality=Fmi2Causality.output, description="Position"))
        self.register_variable(Real("v", causality=Fmi2Causality.output, description="Velocity"))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output))
        self.register_variable(Boolean("moving", causality=Fmi2Causality.output))
        self.register_variable(String("status", causality=Fmi2Causality.output,
                                      getter=lambda: f"{self.label}: step {self.steps}"))
        self.register_variable(Real("x_max", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="The largest |x| a step may reach"))

    def do_step(self, current_time, step_size):
        h = step_size / self.substeps
        for _ in range(self.substeps):
            self.v += h * (-self.k * self.x - self.c * self.v + self.F)
            self.x += h * self.v
        self.steps += 1
        self.moving = abs(self.v) > 1e-3
        return abs(self.x) <= self.x_max
