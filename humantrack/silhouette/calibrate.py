"""Silhouette parameters estimated per camera from the sequence itself, without ground truth.

The thresholds of the HSV shadow test (eq. 6 of Liu et al.; Cucchiara et al. 2003) depend on
the light, the surfaces and the camera, so values tuned in one studio do not carry over to
another. This module finds, in the first frames of a sequence, pixels that are cast shadow with
high confidence, and sets the thresholds from their statistics.

Shadow samples
--------------
A cast shadow lies on the floor; the person stands above it. For a foreground pixel of eq. 5
(delta omitted) in camera i, its *floor point* is where its ray meets the floor plane z = 0.
For a shadow pixel on the floor that point is the shadowed floor itself, so every other camera
that sees it also sees foreground there, darkened by the same per-channel factor (a Lambertian
floor under the same light). For a person pixel the floor point lies behind the person and
another camera sees it, in general, as background, or with another colour. A pixel is a sample
when its floor point is foreground in every other camera whose image contains it (at least
two), with per-channel ratios frame / background that differ by at most
``calibration.tolerance`` from its own, and when it is darker than the background (V ratio
below 1). This is the ground-plane consistency used for shadow detection in multi-camera
tracking, with a photometric check added.

Estimates (per camera, pooled over every ``step``-th of the first ``frames`` frames)
--------------------------------------------------------------------------------
With ``r = V_I / V_B``, ``dS = S_I - S_B`` and ``dH`` the circular hue difference of the samples
(:func:`estimate_shadow_config`):

- ``omega = median(r) - 4 sigma``, with ``sigma = (median(r) - q25(r)) / 0.674`` the spread of
  the samples' darker half (a Gaussian's quartile distance), so that the umbra and its noise
  pass;
- ``epsilon = min(q99(r) + 0.01, 0.98)``: the faintest penumbra seen, kept below 1;
- ``tau_s = q99(dS) + 5`` and ``tau_h = min(q99(dH) + 5, 90)``: the largest changes of the
  samples plus 5 levels of noise.

The level set's window ``radius`` and ``margin`` (:func:`estimate_levelset`) scale with the
median height of the largest shadow-free blob, against the 165 px person they were chosen for.
The baseline's delta (:func:`humantrack.silhouette.delta.delta_removing`) is the smallest that
removes 90% of the samples, as the truth-tuned delta does with the true shadows.

References
----------
.. [1] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, ISCAS 2013, section 2.2, eq. 6.
.. [2] R. Cucchiara, C. Grana, M. Piccardi and A. Prati, "Detecting moving objects, ghosts and
   shadows in video streams", IEEE TPAMI 25(10), 2003.
.. [3] S. M. Khan and M. Shah, "A multiview approach to tracking people in crowded scenes using
   a planar homography constraint", ECCV 2006.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.silhouette.background import BackgroundModel, log_likelihood, log_threshold
from humantrack.silhouette.chain import ViewBackground
from humantrack.silhouette.config import (
    LevelSetConfig,
    ShadowConfig,
    SilhouetteConfig,
)
from humantrack.silhouette.delta import delta_removing
from humantrack.silhouette.shadow import HUE_PERIOD, hsv_of, shadow_mask_hsv

__all__ = [
    "REFERENCE_HEIGHT_PX",
    "ShadowSamples",
    "ViewCalibration",
    "floor_points",
    "pixels_seeing",
    "floor_consistent",
    "hsv_changes",
    "estimate_shadow_config",
    "estimate_levelset",
    "calibrate_views",
    "calibrate_sequence",
]

#: Person height in pixels for which ``LevelSetConfig.radius`` and ``margin`` were chosen.
REFERENCE_HEIGHT_PX = 165.0


@dataclass(frozen=True)
class ShadowSamples:
    """Cast-shadow samples of one camera.

    Attributes
    ----------
    ratio, saturation_change, hue_change : (N,) float64 ndarray
        ``V_I / V_B``, ``S_I - S_B`` and the circular ``|H_I - H_B|`` (OpenCV 8-bit HSV).
    log_likelihood : (N,) float64 ndarray
        log10 likelihood of each sample under the background model (eq. 5).
    """

    ratio: np.ndarray
    saturation_change: np.ndarray
    hue_change: np.ndarray
    log_likelihood: np.ndarray

    @property
    def n(self) -> int:
        return int(self.ratio.size)


@dataclass(frozen=True)
class ViewCalibration:
    """What :func:`calibrate_views` estimated for one camera.

    Attributes
    ----------
    shadow : ShadowConfig
        Thresholds of eq. 6.
    radius, margin : int
        The level set's window half side and reach, pixels.
    log10_delta_baseline : float
        The baseline's delta estimated from the samples.
    samples : int
        Shadow samples found in this camera.
    source : str
        ``"camera"`` (its own samples), ``"rig"`` (too few: the rig's pooled samples) or
        ``"fixed"`` (too few in the rig too: the configured values).
    person_height_px : float
        Median height of the largest shadow-free blob (NaN without one).
    """

    shadow: ShadowConfig
    radius: int
    margin: int
    log10_delta_baseline: float
    samples: int
    source: str
    person_height_px: float

    def apply(self, config: SilhouetteConfig) -> SilhouetteConfig:
        """``config`` with the estimates in place where ``config.calibration`` asks for them."""
        cal = config.calibration
        out = config
        if cal.shadow == "sequence":
            out = replace(out, shadow=self.shadow)
        if cal.levelset == "sequence":
            levelset = replace(out.levelset, radius=self.radius, margin=self.margin)
            out = replace(out, levelset=levelset)
        return out


def floor_points(camera: Camera) -> np.ndarray:
    """Where each pixel's ray meets the floor plane z = 0.

    Parameters
    ----------
    camera : Camera

    Returns
    -------
    (H, W, 3) float64 ndarray
        World points, mm; NaN where the ray does not reach the floor in front of the camera.
    """
    w, h = camera.size
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    origins, dirs = camera.backproject(np.stack([uu, vv], axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -origins[..., 2] / dirs[..., 2]
    out = origins + t[..., None] * dirs
    out[~(t > 0.0)] = np.nan
    return out


def pixels_seeing(
    camera: Camera, points: np.ndarray, valid: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nearest pixel of ``camera`` that sees each world point.

    Parameters
    ----------
    camera : Camera
    points : (N, 3) float64 ndarray
        World points, mm (rows where ``valid`` is False are not read).
    valid : (N,) bool ndarray

    Returns
    -------
    cols, rows : (N,) int64 ndarray
        The pixel nearest each point's projection (0 where not seen).
    seen : (N,) bool ndarray
        Valid, in front of the camera and inside its image.
    """
    safe = np.where(valid[:, None], points, 0.0)
    uv, depth = camera.project(safe, return_depth=True)
    with np.errstate(invalid="ignore"):
        u = np.round(uv[:, 0])
        v = np.round(uv[:, 1])
    w, h = camera.size
    seen = valid & (depth > 0) & (u >= 0) & (v >= 0) & (u <= w - 1) & (v <= h - 1)
    cols = np.zeros(len(points), dtype=np.int64)
    rows = np.zeros(len(points), dtype=np.int64)
    cols[seen] = u[seen].astype(np.int64)
    rows[seen] = v[seen].astype(np.int64)
    return cols, rows, seen


def _ratios(image: np.ndarray, mean_rgb: np.ndarray) -> np.ndarray:
    """(..., 3) per-channel ratio frame / background (background levels below 1 count as 1)."""
    return image.astype(np.float64) / np.maximum(mean_rgb.astype(np.float64), 1.0)


def floor_consistent(
    index: int,
    cameras: Sequence[Camera],
    images: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    masks: Sequence[np.ndarray],
    floor: np.ndarray,
    tolerance: float,
) -> np.ndarray:
    """Foreground pixels of camera ``index`` that look like shadow on the floor to every view.

    Parameters
    ----------
    index : int
        The camera whose pixels are tested.
    cameras : sequence of Camera
    images : sequence of (H_k, W_k, 3) uint8 ndarray
        One RGB frame per camera.
    means : sequence of (H_k, W_k, 3) uint8 ndarray
        Background mean image per camera.
    masks : sequence of (H_k, W_k) bool ndarray
        Foreground (eq. 5) per camera.
    floor : (H, W, 3) float64 ndarray
        :func:`floor_points` of camera ``index``.
    tolerance : float
        Largest difference of any channel's ratio frame / background between the two views.

    Returns
    -------
    (H, W) bool ndarray
        True where ``masks[index]`` is set, at least two other cameras see the floor point, and
        each of them has foreground there with ratios within ``tolerance``.
    """
    mask = masks[index]
    rows, cols = np.nonzero(mask)
    pts = floor[rows, cols]
    valid = np.isfinite(pts[:, 0])
    own = _ratios(images[index][rows, cols], means[index][rows, cols])
    seen = np.zeros(rows.size, dtype=np.int64)
    agree = np.zeros(rows.size, dtype=np.int64)
    for k, cam in enumerate(cameras):
        if k == index:
            continue
        cols_k, rows_k, inside = pixels_seeing(cam, pts, valid)
        ui, vi = cols_k[inside], rows_k[inside]
        other = _ratios(images[k][vi, ui], means[k][vi, ui])
        same = masks[k][vi, ui] & (np.abs(other - own[inside]).max(axis=1) <= tolerance)
        seen[inside] += 1
        agree[inside] += same
    out = np.zeros(mask.shape, dtype=bool)
    hit = (seen >= 2) & (agree == seen)
    out[rows[hit], cols[hit]] = True
    return out


def hsv_changes(
    hsv_image: np.ndarray, hsv_background: np.ndarray, mask: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three quantities eq. 6 thresholds, at the pixels of ``mask``.

    Parameters
    ----------
    hsv_image, hsv_background : (H, W, 3) uint8 ndarray
        OpenCV 8-bit HSV.
    mask : (H, W) bool ndarray

    Returns
    -------
    ratio, saturation_change, hue_change : (N,) float64 ndarray
        ``V_I / V_B`` (NaN where ``V_B = 0``), ``S_I - S_B`` and ``min(|dH|, 180 - |dH|)``.
    """
    hi = hsv_image[mask].astype(np.float64)
    hb = hsv_background[mask].astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(hb[:, 2] > 0, hi[:, 2] / hb[:, 2], np.nan)
    dh = np.abs(hi[:, 0] - hb[:, 0])
    return ratio, hi[:, 1] - hb[:, 1], np.minimum(dh, HUE_PERIOD - dh)


def estimate_shadow_config(samples: ShadowSamples, base: ShadowConfig) -> ShadowConfig:
    """Thresholds of eq. 6 from cast-shadow samples (the rule in the module notes).

    Parameters
    ----------
    samples : ShadowSamples
        At least one sample with a finite ratio.
    base : ShadowConfig
        Only its type and validation are used: the result replaces all four thresholds.

    Returns
    -------
    ShadowConfig
        ``0 <= omega <= epsilon <= 0.98``, ``tau_h <= 90``.

    Raises
    ------
    InputError
        Without a finite sample.
    """
    ok = np.isfinite(samples.ratio)
    if not ok.any():
        raise InputError("expected at least one shadow sample with a finite V ratio")
    r = samples.ratio[ok]
    ds = samples.saturation_change[ok]
    dh = samples.hue_change[ok]
    med = float(np.median(r))
    sigma = (med - float(np.quantile(r, 0.25))) / 0.674
    epsilon = min(float(np.quantile(r, 0.99)) + 0.01, 0.98)
    omega = min(max(med - 4.0 * sigma, 0.0), epsilon)
    return replace(
        base,
        omega=omega,
        epsilon=epsilon,
        tau_s=float(np.quantile(ds, 0.99)) + 5.0,
        tau_h=min(float(np.quantile(dh, 0.99)) + 5.0, 90.0),
    )


def estimate_levelset(height_px: float, config: LevelSetConfig) -> tuple[int, int]:
    """The level set's ``radius`` and ``margin`` scaled to a person ``height_px`` tall.

    Parameters
    ----------
    height_px : float
        The person's height in the image, pixels; NaN or non-positive keeps the configured
        values.
    config : LevelSetConfig
        Values for a person :data:`REFERENCE_HEIGHT_PX` tall.

    Returns
    -------
    radius, margin : int
        ``round(value * height_px / 165)``, the radius at least 3 and the margin at least 4.
    """
    if not (np.isfinite(height_px) and height_px > 0):
        return int(config.radius), int(config.margin)
    s = float(height_px) / REFERENCE_HEIGHT_PX
    return max(int(round(config.radius * s)), 3), max(int(round(config.margin * s)), 4)


def _largest_blob_height(mask: np.ndarray) -> float:
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
    if n < 2:
        return float("nan")
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return float(stats[k, cv2.CC_STAT_HEIGHT])


def _pool(parts: list[ShadowSamples]) -> ShadowSamples:
    if not parts:
        empty = np.zeros(0)
        return ShadowSamples(empty, empty, empty, empty)
    return ShadowSamples(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))


_FIELDS = ("ratio", "saturation_change", "hue_change", "log_likelihood")


def calibrate_views(
    cameras: Sequence[Camera],
    frames: Iterable[Mapping[str, np.ndarray]],
    models: Mapping[str, BackgroundModel],
    means: Mapping[str, np.ndarray],
    config: SilhouetteConfig,
) -> dict[str, ViewCalibration]:
    """Estimate every camera's silhouette parameters from frames of the sequence.

    Parameters
    ----------
    cameras : sequence of Camera
        The rig, calibrated, floor at z = 0.
    frames : iterable of dict of camera name to (H, W, 3) uint8 ndarray
        The frames to learn from (e.g. every ``calibration.step``-th of the first
        ``calibration.frames``).
    models : dict of camera name to BackgroundModel
    means : dict of camera name to (H, W, 3) uint8 ndarray
        The models' mean images.
    config : SilhouetteConfig

    Returns
    -------
    dict of camera name to ViewCalibration
    """
    cal = config.calibration
    names = [c.name for c in cameras]
    floors = [floor_points(c) for c in cameras]
    hsv_b = {n: hsv_of(means[n]) for n in names}
    parts: dict[str, list[ShadowSamples]] = {n: [] for n in names}
    blobs: dict[str, list[np.ndarray]] = {n: [] for n in names}
    for frame in frames:
        images = [frame[n] for n in names]
        delta = config.background.log10_delta_improved
        # eq. 5's foreground is exactly ``log_likelihood < log_threshold``: one density each.
        densities = [log_likelihood(frame[n], models[n]) for n in names]
        masks = [d < log_threshold(delta) for d in densities]
        mean_list = [means[n] for n in names]
        for k, n in enumerate(names):
            hit = floor_consistent(k, cameras, images, mean_list, masks, floors[k], cal.tolerance)
            hsv_i = hsv_of(images[k])
            r, ds, dh = hsv_changes(hsv_i, hsv_b[n], hit)
            logp = densities[k][hit]
            dark = r < 1.0
            parts[n].append(ShadowSamples(r[dark], ds[dark], dh[dark], logp[dark]))
            blobs[n].append((images[k], hsv_i, masks[k]))
    pooled = {n: _pool(parts[n]) for n in names}
    rig = _pool(list(pooled.values()))
    out = {}
    for n in names:
        own = pooled[n]
        if own.n >= cal.min_samples:
            samples, source = own, "camera"
        elif rig.n >= cal.min_samples:
            samples, source = rig, "rig"
        else:
            samples, source = None, "fixed"
        shadow = config.shadow
        if samples is not None:
            shadow = estimate_shadow_config(samples, config.shadow)
        delta = _delta_for_samples(samples, config, names.index(n))
        heights = [
            _largest_blob_height(fg & ~shadow_mask_hsv(hsv_i, hsv_b[n], fg, shadow))
            for _, hsv_i, fg in blobs[n]
        ]
        height = float(np.nanmedian(heights)) if np.isfinite(heights).any() else float("nan")
        radius, margin = estimate_levelset(height, config.levelset)
        out[n] = ViewCalibration(shadow, radius, margin, delta, own.n, source, height)
    return out


def _delta_for_samples(
    samples: ShadowSamples | None, config: SilhouetteConfig, camera_index: int
) -> float:
    """The baseline delta removing 90% of the samples; without samples the configured one."""
    if samples is None or samples.n == 0:
        value = config.background.log10_delta_baseline
        if isinstance(value, tuple | list):
            return float(value[camera_index % len(value)])
        return float(value)
    return delta_removing(samples.log_likelihood)


def calibrate_sequence(
    seq: SequenceFolder, backgrounds: Mapping[str, ViewBackground], config: SilhouetteConfig
) -> dict[str, ViewBackground]:
    """``backgrounds`` with each camera's :class:`ViewCalibration` attached.

    Reads every ``config.calibration.step``-th of the first ``config.calibration.frames``
    frames of ``seq`` (:func:`calibrate_views`). The chains then use the estimates
    (:meth:`ViewCalibration.apply`) as ``config.calibration`` asks; when it fixes every
    parameter, ``backgrounds`` is returned as it is.

    Parameters
    ----------
    seq : humantrack.io.sequence.Sequence
    backgrounds : dict of camera name to ViewBackground
    config : SilhouetteConfig

    Returns
    -------
    dict of camera name to ViewBackground
    """
    cal = config.calibration
    if (cal.shadow, cal.levelset, cal.baseline_delta) == ("fixed", "fixed", "fixed"):
        return dict(backgrounds)
    stop = min(cal.frames, seq.n_frames)
    frames = (f.images for f in seq.frames(0, stop, step=cal.step))
    names = seq.camera_names
    found = calibrate_views(
        seq.cameras,
        frames,
        {n: backgrounds[n].model for n in names},
        {n: backgrounds[n].mean_rgb for n in names},
        config,
    )
    return {n: replace(backgrounds[n], calibration=found[n]) for n in names}
