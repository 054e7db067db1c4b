"""helifmu: the seed paper's small-size helicopter (Kane's method) as FMI 2.0 co-simulation FMUs.

Modules: :mod:`~helifmu.variables` (the variable tables' machinery), :mod:`~helifmu.integrator`
(Dormand–Prince 5(4)), :mod:`helifmu.models` (one folder per model: the Helicopter with its
coefficients (30) and plant, the Controller with its flight controller, the References; each
with its variable table, Python hooks, ``model.h`` writer, C hooks and documentation; and
the descriptors), :mod:`helifmu.runtime` (the generic FMI runtime in C) and
:mod:`helifmu.build` (modelDescription, documentation, compilers, packaging, ``build_fmu.py``).
"""
__version__ = "0.1.0"
