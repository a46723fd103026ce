"""The base of every configuration model: unknown fields refused, non-finite numbers refused.

Each component's settings are one pydantic model defined beside the algorithm (gains, a
vehicle's parameters, the planner's, a link's); the scenario file reuses those models as its
sections, so a setting is defined, bounded and described in one place.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Settings(BaseModel):
    """Frozen, strict settings: ``extra="forbid"``, no NaN or infinity anywhere."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Section(BaseModel):
    """A mutable scenario section (overrides edit it), with the same strictness."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
