"""The stage that limits the silhouettes to the tracked person's region before tracking."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from humantrack.body.kinematics import markers
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.pipeline.runner import FramePacket
from humantrack.silhouette.person_region import (
    PersonRegionConfig,
    limit_to_region,
    person_regions,
)
from humantrack.silhouette.view_agreement import ViewAgreementConfig, agreeing_silhouettes
from humantrack.tracking.hull import rays_meeting_point
from humantrack.tracking.tracker import BodyTracker

__all__ = ["PersonRegionStage", "agree_on_frame"]


def agree_on_frame(
    masks: Sequence[np.ndarray],
    cameras: Sequence[Camera],
    config: ViewAgreementConfig,
    unknown: Sequence[np.ndarray | None] | None = None,
    centre: np.ndarray | None = None,
) -> tuple[list[np.ndarray], dict[str, int]]:
    """One frame's silhouettes limited to what the views agree on
    (:func:`humantrack.silhouette.view_agreement.agreeing_silhouettes`), with the grid at
    ``centre`` or, without one, at the point nearest the rays through the silhouettes'
    centroids; returns the masks and the pixels each camera lost. The masks pass unchanged
    (and nothing is counted) when the test is off or fewer than two views show anything."""
    masks = list(masks)
    if not config.enabled:
        return masks, {}
    if centre is None:
        try:
            centre = rays_meeting_point(cameras, masks)
        except InputError:
            return masks, {}
    if not np.all(np.isfinite(centre)):
        return masks, {}
    result = agreeing_silhouettes(masks, cameras, centre, config, unknown)
    removed = {cam.name: lost for cam, lost in zip(cameras, result.removed, strict=True)}
    return result.masks, removed


class PersonRegionStage:
    """Keep the foreground the views agree on
    (:func:`humantrack.silhouette.view_agreement.agreeing_silhouettes`), then limit every
    view's silhouette to the tracked person's region
    (:func:`humantrack.silhouette.person_region.person_regions`), at the tracker's last
    estimate and its last motion.

    Reads ``silhouettes[cam][kind]`` (from the silhouette stage, with ``unknown`` where the
    background is unknown) and the tracker's ``last_estimate`` and ``velocity`` (the previous
    frame's; a resumed run restores them from its checkpoint, so the results are the same);
    replaces ``silhouettes[cam][kind]`` by the limited mask, keeps the mask as the silhouette
    stage made it (before the agreement and the region) in ``silhouettes[cam]["unlimited"]``
    and adds ``person_region`` (camera name to (H, W) bool) when the region was applied, and
    ``agreement_removed`` (camera name to the foreground pixels the agreement removed) and
    ``scalars["agreement_removed/<cam>"]`` (the same counts, for the recording's time series)
    when the agreement ran.

    The agreement's grid is centred on the mean of the last estimate's 15 markers when the
    tracker has
    confirmed it, else on the point nearest the rays through the silhouettes' centroids
    (:func:`humantrack.tracking.hull.rays_meeting_point`); with fewer than two views showing
    anything, it is skipped.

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
        trusted = (
            tracker.last_estimate is not None
            and tracker.estimate_tracked
            and tracker.doubtful_run == 0
        )
        sils = packet.data["silhouettes"]
        for cam in self.cameras:
            sils[cam.name]["unlimited"] = sils[cam.name][self.kind]
        if self.config.agreement.enabled:
            removed = self._agree(sils, trusted)
            packet.data["agreement_removed"] = removed
            scalars = packet.data.setdefault("scalars", {})
            for name, lost in removed.items():
                scalars[f"agreement_removed/{name}"] = float(lost)
        if not self.config.enabled or not trusted:
            return
        regions = person_regions(
            self.tracker.last_estimate,
            self.tracker.velocity,
            self.tracker.shape,
            self.cameras,
            self.config,
            self.ring_points,
        )
        out = {}
        for cam, region in zip(self.cameras, regions, strict=True):
            masks = sils[cam.name]
            masks[self.kind] = limit_to_region(masks[self.kind], region)
            out[cam.name] = region
        packet.data["person_region"] = out

    def _agree(self, sils: dict, trusted: bool) -> dict[str, int]:
        """Replace each view's silhouette by the part the views agree on; returns the pixels
        each view lost (empty when the test was skipped)."""
        centre = None
        if trusted:
            centre = markers(self.tracker.last_estimate[None], self.tracker.shape)[0].mean(axis=0)
        masks, removed = agree_on_frame(
            [sils[cam.name][self.kind] for cam in self.cameras],
            self.cameras,
            self.config.agreement,
            [sils[cam.name].get("unknown") for cam in self.cameras],
            centre,
        )
        for cam, mask in zip(self.cameras, masks, strict=True):
            sils[cam.name][self.kind] = mask
        return removed
