"""Fault descriptions (the scenario's ``faults`` list, ``--faults``) and the presets.

A fault is active from ``start_s`` for ``duration_s`` (null: to the end). Network faults change
a link's settings or cut it; perception faults spoil the drone's frames (no spill seen, false
blobs, glare, noisy pixels); navigation faults withhold GNSS fixes (the filters dead-reckon) or
offset them by a jump. ``sim/faults.py`` injects them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import Field, TypeAdapter, ValidationError

from encircle.errors import FaultError
from encircle.schema import Section


class _Fault(Section):
    start_s: float = Field(0.0, ge=0, description="when the fault begins [s]")
    duration_s: float | None = Field(None, gt=0, description="how long [s]; null: to the end")

    def active(self, t: float) -> bool:
        return t >= self.start_s and (self.duration_s is None or t < self.start_s + self.duration_s)

    @property
    def end_s(self) -> float | None:
        return None if self.duration_s is None else self.start_s + self.duration_s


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

PRESETS: dict[str, list[dict]] = {
    "lossy-30-bursty": [{"kind": "loss", "burst_enter": 0.13, "burst_exit": 0.3}],
    "lossy-50": [{"kind": "loss", "loss": 0.5}],
    "slow-radio": [{"kind": "latency", "latency_s": 0.5, "jitter_s": 0.5}],
    "link-cut-30s": [
        {"kind": "partition", "between": ["iris", "medusa"], "start_s": 150.0, "duration_s": 30.0}
    ],
    "dropout": [{"kind": "dropout", "vehicle": "medusa2", "start_s": 30.0}],
    "silent-30s": [{"kind": "silence", "vehicle": "medusa", "start_s": 150.0, "duration_s": 30.0}],
    "detection-dropout-20s": [{"kind": "detection_dropout", "start_s": 150.0, "duration_s": 20.0}],
    "noisy-frames": [{"kind": "glare"}, {"kind": "pixel_noise", "fraction": 0.005}],
    "false-blobs": [{"kind": "false_blobs"}],
    "gnss-outage-10s": [
        {"kind": "gnss_outage", "vehicle": "medusa", "start_s": 150.0, "duration_s": 10.0}
    ],
    "gnss-jump-5m": [
        {
            "kind": "gnss_jump",
            "vehicle": "medusa",
            "start_s": 150.0,
            "duration_s": 10.0,
            "offset_m": [5.0, 0.0],
        }
    ],
}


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
