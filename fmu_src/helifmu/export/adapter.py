"""The hooks of an exported pythonfmu slave (``helifmu-export``): what ``runtime/python.h``
and ``runtime/slave.h`` call, over one instance of the slave's ``Fmi2Slave`` subclass.

The runtime (``runtime.h``) keeps the values ``v`` by value reference (Real, Integer and
Boolean as doubles) and checks every call; this adapter keeps the slave in step with it:
before each of the slave's methods it pushes the values the host set (through the slave's
setters, only those that changed), after each it pulls every getter into ``v`` in one pass
(Strings into :attr:`SlaveAdapter.strings`, as UTF-8). A hook returns ``""`` when done, else
a message (for ``do_step``: the step is discarded). An exception of the slave's reaches the
runtime as it is: fmi2Error with its type and text, the interpreter intact.

Standard library only (and pythonfmu, the host's or the one bundled): this module runs inside
the FMU.
"""
from __future__ import annotations

import importlib.util
import json
import math
import os
import sys
from array import array

#: The file in resources/ that says what the build exported.
SPEC = "helifmu-slave.json"
TYPES = ("Real", "Integer", "Boolean", "String")
INT32 = (-2 ** 31, 2 ** 31 - 1)

_classes: dict = {}


def slave_type(var) -> str:
    """The FMI type of a pythonfmu ScalarVariable: the first of :data:`TYPES` in its classes."""
    for cls in type(var).__mro__:
        if cls.__name__ in TYPES:
            return cls.__name__
    raise TypeError(f"{var!r} is not a pythonfmu Real, Integer, Boolean or String")


def load_class(resources: str, spec: dict):
    """The slave's class from the script in *resources* (imported once per extraction, under
    a private name); *resources* and then ``helifmu/vendor`` in it are put on sys.path after
    the host's own entries, so that the script finds its project files and, where the host
    has no pythonfmu, the bundled one."""
    script = os.path.join(resources, spec["script"])
    key = (script, spec["class"])
    if key not in _classes:
        for folder in (resources, os.path.join(resources, "helifmu", "vendor")):   # the bundled pythonfmu last
            if folder not in sys.path:
                sys.path.append(folder)
        name = f"_helifmu_slave_{abs(hash(script)):x}_{spec['module']}"
        loader = importlib.util.spec_from_file_location(name, script)
        module = importlib.util.module_from_spec(loader)
        sys.modules[name] = module
        try:
            loader.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
        _classes[key] = getattr(module, spec["class"])
    return _classes[key]


def blame(e: BaseException, what: str) -> BaseException:
    """*e* as an exception of its type whose text starts with *what* (the getter, the setter
    or the method that raised), or *e* itself where its type cannot be made so."""
    try:
        new = type(e)(f"{what}: {e}")
    except Exception:
        return e
    new.__cause__ = e
    return new


def _convert(kind: str, x):
    return {"Real": float, "Integer": int, "Boolean": bool}[kind](x)


def _same(a: float, b: float) -> bool:
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


class SlaveAdapter:
    """The runtime's hooks over one slave, made as pythonfmu makes it:
    ``cls(instance_name=..., resources=..., visible=...)``."""

    def __init__(self, resources: str, instance_name: str = "", visible: bool = False, **kwargs):
        with open(os.path.join(resources, SPEC), encoding="utf-8") as f:
            self.spec = json.load(f)
        self.resources, self.instance_name, self.visible = resources, instance_name, visible
        self.cls = load_class(resources, self.spec)
        self.kinds = [kind for _, kind in self.spec["variables"]]
        # the Reals, Integers and Booleans the host may set (the runtime refuses the others)
        self._settable = self.spec["settable"]
        self._reals, self._integers, self._booleans, self._strings = (
            [vr for vr, k in enumerate(self.kinds) if k == kind] for kind in TYPES)
        self._v = bytearray(8 * len(self.kinds))
        self._w = bytearray(8)
        self.v = memoryview(self._v).cast("d")
        self._new_slave()

    def close(self):
        """The slave let go: pythonfmu's getters and setters close over their variable and
        the slave, cycles that only the garbage collector would break; without them the
        slave is freed now (fmi2FreeInstance, fmi2Reset)."""
        old = getattr(self, "slave", None)
        for var in getattr(self, "vars", ()):
            var.getter = var.setter = None   # each closes over its variable and the slave
        if old is not None and isinstance(getattr(old, "vars", None), dict):
            old.vars.clear()
        self.slave, self.vars = None, []

    def _new_slave(self):
        slave = self.cls(instance_name=self.instance_name, resources=self.resources, visible=self.visible)
        variables = list(slave.vars.values())
        found = [[v.name, slave_type(v)] for v in variables]
        if found != self.spec["variables"]:
            raise RuntimeError(f"{self.spec['class']} registers other variables than when it was exported "
                               f"({len(found)} instead of {len(self.kinds)}, or other names or types)")
        self.close()
        self.slave, self.vars = slave, variables

        self.strings: dict[int, bytearray] = {}
        self._staged: dict[int, str] = {}
        self._synced = [0.0] * len(variables)   # what the slave holds, as pulled last
        self._pull()

    # ---- the slave's values ------------------------------------------------------------
    def _pull(self, step: bool = False):
        """Every getter into v (Strings into :attr:`strings`), in one pass; a value that is
        not of its type is an exception naming the variable. After a step, a Real that is
        not finite is left to the runtime (fmi2Discard)."""
        try:
            values = [var.getter() for var in self.vars]
        except Exception:
            for var in self.vars:   # which one: call them again, one by one
                try:
                    var.getter()
                except Exception as e:
                    raise blame(e, f"the getter of {var.name}") from e
            raise
        out = [0.0] * len(values)
        for vr in self._reals:
            out[vr] = x = float(values[vr])
            if not step and not math.isfinite(x):
                raise ValueError(f"{self.vars[vr].name} = {x!r}: the getter gave a value that is not finite")
        for vr in self._integers:
            x = values[vr]
            if isinstance(x, float) and not x.is_integer() or not INT32[0] <= int(x) <= INT32[1]:
                raise ValueError(f"{self.vars[vr].name} = {x!r}: not an fmi2Integer (an integer in the int32 range)")
            out[vr] = float(int(x))
        for vr in self._booleans:
            out[vr] = 1.0 if values[vr] else 0.0
        strings = {}
        for vr in self._strings:
            text = str(values[vr])
            if "\0" in text:
                raise ValueError(f"{self.vars[vr].name}: a String with a NUL character cannot be passed to the host")
            strings[vr] = bytearray(text.encode("utf-8") + b"\0")
        self.v[:] = array("d", out)
        self.strings = strings
        self._synced = out

    def _set(self, vr: int, value):
        var = self.vars[vr]
        if var.setter is None:
            raise AttributeError(f"{var.name} has no setter in {self.spec['class']}: it cannot be set")
        try:
            var.setter(value)
        except Exception as e:
            raise blame(e, f"the setter of {var.name}") from e

    def _push(self) -> list[int]:
        """The values the host set (those that differ from the last pull) into the slave:
        their value references; when a setter raises, those already set are set back."""
        done = []
        v, synced = self.v, self._synced
        try:
            for vr in self._settable:
                if v[vr] != synced[vr] or not _same(v[vr], synced[vr]):
                    self._set(vr, _convert(self.kinds[vr], v[vr]))
                    done.append(vr)
        except BaseException:
            self._set_back(done)
            raise
        return done

    def _set_back(self, done):
        """The variables *done* set back to what the slave had (a refused set changes nothing)."""
        for vr in done:
            try:
                self._set(vr, _convert(self.kinds[vr], self._synced[vr]))
            except Exception:
                pass

    def _around(self, method, *args, step=False, blamed=False):
        """The values pushed, *method* called, the getters pulled; *blamed*: an exception of
        the method names it (where the runtime's hook has another name)."""
        self._push()
        try:
            result = method(*args)
        except Exception as e:
            if not blamed:
                raise
            raise blame(e, f"{self.spec['class']}.{method.__name__}") from e
        self._pull(step)
        return result

    # ---- the runtime's hooks -------------------------------------------------------------
    def update_calculated(self) -> str:
        self._pull()
        return ""

    def started(self, start_time: float) -> str:
        return ""

    def setup_experiment(self, tol_defined: int, tolerance: float, start: float, stop_defined: int,
                         stop: float) -> str:
        self._around(self.slave.setup_experiment, start, stop if stop_defined else None,
                     tolerance if tol_defined else None)
        return ""

    def enter_initialization_mode(self) -> str:
        self._around(self.slave.enter_initialization_mode)
        return ""

    def initialize(self, tolerance: float) -> str:
        self._around(self.slave.exit_initialization_mode, blamed=True)
        return ""

    def set_and_get(self) -> str:
        """After a set: the new values in, every getter out; if a getter raises, the values
        are set back (the runtime keeps the old ones)."""
        done = self._push()
        try:
            self._pull()
        except BaseException:
            self._set_back(done)
            raise
        return ""

    tuned = set_and_get

    def do_step(self, t: float, h: float, tolerance: float) -> str:
        if self._around(self.slave.do_step, t, h, step=True):
            return ""
        return f"{self.spec['class']}.do_step({t!r}, {h!r}) returned {False!r}: the step is not done"

    def terminate(self) -> str:
        self._around(self.slave.terminate)
        return ""

    def reset(self) -> str:
        """fmi2Reset: a new slave, as pythonfmu makes one."""
        self._new_slave()
        return ""

    def restored(self, stepping: int, tolerance: float) -> str:
        return ""

    # ---- Strings ------------------------------------------------------------------------
    def stage_string(self, vr: int, text: str) -> str:
        self._staged[vr] = text
        return ""

    def commit_strings(self, apply: int) -> str:
        """The staged strings through the setters (all or none), or dropped."""
        staged, self._staged = self._staged, {}
        if not apply:
            return ""
        old = {vr: self.vars[vr].getter() for vr in staged}
        try:
            self._push()
            for vr, text in staged.items():
                self._set(vr, text)
        except BaseException:
            for vr, text in old.items():
                try:
                    self._set(vr, text)
                except Exception:
                    pass
            raise
        self._pull()
        return ""

    def get_string(self, vr: int) -> bytearray:
        return self.strings[vr]

    # ---- FMU states: pythonfmu's own hooks -------------------------------------------------
    def save_state(self) -> bytearray:
        return bytearray(self.slave._fmu_state_to_bytes(self.slave._get_fmu_state()))

    def check_state(self, blob: bytearray) -> str:
        self.slave._fmu_state_from_bytes(bytes(blob))
        return ""

    def load_state(self, blob: bytearray) -> str:
        """The slave's state from *blob*; if the slave cannot take it, it is given back the
        state it had and the exception goes on (the instance stays as it was)."""
        state = self.slave._fmu_state_from_bytes(bytes(blob))
        backup = self.slave._get_fmu_state()
        try:
            self.slave._set_fmu_state(state)
            self._pull()
        except BaseException:
            try:
                self.slave._set_fmu_state(backup)
                self._pull()
            except Exception:
                pass
            raise
        return ""

    # ---- the slave's log ------------------------------------------------------------------
    def next_log(self) -> str:
        """The oldest message of the slave's log_queue as ``"<status digit><text>"``, or ""."""
        queue = getattr(self.slave, "log_queue", None)
        if not queue:
            return ""
        message = queue.pop(0)
        status = int(getattr(message, "status", 0))
        return f"{min(max(status, 0), 4)}{getattr(message, 'msg', message)}"
