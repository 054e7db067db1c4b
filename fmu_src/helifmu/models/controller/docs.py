"""The documentation sections of the Controller FMU (``documentation/index.html``)."""
from __future__ import annotations

from ..sections import pre, timing
from . import controller


def sections():
    return (("Control law", pre(controller.__doc__)), timing(),
            ("Errors", "<p>A NaN or infinite value: fmi2Error naming the variable. A parameter "
             "outside its range or breaking its rule (see the table): fmi2Error when it is set "
             "(the old value is kept).</p>"))
