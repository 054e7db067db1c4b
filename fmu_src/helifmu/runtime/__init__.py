"""The generic FMI runtime in C of every FMU, native and Python alike, FMI 2.0 and 3.0 (no
Python here: :mod:`helifmu.build.fmu` copies and compiles it). ``runtime.h`` is the FMI
plumbing and state machine, generic over a ``model.h`` generated per model and kind by the
model's ``model_h`` (:mod:`helifmu.models`: the variable table and its rules; for a native
FMU the generated equations or the traced control law and the model's hand-written hooks
header, for a Python FMU ``python.h``, which calls the bundled Python code); ``fmi2.c`` and
``fmi3.c`` are its thin FMI 2.0 and FMI 3.0 layers."""
