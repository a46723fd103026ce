"""A function in a forked child (the animation drawn beside the figures): its value, its
failure and its end reach the parent; a cancelled child leaves no temporary file."""

from __future__ import annotations

import os
import signal
import time

import pytest

from encircle.background import Background

forks = pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="runs inline on one core")


def _pid_and(x: int) -> tuple[int, int]:
    return os.getpid(), 2 * x


def _fails() -> None:
    raise ValueError("no frames to draw")


def _killed() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _writes_then_sleeps(path: str) -> None:
    with open(path, "w") as f:
        f.write("half")
    time.sleep(30)


@forks
def test_the_value_comes_from_another_process():
    (pid, value), took = Background(_pid_and, 21).result()
    assert value == 42 and pid != os.getpid() and took >= 0


def test_a_failure_in_the_child_is_raised_in_the_parent():
    with pytest.raises(ValueError, match="no frames to draw"):
        Background(_fails).result()


@forks
def test_a_child_that_dies_says_how():
    with pytest.raises(RuntimeError, match="ended with code -9"):
        Background(_killed).result()


@forks
def test_cancel_ends_the_child_and_removes_what_it_left(tmp_path):
    tmp = tmp_path / "mission.gif.tmp"
    job = Background(_writes_then_sleeps, str(tmp), leftovers=[tmp])
    for _ in range(200):  # until the child has written
        if tmp.exists():
            break
        time.sleep(0.01)
    assert tmp.exists()
    start = time.perf_counter()
    job.cancel()
    assert time.perf_counter() - start < 25  # ended by SIGTERM, not after its 30 s sleep
    assert not tmp.exists()
