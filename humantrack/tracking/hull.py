"""Visual hull of one frame: where the person stands, where the floor is, how tall they are.

Step 1 of the automatic start (:mod:`humantrack.tracking.auto_start`). Voxel centres on a grid
around the point nearest, in the least-squares sense, to the rays through each silhouette's
centroid are projected into every view; a voxel is kept when it falls inside the silhouette of
every view that sees it, and at least two views see it [1]_.

What a person is not is then cut away, so that it does not size the body:

* **below the floor** (``floor_z``, z = 0 in the studio and in calibrations made on a floor
  target): a cast shadow or a reflection on the floor, seen by every view, makes voxels under
  the feet consistent with all silhouettes;
* **other blobs**: only the 26-connected component with the most voxels is kept (a second
  person, a patch of shadow or a ghost of the background model are not part of it).

(Measuring the height only on slices that hold a share of the fullest slice's voxels, against
the wedges of a loose hull, was tried and left out: a shadow kept on the floor makes the bottom
slice the fullest one, and a 5 % share then cut 200 mm off the head.)

The hull's bottom is then the floor under the feet, its height the stature, and the centroid of
its pelvis slice (between 45% and 65% of the stature above the floor) the pelvis position on
the ground plane.

References
----------
.. [1] A. Laurentini, "The visual hull concept for silhouette-based image understanding",
   IEEE TPAMI 16(2), 1994.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from humantrack.camera import Camera
from humantrack.errors import InputError

__all__ = ["HullEstimate", "rays_meeting_point", "visual_hull"]


@dataclass(frozen=True)
class HullEstimate:
    """What the visual hull says about the person.

    Attributes
    ----------
    voxels : (V, 3) ndarray
        Centres of the voxels kept, world mm.
    centre : (3,) ndarray
        Pelvis-slice centroid (x, y) and the hull's mid-height (z), mm.
    floor_z : float
        Lowest voxel centre kept minus half a voxel, mm.
    height : float
        Hull height (top minus bottom, voxel edges included), mm: an estimate of the stature.
    dropped : int
        Voxels consistent with every silhouette that were cut away (below the floor, or in
        other components).
    """

    voxels: np.ndarray
    centre: np.ndarray
    floor_z: float
    height: float
    dropped: int = 0


def rays_meeting_point(cameras: Sequence[Camera], silhouettes: Sequence[np.ndarray]) -> np.ndarray:
    """Least-squares point nearest the rays through each non-empty silhouette's centroid, (3,).

    ``silhouettes`` are full-size (H, W) bool masks in camera order.

    Raises
    ------
    InputError
        When fewer than two views show a silhouette.
    """
    a = np.zeros((3, 3))
    b = np.zeros(3)
    used = 0
    for camera, mask in zip(cameras, silhouettes, strict=True):
        rows, cols = np.nonzero(mask)
        if len(rows) == 0:
            continue
        origin, direction = camera.backproject(np.array([cols.mean(), rows.mean()]))
        if not np.all(np.isfinite(direction)):
            continue
        proj = np.eye(3) - np.outer(direction, direction)
        a += proj
        b += proj @ origin
        used += 1
    if used < 2:
        raise InputError(
            f"silhouettes: {used} of {len(cameras)} views show a person; at least two are needed "
            "to place the body"
        )
    return np.linalg.solve(a, b)


def visual_hull(
    cameras: Sequence[Camera],
    silhouettes: Sequence[np.ndarray],
    voxel_mm: float = 40.0,
    half_width_mm: float = 1200.0,
    half_height_mm: float = 1400.0,
    floor_z: float | None = 0.0,
) -> HullEstimate:
    """Coarse visual hull of the person on a voxel grid, cut as the module notes say.

    Parameters
    ----------
    cameras : sequence of K Camera
    silhouettes : sequence of K (H, W) bool ndarray
        Full-size silhouettes in camera order.
    voxel_mm : float
        Edge of a voxel.
    half_width_mm, half_height_mm : float
        Half extent of the grid around the rays' meeting point, horizontally and vertically.
    floor_z : float or None
        Height of the floor, mm: voxels whose centre is below it are cut. None keeps them (a
        calibration whose floor is not z = 0).

    Raises
    ------
    InputError
        When fewer than two views show a person, or no voxel is inside every silhouette.
    """
    centre = rays_meeting_point(cameras, silhouettes)
    step = float(voxel_mm)
    half = np.array([half_width_mm, half_width_mm, half_height_mm])
    axes = [np.arange(c - h, c + h + step / 2, step) for c, h in zip(centre, half, strict=True)]
    shape = tuple(len(a) for a in axes)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = np.ones(len(grid), dtype=bool)
    seen = np.zeros(len(grid), dtype=np.int64)
    for camera, mask in zip(cameras, silhouettes, strict=True):
        uv, depth = camera.project(grid, return_depth=True)
        visible = (depth > 0) & camera.in_image(uv)
        cols = np.clip(np.rint(uv[:, 0]), 0, camera.width - 1).astype(np.int64)
        rows = np.clip(np.rint(uv[:, 1]), 0, camera.height - 1).astype(np.int64)
        hit = np.zeros(len(grid), dtype=bool)
        hit[visible] = np.asarray(mask)[rows[visible], cols[visible]]
        inside &= hit | ~visible
        seen += visible
    consistent = inside & (seen >= 2)
    if not consistent.any():
        raise InputError(
            "silhouettes: no point of the capture volume lies inside every view's silhouette; "
            "the views do not show one person consistently with the calibration"
        )
    kept = consistent.copy()
    if floor_z is not None:
        kept &= grid[:, 2] >= floor_z
    kept = _largest_component(kept.reshape(shape)).reshape(-1)
    if not kept.any():  # everything was under the floor: the floor is not at floor_z
        kept = _largest_component(consistent.reshape(shape)).reshape(-1)
    voxels = grid[kept]
    bottom = float(voxels[:, 2].min()) - step / 2
    top = float(voxels[:, 2].max()) + step / 2
    height = top - bottom
    z = voxels[:, 2] - bottom
    slab = voxels[(z >= 0.45 * height) & (z <= 0.65 * height)]
    slab = voxels if len(slab) == 0 else slab
    xy = slab[:, :2].mean(axis=0)
    dropped = int(consistent.sum() - kept.sum())
    return HullEstimate(
        voxels, np.array([xy[0], xy[1], bottom + height / 2]), bottom, height, dropped
    )


def _largest_component(occupied: np.ndarray) -> np.ndarray:
    """The 26-connected component of the (X, Y, Z) bool grid with the most cells."""
    labels, n = ndimage.label(occupied, structure=np.ones((3, 3, 3), dtype=bool))
    if n <= 1:
        return occupied
    sizes = np.bincount(labels.reshape(-1))[1:]
    return labels == 1 + int(np.argmax(sizes))
