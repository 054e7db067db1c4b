"""What the command-line tools share: a user's mistake is one line and exit status 2.

:class:`UserError` is a mistake of the user's (a bad option, an unknown variable, a value an
FMU refuses, a bad file): :func:`run` prints ``prog: message`` on stderr and returns 2;
with ``--debug`` among the arguments the traceback is shown instead.
"""
from __future__ import annotations

import sys


class UserError(ValueError):
    """A mistake of the user's; the message names the thing and the rule."""


def named_numbers(pairs, option: str = "--set") -> dict[str, float]:
    """``{name: value}`` from ``[(name, text), ...]`` of *option*; a text that is not a
    number is a :class:`UserError` naming both."""
    values = {}
    for name, text in pairs:
        try:
            values[name] = float(text)
        except ValueError:
            raise UserError(f"{option} {name} {text}: the value must be a number") from None
    return values


def run(prog: str, main, argv=None) -> int:
    """``main(argv)``, with a :class:`UserError` (or a missing file) as one line and status 2."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    try:
        return main(argv)
    except (UserError, FileNotFoundError) as e:
        if debug:
            raise
        text = str(e) if isinstance(e, UserError) else f"{e.filename}: no such file"
        print(f"{prog}: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
