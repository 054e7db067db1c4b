"""The slaves that the fmpy engine (:mod:`helifmu.cosim.fmpy_engine`) drives, each with the
calls of fmpy's FMU2Slave and its messages in ``log``: :class:`FMU2Logged` (an FMI 2.0
Co-Simulation FMU), :class:`FMI3Slave` (FMI 3.0), :class:`ModelExchangeSlave` (an FMI 2.0
Model Exchange FMU under CVode), :class:`TableSlave` (a table played as the References FMU
plays its rows); :func:`slave_of` the one of a component.
"""
from __future__ import annotations

import numpy as np
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Discard, fmi2Error, fmi2Warning)

from ..steptable import row_at


class Log:
    """An FMU's messages, ``(status, text)``, and the callbacks of FMI 2.0 and 3.0 that
    collect them."""

    def __init__(self):
        self.messages: list[tuple[int, str]] = []

        def logger(env, instance, status, category, message):   # FMI 2.0: the message is a format
            self.messages.append((status, (message or b"").decode("utf-8", "replace").replace("%%", "%")))

        def log_message(env, status, category, message):   # FMI 3.0: plain text
            self.messages.append((status, (message or b"").decode("utf-8", "replace")))

        self.log_message = log_message
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def failed(self) -> bool:
        """Whether the FMU said something with status Error or worse."""
        return any(s >= fmi2Error for s, _ in self.messages)

    def refusal(self, e: FMICallException) -> str:
        """The FMU's own words for a refused call: its last warning, discard or error message
        (an FMI 3.0 FMU that ends the run says why with a warning)."""
        said = [m for status, m in self.messages if status >= fmi2Warning]
        return said[-1] if said else f"{e.function} failed with status {e.status}"


class FMU2Logged(FMU2Slave):   # fmpy loads the functions by the class name: FMU2...
    """An FMI 2.0 Co-Simulation FMU, its messages in ``log``."""

    def __init__(self, md, unzip, name):
        super().__init__(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                         instanceName=name)
        self.log = Log()

    def instantiate(self):
        super().instantiate(callbacks=self.log.callbacks)


class ModelExchangeSlave:
    """An FMU's Model Exchange interface as the co-simulation slave the master drives: over
    each communication step fmpy's CVode integrates its continuous states with the inputs
    held (started anew at each communication point, where the inputs may jump), then
    fmi2CompletedIntegratorStep; a request to terminate is a discarded step."""

    def __init__(self, md, unzip, name, tolerance):
        from fmpy.fmi2 import FMU2Model

        self.md, self.tolerance = md, tolerance
        self.model = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                               instanceName=name)
        self.solver = None
        self.log = Log()

    def __getattr__(self, name):   # getReal, setReal, terminate, reset, freeInstance ...
        return getattr(self.model, name)

    def instantiate(self):
        self.model.instantiate(callbacks=self.log.callbacks)

    def setupExperiment(self, tolerance=None, startTime=0.0):
        if tolerance is not None:
            self.tolerance = tolerance
        self.model.setupExperiment(tolerance=tolerance, startTime=startTime)
        self.start = startTime

    def exitInitializationMode(self):
        from fmpy.sundials import CVodeSolver

        self.model.exitInitializationMode()
        while self.model.newDiscreteStates()[0]:
            pass
        self.model.enterContinuousTimeMode()
        nx = self.md.numberOfContinuousStates
        self.solver = CVodeSolver(nx=nx, nz=self.md.numberOfEventIndicators, get_x=self.model.getContinuousStates,
                                  set_x=self.model.setContinuousStates, get_dx=self.model.getDerivatives,
                                  get_z=self.model.getEventIndicators,
                                  get_nominals=self.model.getNominalsOfContinuousStates, set_time=self.model.setTime,
                                  input=type("NoInput", (), {"apply": staticmethod(lambda t: None)})(),
                                  startTime=self.start, relativeTolerance=self.tolerance)

    def doStep(self, t, h):
        self.solver.reset(t)
        _, _, reached = self.solver.step(t, t + h)
        self.model.setTime(reached)
        _, terminate = self.model.completedIntegratorStep()
        if terminate or abs(reached - (t + h)) > 1e-9 * max(1.0, abs(t)):
            raise FMICallException(function="fmi2CompletedIntegratorStep", status=fmi2Discard)


class FMI3Slave:
    """An FMI 3.0 Co-Simulation FMU (fmpy's FMU3Slave) with the calls the master makes of an
    FMI 2.0 one: the experiment of fmi2SetupExperiment goes to fmi3EnterInitializationMode,
    getReal and setReal are fmi3GetFloat64 and fmi3SetFloat64, and a step after which the FMU
    asks to terminate the simulation (terminateSimulation = true) is a refused step."""

    def __init__(self, md, unzip, name):
        from fmpy.fmi3 import FMU3Slave

        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.experiment = {}
        self.log = Log()

    def __getattr__(self, name):   # exitInitializationMode, terminate, reset, freeInstance ...
        return getattr(self.fmu, name)

    def instantiate(self):
        self.fmu.instantiate(loggingOn=True, logMessage=self.log.log_message)   # FMI 3.0: else no message at all

    def setupExperiment(self, tolerance=None, startTime=0.0):
        self.experiment = {"tolerance": tolerance, "startTime": startTime}

    def enterInitializationMode(self):
        self.fmu.enterInitializationMode(**self.experiment)

    def getReal(self, vrs):
        return self.fmu.getFloat64(vrs)

    def setReal(self, vrs, values):
        self.fmu.setFloat64(vrs, values)

    def doStep(self, t, h):
        _, terminate, _, _ = self.fmu.doStep(t, h)
        if terminate:
            raise FMICallException(function="fmi3DoStep", status=fmi2Discard)


class TableSlave:
    """A table played as the References FMU plays its rows (:func:`helifmu.steptable.row_at`);
    the outputs by value reference."""

    def __init__(self, times, rows):
        self.times, self.rows, self.t = [float(x) for x in times], np.asarray(rows, float), 0.0
        self.log = Log()

    def row(self):
        return self.rows[row_at(self.times, self.t)]

    def instantiate(self):
        pass

    def setupExperiment(self, tolerance=None, startTime=0.0):
        self.t = startTime

    def getReal(self, vrs):
        return [float(x) for x in self.row()[list(vrs)]]

    def doStep(self, t, h):
        self.t = t + h

    def setReal(self, vrs, values):
        pass

    enterInitializationMode = exitInitializationMode = terminate = reset = freeInstance = lambda self: None


def slave_of(c):
    """The slave of the component *c* (:class:`helifmu.cosim.component.Component`); it loads
    the binary."""
    if c.table is not None:
        return TableSlave(*c.table)
    if c.model_exchange:
        return ModelExchangeSlave(c.md, c.dir, c.name, c.tolerance or float(c.md.defaultExperiment.tolerance or 1e-6))
    if c.fmi3:
        return FMI3Slave(c.md, c.dir, c.name)
    return FMU2Logged(c.md, c.dir, c.name)
