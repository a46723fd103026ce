"""Fault injection: network, perception and navigation faults on a schedule (``--faults``).

A fault is active from ``start_s`` for ``duration_s`` (null: to the end). Network faults change
a link's settings or cut it; perception faults spoil the drone's frames (no spill seen, false
blobs, glare, noisy pixels); navigation faults withhold GNSS fixes (the filters dead-reckon) or
offset them by a jump. What was injected, and when, goes to ``metrics.json`` (``faults``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Literal

import cv2
import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError


class _Fault(BaseModel):
    model_config = ConfigDict(extra="forbid")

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


class FaultError(ValueError):
    pass


def load_faults(name_or_path: str) -> list[dict]:
    """Fault descriptions from a preset name or a YAML file (a list of faults)."""
    if name_or_path in PRESETS:
        return [dict(f) for f in PRESETS[name_or_path]]
    path = Path(name_or_path)
    if not path.exists():
        raise FaultError(
            f"--faults {name_or_path}: no such preset or file (presets: "
            f"{', '.join(sorted(PRESETS))})"
        )
    try:
        data = yaml.safe_load(path.read_text())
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


class FaultInjector:
    """Applies a scenario's faults during a run and keeps account of what they did."""

    def __init__(self, faults, sim) -> None:
        self.faults = list(faults)
        self.sim = sim
        self.rng = np.random.default_rng(np.random.SeedSequence([sim.scenario.seed, 4049]))
        self.counts: dict[str, int] = {}
        self._originals: dict = {}
        names = {a.name for a in sim.agents}
        for f in self.faults:
            for name in (getattr(f, "vehicle", None), *(getattr(f, "between", None) or ())):
                if name is not None and name not in names:
                    raise FaultError(f"faults: {f.kind}: unknown vehicle {name!r}")

    def _count(self, key: str, n: int = 1) -> None:
        self.counts[key] = self.counts.get(key, 0) + n

    def active(self, kind: str, t: float, vehicle: str | None = None) -> list:
        return [
            f
            for f in self.faults
            if f.kind == kind
            and f.active(t)
            and (vehicle is None or getattr(f, "vehicle", None) == vehicle)
        ]

    # -- network, every tick ---------------------------------------------------------------
    def apply_network(self, t: float) -> None:
        net = self.sim.network
        if net is None:
            return
        for key, link in net.links.items():
            base = self._originals.setdefault(key, link.config)
            config, up = base, True
            for f in self.faults:
                if not f.active(t):
                    continue
                on_link = getattr(f, "between", None) is None or set(f.between) == set(key)
                if f.kind == "partition" and set(f.between) == set(key):
                    up = False
                elif f.kind in ("silence", "dropout") and f.vehicle in key:
                    up = False
                elif f.kind == "loss" and on_link:
                    config = replace(
                        config,
                        loss=f.loss,
                        burst_enter=f.burst_enter,
                        burst_exit=f.burst_exit,
                        burst_loss=f.burst_loss,
                    )
                elif f.kind == "latency" and on_link:
                    config = replace(config, latency_s=f.latency_s, jitter_s=f.jitter_s)
            link.config, link.up = config, up

    def dropped(self, vehicle: str, t: float) -> bool:
        return bool(self.active("dropout", t, vehicle))

    # -- navigation ------------------------------------------------------------------------
    def gnss(self, vehicle: str, t: float, fix):
        """The fix a vehicle gets now: None in an outage, offset during a jump."""
        if self.active("gnss_outage", t, vehicle):
            self._count("gnss_fixes_withheld")
            return None
        for f in self.active("gnss_jump", t, vehicle):
            fix = np.array(fix, dtype=float)
            fix[:2] += np.asarray(f.offset_m)
            self._count("gnss_fixes_jumped")
        return fix

    # -- perception ------------------------------------------------------------------------
    def spoil_frame(self, image: np.ndarray, t: float, camera, pose) -> np.ndarray:
        if self.active("detection_dropout", t):
            self._count("frames_blanked")
            image = image.copy()
            image[..., 2] = np.minimum(image[..., 2], 80)  # no red left anywhere
            return image
        h, w = image.shape[:2]
        for f in self.active("false_blobs", t):
            hom = camera.plane_homography(pose)
            r_cu, t_cu = camera.extrinsics(pose)
            centre = -r_cu.T @ t_cu
            yaw = pose.yaw
            for _ in range(f.count):
                ahead, side = self.rng.uniform(15, 45), self.rng.uniform(-15, 15)
                c = (
                    centre[:2]
                    + ahead * np.array([math.cos(yaw), math.sin(yaw)])
                    + side * np.array([-math.sin(yaw), math.cos(yaw)])
                )
                ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
                blob = c + f.radius_m * np.column_stack((np.cos(ang), np.sin(ang)))
                pix = cv2.perspectiveTransform(blob[None].astype(np.float64), hom)[0]
                if np.all(np.isfinite(pix)):
                    image = image.copy() if image.base is not None else image
                    cv2.fillPoly(image, [np.round(pix).astype(np.int32)], (30, 30, 200))
            self._count("false_blobs", f.count)
        for f in self.active("glare", t):
            for _ in range(f.patches):
                cx, cy = int(self.rng.uniform(0, w)), int(self.rng.uniform(h * 0.3, h))
                axes = (int(self.rng.uniform(10, 40)), int(self.rng.uniform(5, 15)))
                cv2.ellipse(
                    image,
                    (cx, cy),
                    axes,
                    float(self.rng.uniform(0, 180)),
                    0,
                    360,
                    (250, 250, 250),
                    -1,
                )
            self._count("glare_frames")
        for f in self.active("pixel_noise", t):
            n = int(f.fraction * h * w)
            ys, xs = self.rng.integers(0, h, n), self.rng.integers(0, w, n)
            image[ys, xs] = (30, 30, 200)
            self._count("noisy_frames")
        return image

    def report(self) -> dict:
        return {
            "injected": [
                {
                    "kind": f.kind,
                    "start_s": f.start_s,
                    "end_s": f.end_s,
                    **{
                        k: v
                        for k, v in f.model_dump(mode="json").items()
                        if k not in ("kind", "start_s", "duration_s")
                    },
                }
                for f in self.faults
            ],
            "effects": dict(self.counts),
        }
