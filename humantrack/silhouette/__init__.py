"""Silhouettes of a person against a static background (paper section 2.2), one view at a time.

The two chains of :mod:`~humantrack.silhouette.chain`, baseline and improved, and their stages:
the background model and foreground test of eq. 5 (:mod:`~humantrack.silhouette.background`),
the HSV shadow test of eq. 6 (:mod:`~humantrack.silhouette.shadow`), the localized level set
(:mod:`~humantrack.silhouette.levelset`) and the removal of small components
(:mod:`~humantrack.silhouette.cleanup`); every parameter in :mod:`~humantrack.silhouette.config`;
the baseline's delta tuned from true shadows in :mod:`~humantrack.silhouette.delta`.

The function ``cleanup`` is not re-exported here (the name would hide its module): import it from
:mod:`humantrack.silhouette.cleanup`.

The names load on first use (a module ``__getattr__``, PEP 562), so that importing one module of
the package, as :mod:`humantrack.config` imports ``silhouette.config`` when the command line
builds its help, does not import the others (OpenCV, the level-set kernels and, through
``delta``, the sequence reader and pandas).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from humantrack.lazy import lazy_exports

if TYPE_CHECKING:  # the names of __all__ for type checkers and editors; see __getattr__
    from humantrack.silhouette.background import (
        MAD_TO_SIGMA,
        BackgroundModel,
        background_mean_image,
        fit_background,
        foreground,
        log_likelihood,
        log_threshold,
        median_background,
    )
    from humantrack.silhouette.chain import (
        BaselineResult,
        ImprovedResult,
        ViewBackground,
        baseline_silhouette,
        improved_silhouette,
        level_set_feature,
        refine_by_region,
    )
    from humantrack.silhouette.cleanup import fill_small_holes, remove_small_components
    from humantrack.silhouette.config import (
        BackgroundConfig,
        CleanupConfig,
        LevelSetConfig,
        ShadowConfig,
        SilhouetteConfig,
    )
    from humantrack.silhouette.delta import calibrate_baseline_delta
    from humantrack.silhouette.levelset import PATIENCE, LevelSetResult, reach, refine
    from humantrack.silhouette.shadow import hsv_of, shadow_mask, shadow_mask_hsv

__all__ = [
    "MAD_TO_SIGMA",
    "PATIENCE",
    "BackgroundConfig",
    "BackgroundModel",
    "BaselineResult",
    "CleanupConfig",
    "ImprovedResult",
    "LevelSetConfig",
    "LevelSetResult",
    "ShadowConfig",
    "SilhouetteConfig",
    "ViewBackground",
    "background_mean_image",
    "baseline_silhouette",
    "calibrate_baseline_delta",
    "fill_small_holes",
    "fit_background",
    "foreground",
    "hsv_of",
    "improved_silhouette",
    "level_set_feature",
    "log_likelihood",
    "log_threshold",
    "median_background",
    "reach",
    "refine",
    "refine_by_region",
    "remove_small_components",
    "shadow_mask",
    "shadow_mask_hsv",
]

#: The module of every name of ``__all__``, imported on first use of one of its names.
_EXPORTS = {
    "background": (
        "MAD_TO_SIGMA",
        "BackgroundModel",
        "background_mean_image",
        "fit_background",
        "foreground",
        "log_likelihood",
        "log_threshold",
        "median_background",
    ),
    "chain": (
        "BaselineResult",
        "ImprovedResult",
        "ViewBackground",
        "baseline_silhouette",
        "improved_silhouette",
        "level_set_feature",
        "refine_by_region",
    ),
    "cleanup": ("fill_small_holes", "remove_small_components"),
    "config": (
        "BackgroundConfig",
        "CleanupConfig",
        "LevelSetConfig",
        "ShadowConfig",
        "SilhouetteConfig",
    ),
    "delta": ("calibrate_baseline_delta",),
    "levelset": ("PATIENCE", "LevelSetResult", "reach", "refine"),
    "shadow": ("hsv_of", "shadow_mask", "shadow_mask_hsv"),
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
