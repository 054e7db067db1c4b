"""The Python hooks of the References FMU (:class:`helifmu.models.hooks.Hooks`) and the
reference CSV they play.

Standard library only: this module runs inside the FMU.
"""
from __future__ import annotations

from pathlib import Path

from ... import steptable
from ..hooks import Hooks
from .table import REFERENCES

#: Name of the reference file inside the References FMU's resources.
REFERENCE_FILE = "references.csv"


def read_references(path) -> tuple[list[float], list[list[float]]]:
    """Times and rows of a reference CSV with this model's columns (the header
    ``time,q1_ref,q2_ref,q3_ref,q6_ref``): :func:`helifmu.steptable.read_references`, its
    rules and messages (a ValueError naming the file, the line and the rule)."""
    return steptable.read_references(path, REFERENCES.names("output"))


class ReferencesHooks(Hooks):
    """Plays the reference CSV bundled in its resources, piecewise constant: at time t the
    last row whose time is at or before t (:func:`helifmu.steptable.row_at`).
    ``w[0]`` is the time shown."""

    table = REFERENCES
    n_internal = 1

    def __init__(self, resources, **kwargs):
        super().__init__(resources, **kwargs)
        self.times, self.rows = read_references(Path(resources) / REFERENCE_FILE)

    def _show(self, t):
        row = self.rows[steptable.row_at(self.times, t)]
        for j, value in enumerate(row):
            self.v[j] = value
        self.w[0] = t
        return ""

    def started(self, start_time):
        return self._show(start_time)

    def restored(self, stepping, tolerance):
        return self._show(self.w[0])

    def do_step(self, t, h, tolerance):
        return self._show(t + h)
