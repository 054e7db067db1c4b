"""The co-simulation of an SSP system, from the bottom up: :mod:`~helifmu.cosim.component` and
:mod:`~helifmu.cosim.system` (the SSP's components, extracted and wired), :mod:`~helifmu.cosim.engine`
(the engines' interface), :mod:`~helifmu.cosim.adapters` and :mod:`~helifmu.cosim.fmpy_engine` (the
engine on fmpy), :mod:`~helifmu.cosim.compiled` (the engine in C), :mod:`~helifmu.cosim.engines`
(which runs), :mod:`~helifmu.cosim.stepping` (a run through an engine), :mod:`~helifmu.cosim.sinks`,
:mod:`~helifmu.cosim.matfile`, :mod:`~helifmu.cosim.stepstream` (where the results go),
:mod:`~helifmu.cosim.pacer`, :mod:`~helifmu.cosim.progress`, :mod:`~helifmu.cosim.master` (the
master and its result) and :mod:`~helifmu.cosim.cli` (``helifmu-loop``)."""
