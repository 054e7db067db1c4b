"""helifmu: the seed paper's small-size helicopter (Kane's method) as FMI 2.0 co-simulation FMUs.

Modules: :mod:`~helifmu.variables` (the variable table), :mod:`~helifmu.coefficients` (the
coefficients (30) and the parameters' rules, the generated equations bound to parameters),
:mod:`~helifmu.integrator` (Dormand–Prince 5(4)), :mod:`~helifmu.plant` (the model as a
plain Python object), :mod:`~helifmu.controller` (the flight controller), :mod:`helifmu.fmi`
(the FMU descriptors, the Python models' hooks, modelDescription, build) and
:mod:`helifmu.runtime` (the FMI runtime in C).
"""
__version__ = "0.1.0"
