"""The floor test of shadows: a cast shadow on the floor is seen at one floor point by every view.

Eq. 6 (the HSV test) calls a foreground pixel shadow when it is a darker version of the
background behind it. Clothing in the body's own shade can be exactly that: white or beige
cloth in front of a light floor keeps the floor's hue and loses brightness. Colour alone cannot
tell the two apart; the geometry of several calibrated views can. A cast shadow lies on the
floor, and so does every point of it. The ray of a pixel of cast shadow meets the floor plane
at the shadowed floor itself, which every other camera sees darkened too: foreground. The ray of
a pixel of the person meets the floor *behind* the person, a point that the other cameras see, in
general, as plain floor.

For every pixel eq. 6 calls shadow in a view, :func:`refuted_shadows` takes its floor point and
looks at it in every other view whose image contains it. A view *supports* the shadow when it
has foreground (eq. 5) within ``tolerance`` of the point's projection (the person may hide the
point, which cannot refute it either), and *refutes* it otherwise. The pixel is taken back
from the shadow, i.e. it is the person's, when more views refute it than support it. It stays
shadow when no view can judge, and when its floor point lies outside the floor the rig
surrounds (the convex hull of the cameras' positions on the floor, grown by ``reach_mm``): a
shadow on a wall meets the floor plane behind the wall, where the other views see the wall.

The same consistency finds the samples the shadow thresholds are estimated from
(:func:`humantrack.silhouette.calibrate.floor_consistent`); here it vetoes, pixel by pixel,
what eq. 6 decided. The paper's chain (methods 1-3) does not use it.

References
----------
.. [1] S. M. Khan and M. Shah, "A multiview approach to tracking people in crowded scenes using
   a planar homography constraint", ECCV 2006 (the floor plane seen by several views).
.. [2] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, ISCAS 2013, section 2.2, eq. 6.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import cv2
import numpy as np

from humantrack.camera import Camera
from humantrack.silhouette.calibrate import floor_points, pixels_seeing
from humantrack.silhouette.chain import (
    ImprovedResult,
    ShadowCandidates,
    ViewBackground,
    refine_shadow_free,
    shadow_candidates,
)
from humantrack.silhouette.config import FloorShadowConfig, SilhouetteConfig

__all__ = [
    "FloorShadowConfig",
    "FloorShadowTest",
    "rig_floor",
    "inside_floor",
    "floor_in_rig",
    "refuted_shadows",
    "darker_than_background",
    "floor_lookups",
    "floor_shadow_test",
    "improved_silhouettes",
    "improved_with_refuted",
]


def rig_floor(cameras: Sequence[Camera]) -> np.ndarray:
    """The convex hull of the cameras' positions on the floor, (M, 2) float64 x, y in mm.

    With fewer than three cameras, or cameras on one line, the hull has no area and
    :func:`inside_floor` is False everywhere.
    """
    xy = np.array([cam.center[:2] for cam in cameras], dtype=np.float32).reshape(-1, 1, 2)
    if len(xy) < 3:
        return np.zeros((0, 2))
    return cv2.convexHull(xy).reshape(-1, 2).astype(np.float64)


def inside_floor(points: np.ndarray, hull: np.ndarray, reach_mm: float = 0.0) -> np.ndarray:
    """Whether floor points (..., 2) or (..., 3) mm lie in the convex ``hull`` (M, 2) grown by
    ``reach_mm`` (each edge moved out by it).

    Returns (...,) bool; False for NaN points and for a hull without area.
    """
    pts = np.asarray(points, dtype=np.float64)[..., :2]
    if len(hull) < 3:
        return np.zeros(pts.shape[:-1], dtype=bool)
    a = hull
    b = np.roll(hull, -1, axis=0)
    area2 = float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    if area2 == 0.0:
        return np.zeros(pts.shape[:-1], dtype=bool)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    keep = length > 0
    a, edge, length = a[keep], edge[keep], length[keep]
    ok = np.isfinite(pts).all(axis=-1)
    out = ok.copy()
    x = np.where(ok, pts[..., 0], 0.0)
    y = np.where(ok, pts[..., 1], 0.0)
    sign = 1.0 if area2 > 0 else -1.0  # counter-clockwise: the inside is left of every edge
    for (ax, ay), (ex, ey), n in zip(a, edge, length, strict=True):
        left = sign * (ex * (y - ay) - ey * (x - ax)) / n
        out &= left >= -reach_mm
    return out


def floor_in_rig(floor: np.ndarray, hull: np.ndarray, reach_mm: float = 0.0) -> np.ndarray:
    """``floor`` (H, W, 3) (the camera's floor points) with NaN where the point lies outside the
    rig's floor ``hull`` grown by ``reach_mm``: the pixels the test may judge."""
    out = floor.copy()
    out[~inside_floor(floor, hull, reach_mm)] = np.nan
    return out


def _supported(mask: np.ndarray, radius: int) -> np.ndarray:
    """``mask`` (H, W) bool grown by a disc of ``radius`` pixels."""
    if radius <= 0:
        return mask
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return cv2.dilate(mask.view(np.uint8), disc).astype(bool)


def darker_than_background(step: ShadowCandidates) -> np.ndarray:
    """(H, W) bool: where the frame's brightness V (of the HSV eq. 6 read), averaged over 3 x 3
    pixels, is at most ``epsilon`` (eq. 6's upper bound, the camera's own) times the
    background's, averaged alike."""
    v_img = cv2.blur(step.hsv[..., 2].astype(np.float32), (3, 3))
    v_bg = cv2.blur(step.background.mean_hsv[..., 2].astype(np.float32), (3, 3))
    return v_img <= np.float32(step.config.shadow.epsilon) * v_bg


def floor_lookups(
    cameras: Sequence[Camera], floors: Sequence[np.ndarray]
) -> list[list[np.ndarray | None]]:
    """Where each view's floor points land in every other view.

    Returns ``lookups[k][j]``: (H_k, W_k) int32, the flat index ``row * W_j + col`` of the
    pixel of view j that sees the floor point of view k's pixel (nearest pixel centre), or -1
    where that point is NaN in ``floors[k]``, behind camera j or outside its image; None for
    ``j == k``. The floor points do not move, so the projections are made once per rig.
    """
    out: list[list[np.ndarray | None]] = []
    for k, floor in enumerate(floors):
        h, w = floor.shape[:2]
        pts = floor.reshape(-1, 3)
        testable = np.isfinite(pts[:, 0])
        row: list[np.ndarray | None] = []
        for j, cam in enumerate(cameras):
            if j == k:
                row.append(None)
                continue
            cols, rows, seen = pixels_seeing(cam, pts, testable)
            flat = np.full(pts.shape[0], -1, dtype=np.int32)
            flat[seen] = (rows[seen] * cam.width + cols[seen]).astype(np.int32)
            row.append(flat.reshape(h, w))
        out.append(row)
    return out


def _interior(foreground: np.ndarray, edge_px: int) -> np.ndarray:
    """The pixels of ``foreground`` (H, W) bool farther than ``edge_px`` pixels from its
    outside (an erosion by a disc): at the person's outline, pixels that mix the person and the
    floor look like darker floor to eq. 6 in one view and like plain floor to the others."""
    if edge_px <= 0:
        return foreground
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * edge_px + 1, 2 * edge_px + 1))
    return cv2.erode(foreground.view(np.uint8), disc).astype(bool)


def refuted_shadows(
    shadows: Sequence[np.ndarray],
    foregrounds: Sequence[np.ndarray],
    lookups: Sequence[Sequence[np.ndarray | None]],
    config: FloorShadowConfig,
    darkened: Sequence[np.ndarray] | None = None,
) -> list[np.ndarray]:
    """The pixels of eq. 6's shadow that the other views refute (module notes).

    Parameters
    ----------
    shadows : sequence of (H_k, W_k) bool ndarray
        Eq. 6's shadow per view, one frame.
    foregrounds : sequence of (H_k, W_k) bool ndarray
        Eq. 5's foreground per view (person and shadow).
    lookups : nested sequence of (H_k, W_k) int32 ndarray
        :func:`floor_lookups` of the rig (for the floor points of :func:`floor_in_rig`).
    config : FloorShadowConfig
    darkened : sequence of (H_k, W_k) bool ndarray, optional
        Per view, the pixels darker than the background as eq. 6's brightness bound allows
        (:func:`darker_than_background`): a floor point seen darkened supports the shadow
        even where eq. 5 found no foreground (a faint shadow).

    Returns
    -------
    list of (H_k, W_k) bool ndarray
        Per view, the shadow pixels that more views refute than support. A view's
        ``shadows & ~refuted`` is its shadow after the test.
    """
    support_maps = []
    for j, fg in enumerate(foregrounds):
        grown = _supported(fg, int(round(config.tolerance * fg.shape[0])))
        if darkened is not None:
            grown = grown | darkened[j]
        support_maps.append(grown.ravel())
    out = []
    for k, shadow in enumerate(shadows):
        refuted = np.zeros(shadow.shape, dtype=bool)
        rows, cols = np.nonzero(shadow)
        if rows.size == 0:
            out.append(refuted)
            continue
        votes = np.zeros(rows.size, dtype=np.int64)  # views against minus views for
        for j, lookup in enumerate(lookups[k]):
            if lookup is None:
                continue
            at = lookup[rows, cols]
            seen = at >= 0
            hit = support_maps[j][at[seen]]
            votes[seen] += np.where(hit, -1, 1)
        take = votes > 0
        refuted[rows[take], cols[take]] = True
        out.append(refuted & _interior(foregrounds[k], config.edge_px))
    return out


class FloorShadowTest:
    """The floor test for one rig: where each view's floor points land in the other views
    (:func:`floor_lookups`) is computed once.

    Parameters
    ----------
    cameras : sequence of Camera
        At the size of the frames the chain sees.
    config : FloorShadowConfig
    """

    def __init__(self, cameras: Sequence[Camera], config: FloorShadowConfig) -> None:
        self.cameras = list(cameras)
        self.config = config
        hull = rig_floor(self.cameras)
        floors = [floor_in_rig(floor_points(c), hull, config.reach_mm) for c in cameras]
        self.lookups = floor_lookups(self.cameras, floors)

    def apply(
        self, steps: Sequence[ShadowCandidates]
    ) -> tuple[list[ShadowCandidates], list[np.ndarray]]:
        """One frame's views (in camera order) with the refuted pixels taken out of their
        shadow, and those pixels per view ((H, W) bool)."""
        darkened = [darker_than_background(s) for s in steps]
        refuted = refuted_shadows(
            [s.shadow for s in steps],
            [s.foreground for s in steps],
            self.lookups,
            self.config,
            darkened,
        )
        kept = [replace(s, shadow=s.shadow & ~r) for s, r in zip(steps, refuted, strict=True)]
        return kept, refuted


def floor_shadow_test(
    cameras: Sequence[Camera], config: SilhouetteConfig
) -> FloorShadowTest | None:
    """The rig's :class:`FloorShadowTest`, or None when ``config.floor.enabled`` is off or the
    rig has fewer than three cameras (their floor positions then enclose no floor)."""
    if not config.floor.enabled or len(cameras) < 3:
        return None
    return FloorShadowTest(cameras, config.floor)


def improved_with_refuted(
    images: Sequence[np.ndarray],
    backgrounds: Sequence[ViewBackground],
    config: SilhouetteConfig,
    floor_test: FloorShadowTest | None = None,
) -> tuple[list[ImprovedResult], list[np.ndarray] | None]:
    """The improved chain of one frame's views (camera order), with the floor test between
    eq. 6 and the level set when ``floor_test`` is given; without it, each view's
    :func:`~humantrack.silhouette.chain.improved_silhouette`, bit for bit. Also returns the
    pixels the test took back per view ((H, W) bool), None without a test."""
    steps = [shadow_candidates(im, bg, config) for im, bg in zip(images, backgrounds, strict=True)]
    refuted = None
    if floor_test is not None:
        steps, refuted = floor_test.apply(steps)
    return [refine_shadow_free(step) for step in steps], refuted


def improved_silhouettes(
    images: Sequence[np.ndarray],
    backgrounds: Sequence[ViewBackground],
    config: SilhouetteConfig,
    floor_test: FloorShadowTest | None = None,
) -> list[ImprovedResult]:
    """:func:`improved_with_refuted` without the refuted pixels."""
    return improved_with_refuted(images, backgrounds, config, floor_test)[0]
