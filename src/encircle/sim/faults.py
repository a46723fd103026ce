"""Fault injection during a run: the faults of a scenario act through the hooks that the
network (a link policy), the camera (a frame filter), the GNSS receivers (a fix filter) and
the agents (availability) offer; what they did is counted for ``metrics.json``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import cv2
import numpy as np

from encircle.coordination.network import LinkConfig, Network
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.rendering import CameraSensor

log = logging.getLogger(__name__)

FRAME_FAULTS = {"detection_dropout", "false_blobs", "glare", "pixel_noise"}


def _end(begin: float | None, duration: float | None) -> float | None:
    return None if begin is None or duration is None else begin + duration


class FaultInjector:
    """Applies a scenario's faults during a run and keeps account of what they did.

    :meth:`install` puts its hooks where the faults act; with no faults nothing is installed
    and the run pays nothing for them.
    """

    def __init__(self, faults: list, seed: int) -> None:
        self.faults = list(faults)
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 4049]))
        self.counts: dict[str, int] = {}
        # the mission's events so far (e.g. first_sight -> t), for faults timed from them
        self.events: Callable[[], dict[str, float]] = dict
        kinds = {f.kind for f in self.faults}
        self._network_kinds = kinds & {"partition", "silence", "dropout", "loss", "latency"}

    def install(self, network: Network, agents: list, camera_sensor: CameraSensor | None) -> None:
        """Hook into the radio, the vehicles and the camera (only where a fault acts)."""
        if self._network_kinds:
            network.set_policy(self.link_policy)
        for agent in agents:
            name = agent.name
            if any(getattr(f, "vehicle", None) == name for f in self.faults):
                agent.gnss_filter = lambda t, fix, name=name: self.gnss(name, t, fix)
                agent.available = lambda t, name=name: not self.dropped(name, t)
        if camera_sensor is not None and any(f.kind in FRAME_FAULTS for f in self.faults):
            camera_sensor.filters.append(self.spoil_frame)
            camera_sensor.scene_filters.append(self.spoil_scene)

    def _count(self, key: str, n: int = 1) -> None:
        self.counts[key] = self.counts.get(key, 0) + n
        log.debug("fault: %s (+%d)", key, n)

    def active(self, kind: str, t: float, vehicle: str | None = None) -> list:
        return [
            f
            for f in self.faults
            if f.kind == kind
            and f.active(t, self.events())
            and (vehicle is None or getattr(f, "vehicle", None) == vehicle)
        ]

    # -- network, at every send ------------------------------------------------------------
    def link_policy(
        self, src: str, dst: str, t: float, config: LinkConfig
    ) -> tuple[LinkConfig, bool]:
        """The link ``src -> dst`` at time ``t``: its settings and whether it is up."""
        key = {src, dst}
        up = True
        for f in self.faults:
            if not f.active(t, self.events()):
                continue
            on_link = getattr(f, "between", None) is None or set(f.between) == key
            if f.kind == "partition" and set(f.between) == key:
                up = False
            elif f.kind in ("silence", "dropout") and f.vehicle in key:
                up = False
            elif f.kind == "loss" and on_link:
                config = config.model_copy(
                    update={
                        "loss": f.loss,
                        "burst_enter": f.burst_enter,
                        "burst_exit": f.burst_exit,
                        "burst_loss": f.burst_loss,
                    }
                )
            elif f.kind == "latency" and on_link:
                config = config.model_copy(
                    update={"latency_s": f.latency_s, "jitter_s": f.jitter_s}
                )
        return config, up

    def dropped(self, vehicle: str, t: float) -> bool:
        return bool(self.active("dropout", t, vehicle))

    # -- navigation ------------------------------------------------------------------------
    def gnss(self, vehicle: str, t: float, fix: np.ndarray) -> np.ndarray | None:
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
    def _false_blobs(self, t: float, camera: Camera, pose: CameraPose) -> list[np.ndarray]:
        """Red discs on the sea that are not the spill, 15-45 m ahead of the camera."""
        blobs = []
        for f in self.active("false_blobs", t):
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
                blobs.append(c + f.radius_m * np.column_stack((np.cos(ang), np.sin(ang))))
            self._count("false_blobs", f.count)
        return blobs

    def spoil_scene(
        self, polygons: list, t: float, camera: Camera, pose: CameraPose
    ) -> list | None:
        """Geometry mode: the same faults on the scene's polygons (glare and pixel noise leave
        a geometric frame as they leave the detector's output: nearly untouched)."""
        if self.active("detection_dropout", t):
            self._count("frames_blanked")
            return None
        return polygons + self._false_blobs(t, camera, pose)

    def spoil_frame(
        self, image: np.ndarray, t: float, camera: Camera, pose: CameraPose
    ) -> np.ndarray:
        if self.active("detection_dropout", t):
            self._count("frames_blanked")
            image = image.copy()
            image[..., 2] = np.minimum(image[..., 2], 80)  # no red left anywhere
            return image
        h, w = image.shape[:2]
        blobs = self._false_blobs(t, camera, pose)
        if blobs:
            hom = camera.plane_homography(pose)
            for blob in blobs:
                pix = cv2.perspectiveTransform(blob[None].astype(np.float64), hom)[0]
                if np.all(np.isfinite(pix)):
                    image = image.copy() if image.base is not None else image
                    cv2.fillPoly(image, [np.round(pix).astype(np.int32)], (30, 30, 200))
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
                    "start_s": f.begins(self.events()),
                    "end_s": _end(f.begins(self.events()), f.duration_s),
                    **{
                        k: v
                        for k, v in f.model_dump(mode="json").items()
                        if k not in ("kind", "start_s", "duration_s", "start_fraction")
                    },
                }
                for f in self.faults
            ],
            "effects": dict(self.counts),
        }
