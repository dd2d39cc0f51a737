"""Rasterise the 15-part body model into a calibrated view: binary masks and part labels.

This is the model side of the paper's bi-directional silhouette likelihood (Liu et al., section
2.3; Sigal et al. 2010, section 5.2): each particle's pose becomes a binary mask (the union of its
projected parts) in every view, at full, half or quarter resolution.

Approximation of a projected truncated cone
-------------------------------------------
A solid truncated cone (circular or elliptic) with planar end caps is the convex hull of its two
end ellipses, and a pinhole camera maps the convex hull of a set onto the convex hull of its
image. So each part is drawn as the convex hull of its two projected end rings. Each ring is
sampled at ``K = 16`` points on an ellipse scaled by ``sqrt(2 pi / (K sin(2 pi / K)))`` (1.013),
so that the inscribed 16-gon has the area of the ellipse; the points go through the full lens
model including distortion (which bends straight contour lines slightly). A pixel belongs to
the part when its centre lies inside. The error against the exact image is a ring of at most
about 1% of the radius (``ring_points`` sets K; fewer points are cheaper and coarser). A part
with any ring point closer than 10 mm to the camera plane is not drawn.

Row spans without a hull
------------------------
The sampled cone is a convex polyhedron: two K-gons (the same ellipse scaled, in parallel
planes) joined by K planar trapezoids. The outline of a convex polyhedron's image is made of
its edges between a face seen from the front and one seen from the back. So each image row's
span is the extent, in that row, of the ring edges and of the generator edges where the
projected side faces change orientation: no sorting and no hull construction, work linear in
the rows and ring points. Tests check the spans against Qhull's hull of the same projected
points (equal but for a pixel where the lens model bends a ring).

For part labels, the parts are painted far to near by the mean depth of their ring points (a
painter's algorithm: exact for parts that do not overlap in depth, approximate where they do).

The ring samples, the packed camera, the cones' arrays and the projection and row-extent kernels
are shared with the likelihoods in :mod:`humantrack.cones`; :data:`RING_POINTS`,
:func:`ring_samples` and :func:`camera_parameters` are re-exported here.

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010.
"""

from __future__ import annotations

import numpy as np

from humantrack.body.kinematics import PartPoses, forward_kinematics
from humantrack.body.layout import N_PARTS
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.cones import RING_POINTS, camera_parameters, cone_arrays, ring_samples, ring_table
from humantrack.errors import InputError
from humantrack.render import _rasterize_kernels

__all__ = [
    "RING_POINTS",
    "VALID_SCALES",
    "BACKGROUND_LABEL",
    "block_downsample",
    "camera_parameters",
    "scaled_size",
    "ring_samples",
    "rasterize_cones",
    "rasterize_poses",
    "render_masks",
    "render_labels",
]

#: Down-sampling factors the rasteriser accepts (1 is full resolution).
VALID_SCALES = (1, 2, 4)
#: Label of pixels no part covers; part p is labelled p + 1.
BACKGROUND_LABEL = 0


def scaled_size(camera: Camera, scale: int) -> tuple[int, int]:
    """(height, width) of the image of ``camera`` down-sampled by ``scale``."""
    if scale not in VALID_SCALES:
        raise InputError(f"scale: expected one of {VALID_SCALES}, got {scale!r}")
    width, height = camera.size
    return height // scale, width // scale


def block_downsample(mask: np.ndarray, scale: int) -> np.ndarray:
    """Down-sample a boolean (H, W) mask by ``scale`` with the rasteriser's convention: pixel
    (r, c) covers the full-resolution block ``[scale*r, scale*r + scale) x [scale*c, ...)`` and
    is set when at least half of that block is. Returns ``(H // scale, W // scale)``."""
    if scale not in VALID_SCALES:
        raise InputError(f"scale: expected one of {VALID_SCALES}, got {scale!r}")
    if scale == 1:
        return mask
    h, w = mask.shape[0] // scale, mask.shape[1] // scale
    out = np.empty((h, w), dtype=np.uint8)
    cells = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
    kernel = _rasterize_kernels._downsample_2 if scale == 2 else _rasterize_kernels._downsample_4
    kernel(cells, out)
    return out.view(bool)


def rasterize_cones(
    rotations: np.ndarray,
    origins: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    camera: Camera,
    scale: int = 1,
    labels: bool = False,
    ring_points: int = RING_POINTS,
) -> np.ndarray:
    """Rasterise any set of posed truncated cones into one view.

    Parameters
    ----------
    rotations : (N, P, 3, 3) ndarray
        Frame of every cone in the world.
    origins : (N, P, 3) ndarray
        Origin of every cone frame, world mm.
    ends : (P, 2, 3) ndarray
        Proximal and distal end point of each cone in its frame, mm.
    axes : (P, 2, 3) ndarray
        Unit cross-section axes ``u`` and ``v`` of each cone in its frame.
    radii : (P, 2, 2) ndarray
        ``radii[p, e, a]``: semi-axis along axis a at end e, mm.
    camera : Camera
    scale : {1, 2, 4}
        Down-sampling factor: pixel (r, c) of the result covers full-resolution pixels
        ``[scale*r, scale*r + scale) x [scale*c, scale*c + scale)``.
    labels : bool
        False for binary masks, True for labels (cone p is p + 1, nearer cones on top).
    ring_points : int
        Samples K on each end ring (>= 3; default :data:`RING_POINTS`), area-corrected by
        :func:`ring_samples`: fewer make each part cheaper to project and a coarser polygon.

    Returns
    -------
    (N, H // scale, W // scale) ndarray
        ``bool`` masks, or ``uint8`` labels.
    """
    if int(ring_points) < 3:
        raise InputError(f"ring_points: expected at least 3, got {ring_points!r}")
    rot = np.ascontiguousarray(rotations, dtype=np.float64)
    org = np.ascontiguousarray(origins, dtype=np.float64)
    n_parts = rot.shape[1] if rot.ndim == 4 else -1
    if rot.ndim != 4 or rot.shape[2:] != (3, 3) or org.shape != rot.shape[:3]:
        raise InputError(
            f"expected rotations (N, P, 3, 3) and origins (N, P, 3), got {rot.shape} and "
            f"{org.shape}"
        )
    for name, arr in (("ends", ends), ("axes", axes), ("radii", radii)):
        expected = (n_parts, 2, 2) if name == "radii" else (n_parts, 2, 3)
        if np.shape(arr) != expected:
            raise InputError(f"{name}: expected shape {expected}, got {np.shape(arr)}")
    if labels and n_parts > 254:
        raise InputError(f"labels: at most 254 cones fit in uint8 labels, got {n_parts}")
    h, w = scaled_size(camera, scale)
    out = np.zeros((rot.shape[0], h, w), dtype=np.uint8)
    _rasterize_kernels._rasterize(
        rot,
        org,
        np.ascontiguousarray(ends, dtype=np.float64),
        np.ascontiguousarray(axes, dtype=np.float64),
        np.ascontiguousarray(radii, dtype=np.float64),
        camera_parameters(camera),
        float(scale),
        ring_table(int(ring_points)),
        bool(labels),
        out,
    )
    return out if labels else out.view(bool)


def rasterize_poses(
    poses: PartPoses,
    shape: BodyShape,
    camera: Camera,
    scale: int = 1,
    labels: bool = False,
    ring_points: int = RING_POINTS,
) -> np.ndarray:
    """Rasterise part poses (from :func:`~humantrack.body.forward_kinematics`) into one view.

    Parameters
    ----------
    poses : PartPoses
        ``rotations`` (N, 15, 3, 3) and ``origins`` (N, 15, 3).
    shape : BodyShape
    camera : Camera
    scale : {1, 2, 4}
        Down-sampling factor (see :func:`rasterize_cones`).
    labels : bool
        False for binary masks, True for part labels.
    ring_points : int
        Samples on each end ring (see :func:`rasterize_cones`).

    Returns
    -------
    (N, H // scale, W // scale) ndarray
        ``bool`` masks, or ``uint8`` labels (0 background, part p is p + 1).
    """
    if np.shape(poses.rotations)[1:] != (N_PARTS, 3, 3):
        raise InputError(
            f"poses: expected rotations (N, {N_PARTS}, 3, 3), got {np.shape(poses.rotations)}"
        )
    ends, axes, radii = cone_arrays(shape)
    return rasterize_cones(
        poses.rotations, poses.origins, ends, axes, radii, camera, scale, labels, ring_points
    )


def render_masks(
    states: np.ndarray,
    shape: BodyShape,
    camera: Camera,
    scale: int = 1,
    ring_points: int = RING_POINTS,
) -> np.ndarray:
    """Binary model masks of a batch of states in one view.

    Parameters
    ----------
    states : (N, D) or (D,) ndarray
        Body states (:mod:`humantrack.body.layout`).
    shape : BodyShape
    camera : Camera
    scale : {1, 2, 4}
        Down-sampling factor (see :func:`rasterize_poses`).
    ring_points : int
        Samples on each end ring (see :func:`rasterize_cones`).

    Returns
    -------
    (N, H // scale, W // scale) bool ndarray
    """
    poses = forward_kinematics(states, shape)
    return rasterize_poses(poses, shape, camera, scale, labels=False, ring_points=ring_points)


def render_labels(
    states: np.ndarray,
    shape: BodyShape,
    camera: Camera,
    scale: int = 1,
    ring_points: int = RING_POINTS,
) -> np.ndarray:
    """Part-label images of a batch of states in one view, (N, H // scale, W // scale) uint8.

    0 is background and part p (in :data:`~humantrack.body.layout.PART_NAMES` order) is p + 1;
    ``ring_points`` as in :func:`rasterize_cones`.
    """
    poses = forward_kinematics(states, shape)
    return rasterize_poses(poses, shape, camera, scale, labels=True, ring_points=ring_points)
