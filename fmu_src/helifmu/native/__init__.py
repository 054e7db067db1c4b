"""The native (C99) FMUs: no Python on the host. ``fmu.c`` is the FMI runtime, generic over
a ``model.h`` generated per model by :mod:`helifmu.native.models` (the variable table, the
generated equations or the traced control law) and a hand-written hooks header per model;
:mod:`helifmu.native.generate` builds the FMUs."""
