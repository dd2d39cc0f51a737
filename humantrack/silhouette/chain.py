"""The two silhouette chains of the paper (section 2.2), one view at a time.

* **Baseline** (the HumanEva baseline tracker): eq. 5 with a risk factor delta large enough to
  suppress shadows, then removal of small components.
* **Improved** (Liu et al., Fig. 1): eq. 5 with delta omitted (delta = 1), the HSV shadow test
  of eq. 6 removes cast-shadow pixels, the localized level set of Lankton and Tannenbaum refines
  the shadow-free mask, then small components are removed.

Each stage can also be run alone (:mod:`~humantrack.silhouette.background`,
:mod:`~humantrack.silhouette.shadow`, :mod:`~humantrack.silhouette.levelset`,
:mod:`~humantrack.silhouette.cleanup`); the chains return every intermediate result and pass a
callback on to the level set so that a recorder can watch it iterate.

References
----------
.. [1] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, ISCAS 2013, section 2.2 and Fig. 1.
.. [2] L. Sigal, A. O. Balan and M. J. Black, "HumanEva", IJCV 87, 2010.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from humantrack import checks
from humantrack.errors import InputError
from humantrack.silhouette._cleanup_kernels import _component_boxes
from humantrack.silhouette.background import (
    BackgroundModel,
    background_mean_image,
    fit_background,
    foreground,
    median_background,
)
from humantrack.silhouette.cleanup import cleanup
from humantrack.silhouette.config import FEATURES, SilhouetteConfig
from humantrack.silhouette.exposure import apply_gains, exposure_gains
from humantrack.silhouette.levelset import LevelSetResult, reach, refine
from humantrack.silhouette.shadow import hsv_of, shadow_mask_hsv

if TYPE_CHECKING:
    from humantrack.silhouette.calibrate import ViewCalibration

__all__ = [
    "ViewBackground",
    "BaselineResult",
    "ImprovedResult",
    "level_set_feature",
    "exposure_normalised",
    "baseline_silhouette",
    "improved_silhouette",
    "ShadowCandidates",
    "shadow_candidates",
    "refine_shadow_free",
    "refine_by_region",
]


@dataclass(frozen=True)
class ViewBackground:
    """What the chains know of one camera's empty scene.

    Attributes
    ----------
    model : BackgroundModel
        Per-pixel Gaussian mixture (eq. 5).
    mean_rgb : (H, W, 3) uint8 ndarray
        The model's mean image: B of the shadow test (eq. 6).
    mean_hsv : (H, W, 3) uint8 ndarray
        ``mean_rgb`` in OpenCV 8-bit HSV.
    unknown : (H, W) bool ndarray, optional
        Pixels where the empty scene was never seen (a plate-free background,
        :mod:`~humantrack.silhouette.plate_free`): the model there is not an estimate of the
        background, and the silhouettes there are flagged, not trusted.
    calibration : ViewCalibration, optional
        This camera's parameters estimated from the sequence
        (:func:`humantrack.silhouette.calibrate.calibrate_sequence`); without it the chains use
        the configured values.
    """

    model: BackgroundModel
    mean_rgb: np.ndarray
    mean_hsv: np.ndarray
    unknown: np.ndarray | None = None
    calibration: ViewCalibration | None = None

    def settings(self, config: SilhouetteConfig) -> SilhouetteConfig:
        """``config`` with this camera's estimates in place (as ``config.calibration`` asks)."""
        return config if self.calibration is None else self.calibration.apply(config)

    @classmethod
    def from_model(
        cls, model: BackgroundModel, unknown: np.ndarray | None = None
    ) -> ViewBackground:
        mean = background_mean_image(model)
        return cls(model, mean, hsv_of(mean), unknown)

    @classmethod
    def from_plates(cls, plates: Iterable[np.ndarray], config: SilhouetteConfig) -> ViewBackground:
        """Fit from frames of the empty scene (the toolbox's background captures)."""
        return cls.from_model(fit_background(plates, config.background))

    @classmethod
    def from_sequence(
        cls, frames: Iterable[np.ndarray], config: SilhouetteConfig, step: int = 1
    ) -> ViewBackground:
        """Estimate from the sequence itself (temporal median) when there are no plates."""
        return cls.from_model(median_background(frames, config.background, step=step))


@dataclass(frozen=True)
class BaselineResult:
    """Baseline chain of one view-frame: eq. 5 at the baseline delta, then cleanup."""

    foreground: np.ndarray
    silhouette: np.ndarray


@dataclass(frozen=True)
class ImprovedResult:
    """Improved chain of one view-frame, every stage.

    Attributes
    ----------
    foreground : (H, W) bool
        Eq. 5 without delta: person and cast shadow.
    shadow : (H, W) bool
        Pixels of ``foreground`` the HSV test of eq. 6 calls shadow.
    shadow_free : (H, W) bool
        ``foreground`` without ``shadow``, small components removed: the level set's start.
    levelset : LevelSetResult
        The refined contour (its mask, phi and polylines).
    silhouette : (H, W) bool
        The final silhouette: the level set's mask, small components removed.
    """

    foreground: np.ndarray
    shadow: np.ndarray
    shadow_free: np.ndarray
    levelset: LevelSetResult
    silhouette: np.ndarray


def level_set_feature(image: np.ndarray, background: ViewBackground, kind: str) -> np.ndarray:
    """The (H, W) float32 image the level set separates (see ``LevelSetConfig.feature``).

    ``"grey"``: luminance of the frame (OpenCV's RGB to grey weights). ``"difference"``: RGB
    Euclidean distance to the background mean. ``"chroma"``: 255 times the distance between
    the frame's and the background's normalised (r, g) chromaticity, plus the positive part of
    the brightness change; a cast shadow keeps the chromaticity and darkens, so it scores low.
    """
    checks.one_of(kind, "kind", FEATURES)
    if kind == "grey":
        return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)
    img = image.astype(np.float32)
    bg = background.mean_rgb.astype(np.float32)
    if kind == "difference":
        return np.sqrt(np.sum((img - bg) ** 2, axis=2))
    si = img.sum(axis=2) + 1.0  # "chroma"
    sb = bg.sum(axis=2) + 1.0
    dr = img[:, :, 0] / si - bg[:, :, 0] / sb
    dg = img[:, :, 1] / si - bg[:, :, 1] / sb
    bright = np.maximum(si - sb, 0.0) / 3.0
    return 255.0 * np.sqrt(dr * dr + dg * dg) * 3.0 + bright


def exposure_normalised(
    image: np.ndarray, background: ViewBackground, config: SilhouetteConfig
) -> np.ndarray:
    """``image`` divided by its per-channel gain against the background mean, when
    ``config.background.normalise_exposure`` (else ``image``); unknown pixels are not used to
    measure the gain (:func:`~humantrack.silhouette.exposure.exposure_gains`)."""
    if not config.background.normalise_exposure:
        return image
    sigma = np.sqrt(background.model.variances.mean(axis=0))
    valid = None if background.unknown is None else ~background.unknown
    return apply_gains(image, exposure_gains(image, background.mean_rgb, sigma, valid))


def _delta_for(config: SilhouetteConfig, camera_index: int) -> float:
    value = config.background.log10_delta_baseline
    if isinstance(value, tuple | list):
        if not value:
            raise InputError("expected at least one value", field="background.log10_delta_baseline")
        return float(value[camera_index % len(value)])
    return float(value)


def baseline_silhouette(
    image: np.ndarray,
    background: ViewBackground,
    config: SilhouetteConfig,
    camera_index: int = 0,
    log10_delta: float | None = None,
) -> BaselineResult:
    """The HumanEva baseline silhouette of one view-frame.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        RGB frame; first brought to the background's exposure by :func:`exposure_normalised`.
    background : ViewBackground
    config : SilhouetteConfig
    camera_index : int
        Which entry of ``config.background.log10_delta_baseline`` applies (a per-camera list
        repeats when shorter than the rig).
    log10_delta : float, optional
        Overrides the configured delta (e.g. one tuned from true shadows). Without it, the
        delta estimated from the sequence (``background.calibration``, when
        ``config.calibration.baseline_delta`` is ``"sequence"``), else the configured one.

    Returns
    -------
    BaselineResult
    """
    if log10_delta is not None:
        delta = float(log10_delta)
    elif background.calibration is not None and config.calibration.baseline_delta == "sequence":
        delta = background.calibration.log10_delta_baseline
    else:
        delta = _delta_for(config, camera_index)
    image = exposure_normalised(image, background, config)
    fg = foreground(image, background.model, delta)
    return BaselineResult(fg, cleanup(fg, config.cleanup))


def improved_silhouette(
    image: np.ndarray,
    background: ViewBackground,
    config: SilhouetteConfig,
    callback: Callable[[int, np.ndarray], None] | None = None,
) -> ImprovedResult:
    """The improved silhouette of one view-frame (paper Fig. 1), with every stage.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        RGB frame; first brought to the background's exposure by :func:`exposure_normalised`.
    background : ViewBackground
    config : SilhouetteConfig
    callback : callable, optional
        Passed to the level set: ``callback(iteration, mask)`` after every iteration.

    Returns
    -------
    ImprovedResult
        With ``background.calibration`` set, eq. 6 and the level set use that camera's
        estimated parameters (:meth:`ViewBackground.settings`).
    """
    return refine_shadow_free(shadow_candidates(image, background, config), callback)


@dataclass(frozen=True)
class ShadowCandidates:
    """The improved chain of one view-frame up to eq. 6 (:func:`shadow_candidates`).

    Attributes
    ----------
    image : (H, W, 3) uint8 ndarray
        The frame at the background's exposure.
    background : ViewBackground
    config : SilhouetteConfig
        With the camera's estimated parameters in place.
    foreground : (H, W) bool ndarray
        Eq. 5 without delta.
    shadow : (H, W) bool ndarray
        Eq. 6's shadow among ``foreground``; a multi-view test may take pixels back from it
        before :func:`refine_shadow_free` (:mod:`humantrack.silhouette.floor_shadow`).
    hsv : (H, W, 3) uint8 ndarray
        ``image`` in OpenCV 8-bit HSV, as eq. 6 read it.
    """

    image: np.ndarray
    background: ViewBackground
    config: SilhouetteConfig
    foreground: np.ndarray
    shadow: np.ndarray
    hsv: np.ndarray


def shadow_candidates(
    image: np.ndarray, background: ViewBackground, config: SilhouetteConfig
) -> ShadowCandidates:
    """The first half of :func:`improved_silhouette`: exposure, eq. 5 and eq. 6 of one view."""
    config = background.settings(config)
    image = exposure_normalised(image, background, config)
    fg = foreground(image, background.model, config.background.log10_delta_improved)
    hsv = hsv_of(image)
    shadow = shadow_mask_hsv(hsv, background.mean_hsv, fg, config.shadow)
    return ShadowCandidates(image, background, config, fg, shadow, hsv)


def refine_shadow_free(
    step: ShadowCandidates, callback: Callable[[int, np.ndarray], None] | None = None
) -> ImprovedResult:
    """The second half of :func:`improved_silhouette`: ``foreground & ~shadow`` without small
    components, the level set, and small components removed again."""
    config = step.config
    start = cleanup(step.foreground & ~step.shadow, config.cleanup)
    feature = level_set_feature(step.image, step.background, config.levelset.feature)
    ls = refine_by_region(feature, start, config, callback=callback)
    return ImprovedResult(step.foreground, step.shadow, start, ls, cleanup(ls.mask, config.cleanup))


def _groups(mask: np.ndarray, pad: int) -> list[tuple[np.ndarray, int, tuple[int, int, int, int]]]:
    """Connected components of ``mask`` grouped where their padded boxes overlap.

    Returns, per group and largest first, the group's pixels inside its members' bounding box,
    their count and that box ``(r0, r1, c0, c1)``. The components and their order are those of
    ``cv2.connectedComponents`` (8-connected); their boxes come from one pass over the labels
    (``_component_boxes``).
    """
    n, labels = cv2.connectedComponents(mask.view(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    stats = _component_boxes(labels, n)
    boxes = []
    for k in range(1, n):
        x0, y0, x1, y1, area = (int(v) for v in stats[k])
        boxes.append([x0 - pad, y0 - pad, x1 + pad, y1 + pad, area, [k]])
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]:
                    a[0:4] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
                    a[4] += b[4]
                    a[5] += b[5]
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    boxes.sort(key=lambda b: -b[4])
    out = []
    for b in boxes:
        # The padded box less the padding is the members' bounding box.
        r0, r1, c0, c1 = b[1] + pad, b[3] - pad, b[0] + pad, b[2] - pad
        out.append((np.isin(labels[r0:r1, c0:c1], b[5]), int(b[4]), (r0, r1, c0, c1)))
    return out


def refine_by_region(
    feature: np.ndarray,
    start: np.ndarray,
    config: SilhouetteConfig,
    callback: Callable[[int, np.ndarray], None] | None = None,
) -> LevelSetResult:
    """Run the level set separately on each group of nearby components of ``start``.

    :func:`~humantrack.silhouette.levelset.refine` works in the bounding box of its start, so
    one stray speck far from the person would stretch that box over the whole frame. Here the
    components whose boxes (grown by the level set's margin and window) overlap are refined
    together and the others apart; the masks and contours are then joined. ``callback`` follows
    the largest group (the person). Each group is refined on the crop of the image that
    ``refine`` would read anyway (its box grown by margin and radius, clipped to the image), so
    the result is the same as refining it on the whole frame, bit for bit (tested).

    Returns
    -------
    LevelSetResult
        Joined mask, contours and phi (the minimum over groups), and the largest group's
        iteration count.
    """
    lc = config.levelset
    feature = np.asarray(feature)
    if feature.shape[:2] != start.shape:
        return refine(feature, start, lc)  # refine names the mismatch
    groups = _groups(start, lc.margin + lc.radius)
    if not groups:
        return refine(feature, start, lc)
    h, w = start.shape
    grow = lc.margin + lc.radius
    mask = np.zeros_like(start)
    phi = np.full((h, w), reach(lc.band), dtype=np.float32)
    contours: list[np.ndarray] = []
    iterations = 0
    for g, (members, _, (r0, r1, c0, c1)) in enumerate(groups):
        # refine on the crop it would use anyway: the members' box grown by margin + radius.
        y0, y1, x0, x1 = max(r0 - grow, 0), min(r1 + grow, h), max(c0 - grow, 0), min(c1 + grow, w)
        initial = np.zeros((y1 - y0, x1 - x0), dtype=bool)
        initial[r0 - y0 : r1 - y0, c0 - x0 : c1 - x0] = members
        listen = None
        if g == 0 and callback is not None:
            listen = _in_frame(callback, (h, w), (y0, y1, x0, x1))
        res = refine(feature[y0:y1, x0:x1], initial, lc, callback=listen)
        mask[y0:y1, x0:x1] |= res.mask
        np.minimum(phi[y0:y1, x0:x1], res.phi, out=phi[y0:y1, x0:x1])
        for line in res.contours:
            line += (x0, y0)
        contours += res.contours
        if g == 0:
            iterations = res.iterations
    return LevelSetResult(mask, phi, iterations, contours)


def _in_frame(
    callback: Callable[[int, np.ndarray], None],
    shape: tuple[int, int],
    box: tuple[int, int, int, int],
) -> Callable[[int, np.ndarray], None]:
    """A level-set callback on a crop that passes ``callback`` the whole-frame mask."""
    y0, y1, x0, x1 = box

    def listen(iteration: int, crop: np.ndarray) -> None:
        full = np.zeros(shape, dtype=bool)
        full[y0:y1, x0:x1] = crop
        callback(iteration, full)

    return listen
