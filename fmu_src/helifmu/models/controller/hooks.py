"""The Python hooks of the Controller FMU (:class:`helifmu.models.hooks.Hooks`).

Standard library only: this module runs inside the FMU.
"""
from __future__ import annotations

import struct

from ..helicopter.coefficients import ParameterError
from ..helicopter.table import STATES
from ..hooks import Hooks, pack
from .controller import STATE_NAMES, ControllerError, FlightController
from .table import CONTROLLER


class ControllerHooks(Hooks):
    """The flight controller of :mod:`helifmu.models.controller.controller`; ``w`` is its
    state (:data:`helifmu.models.controller.controller.STATE_NAMES`): the integrals of the
    position errors, the shaped reference's position and velocity."""

    table = CONTROLLER
    n_internal = len(STATE_NAMES)

    _PARAMS = [v.name for v in CONTROLLER if v.causality == "parameter"]
    _P = [CONTROLLER.vr(n) for n in _PARAMS]
    _X = CONTROLLER.span(STATES)
    _R = CONTROLLER.span(("q1_ref", "q2_ref", "q3_ref", "q6_ref"))
    _OUT_PACK, _OUT_OFF, _OUT = pack(CONTROLLER, ("f_MR3", "t_MR1", "t_MR2", "t_MR3", "f_TR2", "t_TR2"))
    _STATE = struct.Struct(f"{len(STATE_NAMES)}d")

    def __init__(self, resources, **kwargs):
        super().__init__(resources, **kwargs)
        self.controller: FlightController | None = None
        self._key = None

    def _bind(self):
        key = tuple(self.v[i] for i in self._P)
        if key != self._key:
            try:
                self.controller = FlightController(**dict(zip(self._PARAMS, key)))
            except (ControllerError, ParameterError) as e:
                return str(e)
            self._key = key
        return ""

    def _command(self, h):
        out, state = self.controller.step(self.v[self._X].tolist(), self.v[self._R].tolist(), self.w.tolist(), h)
        self._OUT_PACK.pack_into(self._v, self._OUT_OFF, *out[:6])
        return state

    def initialize(self, tolerance):
        message = self._bind()
        if not message:
            self._STATE.pack_into(self._w, 0, *self.controller.start(self.v[self._X].tolist()))
            self._command(0.0)
        return message

    def update_calculated(self):
        """Before initialization ends: the commands initialization would give (the
        InitialUnknowns' dependencies), unless a parameter breaks a rule (the exit refuses)."""
        self.initialize(0.0)
        return ""

    def tuned(self):
        return self._bind()

    def restored(self, stepping, tolerance):
        return self._bind() if stepping else ""

    def do_step(self, t, h, tolerance):
        self._STATE.pack_into(self._w, 0, *self._command(h))
        return ""
