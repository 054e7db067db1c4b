"""The FMUs of the project, one descriptor each: what every build, test and CI step loops over.

A :class:`Model` names the model's variable table, its Python hooks (the Python FMU) and, if
it has a native twin, the hand-written C hooks; its ``model.h`` comes from
:mod:`helifmu.runtime.model_h`. Each model is built in the kinds :attr:`Model.kinds`:
``python`` (``models/<name>.fmu``: the runtime in C calling the bundled Python code, FMI 2.0),
``native`` (``models/native/<name>.fmu``: C only, FMI 2.0) and ``fmi3``
(``models/fmi3/<name>.fmu``: the native model's C as an FMI 3.0 FMU).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..variables import CONTROLLER, HELICOPTER, HELICOPTER_ME, REFERENCES, Table

REPO = Path(__file__).resolve().parents[3]
#: The FMI version of each kind, and the folder of ``models/`` it is built into.
FMI_VERSION = {"python": 2, "native": 2, "fmi3": 3}
FOLDER = {"python": "", "native": "native", "fmi3": "fmi3"}
#: Data files bundled by default (``build_fmu.py --references`` overrides them).
DEFAULT_DATA = {"references": REPO / "models" / "references.csv"}


@dataclass(frozen=True)
class Model:
    """One FMU model.

    Parameters
    ----------
    name : str
        The modelIdentifier (and the FMU's file name).
    table : Table
        Its variables (:mod:`helifmu.variables`).
    description : str
        One sentence: the FMU's description.
    hooks : str
        The class of :mod:`helifmu.fmi.hooks` that the Python FMU runs.
    header : str
        The function of :mod:`helifmu.runtime.model_h` that writes its ``model.h``.
    native : tuple of str
        The hand-written C hooks of the native twin (``runtime/``); empty: no native twin.
    data : tuple of (str, str)
        ``(option, file name in resources/)`` of the data files it bundles.
    options : dict
        Keyword arguments of *header* (the derivation of the Helicopter, say).
    documentation : str
        The function of :mod:`helifmu.fmi.docs` that gives its documentation's sections.
    native_table : Table, optional
        The native twin's variables if it has more (the Helicopter's Model Exchange
        derivatives, appended); it is Model Exchange too when some have a ``derivative``.
    """

    name: str
    table: Table
    description: str
    hooks: str
    header: str
    native: tuple[str, ...] = ()
    data: tuple[tuple[str, str], ...] = ()
    options: dict = field(default_factory=dict)
    native_table: Table | None = None
    documentation: str = ""

    def table_of(self, kind: str) -> Table:
        """The variables of the FMU of *kind* (the native ones in the FMI 3.0 kind too)."""
        return self.native_table if kind != "python" and self.native_table is not None else self.table

    def model_exchange(self, kind: str) -> bool:
        """Whether the FMU of *kind* is Model Exchange too (beside Co-Simulation)."""
        return any(v.derivative for v in self.table_of(kind))

    @property
    def kinds(self) -> tuple[str, ...]:
        return ("python", "native", "fmi3") if self.native else ("python",)

    def hooks_class(self):
        from . import hooks
        return getattr(hooks, self.hooks)


MODELS = {m.name: m for m in (
    Model("Helicopter", HELICOPTER,
          "Small-size helicopter of Sandino, Bejar and Ollero (RED-UAS 2011): fuselage and constant-speed "
          "main rotor, Kane's method, eqs. (14) and (34)",
          "HelicopterHooks", "helicopter", ("helicopter.h", "dopri5.h"), options={"derivation": "kane"},
          native_table=HELICOPTER_ME, documentation="helicopter_sections"),
    Model("HelicopterNE", HELICOPTER,
          "Small-size helicopter of Sandino, Bejar and Ollero (RED-UAS 2011), equations of motion derived "
          "by Newton-Euler (the paper's comparison, section 3.4)",
          "HelicopterNEHooks", "helicopter", options={"derivation": "newton_euler"},
          documentation="helicopter_sections"),
    Model("Controller", CONTROLLER,
          "Nonlinear flight controller for the Helicopter FMU: position loops with integral action, "
          "attitude loop inverting eq. (34) with the rotor's gyroscopic terms, yaw through the tail rotor",
          "ControllerHooks", "controller", ("controller.h",), documentation="controller_sections"),
    Model("References", REFERENCES,
          "Piecewise-constant references q1_ref, q2_ref, q3_ref, q6_ref read from a CSV file",
          "ReferencesHooks", "references", ("references.h",), data=(("references", "references.csv"),),
          documentation="references_sections"),
)}


def every_fmu(version: int | None = 2) -> list[tuple[Model, str]]:
    """Every (model, kind) the build writes of FMI *version* (None: of both): the seven
    FMI 2.0 FMUs, the three FMI 3.0 ones."""
    return [(m, kind) for m in MODELS.values() for kind in m.kinds if version in (None, FMI_VERSION[kind])]


def fmu_path(out_dir: Path, model: Model | str, kind: str) -> Path:
    """Where the build writes the FMU of *model* in *kind* under *out_dir*."""
    name = model if isinstance(model, str) else model.name
    return Path(out_dir) / FOLDER[kind] / f"{name}.fmu"


def fmu_key(model: Model | str, kind: str) -> str:
    """The FMU's path under ``models/`` without ``.fmu``: ``Helicopter``, ``native/Helicopter``,
    ``fmi3/Helicopter`` (how the tests name the FMUs they build)."""
    return fmu_path(Path(), model, kind).with_suffix("").as_posix()
