"""What the command-line tools share: a user's mistake is one line and exit status 2.

:class:`helifmu.errors.UserError` is a mistake of the user's (a bad option, an unknown variable, a value an
FMU refuses, a bad file): :func:`run` prints ``prog: message`` on stderr and returns 2;
with ``--debug`` among the arguments the traceback is shown instead. Output piped into a
command that stops reading (``| head``) ends the tool quietly with status 141, as a
SIGPIPE would.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from contextlib import contextmanager

from .errors import UserError


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each default said once: ``(default: X)`` added only where the help
    does not say its default already and there is one to say (not None, False or [])."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default:" in text or "%(default)" in text or action.default in (None, False, [], argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


_interrupted = False


def interrupted() -> bool:
    """Whether Ctrl-C was pressed inside :func:`deferred_interrupt`."""
    return _interrupted


def check_interrupt():
    """Raise KeyboardInterrupt if Ctrl-C was pressed inside :func:`deferred_interrupt`."""
    if _interrupted:
        raise KeyboardInterrupt


@contextmanager
def deferred_interrupt():
    """Ctrl-C only noted (a second one interrupts at once), so that it does not land inside the
    Python code of an FMU (which would report it as the FMU's own error): the caller checks
    :func:`check_interrupt` between steps."""
    global _interrupted
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def note(signum, frame):
        global _interrupted
        if _interrupted:
            raise KeyboardInterrupt
        _interrupted = True

    _interrupted = False
    old = signal.signal(signal.SIGINT, note)
    try:
        yield
        check_interrupt()
    finally:
        signal.signal(signal.SIGINT, old)
        _interrupted = False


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
    except BrokenPipeError:
        if debug:
            raise
        # the reader is gone: nothing more to say, and nothing at exit's flush either
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return 141
