"""Post-processing of silhouettes: drop small components, fill small holes (paper section 2.2).

The HumanEva baseline drops 4-connected foreground components of fewer than 10 pixels after the
test of eq. 5 ([1]_); the paper's improved chain ends with the same filter (Fig. 1). Filling
small holes is an optional extra (``CleanupConfig.fill_holes_under``, off by default).

Conventions
-----------
- A component with ``min_area`` pixels or more is kept; smaller ones are dropped.
- A hole is a 4-connected component of background pixels that touches no image border; holes
  of ``max_area`` pixels or fewer are filled. 4-connected background pairs with 8-connected
  foreground, so a diagonal gap in a foreground ring does not let the hole leak out.
- :func:`cleanup` removes components first, then fills holes (a speck inside a hole is
  removed before the hole is measured).

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva", IJCV 87, 2010 (toolbox
   ``BackgroundSubtraction.m``).
.. [2] Z. Liu et al., "A new multi-view articulated human motion tracking algorithm with
   improved silhouette extraction and view adaptive fusion", section 2.2 and Fig. 1.
"""

from __future__ import annotations

import cv2
import numpy as np

from humantrack import checks
from humantrack.settings import check as check_settings
from humantrack.silhouette._cleanup_kernels import _keep_large_components
from humantrack.silhouette.config import CleanupConfig

__all__ = ["remove_small_components", "fill_small_holes", "cleanup"]


def remove_small_components(mask: np.ndarray, min_area: int, connectivity: int = 4) -> np.ndarray:
    """Drop foreground components with fewer than ``min_area`` pixels.

    Parameters
    ----------
    mask : (H, W) ndarray of bool
        Foreground.
    min_area : int
        Smallest component kept, pixels (the toolbox keeps 10 and more). 0 or 1 keeps all.
    connectivity : {4, 8}
        Pixel connectivity of components (the toolbox uses 4).

    Returns
    -------
    (H, W) ndarray of bool
        A new mask.

    Notes
    -----
    A breadth-first flood fill per component (the Numba kernel ``_keep_large_components``),
    one pass over the image plus one visit per foreground pixel; it gives the components of
    ``cv2.connectedComponentsWithStats`` (tested) at a quarter of its time on the studio's
    masks, which have about a thousand specks each.

    References
    ----------
    HumanEva toolbox ``BackgroundSubtraction.m``.
    """
    m = checks.bool_mask(mask, "mask").astype(np.uint8)
    min_area = checks.integer(min_area, "min_area")
    checks.one_of(connectivity, "connectivity", (4, 8))
    if min_area <= 1:
        return m.astype(bool)
    out = np.zeros(m.shape, dtype=bool)
    _keep_large_components(m, min_area, connectivity == 8, np.empty(m.size, np.int32), out)
    return out


def fill_small_holes(mask: np.ndarray, max_area: int) -> np.ndarray:
    """Fill holes of ``max_area`` pixels or fewer.

    A hole is a 4-connected background component that touches no image border.

    Parameters
    ----------
    mask : (H, W) ndarray of bool
        Foreground.
    max_area : int
        Largest hole filled, pixels; 0 (or less) fills nothing.

    Returns
    -------
    (H, W) ndarray of bool
        A new mask.
    """
    m = checks.bool_mask(mask, "mask").astype(np.uint8)
    max_area = checks.integer(max_area, "max_area")
    if max_area <= 0 or m.all():
        return m.astype(bool)
    background = (1 - m).astype(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(background, connectivity=4)
    height, width = m.shape
    left = stats[:, cv2.CC_STAT_LEFT]
    top = stats[:, cv2.CC_STAT_TOP]
    right = left + stats[:, cv2.CC_STAT_WIDTH]
    bottom = top + stats[:, cv2.CC_STAT_HEIGHT]
    inner = (left > 0) & (top > 0) & (right < width) & (bottom < height)
    fill = inner & (stats[:, cv2.CC_STAT_AREA] <= max_area)
    fill[0] = False  # label 0 is the foreground here
    return m.astype(bool) | fill[labels]


def cleanup(mask: np.ndarray, config: CleanupConfig) -> np.ndarray:
    """Remove small components, then fill small holes, as ``config`` says.

    Parameters
    ----------
    mask : (H, W) ndarray of bool
        Foreground.
    config : CleanupConfig
        Components under ``min_area`` pixels are dropped (4-connected); holes under
        ``fill_holes_under`` pixels are filled (0 keeps every hole).

    Returns
    -------
    (H, W) ndarray of bool
        A new mask.
    """
    check_settings(config, prefix="cleanup")
    out = remove_small_components(mask, config.min_area, connectivity=4)
    return fill_small_holes(out, int(config.fill_holes_under) - 1)
