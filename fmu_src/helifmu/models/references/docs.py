"""The documentation sections of the References FMU (``documentation/index.html``)."""
from __future__ import annotations

from ..sections import pre, timing
from .hooks import ReferencesHooks


def sections():
    return (("Data", pre(ReferencesHooks.__doc__)), timing())
