"""Ctrl-C and SIGTERM held back while code that must not be interrupted by a Python exception runs.

Standard library only, so that the command can use it before numpy, fmpy and the FMUs are loaded.
"""
from __future__ import annotations

import contextlib
import signal

_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM}


@contextlib.contextmanager
def signals_held():
    """Hold Ctrl-C and SIGTERM back for the length of an FMU call; they arrive when it returns.

    An FMU built by pythonfmu runs Python in this interpreter, partly through the C API's PyRun_*: a
    KeyboardInterrupt raised inside that code is seen by CPython as unhandled at top level, and the process
    then ends by killing itself with SIGINT after the command had already returned 130. Held back, the signal
    interrupts the master's own code between FMU calls instead.
    """
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)
    except (AttributeError, OSError, ValueError):  # no POSIX signal masks here
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
