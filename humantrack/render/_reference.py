"""Plain NumPy reference of the model rasteriser, for tests of the Numba kernels only.

Independent of :mod:`humantrack.render._rasterize_kernels`: ring points through
:meth:`humantrack.camera.Camera.project`, hulls from SciPy's Qhull wrapper, and pixel
membership by half-plane tests over the whole pixel grid.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from humantrack.body.kinematics import PartPoses
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.render.rasterize import ring_samples, scaled_size


def part_polygons(
    poses: PartPoses, shape: BodyShape, camera: Camera, scale: int = 1
) -> list[list[np.ndarray | None]]:
    """Projected hull (V, 2) of every part of every state, in scaled pixels; None if not drawn."""
    table = shape.cone_table()
    ring = ring_samples()
    out: list[list[np.ndarray | None]] = []
    for rot, org in zip(poses.rotations, poses.origins, strict=True):
        polys: list[np.ndarray | None] = []
        for p in range(rot.shape[0]):
            local = []
            for e, end in enumerate((table.proximal[p], table.distal[p])):
                ru, rv = table.radii[p, e]
                local.append(end + ring[:, :1] * ru * table.u[p] + ring[:, 1:] * rv * table.v[p])
            world = org[p] + np.concatenate(local) @ rot[p].T
            uv, depth = camera.project(world, return_depth=True)
            if np.any(depth < 10.0):
                polys.append(None)
                continue
            uv = (uv - 0.5 * (scale - 1)) / scale
            polys.append(uv[ConvexHull(uv).vertices])
        out.append(polys)
    return out


def inside_convex(poly: np.ndarray, h: int, w: int) -> np.ndarray:
    """(h, w) bool: pixel centres inside or on the convex polygon ``poly`` (V, 2)."""
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    area = np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    sign = 1.0 if area >= 0 else -1.0
    inside = np.ones((h, w), dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        cross = (b[0] - a[0]) * (rows - a[1]) - (b[1] - a[1]) * (cols - a[0])
        inside &= sign * cross >= -1e-9
    return inside


def render_masks_reference(
    poses: PartPoses, shape: BodyShape, camera: Camera, scale: int = 1
) -> np.ndarray:
    """Binary masks (N, h, w) as the union of part polygons."""
    h, w = scaled_size(camera, scale)
    masks = np.zeros((len(poses.origins), h, w), dtype=bool)
    for n, polys in enumerate(part_polygons(poses, shape, camera, scale)):
        for poly in polys:
            if poly is not None and len(poly) >= 3:
                masks[n] |= inside_convex(poly, h, w)
    return masks
