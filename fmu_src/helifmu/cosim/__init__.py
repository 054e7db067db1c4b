"""The co-simulation of an SSP system: :mod:`~helifmu.cosim.master` (the master and its
result), :mod:`~helifmu.cosim.compiled` (the inner loop in C), :mod:`~helifmu.cosim.sinks`,
:mod:`~helifmu.cosim.matfile`, :mod:`~helifmu.cosim.stepstream` (where the results go),
:mod:`~helifmu.cosim.cli` (``helifmu-loop``)."""
