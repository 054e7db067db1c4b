"""The Helicopter and HelicopterNE FMUs as pythonfmu slaves: each a ``Fmi2Slave`` (its variables
registered from :data:`helifmu.models.helicopter.table.HELICOPTER` by
:class:`helifmu.models.slave.TableSlave`) and the hooks ``runtime/python.h`` calls
(:class:`helifmu.models.helicopter.hooks.HelicopterHooks`), one class and one state.

The class name is the FMU's modelIdentifier. Standard library and pythonfmu only: this module
runs inside the FMU.
"""
from __future__ import annotations

from ..slave import Fmi2Slave, TableSlave
from .hooks import HelicopterHooks, HelicopterNEHooks


class Helicopter(TableSlave, HelicopterHooks, Fmi2Slave):
    """The seed paper's helicopter, Kane's equations (14) and (34), integrated by
    Dormand–Prince 5(4) over each communication step; the FMU state holds the step size the
    integrator proposes next."""


class HelicopterNE(TableSlave, HelicopterNEHooks, Fmi2Slave):
    """The same helicopter with the equations of motion derived by Newton–Euler."""
