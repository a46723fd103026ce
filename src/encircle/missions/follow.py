"""The default mission: the team follows the scenario's reference path (``mission.path``).

It adds nothing to a tick and never ends early: the null mission of the engine.
"""

from __future__ import annotations

from typing import Any

from encircle.geometry.paths import Path


class FollowMission:
    camera_sensor = None

    def __init__(self, scenario: Any) -> None:
        self._reference = scenario.mission.path.build()

    def reference(self) -> Path:
        return self._reference

    def attach(self, agents: list) -> None:
        """Nothing onboard beyond the path-following law and the coordination."""

    def on_tick(self, ctx: Any) -> None:
        """The world has nothing of its own to do."""

    def on_record(self, t: float) -> None:
        return None

    def done(self) -> bool:
        return False

    def events(self) -> dict[str, float]:
        return {}

    def result(self) -> None:
        return None
