"""A fixed-step co-simulation master on fmpy's FMU2Slave, driven by an SSP 1.0 file.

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

import argparse
import shutil
import sys
import tempfile
import time as _time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard

from .ssp import System, read_ssp

ORDERINGS = ("gauss-seidel", "jacobi")


@dataclass
class Result:
    """Time and the recorded outputs ``Component.variable`` of a run."""

    time: np.ndarray
    values: dict[str, np.ndarray]
    wall_time: float
    step_times: dict[str, float] | None = None   # wall time in each component's doStep
    stopped: str | None = None   # why the run ended before the stop time (an FMU refused a step)

    def __getitem__(self, name):
        return self.time if name == "time" else self.values[name]

    def to_csv(self, path: Path) -> Path:
        names = list(self.values)
        data = np.column_stack([self.time, *(self.values[n] for n in names)])
        np.savetxt(path, data, delimiter=",", header=",".join(["time", *names]), comments="",
                   fmt="%.17g")
        return Path(path)


class _Component:
    def __init__(self, name: str, fmu: Path, workdir: Path):
        self.name = name
        self.md = read_model_description(str(fmu))
        self.dir = extract(str(fmu), unzipdir=str(workdir / name))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.output_vrs = [self.vr[n] for n in self.outputs]
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.values: list[float] = []
        self.phase = "new"  # new, instantiated, initialized: what the cleanup must undo
        self.sources: list[tuple[int, list[int]]] = []  # (component index, output indices)
        self.input_vrs: list[int] = []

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
    """

    def __init__(self, ssp, step_size: float = 0.01, ordering: str = "gauss-seidel",
                 parameter_set: str | None = None, values: dict | None = None,
                 tolerance: float | None = None, initial_exchange: bool = True):
        self.initial_exchange = initial_exchange
        if ordering not in ORDERINGS:
            raise ValueError(f"ordering {ordering!r}: choose one of {', '.join(ORDERINGS)}")
        if not step_size > 0.0:
            raise ValueError(f"step_size = {step_size!r}: must be positive")
        self.ssp = Path(ssp)
        self.system: System = read_ssp(self.ssp)
        self.step_size, self.ordering, self.tolerance = step_size, ordering, tolerance
        name = parameter_set if parameter_set is not None else self.system.default_set
        if name is not None and name not in self.system.parameter_sets:
            raise ValueError(f"parameter set {name!r} is not in {self.ssp} "
                             f"(it has {', '.join(self.system.parameter_sets)})")
        self.parameters = {**(self.system.parameter_sets.get(name, {}) if name else {}), **(values or {})}

    def run(self, stop_time: float | None = None, progress: bool = False) -> Result:
        """Simulate from the system's start time to *stop_time* (default: the SSD's)."""
        stop = stop_time if stop_time is not None else self.system.stop_time
        if stop is None:
            raise ValueError("no stop time: give one, the SSP has no DefaultExperiment stopTime")
        start, h = self.system.start_time, self.step_size
        n_steps = int(round((stop - start) / h))
        with tempfile.TemporaryDirectory(prefix="helifmu_master_") as tmp:
            work = Path(tmp)
            with zipfile.ZipFile(self.ssp) as z:
                z.extractall(work / "ssp")
            comps = [_Component(n, work / "ssp" / src, work / "fmus")
                     for n, src in self.system.components.items()]
            try:
                return self._simulate(comps, start, h, n_steps, progress)
            finally:
                for c in comps:   # as far as each got; an error here must not hide the first
                    try:
                        if c.phase == "initialized":
                            c.slave.terminate()
                    except FMICallException:
                        pass
                    if c.phase != "new":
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

    def _apply_parameters(self, comps):
        by_name = {c.name: c for c in comps}
        for full, value in self.parameters.items():
            comp, _, var = full.partition(".")
            if comp not in by_name or var not in by_name[comp].vr:
                raise ValueError(f"{full}: no such variable in the system")
            by_name[comp].slave.setReal([by_name[comp].vr[var]], [float(value)])

    @staticmethod
    def _transfer(c, comps):
        if c.input_vrs:
            values = []
            for src, outs in c.sources:
                v = comps[src].values
                values += [v[i] for i in outs]
            c.slave.setReal(c.input_vrs, values)

    def _simulate(self, comps, start, h, n_steps, progress):
        t_wall = _time.perf_counter()
        self._wire(comps)
        for c in comps:
            c.slave.instantiate()
            c.phase = "instantiated"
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
        for c in comps:
            c.read_outputs()
        names = [f"{c.name}.{o}" for c in comps for o in c.outputs]
        rows = np.empty((n_steps + 1, len(names)))
        rows[0] = [v for c in comps for v in c.values]
        times = start + h * np.arange(n_steps + 1)
        bar = _Progress(n_steps) if progress else None
        jacobi_started = self.initial_exchange
        clock = _time.perf_counter
        spent = [0.0] * len(comps)
        stopped, done = None, n_steps
        for k in range(n_steps):
            t = start + k * h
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
                stopped = f"{c.name} refused the step from t = {t!r} s (fmi2Discard): the run ends there"
                done = k
                break
            rows[k + 1] = [v for c in comps for v in c.values]
            if bar:
                bar.update(k + 1, t + h)
        if bar:
            bar.close()
        return Result(times[:done + 1], {n: rows[:done + 1, i] for i, n in enumerate(names)},
                      _time.perf_counter() - t_wall, {c.name: spent[i] for i, c in enumerate(comps)}, stopped)


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, width: int = 40):
        self.total, self.width, self.last = total, width, -1
        self.tty = sys.stderr.isatty()

    def update(self, done: int, t: float):
        percent = 100 * done // self.total
        if percent == self.last:
            return
        self.last = percent
        filled = self.width * done // self.total
        line = f"[{'#' * filled}{'.' * (self.width - filled)}] {percent:3d}%  t = {t:.2f} s"
        if self.tty:
            sys.stderr.write("\r" + line)
        elif percent % 10 == 0:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self):
        if self.tty:
            sys.stderr.write("\n")


def plot(result: Result, path: Path, title: str = "") -> Path:
    """PNG of q1..q6 against the references and of the six Helicopter inputs."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.time
    fig, axes = plt.subplots(4, 3, figsize=(14, 11), sharex=True)
    states = [("q1", "m", "q1_ref"), ("q2", "m", "q2_ref"), ("q3", "m", "q3_ref"),
              ("q4", "rad", None), ("q5", "rad", None), ("q6", "rad", "q6_ref")]
    for ax, (name, unit, ref) in zip(axes[:2].flat, states):
        ax.plot(t, result[f"Helicopter.{name}"], label=name)
        if ref and f"References.{ref}" in result.values:
            ax.plot(t, result[f"References.{ref}"], "--", label=ref)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
    inputs = [("f_MR3", "N"), ("t_MR1", "N.m"), ("t_MR2", "N.m"),
              ("t_MR3", "N.m"), ("f_TR2", "N"), ("t_TR2", "N.m")]
    for ax, (name, unit) in zip(axes[2:].flat, inputs):
        ax.plot(t, result[f"Controller.{name}"], color="C2")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title or "Helicopter closed loop")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="helifmu-loop",
        description="Run an SSP system (default: the helicopter closed loop) with a fixed-step "
                    "co-simulation master on fmpy; write the results as CSV and a PNG plot.")
    repo_models = Path(__file__).resolve().parents[2] / "models"
    ap.add_argument("ssp", type=Path, nargs="?", default=repo_models / "HelicopterLoop.ssp")
    ap.add_argument("--stop-time", type=float, help="end time in s (default: the SSP's)")
    ap.add_argument("--step-size", type=float, default=0.01, help="communication step in s")
    ap.add_argument("--ordering", choices=ORDERINGS, default="gauss-seidel")
    ap.add_argument("--parameter-set", help="a parameter set of the SSP (default: the bound one)")
    ap.add_argument("--set", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                    help="a parameter or start value, e.g. --set Controller.Kp_xy 3")
    ap.add_argument("--tolerance", type=float, help="relative tolerance for every FMU")
    ap.add_argument("--no-initial-exchange", action="store_true",
                    help="jacobi: keep the inputs' start values for the first step (as fmpy.ssp)")
    ap.add_argument("-o", "--output", type=Path, help="results CSV (default: models/results/<ssp>.csv, "
                    "the SSP's folder under models/ kept)")
    ap.add_argument("--plot", type=Path, help="PNG plot (default: beside the CSV)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if not args.ssp.exists():
        ap.error(f"{args.ssp} not found: run python build_fmu.py first")
    values = {}
    for name, value in args.set:
        try:
            values[name] = float(value)
        except ValueError:
            ap.error(f"--set {name} {value}: the value must be a number")
    master = Master(args.ssp, args.step_size, args.ordering, args.parameter_set, values,
                    args.tolerance, initial_exchange=not args.no_initial_exchange)
    result = master.run(args.stop_time, progress=not args.no_progress)
    try:   # models/native/HelicopterLoop.ssp -> models/results/native/HelicopterLoop.csv
        name = args.ssp.resolve().relative_to(repo_models.resolve()).with_suffix(".csv")
    except ValueError:
        name = Path(f"{args.ssp.stem}.csv")
    out = args.output or repo_models / "results" / name
    out.parent.mkdir(parents=True, exist_ok=True)
    result.to_csv(out)
    png = plot(result, args.plot or out.with_suffix(".png"),
               f"{name.with_suffix('')}, {args.ordering}, step {args.step_size} s")
    if result.stopped:
        print(f"helifmu-loop: {result.stopped}", file=sys.stderr)
    span = result.time[-1] - result.time[0]
    print(f"{len(result.time) - 1} steps of {args.step_size} s in {result.wall_time:.2f} s wall "
          f"time ({span / result.wall_time:.0f}x real time)\nresults: {out}\nplot:    {png}")
    return 1 if result.stopped else 0


if __name__ == "__main__":
    sys.exit(main())
