"""The References FMU as a pythonfmu slave: a ``Fmi2Slave`` (its variables registered from
:data:`helifmu.models.references.table.REFERENCES` by :class:`helifmu.models.slave.TableSlave`)
and the hooks ``runtime/python.h`` calls (:class:`helifmu.models.references.hooks.ReferencesHooks`),
one class and one state.

The class name is the FMU's modelIdentifier. Standard library and pythonfmu only: this module
runs inside the FMU.
"""
from __future__ import annotations

from ..slave import Fmi2Slave, TableSlave
from .hooks import ReferencesHooks


class References(TableSlave, ReferencesHooks, Fmi2Slave):
    """Plays ``references.csv`` of its resources folder, piecewise constant; the FMU state
    holds the time shown."""
