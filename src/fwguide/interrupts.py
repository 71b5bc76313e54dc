"""SIGTERM and Ctrl-C for the `fwguide` command: raised where they land, and noted first, because
raised there they can be lost.

Inside a ctypes callback (LLVM calling back into Python as numba writes its cache) an exception is
printed and dropped, and now and then the process died of a segmentation fault at exit. So the
handlers note the signal and raise it outside llvmlite; inside, a timer (SIGALRM) tries again
every RETRY_S until the command is out of it (a cold compile spends seconds there).
`raise_if_terminated` raises a noted one at the checks too: a write's commit, a progress step, the
command's end (`fwguide.cli_io`, `fwguide.cli`). Light on imports: the entry point installs them
before it imports the command (`fwguide.console`).
"""

from __future__ import annotations

import signal
from types import FrameType


class Terminated(BaseException):
    """SIGTERM, raised where the command is: not an Exception, so no `except Exception` stops it."""


_terminated = False
"""Whether SIGTERM has come."""
_interrupted = False
"""Whether SIGINT (Ctrl-C) has come."""
_raise_now = True
"""Whether the handlers raise (outside llvmlite) or only note (`handle_termination`)."""
RETRY_S = 0.05
"""How soon a signal noted inside llvmlite is tried again (`_retry`)."""


def in_llvmlite(frame: FrameType | None) -> bool:
    """Whether `frame` or a caller of it is llvmlite's: a ctypes callback of LLVM's (numba writing
    its cache), where an exception is printed with its traceback and dropped."""
    while frame is not None:
        if str(frame.f_globals.get("__name__", "")).startswith("llvmlite."):
            return True
        frame = frame.f_back
    return False


def _raise_noted(frame: FrameType | None) -> None:
    """Raise the noted signal where the command is; inside llvmlite try again in RETRY_S."""
    if not _raise_now:
        return
    if in_llvmlite(frame):
        signal.setitimer(signal.ITIMER_REAL, RETRY_S)
        return
    raise_if_terminated()


def _terminate(signum: int, frame: FrameType | None) -> None:
    """SIGTERM's handler: note it, and raise Terminated where the command is (`_raise_noted`)."""
    global _terminated
    _terminated = True
    _raise_noted(frame)


def _interrupt(signum: int, frame: FrameType | None) -> None:
    """SIGINT's handler: note it, and raise KeyboardInterrupt where the command is (`_raise_noted`)."""
    global _interrupted
    _interrupted = True
    _raise_noted(frame)


def _retry(signum: int, frame: FrameType | None) -> None:
    """SIGALRM's handler: a signal noted inside llvmlite, tried again (`_raise_noted`)."""
    if _terminated or _interrupted:
        _raise_noted(frame)


def raise_if_terminated() -> None:
    """Raise Terminated if SIGTERM came, KeyboardInterrupt if SIGINT did, even where their
    exception was swallowed."""
    if _terminated:
        raise Terminated
    if _interrupted:
        raise KeyboardInterrupt


def handle_termination(raise_now: bool = True) -> None:
    """SIGTERM (a `kill`, a `timeout`, a job scheduler) unwinds like Ctrl-C: the stages and
    temporary files of the writes in progress are removed (their clean-up runs on any
    BaseException), and `main` exits 143 (128 + 15); Ctrl-C, noted the same way, exits 130.
    Without `raise_now` the handlers only note (the entry point while it imports the command:
    raised inside an import, or in a finaliser one runs, the exception can be printed and dropped;
    the entry point checks once the imports are done).
    A SIGINT the process was started to ignore (`cmd &` in a script, `trap '' INT`) stays
    ignored, as Python leaves it. With `raise_now` a signal noted before is raised here."""
    global _raise_now
    _raise_now = raise_now
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGALRM, _retry)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _interrupt)
    if raise_now:
        raise_if_terminated()
