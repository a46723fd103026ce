"""SIGTERM and SIGHUP end a run as Ctrl-C does: the log is closed, nothing half-written is left.

:func:`install` routes SIGINT, SIGTERM and SIGHUP here. A signal is recorded, and turned into
:class:`Interrupted` (a ``KeyboardInterrupt``, so every ``finally`` and ``except
KeyboardInterrupt`` runs) either at once (:func:`immediate` mode, for commands that mostly wait)
or at the next :func:`check`: a run checks at every record tick and between output files, so the
exception never lands in an import, a destructor or a native write, where Python would swallow
it. Only the first signal raises; later ones cannot interrupt the clean-up it started. The exit
code is 128 + the first signal's number.
"""

from __future__ import annotations

import signal
from types import FrameType

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """The process was asked to stop by ``signum``."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


_received: list[int] = []
_state = {"raised": False, "immediate": False, "installed": False}


def _raise_first() -> None:
    _state["raised"] = True
    raise Interrupted(_received[0])


def _handler(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    if _state["immediate"] and not _state["raised"]:
        _raise_first()


def install() -> None:
    """Route SIGINT, SIGTERM and SIGHUP here (call from the main thread), except a signal the
    process was started ignoring: ``nohup`` ignores SIGHUP, and a shell starts a background
    job (``encircle run ... &``) ignoring SIGINT, so that the terminal's Ctrl-C and hang-up
    leave it running; Python keeps an inherited SIGINT ignore for the same reason. Routing
    them anyway stopped a ``nohup`` run at hang-up, and a background run at a Ctrl-C meant for
    the shell."""
    _received.clear()
    _state.update(raised=False, immediate=False, installed=True)
    for sig in HANDLED:
        if signal.getsignal(sig) is signal.SIG_IGN:
            continue
        signal.signal(sig, _handler)


def ignore_from_now() -> None:
    """Ignore the handled signals (as the process exits: Python's finalisation would otherwise
    restore the default action, and a late SIGTERM would kill a process that has cleaned up)."""
    for sig in HANDLED:
        signal.signal(sig, signal.SIG_IGN)


def immediate(on: bool = True) -> None:
    """Raise at the signal itself (a command that waits on workers has no checkpoints)."""
    _state["immediate"] = on
    if on:
        check()


def check() -> None:
    """Raise :class:`Interrupted` if a signal came and has not been raised yet."""
    if _received and not _state["raised"]:
        _raise_first()


def first_received() -> int | None:
    """The first signal received since :func:`install`, if any."""
    return _received[0] if _received else None


def exit_code(exc: BaseException) -> int:
    """128 + signal for an :class:`Interrupted`; 130 (SIGINT) for a plain KeyboardInterrupt."""
    return exc.exit_code if isinstance(exc, Interrupted) else 128 + signal.SIGINT


def name(exc: BaseException) -> str:
    return signal.Signals(exc.signum).name if isinstance(exc, Interrupted) else "SIGINT"


class Checkpoint:
    """A recorder that checks for a signal at every record tick of a run."""

    def on_record(self, event: object) -> None:
        check()

    def close(self) -> None:
        pass
