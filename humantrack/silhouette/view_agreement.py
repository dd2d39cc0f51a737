"""Cross-view agreement: keep only the foreground that the other views can explain.

A second person seen by two cameras, clutter the background model cannot explain (a mat, a
treadmill belt, a reflection) or a shadow left in one view puts foreground into some views
that no single body in the room could cast into all of them. The tracked person, on the other
hand, lies in the visual hull of every view's silhouette [1]_. So the foreground that reaches
the tracker is limited to what the views agree on:

1. A voxel grid of edge ``voxel_mm`` covers ``half_width_mm`` horizontally and
   ``half_height_mm`` vertically around a centre (the mean of the last estimate's 15
   markers, or the point nearest the rays through the silhouettes' centroids).
2. A voxel is *supported* when at least two views see it, at least two show foreground within
   its footprint (at least ``min_cover`` of it, and one pixel), and at most ``missing_views``
   of the views that see it show none. The footprint is the box of half size
   ``ceil(fx * r / depth)`` around the pixel its centre projects to, r the radius of the
   voxel's bounding sphere, so a limb thinner than a voxel is mostly not lost between voxel
   centres. The box approximates the sphere's image: it ignores the stretch away from the
   optical axis, the lens distortion and ``fy``, so away from the image centre the sphere's
   image reaches somewhat beyond the box. A pixel
   whose background is unknown (the person never uncovered it,
   :mod:`humantrack.silhouette.plate_free`) counts as foreground: it cannot refute the voxel.
   The grid is searched coarse to fine: voxels of twice the edge first, then the eight
   children of each coarse voxel that passed.
3. Each 8-connected blob of a view's silhouette keeps the pixels in the footprints of the
   supported voxels when at least ``blob_share`` of those pixels are also covered by voxels
   that *every* view supports; otherwise it keeps only the latter.

Allowing ``missing_views`` (1 by default) keeps the person where one view has lost part of
them, for example a torso that matches the background in that view, while the blob rule keeps
a blob that only two of four views show from passing on the strength of one more view that
happens to have foreground along the same rays. A rig of two views cannot refute anything
and is passed unchanged. Voxels of a second person who stands in front of the tracked one in
some view are supported only if the views agree, which is what a visual hull cannot avoid.

What the test keeps of the tracked person: a body that lies inside every view's silhouette
(and inside the grid) is supported by all views, up to the box's approximation above, and is
kept with ``min_cover = 0``. Where one view has lost part of the body, the others keep it only
inside a blob that passes the blob rule; where two views have lost it, it is removed. A voxel
that only one view sees is never supported.

References
----------
.. [1] A. Laurentini, "The visual hull concept for silhouette-based image understanding",
   IEEE TPAMI 16(2), 1994.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from humantrack import settings
from humantrack.camera import Camera
from humantrack.cones import camera_parameters
from humantrack.errors import InputError
from humantrack.settings import setting
from humantrack.silhouette import _agreement_kernels as _k

__all__ = ["ViewAgreementConfig", "AgreementResult", "agreement_grid", "agreeing_silhouettes"]


@dataclass(frozen=True)
class ViewAgreementConfig:
    """The cross-view agreement test (module notes).

    Attributes
    ----------
    enabled : bool
        Keep only the foreground the views agree on; off by default (the silhouettes pass
        whole), since it did not lower the error where it was measured
        (``docs/results.md``, "The views' agreement").
    voxel_mm : float
        Edge of a voxel of the grid.
    half_width_mm, half_height_mm : float
        Half extent of the grid around its centre, horizontally (x and y) and vertically (z).
    missing_views : int
        How many of the views that see a voxel may show no foreground there, in a blob that
        the views otherwise agree on (see ``blob_share``).
    blob_share : float
        A blob (8-connected component of a view's silhouette) keeps the pixels backed with
        ``missing_views`` missing when at least this share of them is backed by voxels every
        view agrees on; other blobs keep only the pixels every view agrees on.
    min_cover : float
        A view supports a voxel when at least this share of the voxel's footprint is
        foreground (or unknown); 0: any one pixel. Speckle spread over a view then no longer
        supports every voxel in front of it.
    """

    enabled: bool = False
    voxel_mm: float = setting(40.0, low=5.0, high=500.0)
    half_width_mm: float = setting(1500.0, low=100.0, high=20000.0)
    half_height_mm: float = setting(1400.0, low=100.0, high=20000.0)
    missing_views: int = setting(1, low=0, high=8)
    blob_share: float = setting(0.7, low=0.0, high=1.0)
    min_cover: float = setting(0.0, low=0.0, high=1.0)

    def __post_init__(self) -> None:
        settings.check(self)


@dataclass(frozen=True)
class AgreementResult:
    """The silhouettes the views agree on, and what the test did.

    Attributes
    ----------
    masks : list of (H, W) bool ndarray
        Each view's foreground limited to the supported voxels' footprints.
    removed : list of int
        Foreground pixels each view lost.
    supported : int
        Supported voxels.
    """

    masks: list[np.ndarray]
    removed: list[int]
    supported: int


def agreement_grid(
    centre: np.ndarray, config: ViewAgreementConfig
) -> tuple[np.ndarray, np.ndarray]:
    """The voxel grid around ``centre`` (3,) mm: its first voxel centre (3,) and its cells per
    axis (3,) int64, even (voxel ``(i, j, l)`` at ``origin + voxel_mm * (i, j, l)``; each
    block of 2 x 2 x 2 voxels from an even index is one voxel of the coarse level, whose
    centres lie ``voxel_mm`` apart from ``centre`` on)."""
    step = float(config.voxel_mm)
    half = np.array([config.half_width_mm, config.half_width_mm, config.half_height_mm])
    coarse = np.floor(half / step).astype(np.int64) + 1  # coarse cells of edge 2 * step
    origin = np.asarray(centre, dtype=np.float64) - step * (coarse - 1) - 0.5 * step
    return origin, 2 * coarse


def agreeing_silhouettes(
    silhouettes: Sequence[np.ndarray],
    cameras: Sequence[Camera],
    centre: np.ndarray,
    config: ViewAgreementConfig,
    unknown: Sequence[np.ndarray | None] | None = None,
) -> AgreementResult:
    """Limit every view's silhouette to the foreground the other views agree on (module notes).

    Parameters
    ----------
    silhouettes : sequence of K (H_k, W_k) bool ndarray
        Foreground of each view, at the size of the matching camera.
    cameras : sequence of K Camera
    centre : (3,) array_like
        Centre of the voxel grid, world mm.
    config : ViewAgreementConfig
    unknown : sequence of K (H_k, W_k) bool ndarray or None, optional
        Pixels of each view whose background is unknown; they support a voxel like foreground
        but are not foreground themselves.

    Returns
    -------
    AgreementResult

    Raises
    ------
    InputError
        When a silhouette's or unknown mask's size is not its camera's, their counts are not
        the cameras', or the centre is not finite.
    """
    cams = list(cameras)
    masks = [np.asarray(s, dtype=bool) for s in silhouettes]
    if len(masks) != len(cams):
        raise InputError(f"view agreement: {len(masks)} silhouettes for {len(cams)} cameras")
    for cam, mask in zip(cams, masks, strict=True):
        if mask.shape != (cam.height, cam.width):
            raise InputError(
                f"view agreement: camera {cam.name}: silhouette {mask.shape[1]}x{mask.shape[0]}, "
                f"expected the camera's {cam.width}x{cam.height}"
            )
    centre = np.asarray(centre, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(centre)):
        raise InputError(f"view agreement: the grid's centre {centre} is not finite")
    unknown = [None] * len(masks) if unknown is None else list(unknown)
    if len(unknown) != len(cams):
        raise InputError(f"view agreement: {len(unknown)} unknown masks for {len(cams)} cameras")
    for cam, extra in zip(cams, unknown, strict=True):
        if extra is not None and np.shape(extra) != (cam.height, cam.width):
            raise InputError(
                f"view agreement: camera {cam.name}: unknown mask {np.shape(extra)[::-1]}, "
                f"expected the camera's {cam.width}x{cam.height}"
            )
    if not config.enabled or len(cams) < 3:
        return AgreementResult([m.copy() for m in masks], [0] * len(masks), 0)
    params = np.stack([camera_parameters(c) for c in cams])
    sizes = np.array([[c.height, c.width] for c in cams], dtype=np.int64)
    tables = np.zeros((len(cams), sizes[:, 0].max() + 1, sizes[:, 1].max() + 1), dtype=np.int32)
    for k, (mask, extra) in enumerate(zip(masks, unknown, strict=True)):
        evidence = mask if extra is None else mask | np.asarray(extra, dtype=bool)
        h, w = mask.shape
        tables[k, : h + 1, : w + 1] = cv2.integral(evidence.astype(np.uint8), sdepth=cv2.CV_32S)
    step = float(config.voxel_mm)
    missing = int(config.missing_views)
    points, misses = _voted_voxels(centre, config, params, tables, sizes)
    planes = tables.shape[:1] + (tables.shape[1] - 1, tables.shape[2] - 1)
    radius = 0.5 * np.sqrt(3.0) * step
    strong = _support(points[misses == 0], params, sizes, radius, planes)
    weak = strong
    if missing > 0:
        weak = _support(points[misses <= missing], params, sizes, radius, planes)
    out, removed = [], []
    for k, mask in enumerate(masks):
        h, w = mask.shape
        limited = _keep_blobs(mask, strong[k, :h, :w], weak[k, :h, :w], config.blob_share)
        out.append(limited)
        removed.append(int(mask.sum() - limited.sum()))
    return AgreementResult(out, removed, int(np.count_nonzero(misses <= missing)))


def _voted_voxels(centre, config, params, tables, sizes) -> tuple[np.ndarray, np.ndarray]:
    """The voxels worth keeping and their misses (:func:`_agreement_kernels.vote_points`),
    coarse to fine: the grid is first voted on at twice the voxel edge, and only the eight
    children of a coarse voxel that passed are voted on at the voxel edge. A child's bounding
    sphere lies inside its parent's, so a child the views support has a parent they support,
    up to the rounding of the footprints to whole pixels and at the image borders (a parent
    whose centre falls outside a view while its child's is inside is not seen there).
    Returns (M, 3) centres and (M,) int8 misses."""
    step = float(config.voxel_mm)
    missing = int(config.missing_views)
    origin, dims = agreement_grid(centre, config)
    index = np.stack(np.meshgrid(*[np.arange(d // 2) for d in dims], indexing="ij"), -1)
    parents = np.ascontiguousarray(origin + 0.5 * step + 2.0 * step * index.reshape(-1, 3))
    votes = np.empty(len(parents), dtype=np.int8)
    _k.vote_points(parents, params, tables, sizes, np.sqrt(3.0) * step, missing, 0.0, votes)
    parents = parents[votes <= missing]
    offsets = 0.5 * step * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
    children = np.ascontiguousarray((parents[:, None, :] + offsets[None]).reshape(-1, 3))
    misses = np.empty(len(children), dtype=np.int8)
    radius = 0.5 * np.sqrt(3.0) * step
    _k.vote_points(children, params, tables, sizes, radius, missing, config.min_cover, misses)
    keep = misses <= missing
    return children[keep], misses[keep]


def _support(points: np.ndarray, params, sizes, radius: float, planes) -> np.ndarray:
    """The footprints of the voxel centres ``points`` (M, 3) in every view, (K, Hmax, Wmax)
    bool: each centre's pixel dilated by a square of side ``2 r + 1``, r its footprint's half
    size (:func:`_agreement_kernels.footprint_radii`)."""
    radii = np.zeros(planes, dtype=np.int32)
    bounds = np.tile(np.array([1 << 30, -1, 1 << 30, -1, 0], dtype=np.int64), (planes[0], 1))
    _k.footprint_radii(np.ascontiguousarray(points), params, sizes, radius, radii, bounds)
    support = np.zeros(planes, dtype=bool)
    for k, (top, bottom, left, right, grow) in enumerate(bounds.tolist()):
        if bottom < 0:
            continue
        r0, c0 = max(top - grow, 0), max(left - grow, 0)
        window = radii[k, r0 : bottom + grow + 1, c0 : right + grow + 1]
        out = support[k, r0 : bottom + grow + 1, c0 : right + grow + 1]
        for r in np.unique(window):
            if r == 0:
                continue
            square = np.ones((2 * int(r) + 1, 2 * int(r) + 1), dtype=np.uint8)
            grown = cv2.dilate((window == r).astype(np.uint8), square, borderValue=0)
            out |= grown > 0
    return support


def _keep_blobs(mask: np.ndarray, strong: np.ndarray, weak: np.ndarray, share: float) -> np.ndarray:
    """Each 8-connected blob of ``mask`` keeps its ``weak`` pixels when at least ``share`` of
    them have ``strong`` support, else only its ``strong`` pixels (all (H, W) bool). Pixels
    without any support do not count: clutter attached to the person does not distrust the
    person's blob."""
    if weak is strong or not mask.any():
        return mask & strong
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    backed = np.bincount(labels[mask & strong], minlength=n)
    supported = np.bincount(labels[mask & weak], minlength=n)
    trusted = backed >= share * np.maximum(supported, 1)
    trusted[0] = False
    return mask & (strong | (weak & trusted[labels]))
