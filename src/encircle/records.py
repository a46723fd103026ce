"""What a run emits and what it leaves: plain data shared by the engine and its recorders.

The engine emits a :class:`RecordEvent` at every record tick to the recorders that subscribe
(the time series behind the metrics, the MCAP log, a live view); at the end it returns a
:class:`SimulationResult`. Nothing here refers to the engine, so ``io/`` and ``analysis/``
depend on these types only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Recorded columns, the same for every vehicle (z and the third estimate are 0 for an ASV).
RECORD_FIELDS = (
    "t",
    "x",
    "y",
    "z",
    "yaw",
    "speed",
    "gamma",
    "gamma_dot",
    "v_d",
    "pd_x",
    "pd_y",
    "cross_track",
    "along_track",
    "pf_error",
    "speed_error",
    "e_gamma",
    "est_x",
    "est_y",
    "est_z",
    "cmd_0",
    "cmd_1",
    "v_coord",
)

#: what each recorded field is, with its unit (the JSON schema of ``/<vehicle>/state`` and the
#: CSV columns)
RECORD_DESCRIPTIONS = {
    "t": "simulated time [s]",
    "x": "true position, east [m]",
    "y": "true position, north [m]",
    "z": "true position, up [m]",
    "yaw": "true heading, from east counter-clockwise [rad]",
    "speed": "true ground speed [m/s]",
    "gamma": "path parameter of the virtual target [-]",
    "gamma_dot": "rate of the path parameter [1/s]",
    "v_d": "desired path-parameter rate from the speed profile [1/s]",
    "pd_x": "virtual target (desired position), east [m]",
    "pd_y": "virtual target (desired position), north [m]",
    "cross_track": "error normal to the path, left positive [m]",
    "along_track": "error along the path tangent [m]",
    "pf_error": "path-following error magnitude [m]",
    "speed_error": "ground speed minus the target's desired speed [m/s]",
    "e_gamma": "virtual-target speed error, gamma_dot - v_d - v_coord [1/s]",
    "est_x": "observer estimate, x (ASV: current east [m/s]; drone: disturbance [m/s^2])",
    "est_y": "observer estimate, y (ASV: current north [m/s]; drone: disturbance [m/s^2])",
    "est_z": "observer estimate, z (drone: disturbance up [m/s^2]; ASV: 0)",
    "cmd_0": "first command (ASV: surge speed [m/s]; drone: acceleration magnitude [m/s^2])",
    "cmd_1": "second command (ASV: yaw rate [rad/s]; drone: yaw [rad])",
    "v_coord": "coordination correction of the path-parameter rate (eq. 44) [1/s]",
}


@dataclass(frozen=True)
class VehicleSample:
    """One vehicle at a record tick: its true pose and its recorded row (RECORD_FIELDS)."""

    name: str
    kind: str
    position: tuple[float, float, float]  # [m] ENU
    attitude: tuple[float, float, float]  # roll, pitch, yaw [rad] (Z-Y-X)
    row: tuple[float, ...]
    #: the path the vehicle follows (a geometry.paths.Path; read only), for recorders to draw
    path: Any = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class CameraFrame:
    """A frame the drone's camera took: the image and the boundary pixels detected in it."""

    t: float
    image: np.ndarray
    pixels: np.ndarray


@dataclass(frozen=True)
class WorldSample:
    """What a mission shows of the world at a record tick (for logs and live views).

    ``boundary`` and ``path`` change rarely: their versions tell a recorder when to log them.
    """

    boundary: np.ndarray  # the true boundary (M, 2) [m]
    boundary_version: int
    path: np.ndarray | None  # the planned path, sampled (K, 2) [m]
    path_version: int
    frame: CameraFrame | None  # the latest camera frame
    camera_tilt_deg: float = 0.0  # the camera's gimbal tilt below its mount [deg]


@dataclass(frozen=True)
class RecordEvent:
    """Everything a recorder gets at one record tick."""

    t: float
    vehicles: tuple[VehicleSample, ...]
    broadcasts: tuple[tuple[str, float], ...]  # (vehicle, time) since the previous event
    separations: tuple[float, ...]  # along-path separation errors of the linked pairs [m]
    world: WorldSample | None = None


@dataclass
class CoordinationRecord:
    """What the team did together: pair separations, broadcast times, link counters."""

    edges: list[tuple[str, str]]
    separation_m: dict[str, np.ndarray]  # "a-b" -> along-path separation error [m] over time
    broadcast_times: dict[str, list[float]]
    link_stats: dict[str, dict]


@dataclass
class EncirclingRecord:
    """What an encircling mission adds to a run's record (truth-side figures for metrics)."""

    detected_at_s: float | None = None
    boundary_times: list[float] = field(default_factory=list)
    boundaries: list[np.ndarray] = field(default_factory=list)  # true boundary snapshots
    signed_distance: dict[str, list[float]] = field(default_factory=dict)  # > 0 outside
    desired_offset_m: dict[str, float] = field(default_factory=dict)
    laps: float = 0.0
    covered_bins: np.ndarray = field(default_factory=lambda: np.zeros(360, dtype=bool))
    replans: list[dict] = field(default_factory=list)
    snapshots: list[dict] = field(default_factory=list)  # point cloud + spline at instants
    frame: dict | None = None  # one camera frame with its detected pixels
    path_messages: int = 0
    path_bytes: int = 0
    path_gaps: int = 0
    final_path: np.ndarray | None = None
    lost_episodes: list[tuple[float, float]] = field(default_factory=list)  # (start, end) [s]
    continuations: int = 0  # search turns planned while the boundary was out of view
    #: frames after first sight in which the detector found no boundary pixel, times the
    #: frame period [s] (what the drone saw, not the truth: issue 16's dynamic altitude)
    out_of_view_s: float = 0.0
    #: (t, true altitude [m]) of the drone at each frame (truth-side, for the metrics)
    altitudes: list[tuple[float, float]] = field(default_factory=list)
    #: (t, the camera's gimbal tilt [deg]) at each frame, when it has a gimbal (else None)
    camera_tilts: list[tuple[float, float]] | None = None
    #: record ticks with a vehicle outside the area, once it has been inside
    operating_area_excursions: int = 0
    #: vehicles launched outside the area (their transit in is not an excursion)
    started_outside: list[str] = field(default_factory=list)
    #: the drone's planned path as it grew: (t, points), at most one every PATH_HISTORY_S
    path_history: list[tuple[float, np.ndarray]] = field(default_factory=list)
    #: the perimeter formation (issue 17): when the boundary closed, who switched when, ...
    team: dict | None = None
    #: the dispersant model: coverage figures, the share sprayed over time, the edge points
    #: with the time each was last sprayed (-inf: never)
    dispersant: dict | None = None
    min_vessel_separation_m: float | None = None
    #: the charted obstacles' outlines (for the figures), each vessel's least clearance from
    #: them [m] and the record ticks with a vessel inside its keep_out_m (issue 16)
    obstacles: list[np.ndarray] = field(default_factory=list)
    obstacle_clearance_m: dict[str, float] = field(default_factory=dict)
    keep_out_violations: int = 0
    #: each vessel's largest |kappa| of its path where it was, times its tightest bend
    #: (formation.min_radius_m or its turning radius): above 1, tighter than it may turn
    path_curvature_ratio: dict[str, float] = field(default_factory=dict)
    #: the same at every record tick from first sight: (t, ratio) a vessel
    path_curvature: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    #: each vessel's offset-path refits refused as bending tighter than its limit where the
    #: old path did not (formation.curvature_limit: constrain)
    offset_paths_refused: dict[str, int] = field(default_factory=dict)
    #: each vessel's offset-path builds' wall times [ms], and their fits' alone
    offset_build_ms: dict[str, list[float]] = field(default_factory=dict)
    offset_fit_ms: dict[str, list[float]] = field(default_factory=dict)


#: spacing of the planned-path snapshots kept for the animation [s]
PATH_HISTORY_S = 5.0


@dataclass
class SimulationResult:
    """Recorded time series: ``series[vehicle][field]`` is a 1-D array over record times."""

    scenario: Any  # config.scenario.Scenario
    series: dict[str, dict[str, np.ndarray]]
    sim_time_s: float
    reference_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    coordination: CoordinationRecord | None = None
    encircling: EncirclingRecord | None = None
    faults: dict | None = None  # what was injected and what it did
    #: vehicle -> (what its observer estimates, e.g. "current_estimate", and the true value)
    estimates: dict[str, tuple[str, tuple[float, ...]]] = field(default_factory=dict)
    timing_s: dict[str, float] = field(default_factory=dict)  # wall time per engine phase
