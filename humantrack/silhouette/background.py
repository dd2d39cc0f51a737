"""Per-pixel background model and the foreground test of eq. 5 (Liu et al., section 2.2).

The baseline of HumanEva (toolbox ``BackgroundSubtraction.m``, [1]_) models every pixel of a
camera as an equal-weight mixture of K diagonal RGB Gaussians, one per background capture, and
calls a pixel foreground when the background density there is below that of a uniform
foreground colour scaled by the risk factor delta (paper eq. 5)::

    p_bg(I) = (1 / K) sum_k N(I; mu_k, diag(sigma_k^2)) < 1 / (256^3 delta)

Here the plates are split into ``K = config.components`` groups of consecutive plates and one
Gaussian is fitted per group. The test is evaluated in log space, so it works for the toolbox's
risk factors of 1e80 without underflow::

    log p_bg(I) < -3 ln 256 - ln(10) log10(delta)

For sequences without background plates, :func:`median_background` builds a one-component
model from the temporal median and the median absolute deviation of the first frames.

Choices not fixed by the sources
--------------------------------
- Group variances are sample variances (divisor n - 1, MATLAB's ``var``); a group of one plate
  has variance 0, which the floor raises to ``config.min_variance``.
- Plates are grouped as ``g = i K // N`` (plate i of N), the split of ``numpy.array_split``.
- Sums are accumulated in float64, which is exact for 8-bit data (integers below 2^53).

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010
   (toolbox ``BackgroundSubtraction.m``).
.. [2] Z. Liu et al., "A new multi-view articulated human motion tracking algorithm with
   improved silhouette extraction and view adaptive fusion", section 2.2, eq. 5.
.. [3] P. J. Rousseeuw and C. Croux, "Alternatives to the median absolute deviation", JASA
   88(424), 1993 (the 1.4826 factor making the MAD a consistent estimate of sigma).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from humantrack import checks
from humantrack.errors import InputError
from humantrack.settings import check as check_settings
from humantrack.silhouette import _background_kernels
from humantrack.silhouette.config import BackgroundConfig

__all__ = [
    "SOURCES",
    "MAD_TO_SIGMA",
    "BackgroundModel",
    "fit_background",
    "median_background",
    "log_likelihood",
    "log_threshold",
    "foreground",
    "foreground_frames",
    "background_mean_image",
]

#: Values of :attr:`BackgroundModel.source`.
SOURCES = ("plates", "temporal median", "masked median")
#: sigma = 1.4826 MAD for Gaussian data (1 / Phi^-1(3/4)).
MAD_TO_SIGMA = 1.4826
#: Rows of frames processed at once by :func:`median_background` (bounds its scratch memory).
_MEDIAN_ROWS = 32


def _check_config(config: BackgroundConfig) -> tuple[int, float]:
    """(components, min_variance) of ``config``, checked (:func:`humantrack.settings.check`)."""
    check_settings(config, prefix="background")
    return int(config.components), float(config.min_variance)


@dataclass(frozen=True, eq=False)
class BackgroundModel:
    """Per-pixel equal-weight mixture of K diagonal RGB Gaussians (8-bit levels).

    Attributes
    ----------
    means : (K, H, W, 3) ndarray of float32
        Component means, RGB.
    variances : (K, H, W, 3) ndarray of float32
        Component variances (levels squared), all > 0.
    source : str
        ``"plates"`` (from background captures), ``"temporal median"`` or ``"masked median"``
        (from the sequence; :mod:`humantrack.silhouette.plate_free`).
    precisions : (K, H, W, 3) ndarray of float32
        Derived: ``1 / variances``, precomputed for the density kernel.
    log_norms : (K, H, W) ndarray of float32
        Derived: ``-ln K - 1.5 ln(2 pi) - 0.5 sum_c ln variances``, the log of each weighted
        component's peak density, precomputed for the density kernel.

    Notes
    -----
    The derived arrays are computed once, at construction, and are read-only: treat
    ``means`` and ``variances`` as read-only too (build a new model to change them).
    """

    means: np.ndarray
    variances: np.ndarray
    source: str
    precisions: np.ndarray = field(init=False, repr=False)
    log_norms: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("means", "variances"):
            arr = getattr(self, name)
            if not isinstance(arr, np.ndarray) or arr.ndim != 4 or arr.shape[3] != 3:
                raise InputError(
                    f"expected an array of shape (K, H, W, 3), got shape {np.shape(arr)}",
                    field=name,
                )
            if arr.dtype != np.float32:
                raise InputError(f"expected dtype float32, got {arr.dtype}", field=name)
            object.__setattr__(self, name, np.ascontiguousarray(arr))
        if self.variances.shape != self.means.shape:
            raise InputError(
                f"expected the shape of means {self.means.shape}, got {self.variances.shape}",
                field="variances",
            )
        if self.means.shape[0] < 1:
            raise InputError("expected at least one component (K >= 1), got K = 0", field="means")
        tiny = np.finfo(np.float32).tiny
        if not np.all(np.isfinite(self.variances)) or not np.all(self.variances >= tiny):
            raise InputError(
                f"expected finite values >= {tiny:.3g} everywhere (normal float32), "
                f"found minimum {np.nanmin(self.variances):.3g}",
                field="variances",
            )
        checks.one_of(self.source, "source", SOURCES)
        var = self.variances.astype(np.float64)
        n_comp = self.means.shape[0]
        log_norms = -math.log(n_comp) - 1.5 * math.log(2.0 * math.pi) - 0.5 * np.log(var).sum(-1)
        precisions = (1.0 / var).astype(np.float32)
        log_norms = log_norms.astype(np.float32)
        precisions.flags.writeable = False
        log_norms.flags.writeable = False
        object.__setattr__(self, "precisions", precisions)
        object.__setattr__(self, "log_norms", log_norms)

    @property
    def n_components(self) -> int:
        """Number K of Gaussians per pixel."""
        return int(self.means.shape[0])

    @property
    def size(self) -> tuple[int, int]:
        """Image size (H, W) the model applies to."""
        return int(self.means.shape[1]), int(self.means.shape[2])


def fit_background(
    plates: Iterable[np.ndarray] | np.ndarray,
    config: BackgroundConfig,
    *,
    count: int | None = None,
) -> BackgroundModel:
    """Fit the toolbox background mixture to background plates (eq. 5's p_bg).

    The plates are split into ``config.components`` groups of consecutive plates; each group
    gives one Gaussian per pixel with the group's mean and sample variance (divisor n - 1),
    variances below ``config.min_variance`` raised to it. Only running sums are kept, so plates
    may come from a generator.

    Parameters
    ----------
    plates : (N, H, W, 3) ndarray of uint8, or iterable of (H, W, 3) ndarrays of uint8
        Background captures (RGB), in capture order.
    config : BackgroundConfig
        Uses ``components`` and ``min_variance``.
    count : int, optional
        Number of plates N when ``plates`` has no ``len()``. Needed to split a generator into
        groups as it streams; without it, and with ``components > 1``, the plates of a
        generator are first collected (uint8, N H W 3 bytes).

    Returns
    -------
    BackgroundModel
        ``means`` and ``variances`` (K, H, W, 3) float32, ``source = "plates"``.

    Raises
    ------
    InputError
        If a plate is not (H, W, 3) uint8, the plates differ in size, there are none, fewer
        than ``components``, or not ``count`` of them.

    References
    ----------
    HumanEva toolbox ``BackgroundSubtraction.m`` (Sigal, Balan and Black, IJCV 2010).
    """
    n_comp, floor = _check_config(config)
    if isinstance(plates, np.ndarray) and plates.ndim != 4:
        raise InputError(
            "expected an (N, H, W, 3) array or an iterable of (H, W, 3) images, "
            f"got an array of shape {plates.shape}",
            field="plates",
        )
    if count is None and hasattr(plates, "__len__"):
        count = len(plates)
    if count is None and n_comp > 1:
        plates = list(plates)
        count = len(plates)
    count = None if count is None else checks.integer(count, "count")
    if count is not None and count < n_comp:
        raise InputError(
            f"expected at least config.components = {n_comp} plates, got {count}", field="plates"
        )
    s1 = s2 = None
    n_in = np.zeros(n_comp, dtype=np.int64)
    size: tuple[int, int] | None = None
    n_seen = 0
    for i, plate in enumerate(plates):
        arr = checks.rgb_image(plate, f"plates[{i}]", size, like="the first plate")
        if s1 is None:
            size = arr.shape[:2]
            s1 = np.zeros((n_comp, *arr.shape), dtype=np.float64)
            s2 = np.zeros((n_comp, *arr.shape), dtype=np.float64)
        if count is not None and i >= count:
            raise InputError(f"expected {count} plates (count), got more", field="plates")
        g = 0 if count is None else i * n_comp // count
        x = arr.astype(np.float64)
        s1[g] += x
        s2[g] += x * x
        n_in[g] += 1
        n_seen += 1
    if s1 is None or s2 is None:
        raise InputError("expected at least one plate, got none", field="plates")
    if count is not None and n_seen != count:
        raise InputError(f"expected {count} plates (count), got {n_seen}", field="plates")
    n = n_in[:, None, None, None].astype(np.float64)
    means = s1 / n
    dev2 = np.maximum(s2 - s1 * means, 0.0)
    variances = np.where(n > 1, dev2 / np.maximum(n - 1.0, 1.0), 0.0)
    variances = np.maximum(variances, floor)
    return BackgroundModel(means.astype(np.float32), variances.astype(np.float32), "plates")


def median_background(
    frames: Iterable[np.ndarray] | np.ndarray, config: BackgroundConfig, *, step: int = 1
) -> BackgroundModel:
    """One-Gaussian background from the temporal median, for sequences without plates.

    Uses every ``step``-th frame from the start, up to ``config.median_frames`` of them (the
    rest of the iterable is not read). Per pixel and channel the mean is the median and the
    variance is ``(1.4826 MAD)^2``, the squared robust estimate of sigma, raised to
    ``config.min_variance``.

    Parameters
    ----------
    frames : (N, H, W, 3) ndarray of uint8, or iterable of (H, W, 3) ndarrays of uint8
        Sequence frames (RGB) in which the moving person covers each pixel less than half
        of the time.
    config : BackgroundConfig
        Uses ``median_frames`` and ``min_variance``.
    step : int
        Take every ``step``-th frame (spread the frames over a longer stretch of motion).

    Returns
    -------
    BackgroundModel
        K = 1, ``source = "temporal median"``.

    Raises
    ------
    InputError
        If a frame is not (H, W, 3) uint8, the frames differ in size, or there are none.

    References
    ----------
    Rousseeuw and Croux, JASA 1993 (MAD to sigma); the test of eq. 5 (Liu et al., 2.2).
    """
    _, floor = _check_config(config)
    if isinstance(frames, np.ndarray) and frames.ndim != 4:
        raise InputError(
            "expected an (N, H, W, 3) array or an iterable of (H, W, 3) images, "
            f"got an array of shape {frames.shape}",
            field="frames",
        )
    limit = config.median_frames
    step = checks.integer(step, "step", low=1)
    kept: list[np.ndarray] = []
    size: tuple[int, int] | None = None
    for i, frame in enumerate(frames):
        if i % step:
            continue
        arr = checks.rgb_image(frame, f"frames[{i}]", size, like="the first frame")
        size = arr.shape[:2]
        kept.append(arr)
        if len(kept) == int(limit):
            break
    if not kept:
        raise InputError("expected at least one frame, got none", field="frames")
    stack = np.stack(kept)
    height = stack.shape[1]
    means = np.empty(stack.shape[1:], dtype=np.float32)
    variances = np.empty(stack.shape[1:], dtype=np.float32)
    for r0 in range(0, height, _MEDIAN_ROWS):
        block = stack[:, r0 : r0 + _MEDIAN_ROWS].astype(np.float32)
        med = np.median(block, axis=0)
        mad = np.median(np.abs(block - med), axis=0)
        means[r0 : r0 + _MEDIAN_ROWS] = med
        variances[r0 : r0 + _MEDIAN_ROWS] = np.maximum((MAD_TO_SIGMA * mad) ** 2, floor)
    return BackgroundModel(means[None], variances[None], "temporal median")


def log_likelihood(image: np.ndarray, model: BackgroundModel) -> np.ndarray:
    """Natural log of the background density p_bg at every pixel (left side of eq. 5).

    ``log p_bg = logsumexp_k [ -ln K - 1.5 ln(2 pi)
    - 0.5 sum_c (ln sigma_kc^2 + (I_c - mu_kc)^2 / sigma_kc^2) ]``, evaluated in float64 by a
    Numba kernel parallel over rows.

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
        RGB frame of the model's camera.
    model : BackgroundModel
        Background of the same size.

    Returns
    -------
    (H, W) ndarray of float32
        Log density (density per unit RGB cube of 8-bit levels).

    Raises
    ------
    InputError
        If ``image`` is not (H, W, 3) uint8 of the model's size.

    References
    ----------
    Liu et al., section 2.2, eq. 5; HumanEva toolbox ``BackgroundSubtraction.m``.
    """
    arr = checks.rgb_image(image, "image", model.size, like="the background model")
    out = np.empty(model.size, dtype=np.float32)
    _background_kernels._mixture_log_likelihood(
        arr, model.means, model.precisions, model.log_norms, out
    )
    return out


def log_threshold(log10_delta: float) -> float:
    """Right side of eq. 5 in natural log: ``-3 ln 256 - ln(10) log10_delta``.

    Parameters
    ----------
    log10_delta : float
        log10 of the risk factor delta (0 for delta = 1).

    Returns
    -------
    float
        Pixels with ``log p_bg`` below this are foreground.
    """
    if isinstance(log10_delta, bool) or not isinstance(log10_delta, Real):
        hint = (
            " (pick one camera's entry of BackgroundConfig.log10_delta_baseline)"
            if isinstance(log10_delta, tuple | list)
            else ""
        )
        raise InputError(f"expected one number{hint}, got {log10_delta!r}", field="log10_delta")
    return -3.0 * math.log(256.0) - math.log(10.0) * checks.number(log10_delta, "log10_delta")


def foreground(image: np.ndarray, model: BackgroundModel, log10_delta: float) -> np.ndarray:
    """Foreground mask of eq. 5: ``p_bg < 1 / (256^3 delta)``, evaluated in log space.

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
        RGB frame of the model's camera.
    model : BackgroundModel
        Background of the same size.
    log10_delta : float
        log10 of the risk factor delta: the toolbox's baseline uses 80, 60, 30, 80 for
        HumanEva-II's C1-C4; the paper's improved chain omits delta (0).

    Returns
    -------
    (H, W) ndarray of bool
        True where ``log p_bg < -3 ln 256 - ln(10) log10_delta``.

    References
    ----------
    Liu et al., section 2.2, eq. 5; HumanEva toolbox ``BackgroundSubtraction.m``.
    """
    threshold = log_threshold(log10_delta)
    return log_likelihood(image, model) < threshold


def foreground_frames(frames: np.ndarray, model: BackgroundModel, log10_delta: float) -> np.ndarray:
    """:func:`foreground` of every frame of a stack, in one kernel launch.

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
        RGB frames of the model's camera.
    model : BackgroundModel
    log10_delta : float

    Returns
    -------
    (S, H, W) ndarray of bool
        ``out[t]`` equals ``foreground(frames[t], model, log10_delta)``.

    Raises
    ------
    InputError
        If ``frames`` is not (S, H, W, 3) uint8 of the model's size.

    References
    ----------
    Liu et al., section 2.2, eq. 5.
    """
    arr = np.asarray(frames)
    if arr.ndim != 4 or arr.shape[1:] != (*model.size, 3) or arr.dtype != np.uint8:
        raise InputError(
            f"frames: expected uint8 (S, {model.size[0]}, {model.size[1]}, 3) like the "
            f"background model, got {arr.dtype} {arr.shape}"
        )
    out = np.empty(arr.shape[:3], dtype=bool)
    _background_kernels._mixture_foreground_frames(
        np.ascontiguousarray(arr),
        model.means,
        model.precisions,
        model.log_norms,
        np.float32(log_threshold(log10_delta)),
        out,
    )
    return out


def background_mean_image(model: BackgroundModel) -> np.ndarray:
    """Mean colour of the mixture, ``(1 / K) sum_k mu_k``: the background B of eq. 6.

    Parameters
    ----------
    model : BackgroundModel

    Returns
    -------
    (H, W, 3) ndarray of uint8
        Rounded to the nearest level.
    """
    mean = model.means.mean(axis=0, dtype=np.float64)
    return np.clip(np.rint(mean), 0, 255).astype(np.uint8)
