"""Every parameter of the silhouette chain (paper section 2.2), with documented defaults.

The chain is: background model (HumanEva toolbox), foreground test of eq. 5 with risk factor
delta, HSV shadow test of eq. 6, localized region-based level set (Lankton and Tannenbaum 2008),
removal of small connected components. The *baseline* silhouette uses eq. 5 with a large delta
and then the component filter; the *improved* one omits delta (delta = 1), removes shadows with
eq. 6, refines with the level set and then filters components.

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva", IJCV 87, 2010 (toolbox
   ``BackgroundSubtraction.m``).
.. [2] R. Cucchiara, C. Grana, M. Piccardi and A. Prati, "Detecting moving objects, ghosts and
   shadows in video streams", IEEE TPAMI 25(10), 2003.
.. [3] S. Lankton and A. Tannenbaum, "Localizing region-based active contours", IEEE TIP
   17(11), 2008.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from humantrack import settings
from humantrack.settings import setting

__all__ = [
    "ENERGIES",
    "WITHOUT_PLATES",
    "FEATURES",
    "BackgroundConfig",
    "ShadowConfig",
    "FloorShadowConfig",
    "LevelSetConfig",
    "CleanupConfig",
    "CALIBRATION_SOURCES",
    "CalibrationConfig",
    "SilhouetteConfig",
]

#: Backgrounds of a camera without plates (:attr:`BackgroundConfig.without_plates`).
WITHOUT_PLATES = ("masked median", "temporal median")
#: The level set's energies (:attr:`LevelSetConfig.energy`).
ENERGIES = ("mean_separation", "chan_vese")
#: The images the level set can separate (:attr:`LevelSetConfig.feature`).
FEATURES = ("grey", "difference", "chroma")
#: Where a calibrated parameter comes from (:class:`CalibrationConfig`).
CALIBRATION_SOURCES = ("sequence", "fixed")


@dataclass(frozen=True)
class BackgroundConfig:
    """Background model and the foreground test of eq. 5.

    Attributes
    ----------
    components : int
        Gaussians per pixel: the plates are split into this many consecutive groups, one
        equal-weight diagonal RGB Gaussian each (the toolbox uses one per background capture).
    min_variance : float
        Variances below this (8-bit levels squared) are raised to it. The toolbox raises zero
        variances to 1e-3; with 8-bit, compressed video a variance under about 1 (quantisation
        alone gives 1/12) only says that the plates happened to agree, and such a floor would
        turn a one-level change into foreground, so the default is 1.
    log10_delta_baseline : float or tuple of float
        log10 of the risk factor delta of the baseline, one value for every camera or one per
        camera. Foreground where ``p_bg < 1 / (256^3 delta)``. The toolbox defaults for
        HumanEva-II's C1-C4 are 80, 60, 30, 80.
    log10_delta_improved : float
        log10 of delta for the improved chain: 0 (delta = 1, "omitted" as in the paper).
    median_frames : int
        Frames used for a temporal-median background when a sequence has no plates.
    without_plates : str
        The background of a camera without plates (see :mod:`humantrack.silhouette.plate_free`):
        ``"masked median"`` (the median of the frames with the person left out, which stays
        clean while the person stands still; pixels never uncovered are reported unknown) or
        ``"temporal median"`` (the plain median of ``median_frames`` frames, for comparison).
    plate_free_frames : int
        Frames, spread evenly over the whole sequence, that the masked median is taken over.
    plate_free_rounds : int
        Rounds of leaving out the foreground and taking the median again (0: only the
        relabelling of the pixels the person covered most of the time).
    plate_free_margin : int
        Pixels the left-out foreground is grown by (its blurred edge and its shadow's).
    normalise_exposure : bool
        Divide every frame by its per-channel gain against the background (median ratio on the
        pixels the background explains, :mod:`humantrack.silhouette.exposure`) before the
        foreground test of eq. 5.
    other_trials : tuple of str
        Sequence folders of other trials of the same session (same cameras, same room),
        relative to the tracked sequence's folder or absolute. Without plates, each camera's
        background then combines every trial's masked median, taking per pixel what most
        trials show (:mod:`humantrack.silhouette.other_trials`): where the person stood still
        in one trial, another shows the room. Empty: the tracked trial alone.
    """

    components: int = setting(1, low=1)
    min_variance: float = setting(1.0, above=0.0)
    log10_delta_baseline: float | tuple[float, ...] = setting((80.0, 60.0, 30.0, 80.0))
    log10_delta_improved: float = setting(0.0)
    median_frames: int = setting(50, low=1)
    without_plates: str = setting("masked median", choices=WITHOUT_PLATES)
    plate_free_frames: int = setting(100, low=1)
    plate_free_rounds: int = setting(1, low=0)
    plate_free_margin: int = setting(2, low=0)
    normalise_exposure: bool = setting(True)
    other_trials: tuple[str, ...] = setting(())


@dataclass(frozen=True)
class ShadowConfig:
    """HSV shadow test of eq. 6 on OpenCV 8-bit HSV (H in 0-179, S and V in 0-255).

    A foreground pixel is shadow when ``omega <= V_I / V_B <= epsilon`` and
    ``S_I - S_B <= tau_s`` and the circular hue difference ``|H_I - H_B| <= tau_h``.

    These values are used as they are only with ``calibration.shadow = "fixed"`` (the paper's
    reproduction), and as the fallback of a camera whose sequence gives too few shadow samples;
    by default every camera's thresholds are estimated from its sequence
    (:mod:`humantrack.silhouette.calibrate`).

    Fixed defaults: a published implementation (Sanin et al.'s shadow-removal suite) uses a V
    ratio in (0.3, 1), ``|dH| < 48`` and ``dS < 40``. On the studio those let dark hair, shaded
    skin and shoes in front of warm-coloured surfaces pass as shadow (discrimination rate
    0.87); a sweep over ``tau_s`` in {10, 20, 40}, ``tau_h`` in {15, 48} and ``omega`` in
    {0.3, 0.5} on the first 12 walk frames (of the 501 docs/results.md's table scores) chose
    ``omega = 0.5`` and ``tau_s = 20``, keeping ``tau_h = 48`` (detection 0.994,
    discrimination 0.955 there).

    Attributes
    ----------
    omega : float
        Lowest brightness ratio of a shadow (how dark shadows may be).
    epsilon : float
        Highest brightness ratio: just below 1 so that noise on the background is not shadow.
    tau_s : float
        Largest saturation increase, 8-bit levels.
    tau_h : float
        Largest hue difference, OpenCV hue units (0-179, 2 degrees each), taken around the
        circle (a difference d counts as min(d, 180 - d)).
    """

    omega: float = setting(0.5, low=0.0, high=1.0, at_most="epsilon")
    epsilon: float = setting(0.95, low=0.0, high=1.0)
    tau_s: float = setting(20.0)
    tau_h: float = setting(48.0, low=0.0, high=90.0)


@dataclass(frozen=True)
class FloorShadowConfig:
    """The floor test of eq. 6's shadows (:mod:`humantrack.silhouette.floor_shadow`).

    Attributes
    ----------
    enabled : bool
        Apply the test in the improved chain when the views are calibrated (never in the
        paper's methods 1-3).
    tolerance : float
        How far from a floor point's projection another view's foreground may be and still
        support it, as a share of that view's image height (0.01: 5 px at 490 rows). It absorbs
        the calibration's error and the shadow's ragged edge in eq. 5.
    reach_mm : float
        How far beyond the convex hull of the cameras' floor positions the test applies, mm.
    edge_px : int
        Refuted pixels within this many pixels of eq. 5's background stay shadow: at the
        outline, pixels that mix the person and the floor are darker floor in one view only.
    """

    enabled: bool = True
    tolerance: float = setting(0.01, low=0.0, high=0.2)
    reach_mm: float = setting(0.0, low=0.0, high=20000.0)
    edge_px: int = setting(1, low=0, high=50)


@dataclass(frozen=True)
class LevelSetConfig:
    """Localized region-based level set (Lankton and Tannenbaum 2008).

    Attributes
    ----------
    iterations : int
        Iterations from the shadow-free mask. The contour moves at most 0.45 px per
        iteration, so a start a few pixels off needs tens (30 measured best on the studio).
    radius : int
        Half side of the square local window, pixels (the reference code's ``rad``), for a
        person about 165 px tall (the studio's). With ``calibration.levelset = "sequence"``
        it and ``margin`` are scaled per camera to the person's height in the sequence.
    alpha : float
        Weight of the curvature (smoothness) term.
    energy : str
        ``"mean_separation"`` (Yezzi, the reference code's default) or ``"chan_vese"``
        (localized Chan-Vese, which scored higher on the studio: F 0.917 against 0.908 on the
        first 12 walk frames; see docs/results.md).
    band : float
        Half width of the narrow band, pixels; at least 1, since the front's pixels lie up to
        1 px from the contour.
    margin : int
        Pixels around the mask's bounding box that the level set may reach.
    feature : str
        The image the contour separates (see :func:`humantrack.silhouette.chain.level_set_feature`):
        ``"grey"`` (the frame's luminance, as the reference code segments a grey image),
        ``"difference"`` (Euclidean RGB distance to the background mean) or ``"chroma"``
        (distance to the background in normalised rg chromaticity plus any brightening, which
        is low on shadows).
    """

    iterations: int = setting(30, low=0)
    radius: int = setting(9, low=1)
    alpha: float = setting(0.2, low=0.0)
    energy: str = setting("chan_vese", choices=ENERGIES)
    band: float = setting(
        1.2,
        low=1.0,
        why="front pixels lie up to 1 px from the contour and must all be in the band",
    )
    margin: int = setting(12, low=0)
    feature: str = setting("grey", choices=FEATURES)


@dataclass(frozen=True)
class CleanupConfig:
    """Removal of small connected components (4-connected, as the toolbox).

    Attributes
    ----------
    min_area : int
        Components with fewer pixels are dropped (the toolbox drops those under 10).
    fill_holes_under : int
        Holes (background components enclosed by foreground) smaller than this are filled
        (0 keeps every hole).
    """

    min_area: int = setting(10, low=0)
    fill_holes_under: int = setting(0, low=0)


@dataclass(frozen=True)
class CalibrationConfig:
    """Which parameters are estimated per camera from the sequence, and how.

    See :mod:`humantrack.silhouette.calibrate`: cast-shadow samples are the foreground pixels
    whose floor point (the pixel's ray met with the floor plane z = 0) is foreground in every
    other camera that sees it, with the same per-channel darkening there. No ground truth is
    used.

    Attributes
    ----------
    shadow : str
        ``"sequence"`` (default): the thresholds of eq. 6 are estimated per camera;
        ``"fixed"``: the values of ``[shadow]`` (the paper's reproduction).
    levelset : str
        ``"sequence"``: the level set's ``radius`` and ``margin`` scale with the person's height
        in each camera; ``"fixed"``: the values of ``[levelset]``.
    baseline_delta : str
        ``"sequence"``: where no true delta is given, the baseline uses a delta estimated from
        the shadow samples; ``"fixed"``: ``background.log10_delta_baseline``.
    frames : int
        Frames read from the start of the sequence.
    step : int
        Every ``step``-th of those frames is used.
    tolerance : float
        Largest difference of the per-channel ratio frame / background between two views of
        one floor point for it to count as the same shadow.
    min_samples : int
        Fewer shadow samples in a camera: the rig's pooled samples are used, and with fewer
        there too, the fixed values.
    """

    shadow: str = setting("sequence", choices=CALIBRATION_SOURCES)
    levelset: str = setting("sequence", choices=CALIBRATION_SOURCES)
    baseline_delta: str = setting("sequence", choices=CALIBRATION_SOURCES)
    frames: int = setting(30, low=1)
    step: int = setting(3, low=1)
    tolerance: float = setting(0.1, above=0.0)
    min_samples: int = setting(500, low=1)


@dataclass(frozen=True)
class SilhouetteConfig:
    """All silhouette settings."""

    background: BackgroundConfig = field(default_factory=BackgroundConfig)
    shadow: ShadowConfig = field(default_factory=ShadowConfig)
    floor: FloorShadowConfig = field(default_factory=FloorShadowConfig)
    levelset: LevelSetConfig = field(default_factory=LevelSetConfig)
    cleanup: CleanupConfig = field(default_factory=CleanupConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)

    def fixed(self) -> SilhouetteConfig:
        """The same settings with every calibrated parameter fixed (the paper's values) and
        without the floor test of shadows, which the paper does not have."""
        fixed = CalibrationConfig(shadow="fixed", levelset="fixed", baseline_delta="fixed")
        return replace(self, calibration=fixed, floor=replace(self.floor, enabled=False))

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict (for TOML)."""
        return settings.to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], path: Path | None = None) -> SilhouetteConfig:
        """Build from a (partial) nested dict (:func:`humantrack.settings.build`): an unknown
        key, a value of the wrong type or out of range is an error naming the dotted key."""
        return settings.build(cls, data, path=path)

    @classmethod
    def read(cls, path: str | Path) -> SilhouetteConfig:
        """Read the ``[background]``, ``[shadow]``, ``[floor]``, ``[levelset]``, ``[cleanup]`` and
        ``[calibration]`` tables."""
        return settings.read(cls, path)
