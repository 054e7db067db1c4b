"""helifmu: the seed paper's small-size helicopter (Kane's method) as FMI 2.0 co-simulation FMUs.

Modules: :mod:`~helifmu.variables` (the variable table), :mod:`~helifmu.model` (the
equations), :mod:`~helifmu.integrator` (Dormand–Prince 5(4)), :mod:`~helifmu.plant` (the
model as a plain Python object) and :mod:`helifmu.fmi` (slaves, modelDescription, build).
"""
__version__ = "0.1.0"
