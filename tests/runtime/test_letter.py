"""The letter of FMI 2.0 and 3.0 (issue 19): each rule once, parametrized over the FMI
version (and the interface, Co-Simulation or Model Exchange, where it applies), for every
FMU of that version. The adversarial suite's forked child
(:func:`raw_host.isolated`) runs each case; :class:`Host` calls either version's functions
by one name."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from ctypes import byref, c_bool, c_char_p, c_double, c_int, c_size_t, c_void_p

import pytest
from fmpy import extract

from helifmu.models import every_fmu, fmu_key
from tests.helpers.phases import EXPORTED
from tests.helpers.raw_host import DISCARD, ERROR, OK, WARNING, RawFMU, isolated

FMUS = {2: [fmu_key(m, k) for m, k in every_fmu(2)], 3: [fmu_key(m, k) for m, k in every_fmu(3)]}
EVERY = [(v, key) for v in (2, 3) for key in FMUS[v]]
ME = [(2, "native/Helicopter"), (3, "fmi3/Helicopter")]
HELICOPTERS = [(v, key) for v, key in EVERY if key.rsplit("/", 1)[-1] in ("Helicopter", "HelicopterNE")]   # the plants


@pytest.fixture(scope="session")
def unzipped_letter(built, tmp_path_factory):
    root = tmp_path_factory.mktemp("letter")
    return {key: extract(str(built[key]), unzipdir=str(root / key.replace("/", "_"))) for _, key in EVERY + EXPORTED}


class Host:
    """One FMU's binary through either version's functions: the statuses, and the log."""

    def __init__(self, version, fmu_file, unzip_dir):
        self.v = version
        self.raw = RawFMU(fmu_file, unzip_dir)
        self.lib = self.raw.lib
        self.f = self.raw.f

    @property
    def log(self):
        return self.raw.log

    def messages(self):
        return "\n".join(m for _, m in self.raw.log)

    def instantiate(self, kind="cs", name="raw", logging=True, event_mode=False, token=None):
        kind = (0 if kind == "me" else 1) if self.v == 2 else kind
        return self.raw.instantiate(name=name, kind=kind, guid=token or self.raw.md.guid, logging=logging,
                                    event_mode=event_mode)

    def init(self, c, start=0.0, stop=None, **values):
        """The experiment (stopTime if given), *values*, initialization: OK or the first other status."""
        got = [self.raw.set(c, **values) if values else OK]
        if self.v == 2:
            got += [self.lib.fmi2SetupExperiment(c, 0, 0.0, start, stop is not None, stop or 0.0),
                    self.lib.fmi2EnterInitializationMode(c)]
        else:
            got.append(self.lib.fmi3EnterInitializationMode(c, False, 0.0, start, stop is not None, stop or 0.0))
        got.append(self.f("ExitInitializationMode")(c))
        return next((s for s in got if s != OK), OK)

    def step(self, c, t, h):
        return self.lib.fmi2DoStep(c, t, h, 1) if self.v == 2 else self.raw.step(c, t, h)[0]

    def set(self, c, **values):
        return self.raw.set(c, **values)

    def get(self, c, *names):
        return self.raw.get(c, *names)

    def set_time(self, c, t):
        return self.f("SetTime")(c, t)

    def completed(self, c):
        flags = (c_bool(), c_bool()) if self.v == 3 else (c_int(), c_int())
        return self.f("CompletedIntegratorStep")(c, 1, *(byref(f) for f in flags))

    def derivatives(self, c):
        n = 13
        out = (c_double * n)()
        name = "GetDerivatives" if self.v == 2 else "GetContinuousStateDerivatives"
        return self.f(name)(c, out, n), list(out)

    def set_states(self, c, x):
        return self.f("SetContinuousStates")(c, (c_double * len(x))(*x), len(x))

    def debug_logging(self, c, on, categories=None):
        """fmi*SetDebugLogging; *categories* a list (None entries are NULL), or None: NULL, 0."""
        if categories is None:
            return self.f("SetDebugLogging")(c, on, 0, None)
        array = (c_char_p * len(categories))(*(s.encode() if s else None for s in categories))
        return self.f("SetDebugLogging")(c, on, len(categories), array)

    def free(self, c):
        self.f("FreeInstance")(c)


def _run(case, version, key, built, unzipped):
    return isolated(case, version, built[key], unzipped[key])


# ---- rule 1: eventModeUsed without hasEventMode (FMI 3.0 section 2.3.1) --------------------
def _event_mode_used(version, fmu_file, unzip_dir):
    h = Host(version, fmu_file, unzip_dir)
    c = h.instantiate(event_mode=True)
    quiet = h.instantiate(event_mode=True, logging=False)
    return bool(c), bool(quiet), h.messages()


@pytest.mark.parametrize("key", FMUS[3])
def test_event_mode_used_is_refused_without_event_mode(built, unzipped_letter, key):
    c, quiet, log = _run(_event_mode_used, 3, key, built, unzipped_letter)
    assert not c and not quiet
    assert log.count("eventModeUsed = fmi3True") == 1 and "hasEventMode = false" in log   # none with logging off


# ---- rule 2: logMessage only for the categories that are on ---------------------------------
def _logging(version, fmu_file, unzip_dir):
    h, out = Host(version, fmu_file, unzip_dir), {}

    def errors_logged(c, label):
        h.log.clear()
        status = h.step(c, 0.0, -1.0)
        out[label] = (status, len(h.log))

    c = h.instantiate(logging=False)
    assert h.init(c) == OK
    errors_logged(c, "loggingOn false")
    h.free(c)
    h.log.clear()
    out["refused instantiation, loggingOn false"] = (bool(h.instantiate(logging=False, token="{no}")), len(h.log))
    c = h.instantiate()
    assert h.init(c) == OK
    errors_logged(c, "on")
    out["off"] = h.debug_logging(c, False)
    errors_logged(c, "after off")
    out["Error on"] = h.debug_logging(c, True, ["logStatusError"])
    errors_logged(c, "after Error on")
    out["Error off"] = h.debug_logging(c, True, ["logStatusWarning", "logStatusDiscard"]), \
        h.debug_logging(c, False, ["logStatusError"])
    errors_logged(c, "after Error off")
    assert h.debug_logging(c, True) == OK
    for label, categories in (("unknown", ["logStatusError", "logEverything"]),
                              ("NULL entry", ["logStatusError", None])):
        h.log.clear()
        out[label] = h.debug_logging(c, False, categories), h.messages()
    errors_logged(c, "after refused")
    h.free(c)
    return out


@pytest.mark.parametrize("version,key", EVERY + EXPORTED)
def test_log_messages_only_for_categories_that_are_on(built, unzipped_letter, version, key):
    """FMI 3.0: loggingOn = false, no logMessage call at all. FMI 2.0: as the Reference-FMUs,
    loggingOn = false turns off the debug messages only, errors are logged. Both:
    fmi*SetDebugLogging turns off every category or those named; an unknown or NULL category
    is Error and changes nothing."""
    r = _run(_logging, version, key, built, unzipped_letter)
    assert r["loggingOn false"] == (ERROR, 0 if version == 3 else 1)
    assert r["refused instantiation, loggingOn false"] == (False, 0 if version == 3 else 1)
    assert r["on"] == (ERROR, 1) and r["off"] == OK and r["after off"] == (ERROR, 0)
    assert r["Error on"] == OK and r["after Error on"] == (ERROR, 1)
    assert r["Error off"] == (OK, OK) and r["after Error off"] == (ERROR, 0)
    assert r["unknown"][0] == ERROR and 'categories[1] = "logEverything" is not a log category' in r["unknown"][1]
    assert r["NULL entry"][0] == ERROR and "categories[1] is NULL" in r["NULL entry"][1]
    assert r["after refused"] == (ERROR, 1)


# ---- rule 3: no computing past stopTime (FMI 2.0 section 2.1.6, FMI 3.0 section 2.3.2) -----
def _stop_time_cs(version, fmu_file, unzip_dir):
    h, out = Host(version, fmu_file, unzip_dir), {}
    c = h.instantiate()
    assert h.init(c, stop=0.05) == OK
    out["one step past"] = h.step(c, 0.0, 1.0)
    t = 0.0
    for _ in range(5):                              # 0.01 five times: 0.05000000000000001
        out.setdefault("steps to it", []).append(h.step(c, t, 0.01))
        t += 0.01
    out["past it"] = h.step(c, t, 0.01)
    out["message"] = "goes past stopTime = 0.05 s" in h.messages()
    h.free(c)
    c = h.instantiate()
    out["not defined"] = h.init(c, stop=None), h.step(c, 0.0, 1.0)
    h.free(c)
    return out


@pytest.mark.parametrize("version,key", EVERY + EXPORTED)
def test_co_simulation_does_not_step_past_stop_time(built, unzipped_letter, version, key):
    r = _run(_stop_time_cs, version, key, built, unzipped_letter)
    assert r["one step past"] == ERROR and r["steps to it"] == [OK] * 5 and r["past it"] == ERROR and r["message"]
    assert r["not defined"] == (OK, OK)


def _model_exchange_time(version, fmu_file, unzip_dir):
    """Rules 3, 4 and 5 in Model Exchange: setTime only in Continuous-Time Mode, not before
    startTime, the last event mode or the second-last completed integrator step, not past
    stopTime; enterEventMode in Event Mode (FMI 3.0: refused; FMI 2.0: allowed)."""
    h, out = Host(version, fmu_file, unzip_dir), {}
    c = h.instantiate(kind="me")
    assert h.init(c, start=1.0, stop=10.0) == OK
    out["setTime in Event Mode"] = h.set_time(c, 1.0)
    out["enterEventMode in Event Mode"] = h.f("EnterEventMode")(c)   # FMI 2.0: allowed, still Event Mode
    assert h.f("EnterContinuousTimeMode")(c) == OK
    out["before startTime"] = h.set_time(c, 0.5)
    for t in (2.0, 3.0):
        assert h.set_time(c, t) == OK and h.completed(c) == OK
    out["after the second-last step"] = h.set_time(c, 2.5)
    out["before it"] = h.set_time(c, 1.9)
    assert h.set_time(c, 4.0) == OK
    assert h.f("EnterEventMode")(c) == OK and h.f("EnterContinuousTimeMode")(c) == OK
    out["before the last event"] = h.set_time(c, 3.9)
    out["at it"] = h.set_time(c, 4.0)
    out["at stopTime"] = h.set_time(c, 10.0), h.derivatives(c)[0]
    out["an integrator's trial past it"] = h.set_time(c, 10.4)        # within 5% of the run (9 s)
    out["past stopTime"] = h.set_time(c, 12.0), h.get(c, "time")[1] if version == 3 else None
    out["messages"] = h.messages()
    h.free(c)
    return out


@pytest.mark.parametrize("version,key", ME)
def test_model_exchange_time_only_forward_within_the_experiment(built, unzipped_letter, version, key):
    r = _run(_model_exchange_time, version, key, built, unzipped_letter)
    assert r["setTime in Event Mode"] == ERROR
    assert r["enterEventMode in Event Mode"] == (OK if version == 2 else ERROR)
    assert r["before startTime"] == ERROR and "is before startTime" in r["messages"]
    assert r["after the second-last step"] == OK and r["before it"] == ERROR
    assert "before the time of the second-last" in r["messages"]
    assert r["before the last event"] == ERROR and r["at it"] == OK and "of the last event mode" in r["messages"]
    assert r["at stopTime"] == (OK, OK) and r["an integrator's trial past it"] == OK
    assert r["past stopTime"][0] == ERROR and "past stopTime = 10.0 s by more than 5" in r["messages"]   # FMI 2.0: %%
    if version == 3:
        assert r["past stopTime"][1] == [10.4]


# ---- rule 6: ranges, and outputs and derivatives that cannot be finite ----------------------
def _parameter_ranges(version, fmu_file, unzip_dir):
    h, out = Host(version, fmu_file, unzip_dir), {}
    c = h.instantiate()
    h.log.clear()
    out["omega_MR = 1e306"] = h.set(c, omega_MR=1e306), h.messages()
    out["m_F = 1e308"] = h.set(c, m_F=1e308)
    out["in range"] = h.set(c, omega_MR=1000.0, g=0.0)
    assert h.init(c) == OK
    h.log.clear()
    # a step of 1e306 s: the states stay at rest (no force, no gravity), q7 = omega_MR t is not finite
    out["q7 not finite"] = h.step(c, 0.0, 1e306), h.get(c, "q7")[1], h.messages()
    h.free(c)
    return out


@pytest.mark.parametrize("version,key", HELICOPTERS)
def test_parameters_out_of_range_are_refused_and_an_infinite_output_is_a_refused_step(built, unzipped_letter,
                                                                                   version, key):
    r = _run(_parameter_ranges, version, key, built, unzipped_letter)
    assert r["omega_MR = 1e306"][0] == ERROR
    assert "parameter omega_MR = 1e+306: must be between -1000 and 1000 rad/s" in r["omega_MR = 1e306"][1]
    assert r["m_F = 1e308"] == ERROR and r["in range"] == OK
    status, q7, log = r["q7 not finite"]
    assert status == (DISCARD if version == 2 else WARNING) and q7 == [0.0]
    assert f"fmi{version}DoStep from t = 0.0 s" in log
    if "native" in key or "fmi3" in key:   # the Python integrator stops at its step floor first
        assert "q7 = inf at its end: an output that cannot be finite" in log, log


def _infinite_derivatives(version, fmu_file, unzip_dir):
    h, out = Host(version, fmu_file, unzip_dir), {}
    c = h.instantiate(kind="me")
    assert h.init(c) == OK and h.f("EnterContinuousTimeMode")(c) == OK
    for name in ("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2"):
        assert h.set(c, **{name: 1e308}) == OK
        status, dx = h.derivatives(c)
        out[name] = status, all(map(math.isfinite, dx))
        assert h.set(c, **{name: 0.0}) == OK
    assert h.set_states(c, [1e308] * 13) == OK
    h.log.clear()
    out["every state"] = h.derivatives(c)[0], h.messages()
    h.free(c)
    c = h.instantiate(kind="me")
    out["parameters"] = [h.set(c, **{n: 1e308}) for n in ("m_F", "m_MR", "I_F33", "d_O_TRO1")]
    h.free(c)
    return out


@pytest.mark.parametrize("version,key", ME)
def test_derivatives_that_cannot_be_finite_are_discard(built, unzipped_letter, version, key):
    r = _run(_infinite_derivatives, version, key, built, unzipped_letter)
    inputs = [r[n] for n in ("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2")]
    assert all(got in ((OK, True), (DISCARD, True)) for got in inputs), inputs   # OK only if all are finite
    assert inputs.count((DISCARD, True)) >= 4, inputs
    assert r["parameters"] == [ERROR] * 4        # out of their ranges: refused when set
    assert r["every state"][0] == DISCARD and "a derivative that cannot be finite" in r["every state"][1]


@pytest.mark.parametrize("version,key", EVERY)
def test_every_parameter_has_a_range_in_the_model_description(built, version, key):
    with zipfile.ZipFile(built[key]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    tag = "ScalarVariable" if version == 2 else "Float64"
    for v in root.iter(tag):
        if v.get("causality") == "parameter" and (version == 3 or v.find("Real") is not None):   # a Boolean: none
            attrs = v.find("Real").attrib if version == 2 else v.attrib
            low, high = float(attrs["min"]), float(attrs["max"])
            assert low <= float(attrs["start"]) <= high and math.isfinite(high - low), (v.get("name"), attrs)


# ---- also: instanceName, the size in messages ------------------------------------------------
def _instance_names(version, fmu_file, unzip_dir):
    h, out = Host(version, fmu_file, unzip_dir), {}
    for label, name in (("empty", ""), ("blank", " \t "), ("NULL", None), ("a name", "x")):
        h.log.clear()
        c = h.instantiate(name=name)
        out[label] = bool(c), h.messages()
        if c:
            h.free(c)
    return out


@pytest.mark.parametrize("version,key", EVERY + EXPORTED)
def test_an_empty_blank_or_null_instance_name_is_refused(built, unzipped_letter, version, key):
    r = _run(_instance_names, version, key, built, unzipped_letter)
    for label in ("empty", "blank", "NULL"):
        assert not r[label][0] and "instanceName is" in r[label][1], (label, r[label])
    assert r["a name"] == (True, "")


def _huge_size(version, fmu_file, unzip_dir):
    h = Host(version, fmu_file, unzip_dir)
    c = h.instantiate()
    assert h.init(c) == OK
    _, s = h.raw.get_state(c)
    _, blob = h.raw.serialize(c, s)
    buf = (h.raw.byte * len(blob)).from_buffer_copy(blob)
    p = c_void_p()
    name = "DeSerializeFMUstate" if version == 2 else "DeserializeFMUState"
    status = h.f(name)(c, buf, c_size_t(2 ** 40), byref(p))
    h.free(c)
    return status, h.messages()


@pytest.mark.parametrize("version,key", [(2, "native/Helicopter"), (3, "fmi3/Helicopter"), (2, "Controller"),
                                         *EXPORTED])
def test_sizes_in_messages_are_printed_in_full(built, unzipped_letter, version, key):
    status, log = _run(_huge_size, version, key, built, unzipped_letter)
    assert status == ERROR and "1099511627776 bytes" in log, log


# ---- also: the Controller's InitialUnknowns are what it computes in Initialization Mode ----
CONTROLLERS = [(v, key) for v, key in EVERY if key.endswith("Controller")]


def _controller_initialization(version, fmu_file, unzip_dir):
    h = Host(version, fmu_file, unzip_dir)
    c = h.instantiate()
    if version == 2:
        assert h.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == OK and h.lib.fmi2EnterInitializationMode(c) == OK
    else:
        assert h.lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == OK
    before = h.get(c, "f_MR3", "t_MR1")[1]
    assert h.set(c, q3_ref=1.0, q4=0.1, m_F=8.0) == OK
    during = h.get(c, "f_MR3", "t_MR1")[1]
    assert h.f("ExitInitializationMode")(c) == OK
    after = h.get(c, "f_MR3", "t_MR1")[1]
    h.free(c)
    return before, during, after


@pytest.mark.parametrize("version,key", CONTROLLERS)
def test_the_controller_computes_its_initial_unknowns_in_initialization_mode(built, unzipped_letter, version, key):
    """Its outputs are InitialUnknowns that depend on every input and parameter (FMI 2.0
    section 2.2.8, FMI 3.0 section 2.4.8): read in Initialization Mode they are the commands
    the exit gives; in Step Mode they are sampled at the step's start (dependencies="")."""
    before, during, after = _run(_controller_initialization, version, key, built, unzipped_letter)
    assert during == after and during != before and all(map(math.isfinite, during))
    with zipfile.ZipFile(built[key]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    names = {(v.get("valueReference") if version == 3 else str(i)): v.get("name")
             for i, v in enumerate(root.find("ModelVariables"), 1)}
    unknowns = root.iter("InitialUnknown") if version == 3 else root.find("ModelStructure/InitialUnknowns")
    for u in unknowns:
        depends = {names[d] for d in u.get("dependencies").split()}
        assert {"q3_ref", "q4", "m_F", "Kp_xy"} <= depends, (u.attrib, depends)
