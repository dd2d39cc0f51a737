"""The tracked person's region in every view: where their body can be in the next frame.

A second person, or clutter that the background model cannot explain, puts foreground pixels
into some views that the tracked body cannot explain. The bi-directional silhouette likelihood
(the paper's section 2.3) then pulls the track towards them. The silhouettes that reach the
tracker are limited to the region where the body model's projected volume lands. The region
is taken at the last estimate and at the estimate moved on by the last frame's motion (the
constant-velocity prediction), and grown by a margin in each view:

``margin_mm = margin_mm + motion_gain * step_mm``

Here ``step_mm`` is the largest distance a marker moved between the last two estimates. A fast
movement therefore widens the region, and the person is not cut where they go. The margin in
pixels is ``fx * margin_mm / z``, with z the depth of the pelvis in the view.

The region stays wide enough for the annealed particle filter to search in. It does not cut
the person where the tracked body explains them; pixels far from the body are simply not shown
to the tracker.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from humantrack import settings
from humantrack.body.kinematics import markers
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.render.rasterize import render_labels
from humantrack.settings import setting
from humantrack.silhouette.view_agreement import ViewAgreementConfig

__all__ = ["PersonRegionConfig", "region_margin_mm", "person_regions", "limit_to_region"]


@dataclass(frozen=True)
class PersonRegionConfig:
    """Where the silhouettes that reach the tracker are kept (module notes).

    Attributes
    ----------
    enabled : bool
        Limit the silhouettes to the tracked person's region (off: the whole frame).
    margin_mm : float
        The margin around the body's projected volume when the body stands still, mm.
    motion_gain : float
        Extra margin per mm of the last frame's largest marker step: the region reaches that
        many steps beyond the constant-velocity prediction.
    scale : int
        The region is drawn at 1/scale of the working size, then enlarged (a coarse region
        is enough; its margin is far wider than one block).
    agreement : ViewAgreementConfig
        The cross-view agreement test, applied before the region on every frame, the first
        included (:mod:`humantrack.silhouette.view_agreement`).
    """

    enabled: bool = True
    margin_mm: float = setting(250.0, low=0.0, high=5000.0)
    motion_gain: float = setting(3.0, low=0.0, high=100.0)
    scale: int = setting(4, choices=(1, 2, 4, 8))
    agreement: ViewAgreementConfig = field(default_factory=ViewAgreementConfig)

    def __post_init__(self) -> None:
        settings.check(self)


def region_margin_mm(
    state: np.ndarray, velocity: np.ndarray | None, shape: BodyShape, config: PersonRegionConfig
) -> float:
    """The margin of the region, mm: ``margin_mm + motion_gain * step_mm``.

    Parameters
    ----------
    state : (D,) ndarray
        The last estimate.
    velocity : (D,) ndarray or None
        The last change of the estimate (state minus the one before); None or zeros when
        still.
    shape : BodyShape
    config : PersonRegionConfig

    Returns
    -------
    float
        ``step_mm`` is the largest distance one of the 15 markers moved between
        ``state - velocity`` and ``state``.
    """
    if velocity is None or not np.any(velocity):
        return float(config.margin_mm)
    both = markers(np.stack([state - velocity, state]), shape)
    step = float(np.max(np.linalg.norm(both[1] - both[0], axis=-1)))
    return float(config.margin_mm + config.motion_gain * step)


def person_regions(
    state: np.ndarray,
    velocity: np.ndarray | None,
    shape: BodyShape,
    cameras: Sequence[Camera],
    config: PersonRegionConfig,
    ring_points: int = 8,
) -> list[np.ndarray]:
    """The region of the tracked person in every view, (H, W) bool at each camera's size.

    Parameters
    ----------
    state : (D,) ndarray
        The last estimate.
    velocity : (D,) ndarray or None
        The last change of the estimate; the region also covers ``state + velocity``.
    shape : BodyShape
    cameras : sequence of Camera
        At the size of the silhouettes to limit.
    config : PersonRegionConfig
    ring_points : int
        Samples per cone end ring of the rasteriser.

    Returns
    -------
    list of (H, W) bool ndarray
        The body's projected volume at both states, grown by :func:`region_margin_mm`
        converted to pixels at the pelvis's depth in each view. A view where the pelvis is
        behind the camera gets the whole frame.
    """
    state = np.asarray(state, dtype=np.float64)
    states = [state] if velocity is None or not np.any(velocity) else [state, state + velocity]
    margin = region_margin_mm(state, velocity, shape, config)
    pelvis = markers(state[None], shape)[0].mean(axis=0)
    s = int(config.scale)
    out = []
    for cam in cameras:
        depth = float(cam.world_to_camera(pelvis[None])[0, 2])
        if depth <= 1.0:
            out.append(np.ones((cam.height, cam.width), dtype=bool))
            continue
        labels = render_labels(np.stack(states), shape, cam, s, ring_points)
        body = np.any(labels > 0, axis=0).astype(np.uint8)
        radius = max(int(np.ceil(cam.fx * margin / depth / s)), 0)
        if radius > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
            body = cv2.dilate(body, kernel)
        full = np.repeat(np.repeat(body, s, axis=0), s, axis=1)
        region = np.zeros((cam.height, cam.width), dtype=bool)
        h, w = min(full.shape[0], cam.height), min(full.shape[1], cam.width)
        region[:h, :w] = full[:h, :w] > 0
        if h < cam.height:  # the rows the 1/s grid leaves out copy its last row
            region[h:, :w] = region[h - 1 : h, :w]
        if w < cam.width:
            region[:, w:] = region[:, w - 1 : w]
        out.append(region)
    return out


def limit_to_region(silhouette: np.ndarray, region: np.ndarray) -> np.ndarray:
    """The silhouette (H, W) bool with every pixel outside ``region`` (H, W) bool cleared."""
    return np.logical_and(silhouette, region)
