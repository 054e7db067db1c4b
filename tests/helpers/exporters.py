"""What an FMU does with a bad resource folder, a bad FMU state and an exception in its slave,
called raw (:class:`tests.helpers.raw_host.RawFMU`): the probes of ``tests/pythonfmu/``, each
meant to run in a new process (:func:`tests.helpers.raw_host.in_new_process`), since stock
pythonfmu's binary may crash its host. Each returns Python literals: whether the instance
was made, the statuses of the calls, the messages logged; and notes each call's status and
the messages so far in ``<work>/calls.txt`` as it goes, which is what is left of a run that
crashed (:func:`calls`).
"""
from __future__ import annotations

import ctypes
import shutil
import zipfile
from pathlib import Path

from tests.helpers.raw_host import RawFMU, file_uri

#: A folder name that breaks hosts which do not decode resource URIs.
AWKWARD = "Jürgen #%1 ä"
#: What the exception probe appends to the References' slave of an extracted FMU.
RAISING = ("\n\ndef _raise(self, *args):\n    raise ZeroDivisionError('probe: do_step raised')\n\n\n"
           "References.do_step = _raise\n")


def _note(raw: RawFMU, work: str, call: str, status) -> None:
    with open(Path(work) / "calls.txt", "a", encoding="utf-8") as f:
        f.write(f"{call}: {status}\n" + "".join(f"  log: {m}\n" for _, m in raw.log))
    raw.log.clear()


def calls(work: str) -> str:
    """What the probe run in *work* noted, call by call."""
    path = Path(work) / "calls.txt"
    return path.read_text(encoding="utf-8") if path.is_file() else ""


def extract(fmu: str, folder: str) -> str:
    """*fmu* unzipped into *folder* (made), its path."""
    Path(folder).mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def _run(fmu: str, unzip: str, work: str, resources=None, steps: int = 3) -> dict:
    raw = RawFMU(fmu, unzip)
    _note(raw, work, "start", "")
    c = raw.instantiate(resources=file_uri(Path(unzip) / "resources") if resources is None else resources)
    _note(raw, work, "fmi2Instantiate", bool(c))
    out = {"instantiated": bool(c), "init": [], "steps": []}
    if c:
        out["init"] = raw.init(c)
        _note(raw, work, "initialization", out["init"])
        out["steps"] = [raw.do_step(c, 0.01 * i, 0.01) for i in range(steps)]
        _note(raw, work, "fmi2DoStep", out["steps"])
    return out


def resources_missing(fmu: str, work: str) -> dict:
    """fmi2Instantiate with the URI of a resources folder that does not exist."""
    return _run(fmu, extract(fmu, str(Path(work) / "unzip")), work, "file:///nonexistent/helifmu/resources")


def resources_awkward(fmu: str, work: str) -> dict:
    """The FMU extracted into a folder named :data:`AWKWARD`, its resources given as the
    correctly percent-encoded file URI, as fmpy gives it."""
    return _run(fmu, extract(fmu, str(Path(work) / AWKWARD)), work)


def _initialized(fmu: str, work: str):
    raw = RawFMU(fmu, extract(fmu, str(Path(work) / "unzip")))
    c = raw.instantiate()
    raw.init(c)
    _note(raw, work, "initialization and a step", raw.do_step(c, 0.0, 0.01))
    return raw, c


def garbage_state(fmu: str, work: str) -> dict:
    """fmi2DeSerializeFMUstate of 64 bytes that are no FMU state, then fmi2SetFMUstate with
    what came back (if anything) and a step."""
    raw, c = _initialized(fmu, work)
    status, state = raw.deserialize(c, bytes(range(7, 71)))
    _note(raw, work, "fmi2DeSerializeFMUstate", status)
    out = {"deserialize": status, "set": None}
    if status == 0 and state:
        out["set"] = raw.f("SetFMUstate")(c, ctypes.c_void_p(state))
        _note(raw, work, "fmi2SetFMUstate", out["set"])
    out["step"] = raw.do_step(c, 0.01, 0.01)
    _note(raw, work, "fmi2DoStep", out["step"])
    return out


def freed_state(fmu: str, work: str) -> dict:
    """fmi2GetFMUstate, fmi2FreeFMUstate, then fmi2SetFMUstate with the freed state and a step."""
    raw, c = _initialized(fmu, work)
    status, state = raw.get_state(c)
    _note(raw, work, "fmi2GetFMUstate", status)
    free_status, _ = raw.free_state(c, state)
    _note(raw, work, "fmi2FreeFMUstate", free_status)
    out = {"get": status, "free": free_status, "set": raw.f("SetFMUstate")(c, ctypes.c_void_p(state))}
    _note(raw, work, "fmi2SetFMUstate", out["set"])
    out["step"] = raw.do_step(c, 0.01, 0.01)
    _note(raw, work, "fmi2DoStep", out["step"])
    return out


def raising_step(fmu: str, work: str) -> dict:
    """The References FMU with its slave's do_step replaced by one that raises (appended to
    ``resources/helifmu/models/references/slave.py`` of the extraction): a step, then a
    getReal of the instance."""
    unzip = extract(fmu, str(Path(work) / "unzip"))
    slave = Path(unzip) / "resources" / "helifmu" / "models" / "references" / "slave.py"
    slave.write_text(slave.read_text() + RAISING)
    shutil.rmtree(slave.parent / "__pycache__", ignore_errors=True)
    raw = RawFMU(fmu, unzip)
    c = raw.instantiate()
    init = raw.init(c)
    _note(raw, work, "initialization", init)
    step = raw.do_step(c, 0.0, 0.01)
    _note(raw, work, "fmi2DoStep", step)
    status, values = raw.get(c, "q1_ref")
    _note(raw, work, "fmi2GetReal", status)
    return {"init": init, "step": step, "get": status}


def replay(fmu: str, work: str, values: dict, steps: int = 30) -> dict:
    """Set *values*, initialize, 20 steps of 0.01 s; then a state, serialized; *steps* more
    steps (every output recorded); the bytes deserialized and set; the same steps again.
    ``first`` and ``again``: the outputs after each step; ``statuses``: every state call's."""
    raw = RawFMU(fmu, extract(fmu, str(Path(work) / "unzip")))
    outputs = [v.name for v in raw.md.modelVariables if v.causality == "output"]
    c = raw.instantiate()
    statuses = raw.init(c, **values) + [raw.do_step(c, 0.01 * i, 0.01) for i in range(20)]
    status, state = raw.get_state(c)
    status_bytes, data = raw.serialize(c, state)
    statuses += [status, status_bytes, raw.free_state(c, state)[0]]

    def run():
        out = []
        for i in range(20, 20 + steps):
            statuses.append(raw.do_step(c, 0.01 * i, 0.01))
            out.append(raw.get(c, *outputs)[1])
        return out

    first = run()
    status, state = raw.deserialize(c, data)
    statuses += [status, raw.f("SetFMUstate")(c, ctypes.c_void_p(state))]
    again = run()
    return {"first": first, "again": again, "statuses": statuses, "state_bytes": len(data)}


def instances(fmu: str, work: str, n: int = 3) -> list:
    """*n* instances at once, each initialized and stepped, all freed, then *n* more: whether
    each was made and its statuses."""
    raw = RawFMU(fmu, extract(fmu, str(Path(work) / "unzip")))
    out = []
    for _ in range(2):
        made = [raw.instantiate(name=f"i{i}") for i in range(n)]
        out += [(bool(c), raw.init(c) + [raw.do_step(c, 0.0, 0.01)] if c else None) for c in made]
        _note(raw, work, "instances", out[-n:])
        for c in made:
            if c:
                raw.fmi2FreeInstance(c)
        _note(raw, work, "fmi2FreeInstance", n)
    return out
