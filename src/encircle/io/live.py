"""A live view: the run's channels streamed over the Foxglove WebSocket protocol as it goes.

The server (foxglove-sdk's) shares the MCAP log's context, so a viewer sees exactly the
channels and messages that the file gets. It binds to 127.0.0.1 unless told otherwise. The run
is paced so that simulated time runs at ``speed`` times the wall clock (``None``: as fast as it
can), which is what a viewer watching a 20-minute mission needs.
"""

from __future__ import annotations

import logging
import time

import foxglove

from encircle.records import RecordEvent

log = logging.getLogger(__name__)


class LiveView:
    """A recorder: serves ``context`` on ``host:port`` and paces the run to ``speed``."""

    def __init__(
        self,
        context: foxglove.Context,
        host: str = "127.0.0.1",
        port: int = 8765,
        speed: float | None = 1.0,
        name: str = "encircle",
    ) -> None:
        self.server = foxglove.start_server(name=name, host=host, port=port, context=context)
        self.host, self.port = host, self.server.port
        self.speed = speed
        self._start: float | None = None

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def on_record(self, event: RecordEvent) -> None:
        now = time.monotonic()
        if self._start is None:
            self._start = now - (event.t / self.speed if self.speed else 0.0)
        if self.speed:
            ahead = event.t / self.speed - (now - self._start)
            if ahead > 0:
                time.sleep(ahead)

    def close(self) -> None:
        self.server.stop()
