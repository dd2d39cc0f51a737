"""Scan-line counts of posed bodies against prepared silhouettes, every view in one pass.

The bi-directional silhouette likelihood of Sigal, Balan and Black [1]_ (section 5.2), used by
Liu et al. [2]_ (section 2.3, eqs. 7 and 9), needs per view only ``|M|`` and ``|M and S|``
of a model mask ``M`` against the observed silhouette ``S``. They are found without drawing
``M`` pixel by pixel (:mod:`humantrack.likelihood._counting_kernels`): per image row, the pixel
spans of every part's polygon (the rasteriser's own hulls and row spans) are OR-ed into a bit mask
packed 64 columns to a word, and counted with the silhouette packed the same way. The counts
equal those of the drawn masks (:func:`~humantrack.render.rasterize.rasterize_poses` then
:func:`~humantrack.likelihood.silhouette.overlap_counts`) exactly.

A frame is prepared once (:func:`prepare_silhouettes`: down-sampled, bit-packed, stacked
over the views in a :class:`PreparedViews`) and then scored for every annealing layer; one
kernel call scores a whole batch in every view, the states split across threads.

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
from dataclasses import dataclass

import numba as nb
import numpy as np

from humantrack.body.kinematics import PartPoses
from humantrack.body.layout import N_PARTS
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.cones import camera_parameters
from humantrack.cones import cone_arrays as _cone_arrays
from humantrack.cones import ring_table as _ring_table
from humantrack.errors import InputError
from humantrack.likelihood import _counting_kernels
from humantrack.render.rasterize import RING_POINTS, block_downsample, scaled_size

__all__ = [
    "PARALLEL_MIN",
    "PreparedSilhouette",
    "PreparedViews",
    "multiview_counts",
    "pose_overlap_counts",
    "prepare_silhouettes",
    "row_bits",
]

#: Batches of at least this many view-evaluations (states x views) run on all threads. A
#: threaded call costs a wake-up of the other threads (tens of microseconds on an idle machine,
#: milliseconds when another process holds the cores), so a handful of states stay serial.
PARALLEL_MIN = 64


def row_bits(silhouette: np.ndarray) -> np.ndarray:
    """A silhouette packed 64 columns to a word: bit ``c % 64`` of word ``c // 64`` of row r is
    ``S[r, c]``; the columns past the width are 0.

    Parameters
    ----------
    silhouette : (h, w) bool ndarray

    Returns
    -------
    (h, ceil(w / 64)) uint64 ndarray
    """
    silhouette = np.asarray(silhouette)
    if silhouette.dtype != np.bool_ or silhouette.ndim != 2:
        raise InputError(
            f"expected a (h, w) bool array, got {silhouette.dtype} {silhouette.shape}",
            field="silhouette",
        )
    h, w = silhouette.shape
    n_words = (w + 63) // 64
    packed = np.zeros((h, 8 * n_words), dtype=np.uint8)
    packed[:, : (w + 7) // 8] = np.packbits(silhouette, axis=1, bitorder="little")
    return np.ascontiguousarray(packed).view("<u8").astype(np.uint64, copy=False).reshape(h, -1)


@dataclass(frozen=True)
class PreparedSilhouette:
    """One view's silhouette ready for counting: prepare once per frame, score many batches.

    Attributes
    ----------
    small : (H // scale, W // scale) bool ndarray
        The silhouette at the comparison's resolution.
    bits : (H // scale, ceil(W // scale / 64)) uint64 ndarray
        It packed by :func:`row_bits`.
    area : int
        ``|S|``, its pixel count.
    scale : int
        The resolution divisor it was prepared for.
    """

    small: np.ndarray
    bits: np.ndarray
    area: int
    scale: int


class PreparedViews(list):
    """The :class:`PreparedSilhouette` of every camera of a frame (a list, in camera order),
    with their packed bits stacked once for the multi-view kernel.

    Attributes
    ----------
    bits : (K, h_max, W64_max) uint64 ndarray
        View k's :func:`row_bits` in the top-left corner, zeros elsewhere.
    sizes : (K, 2) int64 ndarray
        ``(h, w)`` of each view at the comparison's scale.
    areas : (K,) int64 ndarray
        ``|S_k|``.
    scale : int
    """

    def __init__(self, views: Sequence[PreparedSilhouette], scale: int) -> None:
        super().__init__(views)
        self.scale = scale
        self.sizes = np.array([v.small.shape for v in views], dtype=np.int64).reshape(-1, 2)
        self.areas = np.array([v.area for v in views], dtype=np.int64)
        h_max, w_max = self.sizes.max(axis=0) if len(views) else (0, 0)
        self.bits = np.zeros((len(views), h_max, (w_max + 63) // 64), dtype=np.uint64)
        for k, v in enumerate(views):
            self.bits[k, : v.bits.shape[0], : v.bits.shape[1]] = v.bits


def per_camera(
    cameras: Sequence[Camera],
    items: Mapping[str, object] | Sequence[object],
    name: str,
    one: str,
    many: str,
) -> list:
    """One entry per camera, in camera order, from a mapping by camera name or a sequence.

    ``name`` is the argument's name and ``one``/``many`` what an entry is called, for the
    messages: a missing camera, or a sequence of the wrong length, raises InputError.
    """
    if isinstance(items, Mapping):
        missing = [c.name for c in cameras if c.name not in items]
        if missing:
            raise InputError(f"no {one} for camera(s) {missing}; got {sorted(items)}", field=name)
        return [items[c.name] for c in cameras]
    entries = list(items)
    if len(entries) != len(cameras):
        raise InputError(
            f"expected {len(cameras)} {many} (one per camera), got {len(entries)}", field=name
        )
    return entries


def _scaled_silhouette(camera: Camera, mask: np.ndarray, scale: int) -> np.ndarray:
    """The silhouette of ``camera`` at 1/scale, checked; the message names the camera."""
    small = scaled_size(camera, scale)
    mask = np.asarray(mask)
    if mask.dtype != np.bool_:
        raise InputError(
            f"expected a bool mask, got dtype {mask.dtype}", field="silhouettes", camera=camera.name
        )
    width, height = camera.size
    if mask.shape == small:
        return mask
    if mask.shape == (height, width):
        return block_downsample(mask, scale)
    raise InputError(
        f"expected shape {(height, width)} (full) or {small} (1/{scale}), got {mask.shape}",
        field="silhouettes",
        camera=camera.name,
    )


def prepare_silhouettes(
    cameras: Sequence[Camera],
    silhouettes: Mapping[str, np.ndarray] | Sequence[np.ndarray],
    scale: int = 4,
) -> PreparedViews:
    """Check, down-sample and bit-pack one silhouette per camera for scoring.

    The filter scores every annealing layer of a frame against the same silhouettes, so the
    body model prepares them once per frame (:meth:`BodyTrackingModel.set_frame`). Entries that
    are already :class:`PreparedSilhouette` (at this ``scale``) are passed through; a
    :class:`PreparedViews` for the same cameras is returned as it is.

    Parameters
    ----------
    cameras : sequence of K Camera
    silhouettes : mapping camera name -> mask, or sequence of K masks in camera order
        Bool masks at full resolution or at 1/``scale``.
    scale : {1, 2, 4}

    Returns
    -------
    PreparedViews
        A list of K :class:`PreparedSilhouette`, with their bits stacked.

    Raises
    ------
    InputError
        When a camera has no silhouette, or one has the wrong dtype, shape or scale; the
        message names the camera.
    """
    cameras = list(cameras)
    if (
        isinstance(silhouettes, PreparedViews)
        and silhouettes.scale == scale
        and len(silhouettes) == len(cameras)
        and all(
            v.small.shape == scaled_size(c, scale)
            for c, v in zip(cameras, silhouettes, strict=True)
        )
    ):
        return silhouettes
    masks = per_camera(cameras, silhouettes, "silhouettes", "silhouette", "masks")
    out = []
    for camera, mask in zip(cameras, masks, strict=True):
        if isinstance(mask, PreparedSilhouette):
            if mask.scale != scale:
                raise InputError(
                    f"prepared at 1/{mask.scale}, compared at 1/{scale}",
                    field="silhouettes",
                    camera=camera.name,
                )
            if mask.small.shape != scaled_size(camera, scale):
                raise InputError(
                    f"prepared at {mask.small.shape}, expected "
                    f"{scaled_size(camera, scale)} (1/{scale} of the camera's image)",
                    field="silhouettes",
                    camera=camera.name,
                )
            out.append(mask)
            continue
        small = _scaled_silhouette(camera, mask, scale)
        out.append(PreparedSilhouette(small, row_bits(small), int(np.count_nonzero(small)), scale))
    return PreparedViews(out, scale)


def _check_poses(poses: PartPoses) -> tuple[np.ndarray, np.ndarray]:
    rot = np.ascontiguousarray(poses.rotations, dtype=np.float64)
    org = np.ascontiguousarray(poses.origins, dtype=np.float64)
    if rot.ndim != 4 or rot.shape[1:] != (N_PARTS, 3, 3) or org.shape != rot.shape[:3]:
        raise InputError(
            f"expected rotations (N, {N_PARTS}, 3, 3) and origins (N, {N_PARTS}, 3), "
            f"got {rot.shape} and {org.shape}",
            field="poses",
        )
    return rot, org


def multiview_counts(
    poses: PartPoses,
    shape: BodyShape,
    cameras: Sequence[Camera],
    views: PreparedViews,
    ring_points: int = RING_POINTS,
    parallel: bool | None = None,
) -> np.ndarray:
    """``|M_ik|`` and ``|M_ik and S_k|`` of N posed bodies in K views, no masks drawn.

    The model side of the bi-directional likelihood ([1]_ section 5.2, [2]_ section 2.3): equal,
    count for count, to drawing each state's mask in each view with
    :func:`~humantrack.render.rasterize.rasterize_poses` (same ``ring_points``) and counting.

    Parameters
    ----------
    poses : PartPoses
        ``rotations`` (N, 15, 3, 3) and ``origins`` (N, 15, 3) from
        :func:`~humantrack.body.forward_kinematics`.
    shape : BodyShape
    cameras : sequence of K Camera
    views : PreparedViews
        From :func:`prepare_silhouettes` for these cameras.
    ring_points : int
        Samples on each end ring of a cone (>= 3; the rasteriser's default 16).
    parallel : bool, optional
        Split the states across Numba's threads; None (default) does so from
        :data:`PARALLEL_MIN` view-evaluations.

    Returns
    -------
    (N, K, 2) int64 ndarray
        ``[..., 0] = |M|``, ``[..., 1] = |M and S|``.

    Raises
    ------
    InputError
        On a wrong shape, a view count that does not match the cameras, or fewer than 3 ring
        points; the message names the argument.
    """
    rot, org = _check_poses(poses)
    cameras = list(cameras)
    if not isinstance(views, PreparedViews) or len(views) != len(cameras):
        raise InputError(
            f"expected the PreparedViews of {len(cameras)} cameras "
            "(humantrack.likelihood.counting.prepare_silhouettes)",
            field="views",
        )
    if int(ring_points) < 3:
        raise InputError(f"expected at least 3, got {ring_points!r}", field="ring_points")
    for camera, size in zip(cameras, views.sizes, strict=True):
        if tuple(size) != scaled_size(camera, views.scale):
            raise InputError(
                f"prepared at {tuple(size)}, expected {scaled_size(camera, views.scale)}",
                field="views",
                camera=camera.name,
            )
    return _count(rot, org, _cone_arrays(shape), cameras, views, int(ring_points), parallel)


def _count(
    rot: np.ndarray,
    org: np.ndarray,
    cones: tuple[np.ndarray, np.ndarray, np.ndarray],
    cameras: Sequence[Camera],
    views: PreparedViews,
    ring_points: int,
    parallel: bool | None,
) -> np.ndarray:
    """The kernel call of :func:`multiview_counts` on checked, contiguous inputs."""
    n = rot.shape[0]
    out = np.zeros((n, len(cameras), 2), dtype=np.int64)
    if n == 0 or not cameras:
        return out
    cams = np.stack([camera_parameters(c) for c in cameras])
    args = (rot, org, *cones, cams, float(views.scale), _ring_table(ring_points))
    if parallel is None:
        parallel = n * len(cameras) >= PARALLEL_MIN and nb.get_num_threads() > 1
    if parallel:
        chunks = min(n, 4 * nb.get_num_threads())
        _counting_kernels._multiview_counts(*args, views.bits, views.sizes, chunks, out)
    else:
        _counting_kernels._multiview_counts_serial(*args, views.bits, views.sizes, out)
    return out


def pose_overlap_counts(
    poses: PartPoses,
    shape: BodyShape,
    camera: Camera,
    silhouette: np.ndarray,
    scale: int = 4,
    ring_points: int = RING_POINTS,
) -> np.ndarray:
    """``|M_i|`` and ``|M_i and S|`` of posed bodies in one view, without drawing the masks.

    :func:`multiview_counts` for a single view: equal, count for count, to
    ``overlap_counts(rasterize_poses(poses, shape, camera, scale), silhouette)``.

    Parameters
    ----------
    poses : PartPoses
        ``rotations`` (N, 15, 3, 3) and ``origins`` (N, 15, 3).
    shape : BodyShape
    camera : Camera
    silhouette : (H // scale, W // scale) bool ndarray
        Observed silhouette ``S`` at the comparison scale.
    scale : {1, 2, 4}
    ring_points : int
        Samples on each end ring (as in :func:`multiview_counts`).

    Returns
    -------
    (N, 2) int64 ndarray
        ``[:, 0] = |M_i|``, ``[:, 1] = |M_i and S|``.

    Raises
    ------
    InputError
        On a wrong shape or dtype; the message names the argument.
    """
    small = scaled_size(camera, scale)
    silhouette = np.asarray(silhouette)
    if silhouette.dtype != np.bool_ or silhouette.shape != small:
        raise InputError(
            f"expected a {small} bool mask (1/{scale} of the camera's image), "
            f"got {silhouette.dtype} {silhouette.shape}",
            field="silhouette",
            camera=camera.name,
        )
    views = prepare_silhouettes([camera], [silhouette], scale)
    return multiview_counts(poses, shape, [camera], views, ring_points)[:, 0]
