"""Path descriptions in scenario files: one model per path type, each builds a geometry Path."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from encircle.geometry.paths import (
    Arc,
    BSplinePath,
    Circle,
    Lemniscate,
    Line,
    Path,
    PathSequence,
    lawn_mower,
)

Point2 = tuple[float, float]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class LineSpec(_Spec):
    """Straight segment, gamma in [0, 1]."""

    type: Literal["line"] = "line"
    start: Point2 = Field(description="start point [m] (east, north)")
    end: Point2 = Field(description="end point [m] (east, north)")

    def build(self) -> Path:
        return Line(self.start, self.end)


class ArcSpec(_Spec):
    """Circular arc, gamma in [0, 1]; positive sweep turns left (counter-clockwise)."""

    type: Literal["arc"] = "arc"
    center: Point2 = Field(description="centre [m]")
    radius_m: float = Field(gt=0, description="radius [m]")
    start_angle_deg: float = Field(0.0, description="polar angle of the start point [deg]")
    sweep_deg: float = Field(description="signed sweep [deg], any magnitude")

    def build(self) -> Path:
        return Arc(
            self.center,
            self.radius_m,
            math.radians(self.start_angle_deg),
            math.radians(self.sweep_deg),
        )


class CircleSpec(_Spec):
    """Full circle, periodic; one unit of gamma per turn."""

    type: Literal["circle"] = "circle"
    center: Point2 = Field(description="centre [m]")
    radius_m: float = Field(gt=0, description="radius [m]")
    start_angle_deg: float = Field(0.0, description="polar angle of the start point [deg]")
    clockwise: bool = Field(False, description="travel clockwise")

    def build(self) -> Path:
        return Circle(
            self.center, self.radius_m, math.radians(self.start_angle_deg), self.clockwise
        )


class LemniscateSpec(_Spec):
    """Lemniscate of Bernoulli (figure eight), periodic; one unit of gamma per figure."""

    type: Literal["lemniscate"] = "lemniscate"
    center: Point2 = Field((0.0, 0.0), description="centre [m]")
    half_width_m: float = Field(gt=0, description="half-width a [m]")
    rotation_deg: float = Field(0.0, description="rotation of the long axis from east [deg]")

    def build(self) -> Path:
        return Lemniscate(self.center, self.half_width_m, math.radians(self.rotation_deg))


class LawnMowerSpec(_Spec):
    """Straight legs joined by half circles (the lab's search pattern); one gamma unit a section."""

    type: Literal["lawn_mower"] = "lawn_mower"
    start: Point2 = Field((0.0, 0.0), description="start of the first leg [m]")
    heading_deg: float = Field(0.0, description="direction of the first leg [deg from east]")
    leg_length_m: float | list[float] = Field(
        60.0, description="length of every leg, or one length per leg [m]"
    )
    spacing_m: float = Field(26.5, gt=0, description="distance between legs [m]")
    n_legs: int = Field(4, ge=1, description="number of legs")
    first_turn: Literal["left", "right"] = Field("left", description="side of the first turn")

    @field_validator("leg_length_m")
    @classmethod
    def _positive(cls, v: float | list[float]) -> float | list[float]:
        values = v if isinstance(v, list) else [v]
        if not values or any(not x > 0 for x in values):
            raise ValueError("every leg length must be > 0")
        return v

    def build(self) -> Path:
        return lawn_mower(
            self.start,
            math.radians(self.heading_deg),
            self.leg_length_m,
            self.spacing_m,
            self.n_legs,
            self.first_turn,
        )


class BSplineSpec(_Spec):
    """Uniform cubic B-spline through its control points; gamma in [0, points - 3]."""

    type: Literal["bspline"] = "bspline"
    control_points: list[Point2] = Field(min_length=4, description="control points [m]")

    def build(self) -> Path:
        return BSplinePath(self.control_points)


class SequenceSpec(_Spec):
    """Sections joined end to end; section k spans gamma in [k, k + 1]."""

    type: Literal["sequence"] = "sequence"
    sections: list[PathSpec] = Field(min_length=1, description="the sections, in order")

    def build(self) -> Path:
        return PathSequence([s.build() for s in self.sections])


PathSpec = Annotated[
    LineSpec | ArcSpec | CircleSpec | LemniscateSpec | LawnMowerSpec | BSplineSpec | SequenceSpec,
    Field(discriminator="type"),
]
SequenceSpec.model_rebuild()
