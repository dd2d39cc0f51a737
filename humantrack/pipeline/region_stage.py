"""The stage that limits the silhouettes to the tracked person's region before tracking."""

from __future__ import annotations

from collections.abc import Sequence

from humantrack.camera import Camera
from humantrack.pipeline.runner import FramePacket
from humantrack.silhouette.person_region import (
    PersonRegionConfig,
    limit_to_region,
    person_regions,
)
from humantrack.tracking.tracker import BodyTracker

__all__ = ["PersonRegionStage"]


class PersonRegionStage:
    """Limit every view's silhouette to the tracked person's region
    (:func:`humantrack.silhouette.person_region.person_regions`), at the tracker's last
    estimate and its last motion.

    Reads ``silhouettes[cam][kind]`` (from the silhouette stage) and the tracker's
    ``last_estimate`` and ``velocity`` (the previous frame's; a resumed run restores them from
    its checkpoint, so the regions are the same); replaces ``silhouettes[cam][kind]`` by the
    limited mask, keeps the mask as it was in ``silhouettes[cam]["unlimited"]`` and adds
    ``person_region``: camera name to (H, W) bool.

    The region follows only an estimate the tracker has confirmed: on the first frame (the
    estimate is the starting state), after a restart and while the last frame was doubtful
    (``tracker.doubtful_run > 0``), the silhouettes pass whole. A wrong start or a lost track
    would otherwise hide the evidence that it is wrong, and the lost-track test
    (``tracker.lost_cost``, ``lost_explained``) would see nothing amiss.

    Parameters
    ----------
    tracker : BodyTracker
        Initialised before the first frame.
    cameras : sequence of Camera
        The tracker's cameras (at the silhouettes' size), in order.
    kind : {"baseline", "improved"}
    config : PersonRegionConfig
    ring_points : int
        Samples per cone end ring (the tracker's setting).
    """

    def __init__(
        self,
        tracker: BodyTracker,
        cameras: Sequence[Camera],
        kind: str,
        config: PersonRegionConfig,
        ring_points: int = 8,
    ) -> None:
        self.tracker = tracker
        self.cameras = list(cameras)
        self.kind = kind
        self.config = config
        self.ring_points = ring_points

    def process(self, packet: FramePacket) -> None:
        tracker = self.tracker
        trusted = tracker.estimate_tracked and tracker.doubtful_run == 0
        if not self.config.enabled or tracker.last_estimate is None or not trusted:
            return
        regions = person_regions(
            self.tracker.last_estimate,
            self.tracker.velocity,
            self.tracker.shape,
            self.cameras,
            self.config,
            self.ring_points,
        )
        sils = packet.data["silhouettes"]
        out = {}
        for cam, region in zip(self.cameras, regions, strict=True):
            masks = sils[cam.name]
            masks["unlimited"] = masks[self.kind]
            masks[self.kind] = limit_to_region(masks[self.kind], region)
            out[cam.name] = region
        packet.data["person_region"] = out
