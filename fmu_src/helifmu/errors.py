"""The library's exceptions. The commands map them to one line and exit status 2
(:func:`helifmu.cli.run`); inside the library they are raised, never printed.
"""
from __future__ import annotations


class HelifmuError(Exception):
    """Base class of the exceptions the library raises on purpose."""


class UserError(HelifmuError, ValueError):
    """A mistake of the user's (a bad option, an unknown variable, a value an FMU refuses, a
    bad file); the message names the thing and the rule."""
