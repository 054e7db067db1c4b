"""Read a pythonfmu slave (build time): its script imported under a private name, its one
``Fmi2Slave`` subclass instantiated once as pythonfmu does, its registered variables mapped
to a :class:`helifmu.variables.Table` and checked against the rules of FMI 2.0 (section
2.2.7): each mistake a :class:`helifmu.errors.UserError` of one line naming the variable and
the rule.

Where the slave leaves variability unset, FMI 2.0's default is ``continuous``, which only a
Real input, output or local may be: a parameter (and a calculated parameter) then gets
``fixed``, an Integer, Boolean or String input, output or local ``discrete`` (the README says
so). Causality unset is FMI's default, ``local``.
"""
from __future__ import annotations

import importlib.util
import inspect
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from ..variables import UNITS, Table, Variable
from .adapter import INT32, slave_type

#: FMI 2.0 section 2.2.7, the table of causality and variability: for each combination
#: allowed, the values initial may take (the first is the default; none: no initial).
INITIAL = {
    ("constant", "output"): ("exact",), ("constant", "local"): ("exact",),
    ("fixed", "parameter"): ("exact",), ("tunable", "parameter"): ("exact",),
    **{(v, c): ("calculated", "approx") for v in ("fixed", "tunable") for c in ("calculatedParameter", "local")},
    ("discrete", "input"): (), ("continuous", "input"): (),
    **{(v, c): ("calculated", "exact", "approx") for v in ("discrete", "continuous") for c in ("output", "local")},
}
#: What each causality may be, for the message when the combination is not in :data:`INITIAL`.
ALLOWED = {"parameter": "fixed or tunable", "calculatedParameter": "fixed or tunable",
           "input": "discrete or continuous (a Real), discrete (an Integer, Boolean or String)",
           "output": "constant, discrete or continuous (a fixed or tunable result is a calculatedParameter)",
           "local": "any variability"}


@dataclass(frozen=True)
class Slave:
    """What the build knows of a slave: its class, its variables (value reference = index,
    pythonfmu's order of registration), its modelDescription's attributes and experiment."""

    cls: type
    name: str
    table: Table
    info: dict
    description: str
    experiment: dict
    module: str


def import_script(script: Path, private: str):
    """The module of *script* under the name *private*, its folder on sys.path while it is
    imported (its own modules, as pythonfmu's builder allows)."""
    spec = importlib.util.spec_from_file_location(private, script)
    if spec is None:
        raise UserError(f"{script}: not a Python script (it must end in .py)")
    module = importlib.util.module_from_spec(spec)
    folder = str(script.parent.resolve())
    sys.path.insert(0, folder)
    sys.modules[private] = module
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        raise UserError(f"{script}: importing it raised {type(e).__name__}: {e}") from e
    finally:
        sys.path.remove(folder)
        sys.modules.pop(private, None)
    return module


def find_class(module, script: Path, name: str | None = None) -> type:
    """The script's one Fmi2Slave subclass (defined in it, not abstract), or the one called
    *name*."""
    from pythonfmu import Fmi2Slave

    found = {n: c for n, c in vars(module).items()
             if inspect.isclass(c) and issubclass(c, Fmi2Slave) and c is not Fmi2Slave and not inspect.isabstract(c)}
    own = {n: c for n, c in found.items() if c.__module__ == module.__name__} or found
    if name is not None:
        if name not in found:
            raise UserError(f"{script}: --class {name}: no Fmi2Slave subclass of that name in it "
                            f"(it has {', '.join(sorted(found)) or 'none'})")
        return found[name]
    if not own:
        raise UserError(f"{script}: no subclass of pythonfmu.Fmi2Slave in it (define one: class MySlave(Fmi2Slave))")
    if len(own) > 1:
        raise UserError(f"{script}: several Fmi2Slave subclasses: {', '.join(sorted(own))}; choose one with "
                        "--class NAME")
    return next(iter(own.values()))


def _a(word: str) -> str:
    return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"


def _start(var, kind: str, causality: str):
    """The start value through the getter, as pythonfmu reads it, checked for its type."""
    try:
        x = var.getter()
    except Exception as e:
        raise UserError(f"{var.name}: {_a(causality)} needs a start value, but its getter raised "
                        f"{type(e).__name__}: {e}") from e
    if kind == "Real":
        if not isinstance(x, (int, float)) and not hasattr(x, "__float__") or not math.isfinite(float(x)):
            raise UserError(f"{var.name}: start value {x!r} is not a finite Real")
        return float(x)
    if kind == "Integer":
        if isinstance(x, float) and not x.is_integer() or not isinstance(x, (int, float)) or \
                not INT32[0] <= int(x) <= INT32[1]:
            raise UserError(f"{var.name}: start value {x!r} is not an Integer in the int32 range")
        return int(x)
    if kind == "Boolean":
        return bool(x)
    text = str(x)
    if "\0" in text:
        raise UserError(f"{var.name}: a String start value with a NUL character")
    return text


def variable(var) -> Variable:
    """The :class:`Variable` of a registered pythonfmu variable, checked (FMI 2.0 2.2.7)."""
    kind = slave_type(var)
    name = var.name
    causality = var.causality.name if var.causality is not None else "local"
    given = var.variability.name if var.variability is not None else None
    variability = given or ("fixed" if causality in ("parameter", "calculatedParameter") else
                            "continuous" if kind == "Real" else "discrete")
    if variability == "continuous" and kind != "Real":
        raise UserError(f"{name}: an {kind} cannot have variability continuous (FMI 2.0 section 2.2.7: only Real "
                        "variables are continuous; use Fmi2Variability.discrete)")
    if (variability, causality) not in INITIAL:
        raise UserError(f"{name}: {_a(causality)} cannot have variability {variability} (FMI 2.0 section 2.2.7: "
                        f"{_a(causality)} is {ALLOWED[causality]})")
    allowed = INITIAL[variability, causality]
    initial = var.initial.name if var.initial is not None else (allowed[0] if allowed else None)
    if initial is not None and initial not in allowed:
        raise UserError(f"{name}: initial={initial} is not allowed for a {variability} {causality} (FMI 2.0 section "
                        f"2.2.7: {'initial must be one of ' + ', '.join(allowed) if allowed else 'no initial'})")
    if causality in ("parameter", "input") and var.setter is None:
        raise UserError(f"{name}: {_a(causality)} needs a setter (the attribute did not exist when it was registered, "
                        "or pass setter=)")
    needs_start = initial in ("exact", "approx") or causality in ("input", "parameter") or variability == "constant"
    start = _start(var, kind, causality) if needs_start else None
    unit = getattr(var, "unit", None) or ""
    if unit and (kind != "Real" or unit not in UNITS):
        raise UserError(f"{name}: unit {unit!r} unknown to helifmu (known: {', '.join(UNITS)})")
    return Variable(name, causality, variability, unit if kind == "Real" else "1", var.description or "", start,
                    initial, type=kind)


def _attribute(cls, instance, attr):
    """As pythonfmu's to_xml: the class's attribute, else the instance's."""
    return getattr(cls, attr, getattr(instance, attr, None))


def read_slave(script: Path, class_name: str | None, resources: Path) -> Slave:
    """The slave of *script* (its class *class_name* if given), instantiated once with
    *resources* (a folder laid out as the FMU's resources/)."""
    script = Path(script)
    if not script.is_file():
        raise UserError(f"{script}: no such file")
    if script.suffix != ".py":
        raise UserError(f"{script}: not a Python script (it must end in .py)")
    module = import_script(script, f"_helifmu_export_{script.stem}")
    cls = find_class(module, script, class_name)
    sys.path.insert(0, str(resources))
    try:
        instance = cls(instance_name="helifmu-export", resources=str(resources), visible=False)
    except Exception as e:
        raise UserError(f"{cls.__name__}(instance_name=..., resources=...) raised {type(e).__name__}: {e}") from e
    finally:
        sys.path.remove(str(resources))
    name = instance.modelName or cls.__name__
    if not re.fullmatch(r"[A-Za-z_]\w*", name):
        raise UserError(f"{cls.__name__}: modelName {name!r} must be a C identifier (it names the FMU's binary)")
    variables = [variable(v) for v in instance.vars.values()]
    if not variables:
        raise UserError(f"{cls.__name__} registers no variable: an exported FMU needs at least one "
                        "(self.register_variable in __init__)")
    names = [v.name for v in variables]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise UserError(f"{cls.__name__}: variable {twice[0]} is registered twice (FMI 2.0: names are unique)")
    info = {a: str(x) for a in ("author", "version", "copyright", "license")
            if (x := _attribute(cls, instance, a)) is not None}
    experiment = _attribute(cls, instance, "default_experiment")
    fields = {"startTime": "start_time", "stopTime": "stop_time", "stepSize": "step_size", "tolerance": "tolerance"}
    experiment = {k: float(getattr(experiment, f)) for k, f in fields.items()
                  if experiment is not None and getattr(experiment, f, None) is not None}
    description = _attribute(cls, instance, "description")
    return Slave(cls, name, Table(tuple(variables)), info, "" if description is None else str(description),
                 experiment, script.stem)
