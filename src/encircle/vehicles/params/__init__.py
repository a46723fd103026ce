"""Named parameter sets (a vessel, an airframe, a camera), each with its sources.

A scenario names a set (``medusa: medusa``) or gives every field; ``scenarios show`` writes the
set out in full. Sets are data: the models they fill are defined beside the algorithms that use
them (``vehicles/asv.py``, ``vehicles/quadrotor.py``, ``perception/camera.py``).
"""

from __future__ import annotations

import importlib
from typing import Any

#: group -> name -> "module:attribute" of the set
SETS: dict[str, dict[str, str]] = {
    "vessel": {"medusa": "encircle.vehicles.params.medusa:MEDUSA"},
    "aircraft": {"iris": "encircle.vehicles.params.iris:IRIS"},
    "camera": {"paper": "encircle.vehicles.params.paper_camera:PAPER_CAMERA"},
}


def named_set(group: str, name: str) -> Any:
    """The parameter set ``name`` of ``group``; ValueError naming the known ones."""
    sets = SETS[group]
    if name not in sets:
        raise ValueError(f"unknown {group} parameter set {name!r} (known: {', '.join(sets)})")
    module, _, attr = sets[name].partition(":")
    return getattr(importlib.import_module(module), attr)


def expand_named(group: str):
    """A pydantic 'before' validator: a set's name stands for all its fields."""

    def expand(value: Any) -> Any:
        if isinstance(value, str):
            return named_set(group, value).model_dump()
        return value

    return expand
