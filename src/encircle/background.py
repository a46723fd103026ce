"""One function run in a forked child process while the parent goes on.

A run's post-run work is the figures (matplotlib, about 1.7 s for ``paper-encircle``) and the
animation (GIF and MP4, about 1.9 s); one after the other they took 24 % of the simulation's
wall time against issue 13's 20 %. The animation needs only the finished result, so it is
drawn in a child beside the figures. The child is forked (it starts at once, with everything
imported, and reads the result without a copy); where there is one core, or no ``fork``, the
function runs inline instead.

The child ignores Ctrl-C and takes SIGTERM's default: the parent handles the signal
(``encircle.signals``) and ends the child. A failure in the child is raised in the parent
when it asks for the result.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from encircle import signals


def _child(send: Any, fn: Callable[..., Any], args: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for signum in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_DFL)
    start = time.perf_counter()
    try:
        value = fn(*args)
        send.send((True, (value, time.perf_counter() - start)))
    except BaseException as exc:  # reported to the parent, which raises it
        try:
            send.send((False, exc))
        except Exception:  # an exception that does not pickle: its text
            send.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        send.close()


class Background:
    """``fn(*args)`` in a forked child (inline without ``fork`` or a second core); its value
    from :meth:`result`, which also says how long the child took."""

    def __init__(self, fn: Callable[..., Any], *args: Any, leftovers: Sequence[Path] = ()) -> None:
        #: files a child ended early may leave (its temporary files): removed by cancel
        self.leftovers = list(leftovers)
        self._inline: tuple[Callable[..., Any], tuple] | None = None
        self._proc: Any = None
        if (os.cpu_count() or 1) < 2 or "fork" not in multiprocessing.get_all_start_methods():
            self._inline = (fn, args)
            return
        ctx = multiprocessing.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(send, fn, args), daemon=True)
        self._proc.start()
        send.close()

    def result(self) -> tuple[Any, float]:
        """``(value, seconds the function took)``; waits for the child, checking for signals
        (a Ctrl-C while waiting ends the child: see :meth:`cancel`)."""
        if self._inline is not None:
            fn, args = self._inline
            start = time.perf_counter()
            return fn(*args), time.perf_counter() - start
        try:
            while not self._recv.poll(0.05):  # data, or the child's end closed
                signals.check()
            try:
                ok, value = self._recv.recv()
            except EOFError:  # it ended without a word (killed)
                self._proc.join()
                raise RuntimeError(
                    f"the background process ended with code {self._proc.exitcode}"
                ) from None
        except BaseException:
            self.cancel()
            raise
        self._proc.join()
        if not ok:
            raise value
        return value

    def cancel(self) -> None:
        """End the child (if any) and wait for it; what it left half-written is removed."""
        if self._proc is None:
            return
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
            for path in self.leftovers:
                path.unlink(missing_ok=True)
        self._proc.join()
