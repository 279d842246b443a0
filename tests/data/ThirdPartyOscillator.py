import math
from pythonfmu import Fmi2Causality, Fmi2Variability, Fmi2Initial, Fmi2Slave, Real


class ThirdPartyOscillator(Fmi2Slave):
    """x'' + 2 zeta w x' + w^2 x = 0, advanced exactly (matrix exponential) in do_step."""

    author = "pysweep tests"
    description = "damped linear oscillator with an exact-propagation doStep"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.zeta = 0.1
        self.w = 2.0
        self.x = 1.0
        self.v = 0.0
        self.register_variable(Real("zeta", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("w", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))
        self.register_variable(Real("v", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        a = self.zeta * self.w
        wd = self.w * math.sqrt(1 - self.zeta ** 2)
        e, c, s = math.exp(-a * step_size), math.cos(wd * step_size), math.sin(wd * step_size)
        x, v = self.x, self.v
        self.x = e * (x * c + (v + a * x) / wd * s)
        self.v = e * (v * c - (self.w ** 2 * x + a * v) / wd * s)
        return True
