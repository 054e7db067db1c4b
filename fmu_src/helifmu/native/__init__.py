"""The native (C99) FMUs: no Python on the host. ``fmu.c`` is the FMI runtime; ``model.h`` is
generated per model by :mod:`helifmu.native.generate` from the variable table and the
generated equations."""
