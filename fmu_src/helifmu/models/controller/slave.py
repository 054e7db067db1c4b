"""The Controller FMU as a pythonfmu slave: a ``Fmi2Slave`` (its variables registered from
:data:`helifmu.models.controller.table.CONTROLLER` by :class:`helifmu.models.slave.TableSlave`)
and the hooks ``runtime/python.h`` calls (:class:`helifmu.models.controller.hooks.ControllerHooks`),
one class and one state.

The class name is the FMU's modelIdentifier. Standard library and pythonfmu only: this module
runs inside the FMU.
"""
from __future__ import annotations

from ..slave import Fmi2Slave, TableSlave
from .hooks import ControllerHooks


class Controller(TableSlave, ControllerHooks, Fmi2Slave):
    """The nonlinear flight controller, sampled at each communication point; the FMU state
    holds its integrals and its shaped references."""
