"""The one table of FMU variables.

Each variable's name, value reference, causality, variability, initial, start, unit and
description is written here once. The slave code, modelDescription.xml, the FMU's
documentation and the README table are all generated from these tables (the same idea as
the Modelica Reference-FMUs' ``config.h``). Names follow the paper. This table is the
interface contract of every FMU (the README's "Variables of" tables are printed from it):
names and value references never change, new variables are appended.

Only the standard library is used: this module runs inside the FMU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

#: SI units used by the project, as exponents of the SI base units (FMI 2.0 ``BaseUnit``).
UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/s3": {"s": -3},
    "m.s": {"m": 1, "s": 1},
    "1": {},
}
#: The quantity of each unit: the name and ``quantity`` of its FMI 3.0 ``Float64Type``.
QUANTITIES: dict[str, str] = {
    "m": "Length", "m/s": "Velocity", "m/s2": "Acceleration", "rad": "Angle", "rad/s": "AngularVelocity",
    "rad/s2": "AngularAcceleration", "kg": "Mass", "kg.m2": "MomentOfInertia", "N": "Force", "N.m": "Torque",
    "s": "Time", "1/s": "Rate", "1/s2": "RatePerSecond", "1/s3": "RatePerSecondSquared", "m.s": "Absement",
    "1": "Dimensionless",
}


@dataclass(frozen=True)
class Variable:
    """One FMI 2.0 scalar Real variable.

    Parameters
    ----------
    name : str
        Exact name of the interface contract (this table; the README prints it).
    causality : str
        ``parameter``, ``input`` or ``output``.
    variability : str
        ``fixed`` (parameters), ``tunable`` or ``continuous``.
    unit : str
        A key of :data:`UNITS`.
    description : str
        Shown in modelDescription.xml and the documentation.
    start : float or None
        Start value; ``None`` for ``initial="calculated"`` variables.
    initial : str or None
        ``exact`` or ``calculated`` where FMI asks for it.
    positive : bool
        Physical rule checked at fmi2ExitInitializationMode: the value must be > 0.
    rule : tuple of (str, str), optional
        A further rule, ``(condition, what it means)``: a condition on the value ``x`` that
        is both a Python and a C expression, e.g. ``("x != 0.0", "the tail rotor needs an arm")``.
    depends_on : tuple of str
        For calculated outputs: the variables they are computed from at initialization.
    bound : float, optional
        A further rule: |x| <= bound.
    derivative : str, optional
        For Model Exchange: the name of the state this variable is the time derivative of.
    range : (float, float), optional
        A parameter's physically sensible ``(min, max)``: written as min and max into
        modelDescription.xml (FMI 2.0 section 2.2.7, FMI 3.0 section 2.4.4) and checked,
        with its other rules, when the parameter is set.
    """

    name: str
    causality: str
    variability: str
    unit: str
    description: str
    start: float | None = 0.0
    initial: str | None = None
    positive: bool = False
    depends_on: tuple[str, ...] = field(default_factory=tuple)
    rule: tuple[str, str] | None = None
    bound: float | None = None
    derivative: str | None = None
    range: tuple[float, float] | None = None

    def __post_init__(self):
        if self.unit not in UNITS:
            raise ValueError(f"{self.name}: unknown unit {self.unit!r}")
        if self.range and not (self.range[0] <= (self.start or 0.0) <= self.range[1]):
            raise ValueError(f"{self.name}: start {self.start!r} outside its range {self.range}")

    def rules(self) -> list[tuple[str, str]]:
        """The rules of a parameter as ``(condition on x, what x must be)``, in the order they
        are checked. Each condition is valid Python and C (``isfinite`` is math.isfinite or
        C99's): the Python and the native FMUs check the same rules with the same words."""
        rules = [("isfinite(x)", "must be a finite number")]
        if self.positive:
            rules.append(("x > 0.0", f"must be positive ({self.description.lower()})"))
        if self.rule:
            rules.append(self.rule)
        if self.bound is not None:
            text = f"must be at most {self.bound:g} in magnitude"
            rules += [(f"x <= {self.bound!r}", text), (f"x >= {-self.bound!r}", text)]
        if self.range is not None:
            low, high = map(float, self.range)
            unit = "" if self.unit == "1" else f" {self.unit}"
            text = f"must be between {low:g} and {high:g}{unit} (its min and max in modelDescription.xml)"
            rules += [(f"x >= {low!r}", text), (f"x <= {high!r}", text)]
        return rules

    def violation(self, value) -> str | None:
        """The message for a *value* that breaks one of :meth:`rules`, or None."""
        if not isinstance(value, (int, float)):
            return f"parameter {self.name} = {value!r}: must be a finite number"
        for condition, text in self.rules():
            if not eval(condition, {"isfinite": math.isfinite, "x": value}):  # our table's text
                return f"parameter {self.name} = {value!r}: {text}"
        return None


@dataclass(frozen=True)
class Table:
    """An ordered table of variables; a variable's value reference is its index."""

    variables: tuple[Variable, ...]

    def __post_init__(self):
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise ValueError("duplicate variable names")
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(names)})

    def __iter__(self):
        return iter(self.variables)

    def __len__(self):
        return len(self.variables)

    def __getitem__(self, key: int | str) -> Variable:
        return self.variables[self.vr(key) if isinstance(key, str) else key]

    def vr(self, name: str) -> int:
        """Value reference of the variable called *name*."""
        return self._index[name]

    def names(self, causality: str) -> list[str]:
        """Names of the variables with the given causality, in table order."""
        return [v.name for v in self.variables if v.causality == causality]

    def starts(self) -> list[float]:
        """Start values by value reference (0 for calculated variables, until computed)."""
        return [0.0 if v.start is None else float(v.start) for v in self.variables]

    def span(self, names) -> slice:
        """The value references of *names* as a slice; they must be contiguous, in order."""
        first = self.vr(names[0])
        if [self.vr(n) for n in names] != list(range(first, first + len(names))):
            raise ValueError(f"{names} are not contiguous in the table")
        return slice(first, first + len(names))


def _param(name, unit, start, description, range, positive=False):
    return Variable(name, "parameter", "fixed", unit, description, start, "exact", positive, range=range)


def _input(name, unit, description):
    return Variable(name, "input", "continuous", unit, description, 0.0)


def _state(name, unit, description):
    return Variable(name, "output", "continuous", unit, description, 0.0, "exact")


#: Default parameters: an X-Cell 60 class vehicle (8.2 kg, rotor radius 0.775 m, about 1600 rpm),
#: O at the fuselage's centre of mass.
HELICOPTER = Table((
    _param("m_F", "kg", 7.6, "Fuselage mass", (0.01, 500.0), positive=True),
    _param("m_MR", "kg", 0.6, "Main rotor mass", (0.001, 100.0), positive=True),
    _param("I_F11", "kg.m2", 0.18, "Fuselage central moment of inertia about f1", (1e-06, 1000.0), positive=True),
    _param("I_F22", "kg.m2", 0.34, "Fuselage central moment of inertia about f2", (1e-06, 1000.0), positive=True),
    _param("I_F33", "kg.m2", 0.28, "Fuselage central moment of inertia about f3", (1e-06, 1000.0), positive=True),
    _param("I_MR11", "kg.m2", 0.05,
           "Main rotor (thin disk) central moment of inertia about mr1 = mr2; 2*I_MR11 about mr3",
           (1e-07, 500.0), positive=True),
    _param("d_O_FO3", "m", 0.0, "Position of the fuselage centre of mass F_O along f3 from O", (-2.0, 2.0)),
    _param("d_O_MRO3", "m", 0.235, "Position of the main rotor centre MR_O along f3 from O", (-2.0, 5.0)),
    _param("d_O_TRO1", "m", -0.91, "Position of the tail rotor hub TR_O along f1 from O (negative: behind O)",
           (-10.0, 10.0)),
    _param("omega_MR", "rad/s", 167.0, "Constant spin rate of the main rotor relative to F, about f3",
           (-1000.0, 1000.0)),
    _param("g", "m/s2", 9.81, "Acceleration of gravity, along -n3", (0.0, 30.0)),
    _input("f_MR3", "N", "Main rotor thrust along f3, applied at MR_O"),
    _input("t_MR1", "N.m", "Torque on the main rotor along f1"),
    _input("t_MR2", "N.m", "Torque on the main rotor along f2"),
    _input("t_MR3", "N.m", "Torque on the main rotor along f3"),
    _input("f_TR2", "N", "Tail rotor force along f2, applied at TR_O"),
    _input("t_TR2", "N.m", "Tail rotor torque on the fuselage along f2"),
    _state("q1", "m", "Position of the centre of mass H_O along n1"),
    _state("q2", "m", "Position of the centre of mass H_O along n2"),
    _state("q3", "m", "Position of the centre of mass H_O along n3 (up)"),
    _state("q4", "rad", "Roll: first body-123 Euler angle of F in N (about f1)"),
    _state("q5", "rad", "Pitch: second body-123 Euler angle of F in N (about f2); singular at +-pi/2"),
    _state("q6", "rad", "Yaw: third body-123 Euler angle of F in N (about f3)"),
    _state("q7", "rad", "Rotor angle relative to F, about f3 (advances at omega_MR)"),
    _state("u1", "m/s", "Velocity of H_O in N along n1, eq. (11)"),
    _state("u2", "m/s", "Velocity of H_O in N along n2, eq. (11)"),
    _state("u3", "m/s", "Velocity of H_O in N along n3, eq. (11)"),
    _state("u4", "rad/s", "Angular velocity of F in N along f1, eq. (12)"),
    _state("u5", "rad/s", "Angular velocity of F in N along f2, eq. (12)"),
    _state("u6", "rad/s", "Angular velocity of F in N along f3, eq. (12)"),
    Variable("u7", "output", "continuous", "rad/s",
             "Rotor spin relative to F, eq. (13); equals omega_MR by the motion constraint (15)",
             None, "calculated", depends_on=("omega_MR",)),
))

def _der(state: str, unit: str, what: str) -> Variable:
    return Variable(f"der({state})", "local", "continuous", unit, f"Time derivative of {state}: {what}", None,
                    "calculated", derivative=state)


#: The Helicopter with Model Exchange (the native FMU): the same variables, u1, u2, u3 marked as
#: the derivatives of q1, q2, q3 (eq. (14)) and u7 as that of q7, and the other derivatives
#: appended (value references 31 to 39).
HELICOPTER_ME = Table((
    *(replace(v, derivative={"u1": "q1", "u2": "q2", "u3": "q3", "u7": "q7"}[v.name])
      if v.name in ("u1", "u2", "u3", "u7") else v for v in HELICOPTER),
    _der("q4", "rad/s", "eq. (14)"), _der("q5", "rad/s", "eq. (14)"), _der("q6", "rad/s", "eq. (14)"),
    _der("u1", "m/s2", "eq. (34)"), _der("u2", "m/s2", "eq. (34)"), _der("u3", "m/s2", "eq. (34)"),
    _der("u4", "rad/s2", "eq. (34)"), _der("u5", "rad/s2", "eq. (34)"), _der("u6", "rad/s2", "eq. (34)"),
))

#: Names of the twelve integrated states, in the order of the state vector x.
STATES = ("q1", "q2", "q3", "q4", "q5", "q6", "u1", "u2", "u3", "u4", "u5", "u6")
#: Names of the six inputs, in the order of the input vector f.
INPUTS = tuple(HELICOPTER.names("input"))
#: Names of the eleven parameters.
PARAMETERS = tuple(HELICOPTER.names("parameter"))
#: Default parameter values, from the table.
DEFAULTS = {name: HELICOPTER[name].start for name in PARAMETERS}


#: Every parameter of the Controller is at most this in magnitude, and the law saturates
#: its inputs there: so that no value a host can set makes its arithmetic overflow into a
#: NaN, and the Python and the native Controller give the same commands for every input.
CONTROLLER_BOUND = 1e9


def _gain(name, unit, start, description, range=(1e-06, 1e6), positive=True, rule=None):
    return Variable(name, "parameter", "tunable", unit, description, start, "exact", positive, rule=rule,
                    bound=CONTROLLER_BOUND, range=range)


def _assumed(v: Variable) -> Variable:
    """A Helicopter parameter as the controller assumes it, with the controller's own rules."""
    if v.name == "d_O_TRO1":
        v = replace(v, rule=("x != 0.0", "must not be 0: the tail rotor needs an arm to control yaw"))
    return replace(v, bound=CONTROLLER_BOUND)


_MEASURED = tuple(
    Variable(v.name, "input", "continuous", v.unit, f"Measured: {v.description[0].lower()}{v.description[1:]}", 0.0)
    for v in HELICOPTER if v.name in STATES)
_REFERENCES = (
    Variable("q1_ref", "input", "continuous", "m", "Reference for q1", 0.0),
    Variable("q2_ref", "input", "continuous", "m", "Reference for q2", 0.0),
    Variable("q3_ref", "input", "continuous", "m", "Reference for q3 (up)", 0.0),
    Variable("q6_ref", "input", "continuous", "rad", "Reference for the yaw q6", 0.0),
)
#: The commands: calculated at initialization (and, as the InitialUnknowns say, whenever an
#: input or a parameter is set in Instantiated or Initialization Mode) from the measured state,
#: the references and every parameter; then sampled at each step's start (no feedthrough).
_COMMANDS = tuple(
    Variable(v.name, "output", "continuous", v.unit, f"Command: {v.description[0].lower()}{v.description[1:]}",
             None, "calculated", depends_on=tuple(m.name for m in _MEASURED + _REFERENCES))
    for v in HELICOPTER if v.causality == "input")

#: The flight controller (:mod:`helifmu.controller`): the vehicle parameters it assumes
#: (named and defaulting as the Helicopter's), its gains and limits, the measured state and
#: references as inputs, the six Helicopter inputs as outputs.
CONTROLLER = Table((
    *(_assumed(v) for v in HELICOPTER if v.causality == "parameter"),
    _gain("Kp_xy", "1/s2", 4.32, "Horizontal position gain (3 lam^2, lam = 1.2 rad/s)"),
    _gain("Kd_xy", "1/s", 3.6, "Horizontal velocity gain (3 lam)"),
    _gain("Ki_xy", "1/s3", 1.728, "Horizontal integral gain (lam^3)"),
    _gain("Kp_z", "1/s2", 12.0, "Vertical position gain (3 lam^2, lam = 2 rad/s)"),
    _gain("Kd_z", "1/s", 6.0, "Vertical velocity gain (3 lam)"),
    _gain("Ki_z", "1/s3", 8.0, "Vertical integral gain (lam^3)"),
    _gain("b_pos", "1", 1.0, "Setpoint weight of the position loops on the shaped reference (1: the "
          "integral carries only model error; below 1 it also carries (1 - b_pos) Kp times the reference, "
          "within xi_max)", (-10.0, 1.0), positive=False, rule=("x <= 1.0", "must be at most 1")),
    _gain("xi_max", "m.s", 5.0, "Limit of each position error integral", (1e-06, 1000.0)),
    _gain("Kp_att", "1/s2", 144.0, "Roll and pitch attitude gain (omega^2, omega = 12 rad/s)"),
    _gain("Kd_att", "1/s", 24.0, "Roll and pitch rate gain (2 omega)"),
    _gain("Kp_yaw", "1/s2", 16.0, "Yaw attitude gain (omega^2, omega = 4 rad/s)"),
    _gain("Kd_yaw", "1/s", 8.0, "Yaw rate gain (2 omega)"),
    _gain("tilt_max", "rad", 0.35, "Largest tilt of the rotor force from the vertical n3", (1e-06, 1.5),
          rule=(f"x < {math.pi / 2!r}", "must be between 0 and pi/2 rad")),
    _gain("f_MR3_max", "N", 160.0, "Largest main rotor thrust (thrust is limited to 0..f_MR3_max)", (1e-06, 1e5)),
    _gain("t_MR_max", "N.m", 30.0, "Largest |t_MR1| and |t_MR2|", (1e-06, 1e4)),
    _gain("f_TR2_max", "N", 30.0, "Largest |f_TR2|", (1e-06, 1e4)),
    _gain("k_Q_MR", "m", 0.06, "Main rotor drag torque per thrust: t_MR3 = -k_Q_MR f_MR3", (-1.0, 1.0),
          positive=False),
    _gain("k_Q_TR", "m", 0.01, "Tail rotor drag torque per force: t_TR2 = k_Q_TR f_TR2", (-1.0, 1.0), positive=False),
    *_MEASURED,
    *_REFERENCES,
    *_COMMANDS,
    # appended after the interface of version 0.1 (value references 51, 52)
    _gain("v_max", "m/s", 3.0, "Largest speed of the shaped position reference (the reference shaper)", (1e-06, 100.0)),
    _gain("a_max", "m/s2", 2.5, "Largest acceleration of the shaped position reference, fed forward", (1e-06, 100.0)),
))
# the commands depend on every parameter too (FMI 2.0 section 2.2.8: knowns with initial="exact")
CONTROLLER = Table(tuple(replace(v, depends_on=(*CONTROLLER.names("parameter"), *v.depends_on))
                         if v in _COMMANDS else v for v in CONTROLLER))

#: The reference player: piecewise-constant references read from a CSV file.
REFERENCES = Table(tuple(
    Variable(v.name, "output", "continuous", v.unit, f"{v.description}, held from the CSV row at or "
             "before the time", None, "calculated") for v in _REFERENCES))
