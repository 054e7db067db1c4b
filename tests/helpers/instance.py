"""A small driver around fmpy's FMU2Slave: variables by name, the FMU's log recorded."""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)


class Instance:
    """An FMU2Slave instance addressed by variable names, with its log recorded.

    ``log`` holds ``(status, category, message)`` tuples.
    """

    def __init__(self, fmu: Path, unzip_dir: str | None = None, name: str = "instance"):
        self.md = read_model_description(str(fmu))
        self.dir = unzip_dir or extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="heli_"))
        self._own_dir = unzip_dir is None
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, str, str]] = []

        def logger(env, instance, status, category, message):
            self.log.append((status, (category or b"").decode(), (message or b"").decode()))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as e:
            raise RuntimeError(f"fmi2Instantiate failed; the FMU logged {self.log}") from e
        self.t = 0.0

    def set(self, **values: float) -> None:
        self.slave.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.vr[n] for n in names])

    def init(self, tolerance: float | None = None, start_time: float = 0.0, **values: float):
        self.slave.setupExperiment(tolerance=tolerance, startTime=start_time)
        self.t = start_time
        self.set(**values)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        return self

    def init_error(self, **values: float) -> FMICallException:
        """Initialize with *values* that must be refused; the exception of fmi2SetReal (a
        parameter's own rules and range are checked when it is set) or else of
        fmi2ExitInitializationMode (the test asserts one was raised)."""
        self.slave.setupExperiment(startTime=0.0)
        try:
            self.set(**values)
        except FMICallException as e:
            return e
        self.slave.enterInitializationMode()
        with pytest.raises(FMICallException) as e:
            self.slave.exitInitializationMode()
        return e.value

    def step(self, h: float) -> None:
        self.slave.doStep(self.t, h)
        self.t += h

    def messages(self) -> str:
        return "\n".join(m for _, _, m in self.log)

    def close(self):
        try:
            self.slave.terminate()
        except FMICallException:
            pass
        self.slave.freeInstance()
        if self._own_dir:
            shutil.rmtree(self.dir, ignore_errors=True)
