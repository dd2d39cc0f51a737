"""Bi-directional silhouette likelihood of a batch of poses in one view (Liu et al., section 2.3).

The likelihood of Sigal, Balan and Black [1]_ (section 5.2) compares the model mask ``M`` of a
pose (the union of its projected parts, :func:`humantrack.render.rasterize.render_masks`) with
the observed silhouette ``S`` of the same view at the same resolution, in both directions:

* model to image: the fraction of model pixels that fall off the silhouette,
  ``|M and not S| / |M|`` (the body must lie inside the silhouette);
* image to model: the fraction of silhouette pixels the model does not cover,
  ``|S and not M| / |S|`` (the silhouette must be explained by the body).

The per-view negative log-likelihood is ``-log p(y^(k) | x) = w_m2i * term1 + w_i2m * term2``,
with the default weights ``(0.5, 0.5)`` of [1]_, so it lies in ``[0, w_m2i + w_i2m]``: 0 for a
model equal to the silhouette, the maximum for a model disjoint from it. These per-view costs
are what the fusion rules of :mod:`humantrack.likelihood.fusion` (paper eqs. 7 and 9) combine.

Empty masks
-----------
* ``|M| = 0`` (the pose shows nothing in this view): ``term1 = 1``. A model that shows nothing
  explains nothing, so it costs as much as a disjoint model and particles are never rewarded for
  leaving a view. (Taking 0 instead would make an invisible model beat a half-fitting one.)
* ``|S| = 0`` (no person observed): ``term2 = 0``, there is no silhouette to cover.

With both rules, when ``S`` is empty every particle costs exactly ``w_m2i`` in that view
(visible models have all their pixels off the silhouette), so an empty view carries no
information and does not change the ranking of particles.

Counting without masks
----------------------
The costs need only ``|M|`` and ``|M and S|``. :mod:`humantrack.likelihood.counting` finds
them for every view in one pass without drawing ``M``: per image row, the pixel spans of every
part's polygon (the rasteriser's own hulls and row spans) are OR-ed into a bit mask and
counted against ``S`` packed the same way. The counts are identical to drawing the masks with
:func:`~humantrack.render.rasterize.rasterize_poses` and counting with :func:`overlap_counts`;
the work per particle grows with the number of rows the body covers, not with the image area.
:func:`view_costs` uses it by default (``method="scanline"``); ``method="masks"`` keeps the
drawn-mask path as the reference.

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87(1-2),
   pp. 4-27, 2010, section 5.2.
.. [2] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, "A new multi-view articulated human motion
   tracking algorithm with improved silhouette extraction and view adaptive fusion",
   ISCAS 2013, section 2.3.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from humantrack.body.kinematics import forward_kinematics
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.likelihood import _silhouette_kernels
from humantrack.likelihood.counting import (
    PreparedSilhouette,
    PreparedViews,
    multiview_counts,
    pose_overlap_counts,
    prepare_silhouettes,
    row_bits,
)
from humantrack.render.rasterize import RING_POINTS, rasterize_poses

__all__ = [
    "DEFAULT_WEIGHTS",
    "METHODS",
    "overlap_counts",
    "pose_overlap_counts",
    "row_bits",
    "silhouette_costs",
    "view_costs",
    "PreparedSilhouette",
    "PreparedViews",
    "prepare_silhouettes",
]

#: ``(w_m2i, w_i2m)``: weights of the model-to-image and image-to-model terms, as in [1]_.
DEFAULT_WEIGHTS: tuple[float, float] = (0.5, 0.5)
#: How :func:`view_costs` counts: ``"scanline"`` (default, no masks drawn) or ``"masks"``.
METHODS: tuple[str, ...] = ("scanline", "masks")


def _check_weights(weights: Sequence[float]) -> tuple[float, float]:
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (2,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InputError(
            f"expected two finite non-negative numbers (w_m2i, w_i2m), got {weights!r}",
            field="weights",
        )
    return float(w[0]), float(w[1])


def _check_masks(model_masks: np.ndarray, silhouette: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model_masks = np.asarray(model_masks)
    silhouette = np.asarray(silhouette)
    if model_masks.dtype != np.bool_:
        raise InputError(
            f"expected a bool array, got dtype {model_masks.dtype}", field="model_masks"
        )
    if silhouette.dtype != np.bool_:
        raise InputError(f"expected a bool array, got dtype {silhouette.dtype}", field="silhouette")
    if model_masks.ndim != 3:
        raise InputError(
            f"expected shape (N, h, w), got {model_masks.shape} (pass a single mask as mask[None])",
            field="model_masks",
        )
    if silhouette.ndim != 2:
        raise InputError(f"expected shape (h, w), got {silhouette.shape}", field="silhouette")
    if model_masks.shape[1:] != silhouette.shape:
        raise InputError(
            f"shape {silhouette.shape} does not match the model masks' image shape "
            f"{model_masks.shape[1:]} (render and observe at the same scale)",
            field="silhouette",
        )
    n = model_masks.shape[0]
    flat_m = np.ascontiguousarray(model_masks).reshape(n, -1).view(np.uint8)
    flat_s = np.ascontiguousarray(silhouette).reshape(-1).view(np.uint8)
    return flat_m, flat_s


def overlap_counts(model_masks: np.ndarray, silhouette: np.ndarray) -> np.ndarray:
    """Pixel counts ``|M_i|`` and ``|M_i and S|`` of a batch of model masks.

    Parameters
    ----------
    model_masks : (N, h, w) bool ndarray
        Model masks ``M_i`` of N particles in one view.
    silhouette : (h, w) bool ndarray
        Observed silhouette ``S`` of the view, at the same scale.

    Returns
    -------
    (N, 2) int64 ndarray
        ``[:, 0] = |M_i|``, ``[:, 1] = |M_i and S|``.

    Raises
    ------
    InputError
        On a wrong dtype or shape; the message names the argument.
    """
    flat_m, flat_s = _check_masks(model_masks, silhouette)
    return _silhouette_kernels._overlap_counts(flat_m, flat_s)


def silhouette_costs(
    model_masks: np.ndarray,
    silhouette: np.ndarray,
    weights: Sequence[float] = DEFAULT_WEIGHTS,
) -> np.ndarray:
    """Bi-directional silhouette negative log-likelihood of N particles in one view.

    ``cost_i = w_m2i * |M_i and not S| / |M_i| + w_i2m * |S and not M_i| / |S|`` ([1]_,
    section 5.2), with the empty-mask conventions of the module docstring.

    Parameters
    ----------
    model_masks : (N, h, w) bool ndarray
        Model masks ``M_i`` (:func:`~humantrack.render.rasterize.render_masks`).
    silhouette : (h, w) bool ndarray
        Observed silhouette ``S`` at the same scale.
    weights : (2,) sequence of float, optional
        ``(w_m2i, w_i2m)``, non-negative; default ``(0.5, 0.5)``.

    Returns
    -------
    (N,) float64 ndarray
        ``-log p(y^(k) | x_i)``, in ``[0, w_m2i + w_i2m]``.

    Raises
    ------
    InputError
        On a wrong dtype or shape or bad weights; the message names the argument.
    """
    w_m2i, w_i2m = _check_weights(weights)
    flat_m, flat_s = _check_masks(model_masks, silhouette)
    counts = _silhouette_kernels._overlap_counts(flat_m, flat_s)
    s_area = int(np.count_nonzero(flat_s))
    return _costs_from_counts(counts, s_area, w_m2i, w_i2m)


def _costs_from_counts(
    counts: np.ndarray, s_area: int | np.ndarray, w_m2i: float, w_i2m: float
) -> np.ndarray:
    """Costs from counts (N, 2) or (N, K, 2) (``|M|``, ``|M and S|``) and ``|S|`` (an int for
    one view, (K,) for K views): (N,) or (N, K), by the kernel
    ``_silhouette_kernels._bidirectional_costs``."""
    c = np.ascontiguousarray(counts, dtype=np.int64)
    single = c.ndim == 2
    if single:
        c = c[:, None, :]
    s = np.ascontiguousarray(np.broadcast_to(np.asarray(s_area, dtype=np.int64), c.shape[1:2]))
    out = np.empty(c.shape[:2])
    _silhouette_kernels._bidirectional_costs(c, s, float(w_m2i), float(w_i2m), out)
    return out[:, 0] if single else out


def view_costs(
    states: np.ndarray,
    shape: BodyShape,
    cameras: Sequence[Camera],
    silhouettes: Mapping[str, np.ndarray] | Sequence[np.ndarray],
    scale: int = 4,
    weights: Sequence[float] = DEFAULT_WEIGHTS,
    method: str = "scanline",
    ring_points: int = RING_POINTS,
    parallel: bool | None = None,
) -> np.ndarray:
    """Score N states in every view against its silhouette.

    Parameters
    ----------
    states : (N, D) or (D,) ndarray
        Body states (:mod:`humantrack.body.layout`).
    shape : BodyShape
    cameras : sequence of K Camera
    silhouettes : mapping camera name -> mask, or sequence of K masks in camera order
        Observed bool silhouettes, each either at full resolution ``(H, W)`` (down-sampled here
        by ``scale`` with :func:`humantrack.render.rasterize.block_downsample`) or already at
        ``(H // scale, W // scale)``, or :class:`PreparedSilhouette` from
        :func:`prepare_silhouettes`.
    scale : {1, 2, 4}
        Resolution of the comparison (see :func:`~humantrack.render.rasterize.render_masks`).
    weights : (2,) sequence of float, optional
        ``(w_m2i, w_i2m)`` of :func:`silhouette_costs`.
    method : {"scanline", "masks"}
        ``"scanline"`` counts without drawing masks (:func:`pose_overlap_counts`);
        ``"masks"`` draws them with :func:`~humantrack.render.rasterize.rasterize_poses` and
        counts with :func:`overlap_counts`. Both give the same costs, bit for bit.
    ring_points : int
        Samples on each end ring of a cone, for either method (default 16, the rasteriser's).
    parallel : bool, optional
        Scan-line only: split the states across Numba's threads (None: from
        :data:`~humantrack.likelihood.counting.PARALLEL_MIN` view-evaluations).

    Returns
    -------
    (N, K) float64 ndarray
        ``costs[i, k] = -log p(y^(k) | x_i)``; fuse with :mod:`humantrack.likelihood.fusion`.

    Raises
    ------
    InputError
        When a camera has no silhouette, or a silhouette has the wrong dtype or shape (the
        message names the camera), or on an unknown method.

    Notes
    -----
    Raw masks are prepared (down-sampled, bit-packed) on every call; to score many batches
    against one frame, pass :func:`prepare_silhouettes` once instead.
    """
    if method not in METHODS:
        raise InputError(f"expected one of {METHODS}, got {method!r}", field="method")
    w_m2i, w_i2m = _check_weights(weights)
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    cameras = list(cameras)
    prepared = prepare_silhouettes(cameras, silhouettes, scale)
    poses = forward_kinematics(states, shape)  # once for every view
    if method == "scanline" and cameras:
        counts = multiview_counts(poses, shape, cameras, prepared, ring_points, parallel)
        return _costs_from_counts(counts, prepared.areas, w_m2i, w_i2m)
    out = np.empty((states.shape[0], len(cameras)), dtype=np.float64)
    for k, (camera, sil) in enumerate(zip(cameras, prepared, strict=True)):
        model = rasterize_poses(poses, shape, camera, scale, ring_points=ring_points)
        out[:, k] = silhouette_costs(model, sil.small, weights)
    return out
