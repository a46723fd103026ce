"""Fault descriptions (the scenario's ``faults`` list, ``--faults``) and the presets.

A fault is active from ``start_s`` for ``duration_s`` (null: to the end); ``start_s`` counts from
``after`` (the start, or the mission's first sight of the spill), and ``start_fraction`` adds a
share of the run's duration. Vehicles are named, or given by role: ``drone`` (the first
quadrotor), ``vessel`` (the first ASV), ``vessel[k]`` (the k-th ASV), ``all`` (every vehicle: one
fault each); roles are resolved when the scenario loads, so presets work on any scenario that
has the vehicles they need, and say why when it has not. Network faults change
a link's settings or cut it; perception faults spoil the drone's frames (no spill seen, false
blobs, glare, noisy pixels); navigation faults withhold GNSS fixes (the filters dead-reckon) or
offset them by a jump. ``sim/faults.py`` injects them.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, TypeAdapter, ValidationError

from encircle.errors import FaultError
from encircle.schema import Section


class _Fault(Section):
    start_s: float = Field(0.0, ge=0, description="when the fault begins, after `after` [s]")
    duration_s: float | None = Field(None, gt=0, description="how long [s]; null: to the end")
    after: Literal["start", "first_sight"] = Field(
        "start", description="what start_s counts from: the run's start or the first sight"
    )
    start_fraction: float | None = Field(
        None, ge=0, le=1, description="adds this share of the run's duration to start_s"
    )

    def begins(self, events: dict[str, float] | None = None) -> float | None:
        """When the fault begins [s], or None while its event has not happened."""
        if self.after == "start":
            return self.start_s
        t0 = (events or {}).get(self.after)
        return None if t0 is None else t0 + self.start_s

    def active(self, t: float, events: dict[str, float] | None = None) -> bool:
        begin = self.begins(events)
        if begin is None or t < begin:
            return False
        return self.duration_s is None or t < begin + self.duration_s


class PartitionFault(_Fault):
    kind: Literal["partition"] = "partition"
    between: tuple[str, str] = Field(description="the link cut (both directions)")


class LossFault(_Fault):
    kind: Literal["loss"] = "loss"
    between: tuple[str, str] | None = Field(None, description="one link, or null: every link")
    loss: float = Field(0.0, ge=0, le=1, description="independent loss probability")
    burst_enter: float = Field(0.0, ge=0, le=1, description="Gilbert-Elliott P(good -> bad)")
    burst_exit: float = Field(0.3, ge=0, le=1, description="Gilbert-Elliott P(bad -> good)")
    burst_loss: float = Field(1.0, ge=0, le=1, description="loss probability in the bad state")


class LatencyFault(_Fault):
    kind: Literal["latency"] = "latency"
    between: tuple[str, str] | None = Field(None, description="one link, or null: every link")
    latency_s: float = Field(0.5, ge=0, description="transport delay [s]")
    jitter_s: float = Field(0.5, ge=0, description="extra uniform delay [s]")


class SilenceFault(_Fault):
    kind: Literal["silence"] = "silence"
    vehicle: str = Field(description="this vehicle's radio is off (it neither sends nor hears)")


class DropoutFault(_Fault):
    kind: Literal["dropout"] = "dropout"
    vehicle: str = Field(description="this vehicle drops out: radio off, controllers stopped")


class DetectionDropoutFault(_Fault):
    kind: Literal["detection_dropout"] = "detection_dropout"


class FalseBlobsFault(_Fault):
    kind: Literal["false_blobs"] = "false_blobs"
    count: int = Field(3, ge=1, description="red blobs in view that are not the spill")
    radius_m: float = Field(2.0, gt=0, description="blob radius [m]")


class GlareFault(_Fault):
    kind: Literal["glare"] = "glare"
    patches: int = Field(4, ge=1, description="bright sun-glint patches in the image")


class PixelNoiseFault(_Fault):
    kind: Literal["pixel_noise"] = "pixel_noise"
    fraction: float = Field(0.01, gt=0, le=0.2, description="share of pixels turned red")


class GnssOutageFault(_Fault):
    kind: Literal["gnss_outage"] = "gnss_outage"
    vehicle: str = Field(description="this vehicle gets no GNSS fix")


class GnssJumpFault(_Fault):
    kind: Literal["gnss_jump"] = "gnss_jump"
    vehicle: str = Field(description="this vehicle's fixes jump")
    offset_m: tuple[float, float] = Field((5.0, 0.0), description="the jump [east, north] [m]")


FaultSpec = Annotated[
    PartitionFault
    | LossFault
    | LatencyFault
    | SilenceFault
    | DropoutFault
    | DetectionDropoutFault
    | FalseBlobsFault
    | GlareFault
    | PixelNoiseFault
    | GnssOutageFault
    | GnssJumpFault,
    Field(discriminator="kind"),
]
_FAULT_LIST = TypeAdapter(list[FaultSpec])

#: fault presets, by role and relative time, so that they apply to any scenario that has the
#: vehicles (and the mission) they need
PRESETS: dict[str, list[dict]] = {
    "lossy-30-bursty": [{"kind": "loss", "burst_enter": 0.13, "burst_exit": 0.3}],
    "lossy-50": [{"kind": "loss", "loss": 0.5}],
    "slow-radio": [{"kind": "latency", "latency_s": 0.5, "jitter_s": 0.5}],
    "link-cut-30s": [
        {
            "kind": "partition",
            "between": ["drone", "vessel"],
            "start_fraction": 0.25,
            "duration_s": 30.0,
        }
    ],
    "dropout": [{"kind": "dropout", "vehicle": "vessel[1]", "start_fraction": 0.1}],
    "dropout-mid": [{"kind": "dropout", "vehicle": "vessel[1]", "start_fraction": 0.45}],
    "silent-30s": [
        {"kind": "silence", "vehicle": "vessel", "start_fraction": 0.25, "duration_s": 30.0}
    ],
    "detection-dropout-20s": [
        {"kind": "detection_dropout", "after": "first_sight", "start_s": 30.0, "duration_s": 20.0}
    ],
    "noisy-frames": [{"kind": "glare"}, {"kind": "pixel_noise", "fraction": 0.005}],
    "false-blobs": [{"kind": "false_blobs"}],
    "gnss-outage-10s": [
        {"kind": "gnss_outage", "vehicle": "vessel", "start_fraction": 0.25, "duration_s": 10.0}
    ],
    "gnss-jump-5m": [
        {
            "kind": "gnss_jump",
            "vehicle": "vessel",
            "start_fraction": 0.25,
            "duration_s": 10.0,
            "offset_m": [5.0, 0.0],
        }
    ],
}

#: what each preset does (``encircle faults``)
PRESET_HELP = {
    "lossy-30-bursty": "every link: bursty loss (Gilbert-Elliott), about 30 % of packets",
    "lossy-50": "every link: half the packets lost, independently",
    "slow-radio": "every link: 0.5 s latency plus up to 0.5 s jitter",
    "link-cut-30s": "the drone-vessel link cut for 30 s from a quarter of the run",
    "dropout": "the second vessel drops out (radio and controllers off) from a tenth of the run",
    "dropout-mid": "the second vessel drops out at 45 % of the run (after encircle-team's "
    "switch to the closed boundary: the others re-spread)",
    "silent-30s": "the first vessel's radio off for 30 s from a quarter of the run",
    "detection-dropout-20s": "the camera sees no spill for 20 s, 30 s after the first sight",
    "noisy-frames": "sun glint and red pixel noise in every frame",
    "false-blobs": "three red blobs that are not the spill in view",
    "gnss-outage-10s": "the first vessel gets no GNSS fix for 10 s from a quarter of the run",
    "gnss-jump-5m": "the first vessel's fixes jump 5 m east for 10 s from a quarter of the run",
}

FRAME_KINDS = {"detection_dropout", "false_blobs", "glare", "pixel_noise"}
NETWORK_KINDS = {"partition", "loss", "latency", "silence"}
_ROLE = re.compile(r"^(drone|vessel)(?:\[(\d+)\])?$")


def _role(role: str, scenario: Any, where: str) -> str:
    """A vehicle's name from a role (``drone``, ``vessel``, ``vessel[k]``) or a name."""
    m = _ROLE.match(role)
    if m is None:
        return role  # a name: checked against the vehicles by the scenario
    kind = "quadrotor" if m.group(1) == "drone" else "asv"
    of_kind = [v.name for v in scenario.vehicles if v.kind == kind]
    k = int(m.group(2) or 0)
    if k >= len(of_kind):
        have = f"{len(of_kind)} {m.group(1)}(s)" + (f": {', '.join(of_kind)}" if of_kind else "")
        raise ValueError(
            f"{where}: {role!r} needs a {m.group(1)} number {k + 1}, the scenario has {have}"
        )
    return of_kind[k]


def resolve_faults(faults: list, scenario: Any) -> list:
    """``faults`` with roles replaced by names, ``all`` expanded, ``start_fraction`` applied,
    and a refusal (ValueError) for a fault the scenario cannot have."""
    out = []
    for k, fault in enumerate(faults):
        where = f"faults[{k}] ({fault.kind})"
        if fault.kind in FRAME_KINDS and scenario.mission.kind != "encircle":
            raise ValueError(f"{where}: needs the encircling mission's camera")
        if fault.after == "first_sight" and scenario.mission.kind != "encircle":
            raise ValueError(f"{where}: after first_sight needs an encircling mission")
        if fault.kind in NETWORK_KINDS and scenario.coordination is None:
            raise ValueError(f"{where}: needs a team with radio links (coordination)")
        update: dict[str, Any] = {}
        if fault.start_fraction is not None:
            update["start_s"] = fault.start_s + fault.start_fraction * scenario.duration_s
            update["start_fraction"] = None
        if getattr(fault, "between", None) is not None:
            pair = tuple(_role(r, scenario, f"{where}.between") for r in fault.between)
            if pair[0] == pair[1]:
                raise ValueError(f"{where}.between: a link needs two vehicles, got {pair}")
            update["between"] = pair
        vehicle = getattr(fault, "vehicle", None)
        if vehicle == "all":
            out += [
                fault.model_copy(update={**update, "vehicle": v.name}) for v in scenario.vehicles
            ]
            continue
        if vehicle is not None:
            update["vehicle"] = _role(vehicle, scenario, f"{where}.vehicle")
        out.append(fault.model_copy(update=update) if update else fault)
    return out


def load_faults(name_or_path: str) -> list[dict]:
    """Fault descriptions from a preset name or a YAML file (a list of faults)."""
    if name_or_path in PRESETS:
        return [dict(f) for f in PRESETS[name_or_path]]
    if not name_or_path.strip():
        raise FaultError(f"--faults: empty name (presets: {', '.join(sorted(PRESETS))})")
    path = Path(name_or_path)
    if path.is_dir():
        raise FaultError(f"--faults {name_or_path}: is a folder, expected a preset or a YAML file")
    if not path.exists():
        raise FaultError(
            f"--faults {name_or_path}: no such preset or file (presets: "
            f"{', '.join(sorted(PRESETS))})"
        )
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise FaultError(f"{path}: cannot read the file ({exc})") from None
    except yaml.YAMLError:
        raise FaultError(f"{path}: not valid YAML") from None
    if isinstance(data, dict) and "faults" in data:
        data = data["faults"]
    if not isinstance(data, list):
        raise FaultError(f"{path}: expected a list of faults")
    try:
        _FAULT_LIST.validate_python(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err["loc"])
        raise FaultError(f"{path}: faults{where}: {err['msg']}") from None
    return data
