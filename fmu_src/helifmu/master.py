"""A fixed-step co-simulation master on fmpy's FMU2Slave and FMU3Slave, driven by an SSP 1.0 file.

Orderings, at each communication point t_k:

- ``gauss-seidel`` (default): the components step one after the other in the SSD's order,
  each after its inputs were set from the latest outputs of the others. For the helicopter
  loop (Controller, Helicopter, References) the controller samples the vehicle and the
  references at t_k and the vehicle flies the new commands over [t_k, t_k+1]: no lag.
  At initialization the inputs are set the same way, in that order, before each
  fmi2ExitInitializationMode.
- ``jacobi``: every component steps from the outputs the others had after the previous
  step: every connection lags one step. Before the first step the outputs after
  initialization are exchanged (as libcosim and ecos do); with ``initial_exchange=False``
  nothing is exchanged then and the inputs keep their start values for the first step (as
  fmpy.ssp does).

Parameters and start values come from the SSP's parameter sets (``.ssv``, names
``Component.variable``) and from the caller. The result holds every output of every
component at every communication point, named ``Component.variable``.
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time as _time
import zipfile
from xml.etree import ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Discard, fmi2Error, fmi2Warning)

from .errors import UserError
from .figure import plot
from .sinks import PLOT_POINTS, SINKS, CsvSink, MatSink, MemorySink, ParquetSink, Recorder
from .ssp import System, read_ssp

__all__ = ["Master", "Result", "plot", "loop_of", "PLOT_POINTS", "SINKS", "CsvSink", "MatSink", "MemorySink",
           "ParquetSink", "read_table"]

ORDERINGS = ("gauss-seidel", "jacobi")
ENGINES = ("auto", "compiled", "fmpy")
#: Where build_fmu.py writes the SSPs by default.
REPO_MODELS = Path(__file__).resolve().parents[2] / "models"


@dataclass
class Result:
    """Time and the recorded outputs ``Component.variable`` of a run."""

    time: np.ndarray
    values: dict[str, np.ndarray]
    wall_time: float
    step_times: dict[str, float] | None = None   # wall time in each component's doStep
    stopped: str | None = None   # why the run ended before the stop time (an FMU refused a step)
    timing: dict | None = None   # with real_time: the task execution time per step, the overruns
    parameters: dict | None = None   # every component's parameters after initialization
    engine: str = "fmpy"   # which engine ran it (Master's engine)
    steps: list | None = None   # the step metrics from every step (streamed; None when time and values
    #                             hold every step: helifmu.metrics.step_metrics of them)
    n_steps: int = 0   # the communication steps done

    def __getitem__(self, name):
        return self.time if name == "time" else self.values[name]

    def to_csv(self, path: Path) -> Path:
        names = list(self.values)
        data = np.column_stack([self.time, *(self.values[n] for n in names)])
        np.savetxt(path, data, delimiter=",", header=",".join(["time", *names]), comments="",
                   fmt="%.17g")
        return Path(path)


class _ModelExchangeSlave:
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

    def __getattr__(self, name):   # getReal, setReal, setupExperiment, terminate, freeInstance ...
        return getattr(self.model, name)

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


class _FMI3Slave:
    """An FMI 3.0 Co-Simulation FMU (fmpy's FMU3Slave) with the calls the master makes of an
    FMI 2.0 one: the experiment of fmi2SetupExperiment goes to fmi3EnterInitializationMode,
    getReal and setReal are fmi3GetFloat64 and fmi3SetFloat64, and a step after which the FMU
    asks to terminate the simulation (terminateSimulation = true) is a refused step."""

    def __init__(self, md, unzip, name):
        from fmpy.fmi3 import FMU3Slave

        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.experiment = {}

    def __getattr__(self, name):   # exitInitializationMode, terminate, freeInstance ...
        return getattr(self.fmu, name)

    def instantiate(self, log_message):
        self.fmu.instantiate(loggingOn=True, logMessage=log_message)   # FMI 3.0: else no message at all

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


class _TableSlave:
    """A table played as the References FMU plays its rows: at time t the last row at or
    before t (within 1e-9 s relative), the first before it; the outputs by value reference."""

    def __init__(self, times, rows):
        self.times, self.rows, self.t = np.asarray(times, float), np.asarray(rows, float), 0.0

    def row(self):
        limit = self.t + 1e-9 * max(1.0, abs(self.t))
        return self.rows[max(0, int(np.searchsorted(self.times, limit, side="right")) - 1)]

    def instantiate(self, *args, **kwargs):
        pass

    def setupExperiment(self, tolerance=None, startTime=0.0):
        self.t = startTime

    def getReal(self, vrs):
        return [float(x) for x in self.row()[list(vrs)]]

    def doStep(self, t, h):
        self.t = t + h

    def setReal(self, vrs, values):
        pass

    enterInitializationMode = exitInitializationMode = terminate = freeInstance = lambda self: None


def read_table(path: Path, md) -> tuple[np.ndarray, np.ndarray]:
    """The rows of a references CSV (helifmu.models.references.hooks.read_references: its rules and
    messages) as ``(times, rows by the value references of md's outputs)``."""
    from .models.references.hooks import read_references

    try:
        times, rows = read_references(path)
    except ValueError as e:
        raise UserError(str(e)) from None
    header = ("q1_ref", "q2_ref", "q3_ref", "q6_ref")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    table = np.zeros((len(times), max(vr.values()) + 1))
    for j, name in enumerate(header):
        table[:, vr[name]] = [r[j] for r in rows]
    return np.asarray(times, float), table


class _Component:
    def __init__(self, name: str, fmu: Path, workdir: Path, model_exchange: bool = False,
                 tolerance: float | None = None):
        from fmpy import calloc, free

        self.name = name
        self.md = read_model_description(str(fmu))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        if self.fmi3 and model_exchange:
            raise UserError(f"--model-exchange {name}: {fmu.name} is an FMI 3.0 FMU; the master drives Model "
                            f"Exchange FMUs of FMI 2.0 (models/native/)")
        self.dir = extract(str(fmu), unzipdir=str(workdir / name))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.output_vrs = [self.vr[n] for n in self.outputs]
        if model_exchange and self.md.modelExchange is None:
            raise UserError(f"--model-exchange {name}: {fmu.name} is not a Model Exchange FMU")
        self.model_exchange, self.tolerance = model_exchange, tolerance
        self.table = None   # (times, rows by value reference): played instead of the FMU
        self.slave = None
        self.log: list[tuple[int, str]] = []   # the FMU's messages: (status, text)

        def logger(env, instance, status, category, message):   # FMI 2.0: the message is a format
            self.log.append((status, (message or b"").decode("utf-8", "replace").replace("%%", "%")))

        def log_message(env, status, category, message):   # FMI 3.0: plain text
            self.log.append((status, (message or b"").decode("utf-8", "replace")))

        self.log_message = log_message

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.values: list[float] = []
        self.phase = "new"  # new, instantiated, initialized: what the cleanup must undo
        self.sources: list[tuple[int, list[int]]] = []  # (component index, output indices)
        self.input_vrs: list[int] = []

    def make_slave(self):
        """The fmpy object that the fmpy engine drives (it loads the binary)."""
        if self.table is not None:
            self.slave = _TableSlave(*self.table)
        elif self.model_exchange:
            self.slave = _ModelExchangeSlave(self.md, self.dir, self.name,
                                             self.tolerance or float(self.md.defaultExperiment.tolerance or 1e-6))
        elif self.fmi3:
            self.slave = _FMI3Slave(self.md, self.dir, self.name)
        else:
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                                   modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def binary(self) -> str:
        platform = "x86_64-linux" if self.fmi3 else "linux64"
        return str(Path(self.dir) / "binaries" / platform / f"{self.md.coSimulation.modelIdentifier}.so")

    def instantiate(self):
        if self.table is not None:
            self.slave.instantiate()
        elif self.fmi3:
            self.slave.instantiate(self.log_message)
        else:
            self.slave.instantiate(callbacks=self.callbacks)
        self.phase = "instantiated"

    def refusal(self, e: FMICallException) -> str:
        """The FMU's own words for a refused call: its last warning, discard or error message
        (an FMI 3.0 FMU that ends the run says why with a warning)."""
        said = [m for status, m in self.log if status >= fmi2Warning]
        return f"{self.name}: {said[-1] if said else f'{e.function} failed with status {e.status}'}"

    def read_outputs(self):
        self.values = self.slave.getReal(self.output_vrs) if self.output_vrs else []


class Master:
    """Run the system of an SSP file.

    Parameters
    ----------
    ssp : path
        An SSP 1.0 archive (``build_fmu.py`` writes ``models/HelicopterLoop.ssp``).
    step_size : float
        Fixed communication step size (s).
    ordering : str
        ``gauss-seidel`` or ``jacobi``.
    parameter_set : str or None
        Name of a parameter set in the SSP (default: the one the system binds).
    values : dict, optional
        More parameters and start values, ``{"Helicopter.q3": 10.0}``, applied last.
    tolerance : float, optional
        Passed to every fmi2SetupExperiment.
    initial_exchange : bool
        Jacobi only: exchange the outputs after initialization before the first step.
    model_exchange : sequence of str
        Components to drive through their Model Exchange interface (CVode over each step).
    references : path, optional
        A references CSV (as ``build_fmu.py --references`` takes) played instead of the
        component ``References``: another scenario without building an FMU.
    engine : str
        ``compiled``: the inner loop in C (:mod:`helifmu.loop`; FMI 2.0 and 3.0 Co-Simulation
        FMUs, Linux); ``fmpy``: fmpy's FMU2Slave and FMU3Slave; ``auto`` (default): compiled
        where it can be (not with Model Exchange or real-time pacing), else fmpy. Both make
        the same FMI calls in the same order: the same results.
    """

    def __init__(self, ssp, step_size: float = 0.01, ordering: str = "gauss-seidel",
                 parameter_set: str | None = None, values: dict | None = None,
                 tolerance: float | None = None, initial_exchange: bool = True, model_exchange=(),
                 references=None, engine: str = "auto"):
        self.initial_exchange = initial_exchange
        self.model_exchange = tuple(model_exchange)
        if engine not in ENGINES:
            raise UserError(f"engine {engine!r}: choose one of {', '.join(ENGINES)}")
        self.engine = engine
        self.references = Path(references) if references is not None else None
        if self.references is not None and not self.references.is_file():
            raise UserError(f"--references {self.references}: no such file")
        if ordering not in ORDERINGS:
            raise UserError(f"ordering {ordering!r}: choose one of {', '.join(ORDERINGS)}")
        if not (step_size > 0.0 and np.isfinite(step_size)):
            raise UserError(f"step size {step_size!r} s: must be positive and finite")
        if tolerance is not None and not (tolerance > 0.0 and np.isfinite(tolerance)):
            raise UserError(f"tolerance {tolerance!r}: must be positive and finite")
        self.ssp = Path(ssp)
        if not self.ssp.is_file():
            built_here = self.ssp.resolve().parent in (REPO_MODELS, REPO_MODELS / "native", REPO_MODELS / "fmi3")
            raise UserError(f"{self.ssp}: no such file" + (" (python build_fmu.py builds it)" if built_here else ""))
        try:
            self.system: System = read_ssp(self.ssp)
        except ElementTree.ParseError as e:
            raise UserError(f"{self.ssp}: its SystemStructure.ssd is not well-formed XML ({e})") from None
        except (zipfile.BadZipFile, KeyError, AttributeError) as e:
            raise UserError(f"{self.ssp} is not an SSP 1.0 archive (a zip with a SystemStructure.ssd): "
                            f"{e}") from None
        self.step_size, self.ordering, self.tolerance = step_size, ordering, tolerance
        name = parameter_set if parameter_set is not None else self.system.default_set
        if name is not None and name not in self.system.parameter_sets:
            raise UserError(f"parameter set {name!r} is not in {self.ssp} "
                            f"(it has {', '.join(self.system.parameter_sets) or 'none'})")
        self.parameters = {**(self.system.parameter_sets.get(name, {}) if name else {}), **(values or {})}

    def run(self, stop_time: float | None = None, progress: bool = False, sink=None,
            output_interval: float | None = None, real_time: bool = False) -> Result:
        """Simulate from the system's start time to *stop_time* (default: the SSD's).

        Parameters
        ----------
        sink : object, optional
            Where the results go as the run goes (:mod:`helifmu.sinks`: CSV, .mat, Parquet):
            ``open(names, n_rows)``, ``write_many(times, rows)``, ``close()``. Default: kept
            in memory and returned in the :class:`Result`.
        output_interval : float, optional
            Record every this many seconds, a multiple of the step size (default: every step).
        real_time : bool
            Pace each communication step to the wall clock (a step from t ends no earlier than
            t + h after the start); the Result's ``timing`` then holds the task execution time
            per step (mean, 99th percentile, max) and the overruns.

        Returns
        -------
        Result
            With a sink, its ``time`` and ``values`` are the sink's thinned copy (at most
            :data:`PLOT_POINTS` rows, for the figure); its ``steps`` (the step metrics) and
            ``n_steps`` come from every step of the run.
        """
        stop = stop_time if stop_time is not None else self.system.stop_time
        if stop is None:
            raise UserError("no stop time: give one (the SSP has no DefaultExperiment stopTime)")
        start, h = self.system.start_time, self.step_size
        if not (np.isfinite(stop) and stop > start):
            raise UserError(f"stop time {stop!r} s: must be after the start time {start!r} s")
        n_steps = whole_steps(start, stop, h)
        if n_steps < 1:
            raise UserError(f"stop time {stop!r} s: not one step of {h!r} s after the start time {start!r} s")
        every = 1
        if output_interval is not None:
            every = int(round(output_interval / h))
            if not output_interval > 0:
                raise UserError(f"output interval {output_interval!r} s: must be positive")
            if not (every >= 1 and abs(every * h - output_interval) <= 1e-9 * output_interval):
                raise UserError(f"output interval {output_interval!r} s: must be a multiple of the step size {h!r} s")
        sink = sink if sink is not None else MemorySink()
        with tempfile.TemporaryDirectory(prefix="helifmu_master_") as tmp:
            work = Path(tmp)
            with zipfile.ZipFile(self.ssp) as z:
                z.extractall(work / "ssp")
            unknown = [n for n in self.model_exchange if n not in self.system.components]
            if unknown:
                raise UserError(f"--model-exchange {', '.join(unknown)}: no such component "
                                f"(components: {', '.join(self.system.components)})")
            missing = [f"{n} ({src})" for n, src in self.system.components.items() if not (work / "ssp" / src).is_file()]
            if missing:
                raise UserError(f"{self.ssp}: the FMU of {', '.join(missing)} is not in the archive")
            comps = [_Component(n, work / "ssp" / src, work / "fmus", n in self.model_exchange, self.tolerance)
                     for n, src in self.system.components.items()]
            if self.references is not None:
                player = next((c for c in comps if c.name == "References"), None)
                if player is None:
                    raise UserError(f"--references: the system has no component References "
                                    f"(components: {', '.join(self.system.components)})")
                player.table = read_table(self.references, player.md)
            engine = self.engine_for(comps, real_time)
            try:
                if engine == "compiled":
                    return self._simulate_compiled(comps, start, h, n_steps, progress, sink, every)
                for c in comps:
                    c.make_slave()
                return self._simulate(comps, start, h, n_steps, progress, sink, every, real_time)
            except FMICallException as e:   # an FMU refused a call: its own words
                c = next((c for c in comps if any(s >= fmi2Error for s, _ in c.log)), None)
                if c is None:
                    raise
                raise UserError(c.refusal(e)) from None
            finally:
                for c in comps:   # as far as each got; an error here must not hide the first
                    try:
                        if c.phase == "initialized" and c.slave is not None:
                            c.slave.terminate()
                    except FMICallException:
                        pass
                    if c.phase != "new" and c.slave is not None:
                        c.slave.freeInstance()
                shutil.rmtree(work, ignore_errors=True)

    def _wire(self, comps):
        index = {c.name: i for i, c in enumerate(comps)}
        for c in comps:
            by_source: dict[int, tuple[list[int], list[int]]] = {}
            for conn in self.system.connections:
                if conn.end_element == c.name:
                    src = index[conn.start_element]
                    outs, ins = by_source.setdefault(src, ([], []))
                    outs.append(comps[src].outputs.index(conn.start_connector))
                    ins.append(c.vr[conn.end_connector])
            c.sources = [(src, outs) for src, (outs, _) in by_source.items()]
            c.input_vrs = [vr for _, ins in by_source.values() for vr in ins]

    def engine_for(self, comps, real_time: bool = False) -> str:
        """The engine a run of *comps* takes (see the class's *engine*)."""
        from . import loop

        why = "Model Exchange" if self.model_exchange else "real-time pacing" if real_time else None
        if self.engine == "fmpy" or (self.engine == "auto" and (why or not loop.available())):
            return "fmpy"
        if why:
            raise UserError(f"engine compiled: not with {why} (use engine fmpy or auto)")
        if not loop.available():
            raise UserError(f"engine compiled: the C loop cannot be built here ({loop._error or 'not Linux'})")
        return "compiled"

    def parameter_calls(self, comps) -> list[tuple[int, int, float]]:
        """``(component index, value reference, value)`` of every parameter and start value
        to set, each checked: a name the system has, a variable that can be set."""
        by_name = {c.name: c for c in comps}
        index = {c.name: i for i, c in enumerate(comps)}
        calls = []
        for full, value in self.parameters.items():
            comp, _, var = full.partition(".")
            if comp not in by_name:
                raise UserError(f"{full}: no such variable in the system (components: {', '.join(sorted(by_name))})")
            if var not in by_name[comp].vr:
                settable = [v.name for v in by_name[comp].md.modelVariables if v.causality in ("parameter", "input")
                            or (v.causality == "output" and v.initial == "exact")]
                raise UserError(f"{full}: no such variable in the system (what {comp} can set: {', '.join(settable)})")
            if by_name[comp].md.modelVariables[by_name[comp].vr[var]].causality == "output" and \
                    by_name[comp].md.modelVariables[by_name[comp].vr[var]].initial != "exact":
                raise UserError(f"{full}: calculated by the FMU, it cannot be set")
            calls.append((index[comp], by_name[comp].vr[var], float(value)))
        return calls

    def _apply_parameters(self, comps):
        for i, vr, value in self.parameter_calls(comps):
            comps[i].slave.setReal([vr], [value])

    @staticmethod
    def _transfer(c, comps):
        if c.input_vrs:
            values = []
            for src, outs in c.sources:
                v = comps[src].values
                values += [v[i] for i in outs]
            c.slave.setReal(c.input_vrs, values)

    def _simulate_compiled(self, comps, start, h, n_steps, progress, sink, every):
        """:meth:`_simulate` with the inner loop in C: the same calls in the same order."""
        from .loop import LoopError

        t_wall = _time.perf_counter()
        self._wire(comps)
        gauss_seidel = self.ordering == "gauss-seidel"
        loop = loop_of(comps)
        for c in comps:
            c.phase = "compiled"   # the loop frees its own instances
        names = [f"{c.name}.{o}" for c in comps for o in c.outputs]
        stopped, parameters, initialized, rec = None, {}, False, None
        bar = _Progress(start, start + n_steps * h) if progress else None
        try:
            try:
                loop.setup(start, self.tolerance)
                for i, vr, value in self.parameter_calls(comps):
                    loop.set(i, [vr], [value])
                loop.initialize(gauss_seidel)
                initialized = True
                for i, c in enumerate(comps):
                    names_p = [v.name for v in c.md.modelVariables if v.causality == "parameter"]
                    if names_p and c.table is None:
                        parameters.update({f"{c.name}.{n}": v for n, v in
                                           zip(names_p, loop.get(i, [c.vr[n] for n in names_p]))})
                rec = Recorder(sink, names, n_steps, start, h, every)
                rec.first(loop.values())
                chunk = max(every, (2000 // every) * every)
                rows = np.empty((chunk, len(names)))
                for k0 in range(0, n_steps, chunk):
                    n = min(chunk, n_steps - k0)
                    try:
                        loop.run(start, h, k0, n, gauss_seidel, k0 > 0 or self.initial_exchange, rows=rows)
                    except LoopError as e:
                        if e.status != 2:
                            raise
                        t = start + (k0 + loop.done) * h
                        how = "terminateSimulation" if comps[e.component].fmi3 else "fmi2Discard"
                        stopped = (f"{comps[e.component].name} refused the step from t = {t!r} s ({how}): "
                                   f"the run ends there ({e.message})")
                        n = loop.done
                    rec.steps(k0, rows[:n])
                    if bar:
                        bar.update(start + (k0 + n) * h)
                    if stopped:
                        break
            except LoopError as e:
                if e.component < 0:
                    raise UserError(e.message) from None
                raise UserError(f"{comps[e.component].name}: {e.message or 'a call failed'}") from None
        finally:
            if bar:
                bar.close()
            if initialized:
                loop.terminate()
            spent = loop.step_times()
            loop.free()
            time, values, steps = rec.close() if rec is not None else (np.zeros(0), {}, None)
        return Result(time, values, _time.perf_counter() - t_wall, {c.name: spent[i] for i, c in enumerate(comps)},
                      stopped, None, parameters, "compiled", steps, rec.done if rec is not None else 0)

    def _simulate(self, comps, start, h, n_steps, progress, sink, every, real_time=False):
        t_wall = _time.perf_counter()
        self._wire(comps)
        for c in comps:
            c.instantiate()
            c.slave.setupExperiment(tolerance=self.tolerance, startTime=start)
        self._apply_parameters(comps)
        for c in comps:
            c.slave.enterInitializationMode()
        gauss_seidel = self.ordering == "gauss-seidel"
        for c in comps:
            if gauss_seidel:
                for other in comps:
                    other.read_outputs()
                self._transfer(c, comps)
            c.slave.exitInitializationMode()
            c.phase = "initialized"
        parameters = {}
        for c in comps:
            c.read_outputs()
            names_p = [v.name for v in c.md.modelVariables if v.causality == "parameter"]
            if names_p:
                parameters.update({f"{c.name}.{n}": v for n, v in
                                   zip(names_p, c.slave.getReal([c.vr[n] for n in names_p]))})
        names = [f"{c.name}.{o}" for c in comps for o in c.outputs]
        rec = Recorder(sink, names, n_steps, start, h, every)
        rec.first([v for c in comps for v in c.values])
        bar = _Progress(start, start + n_steps * h) if progress else None
        jacobi_started = self.initial_exchange
        clock = _time.perf_counter
        spent = [0.0] * len(comps)
        stopped = None
        pacer = _Pacer(h, n_steps) if real_time else None
        try:
            for k in range(n_steps):
                t = start + k * h
                if pacer:
                    pacer.begin(k)
                try:
                    if gauss_seidel:
                        for i, c in enumerate(comps):
                            self._transfer(c, comps)
                            t0 = clock()
                            c.slave.doStep(t, h)
                            spent[i] += clock() - t0
                            c.read_outputs()
                    else:
                        if jacobi_started:
                            for c in comps:
                                self._transfer(c, comps)
                        jacobi_started = True
                        for i, c in enumerate(comps):
                            t0 = clock()
                            c.slave.doStep(t, h)
                            spent[i] += clock() - t0
                        for c in comps:
                            c.read_outputs()
                except FMICallException as e:
                    if e.status != fmi2Discard:
                        raise
                    # an FMU refused the step (its log says why): the run ends at t, cleanly
                    how = "terminateSimulation" if e.function == "fmi3DoStep" else "fmi2Discard"
                    stopped = (f"{c.name} refused the step from t = {t!r} s ({how}): the run ends "
                               f"there ({c.refusal(e).split(': ', 1)[1]})")
                    break
                rec.step(k, [v for c in comps for v in c.values])
                if pacer:
                    pacer.end(k)
                if bar:
                    bar.update(t + h)
        finally:
            if bar:
                bar.close()
            time, values, steps = rec.close()
        return Result(time, values, _time.perf_counter() - t_wall,
                      {c.name: spent[i] for i, c in enumerate(comps)}, stopped, pacer.report() if pacer else None,
                      parameters, "fmpy", steps, rec.done)


def whole_steps(start: float, stop: float, h: float) -> int:
    """The number of steps of *h* from *start* to *stop*; a :class:`UserError` if *h* does not
    divide the span (within 1e-9 relative)."""
    n_steps = int(round((stop - start) / h))
    if n_steps >= 1 and abs(n_steps * h - (stop - start)) > 1e-9 * max(1.0, abs(stop - start)):
        raise UserError(f"step size {h!r} s does not divide the run from {start!r} to {stop!r} s "
                        f"({(stop - start) / h:.2f} steps): choose one that does, or another stop time")
    return n_steps


def loop_of(comps, record=None):
    """A :class:`helifmu.loop.CompiledLoop` of *comps* (wired by :meth:`Master._wire`):
    every output read after each step, those named in *record* (``Component.variable``,
    default: all) recorded."""
    from .loop import CompiledLoop

    offsets = np.cumsum([0] + [len(c.output_vrs) for c in comps])
    names = [f"{c.name}.{o}" for c in comps for o in c.outputs]
    inputs = []
    for c in comps:
        sources = [int(offsets[src]) + i for src, outs in c.sources for i in outs]
        inputs.append(list(zip(c.input_vrs, sources)))
    specs = [{"name": c.name, "table": c.table} if c.table is not None else
             {"name": c.name, "binary": c.binary(), "version": 3 if c.fmi3 else 2, "guid": c.md.guid,
              "resources": str(Path(c.dir, "resources")) + os.sep if c.fmi3 else Path(c.dir, "resources").as_uri()}
             for c in comps]
    indices = list(range(len(names))) if record is None else [names.index(n) for n in record]
    return CompiledLoop(specs, [c.output_vrs for c in comps], inputs, indices)


class _Pacer:
    """Real-time pacing: step k may not end before k + 1 steps of wall time from the start.
    The task execution time of a step (its FMI calls and recording, before any wait) is
    measured; a step whose task execution time exceeds the step size is an overrun. A step
    that ends after its deadline (an overrun, or earlier ones that ran late) starts the next
    at once: the loop catches up instead of drifting. The jitter is how late each wait
    wakes up after its deadline."""

    def __init__(self, h: float, n_steps: int):
        self.h, self.t0, self.tet, self.overruns = h, _time.perf_counter(), np.empty(n_steps), 0
        self.late = np.zeros(n_steps)
        self.k = 0

    def begin(self, k):
        self.started = _time.perf_counter()

    def end(self, k):
        now = _time.perf_counter()
        self.tet[k], self.k = now - self.started, k + 1
        if self.tet[k] > self.h:
            self.overruns += 1
        deadline = self.t0 + (k + 1) * self.h
        if now > deadline:
            return
        while True:   # sleep most of the way, then wait out the rest
            left = deadline - _time.perf_counter()
            if left <= 0:
                break
            _time.sleep(left - 0.0005 if left > 0.001 else 0)
        self.late[k] = _time.perf_counter() - deadline

    def report(self) -> dict:
        tet, late = self.tet[:self.k], self.late[:self.k]
        return {"steps": int(self.k), "step_size_s": self.h, "wall_time_s": _time.perf_counter() - self.t0,
                "tet_mean_s": float(tet.mean()) if len(tet) else 0.0,
                "tet_p99_s": float(np.percentile(tet, 99)) if len(tet) else 0.0,
                "tet_max_s": float(tet.max()) if len(tet) else 0.0, "overruns": int(self.overruns),
                "jitter_mean_s": float(late.mean()) if len(late) else 0.0,
                "jitter_max_s": float(late.max()) if len(late) else 0.0}


class _Progress:
    """One line on stderr, from the first second on: simulated time, rate, time left."""

    def __init__(self, start: float, stop: float):
        self.start, self.stop = start, stop
        self.t0 = self.shown = _time.perf_counter()
        self.t = start
        self.tty = sys.stderr.isatty()

    def update(self, t: float, final: bool = False):
        self.t = t
        now = _time.perf_counter()
        wait = 0.2 if self.tty else (1.0 if self.shown == self.t0 else 10.0)   # a log: after 1 s, then every 10 s
        if not final and now - self.shown < wait:
            return
        self.shown = now
        done = (t - self.start) / (self.stop - self.start)
        rate = (t - self.start) / max(now - self.t0, 1e-9)
        left = (self.stop - t) / rate if rate > 0 else float("inf")
        line = (f"[{'#' * int(30 * done)}{'.' * (30 - int(30 * done))}] {100 * done:5.1f}%  t = {t:.2f} s of "
                f"{self.stop:g} s  {rate:.0f}x real time  {left:.0f} s left")
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def close(self):
        if self.shown == self.t0 and self.t <= self.start:   # nothing ran (an error before the first step)
            return
        self.update(self.t, final=True)
        if self.tty:
            sys.stderr.write("\n")


def main(argv=None) -> int:
    """``helifmu-loop`` (:mod:`helifmu.loopcli`)."""
    from .cli import run
    from .loopcli import run_loop
    return run("helifmu-loop", run_loop, argv)


if __name__ == "__main__":
    sys.exit(main())
