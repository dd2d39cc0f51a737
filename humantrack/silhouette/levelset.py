"""Localized region-based level set: the silhouette refinement of Liu et al., section 2.2.

The paper refines the shadow-free foreground mask (eq. 5 with delta = 1, then the HSV shadow
test of eq. 6) with the localized active contour of Lankton and Tannenbaum [1]_, started from
that mask. This module implements the reference code ``localized_seg.m`` [2]_ with the changes
listed below.

Model
-----
The contour is the zero level set of phi, negative inside; a pixel is inside when
``phi <= 0``. For every band pixel x (``|phi(x)| <= band``) the window B(x) is the square of side
``2 radius + 1`` centred on x (truncated at the image border), and

* ``A_in = |B(x) and {phi <= 0}|``, ``A_out = |B(x) and {phi > 0}|`` (plus MATLAB's eps),
* ``u = sum_{B(x), phi <= 0} I / A_in``, ``v = sum_{B(x), phi > 0} I / A_out``,
* localized mean separation (Yezzi et al., the reference's default):
  ``F = -(u - v) ((I - u) / A_in + (I - v) / A_out)``,
* localized Chan-Vese: ``F = -(u - v) (2 I - u - v)``,
* ``dphi = F / max_band |F| + alpha kappa`` with ``kappa = div(grad phi / |grad phi|)``,
* ``phi <- phi + dt dphi`` on the band, ``dt = 0.45 / (max_band |dphi| + eps)``.

Sign convention (checked against the reference and by the tests): with phi negative inside, a
negative F lowers phi and pulls the pixel inside. Near a bright object on a dark background a
pixel outside the contour but on the object has ``I ~ u > v``, so F < 0 and the contour grows
onto it; a background pixel inside the contour has ``I ~ v < u``, so F > 0 and it is pushed
out. kappa is positive where the inside is convex, so ``+alpha kappa`` shrinks bumps (curve
shortening).

Differences from ``localized_seg.m``
------------------------------------
* Re-initialisation. The reference runs one Sussman step per iteration. Here phi is
  re-initialised every iteration to the signed distance of its zero crossing, keeping the
  sub-pixel position of the crossing (kernels ``_interface`` and ``_spread``): a front pixel
  (a 4-neighbour on the other side) takes phi linear with the one-sided slope g towards the
  crossing, so its distance is ``|phi| / |g|`` and its closest point on the crossing is
  ``x - phi g / |g|^2``; every other pixel within ``reach - 1`` rows and columns of a front
  pixel on its side takes its distance to the nearest such closest point's tangent line
  (within one pixel along the line); phi is truncated at ``+-reach``, ``reach = ceil(band +
  1.5)`` (3 px for the default band), which covers the band and its curvature stencils (the
  masks do not change when the truncation is doubled: tested). The result is exact
  for a straight contour and within 0.04 px (0.17 px) of a circle of radius 20 (4) px near the
  contour. Re-initialising from the binary mask alone (``phi = +-(d - 1/2)``, an exact
  distance transform of the mask) would freeze the contour: the CFL step moves phi by at most
  0.45 per iteration, less than the 0.5 a boundary pixel needs to change side, and the next
  re-initialisation undoes it (checked: not one pixel changes).
* The reference's curvature uses ``phi_xy`` with the wrong sign (its ``0.25 (ul + dr - dl -
  ur)``), which makes kappa vanish on a circle at 45 degrees, and multiplies by
  ``|grad phi|``; here kappa is the exact central-difference curvature of phi.
* ``dt`` uses ``max|dphi|``, with the absolute value, as the reference [2]_ does; some copies of
  ``localized_seg.m`` drop the abs.
* Only the region of interest (the initial mask's bounding box grown by ``margin``) may change,
  and the level set stops after :data:`PATIENCE` iterations without any pixel changing side.

Two implementations give the same masks, phi and iteration counts, bit for bit (tested), chosen
by ``refine(..., method=)``:

* ``"lists"`` (the default; :mod:`~humantrack.silhouette._levelset_sparse`) keeps the front,
  the near pixels and the band as pixel lists and works on them alone: the step on the band, the
  front test on the pixels that can be on the new front (the old front and the pixels that
  changed side, with their 4-neighbours), the spreading from the new front. For an integer
  feature (the grey levels of an 8-bit frame) the window sums of ``H(-phi)`` and ``I H(-phi)``
  are kept up to date for the 10-30 pixels that change side per iteration, exact in any order;
  otherwise the integral images are rebuilt every iteration.
* ``"spans"`` (the earlier kernels, the reference) builds integral images of ``I H(-phi)``,
  ``H(-phi)`` and ``I`` (the first two rebuilt every iteration by a kernel in
  ``cv2.integral``'s summation order) and visits, per row, every column between the first and
  last pixel within a few pixels of the front (see :mod:`~humantrack.silhouette._levelset_kernels`
  for why that gives the same result as visiting the whole region of interest, bit for bit).

Either runs all iterations in one call of its Numba kernel (one per iteration when a callback
listens).

Why the region of interest is exact, not an approximation: only band pixels move, only inside
the initial mask's box grown by ``margin`` (the ``active`` box), and the front moves at most
0.45 px per iteration; the window sums of an active pixel read ``radius`` pixels further, which
the region of interest includes, and no front pixel, curvature stencil or re-initialisation
window reaches its border except where it is the image border. Running every kernel over the
whole image gives the same masks and phi bit for bit (tested, also with the mask cut by the
image border).

References
----------
.. [1] S. Lankton and A. Tannenbaum, "Localizing region-based active contours", IEEE
   Transactions on Image Processing 17(11), 2029-2039, 2008.
.. [2] S. Lankton, ``localized_seg.m`` (MATLAB, 2008), "Localized Region Based Active Contour
   Segmentation".
.. [3] D. Adalsteinsson and J. A. Sethian, "A fast level set method for propagating
   interfaces", J. Comput. Phys. 118, 1995 (narrow band).
.. [4] A. Yezzi, A. Tsai and A. Willsky, "A statistical approach to snakes for bimodal and
   trimodal imagery", ICCV 1999 (mean separation energy).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from humantrack.errors import InputError
from humantrack.settings import check as check_settings
from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette import _levelset_sparse as _sparse
from humantrack.silhouette import _levelset_sparse_state as _sparse_state
from humantrack.silhouette.config import ENERGIES, LevelSetConfig

__all__ = ["ENERGIES", "METHODS", "PATIENCE", "LevelSetResult", "reach", "refine"]

#: Implementations of :func:`refine`, equal bit for bit: ``"lists"`` (pixel lists, window sums
#: kept up to date; :mod:`~humantrack.silhouette._levelset_sparse`) and ``"spans"`` (row spans,
#: integral images rebuilt every iteration; the reference).
METHODS = ("lists", "spans")

#: Consecutive iterations without a pixel changing side after which :func:`refine` stops. A front
#: pixel is within one pixel of the zero crossing and moves at most 0.45 px per iteration, so a
#: front that moves at full speed changes a pixel within three iterations.
PATIENCE = 3


@dataclass(frozen=True, eq=False)
class LevelSetResult:
    """Output of :func:`refine`.

    Attributes
    ----------
    mask : (H, W) bool ndarray
        Refined silhouette, ``phi <= 0``; equal to the initial mask outside the region of
        interest.
    phi : (H, W) float32 ndarray
        Signed distance to the final contour, pixels, negative inside, truncated at
        ``+-reach(config.band)`` (3 px for the default band; see the module docstring for its
        accuracy). Outside the region of interest it is ``+reach``.
    iterations : int
        Iterations run (at most ``config.iterations``; fewer after an early stop).
    contours : list of (V, 2) float64 ndarray
        Zero level set of phi as closed polylines (first vertex repeated) of (x = column,
        y = row) in pixels, one per outer boundary or hole: the mask's boundary pixels in
        ``cv2.findContours`` order, each moved onto the zero crossing by one Newton step (within
        0.15 px of it in the tests). Where the mask meets the image border the polyline runs
        along the border pixels.
    """

    mask: np.ndarray
    phi: np.ndarray
    iterations: int
    contours: list[np.ndarray] = field(default_factory=list)


@functools.lru_cache(maxsize=32)
def _checked(config: LevelSetConfig, types: tuple[type, ...]) -> None:
    """check_settings, remembered per (config, field types): the chain refines several regions
    per view-frame with one config, and each check costs about 60 us."""
    check_settings(config, prefix="levelset")


def _check_config(config: LevelSetConfig) -> None:
    """Check the settings (raises ConfigError), once per distinct config and field types."""
    try:
        types = tuple(type(getattr(config, f.name)) for f in dataclasses.fields(config))
        _checked(config, types)
    except TypeError:  # not a dataclass or not hashable: check without remembering
        check_settings(config, prefix="levelset")


def reach(band: float) -> int:
    """Distance (pixels) at which phi is truncated for a narrow band of half width ``band``.

    Band pixels lie within ``band`` px of the contour and their curvature stencils (diagonal
    neighbours included) within ``band + sqrt(2)``; ``ceil(band + 1.5)`` keeps all of them
    below the truncation.
    """
    return int(math.ceil(band + 1.5))


def _check_inputs(feature: np.ndarray, initial: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate shapes and dtypes; returns the two arrays as ndarrays."""
    feature = np.asarray(feature)
    initial = np.asarray(initial)
    if feature.ndim != 2:
        raise InputError(
            f"expected a 2-D (H, W) image, got shape {feature.shape}; pass one channel "
            "(e.g. grey levels or a background difference)",
            field="feature",
        )
    if feature.dtype == np.bool_ or not (
        np.issubdtype(feature.dtype, np.floating) or np.issubdtype(feature.dtype, np.integer)
    ):
        raise InputError(
            f"expected a real float or integer image, got dtype {feature.dtype}", field="feature"
        )
    if initial.dtype != np.bool_:
        raise InputError(
            f"expected a bool mask, got dtype {initial.dtype}; convert with `mask > 0` "
            "(non-bool masks are refused so that label or 0/255 images are not misread)",
            field="initial",
        )
    if initial.shape != feature.shape:
        raise InputError(
            f"expected the shape of the feature image {feature.shape}, got {initial.shape}",
            field="initial",
        )
    return feature, initial


def _window(
    initial: np.ndarray, margin: int, radius: int
) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """Region of interest (r0, r1, c0, c1) and the active rows and columns inside it.

    Active: the bounding box of ``initial`` grown by ``margin`` (clipped to the image); ROI: the
    active box grown by ``radius`` so that every active pixel sees its whole window.
    """
    h, w = initial.shape
    x, y, bw, bh = cv2.boundingRect(initial.view(np.uint8))
    a0, a1 = max(y - margin, 0), min(y + bh + margin, h)
    b0, b1 = max(x - margin, 0), min(x + bw + margin, w)
    r0, r1 = max(a0 - radius, 0), min(a1 + radius, h)
    c0, c1 = max(b0 - radius, 0), min(b1 + radius, w)
    active = np.array([a0 - r0, a1 - r0, b0 - c0, b1 - c0], dtype=np.int64)
    return (r0, r1, c0, c1), active


def _contours(phi: np.ndarray, inside: np.ndarray, row0: int, col0: int) -> list[np.ndarray]:
    """Zero level set of an ROI's phi as closed (x, y) polylines in image coordinates.

    The boundary pixels of the mask are traced by ``cv2.findContours`` (8-connected, holes
    included) and each is moved onto the zero level set by one Newton step along the gradient,
    ``p - phi(p) grad phi / |grad phi|^2`` (at most one pixel).
    """
    h, w = phi.shape
    traced, _ = cv2.findContours(inside.view(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    if not traced:
        return []
    # All traced points in one pass, split per line afterwards.
    points = np.concatenate(traced)[:, 0, :]
    x = points[:, 0].astype(np.intp)
    y = points[:, 1].astype(np.intp)
    xm, xp = np.maximum(x - 1, 0), np.minimum(x + 1, w - 1)
    ym, yp = np.maximum(y - 1, 0), np.minimum(y + 1, h - 1)
    gx = (phi[y, xp] - phi[y, xm]) / np.maximum(xp - xm, 1)
    gy = (phi[yp, x] - phi[ym, x]) / np.maximum(yp - ym, 1)
    g2 = gx * gx + gy * gy
    step = np.where(g2 > 1e-12, -phi[y, x] / np.maximum(g2, 1e-12), 0.0)
    dx, dy = step * gx, step * gy
    norm = np.maximum(np.hypot(dx, dy), 1.0)
    moved = np.empty((x.size, 2))
    moved[:, 0] = x + dx / norm + col0
    moved[:, 1] = y + dy / norm + row0
    out = []
    start = 0
    for line in traced:
        n = len(line)
        xy = np.empty((n + 1, 2))
        xy[:-1] = moved[start : start + n]
        xy[-1] = xy[0]
        out.append(xy)
        start += n
    return out


def _kernel_arguments(
    feat: np.ndarray, inside: np.ndarray, config: LevelSetConfig, active: np.ndarray, far: float
) -> tuple:
    """The arguments of ``_k._iterate`` before its iteration count, for the ROI's feature
    ``feat`` (h, w) float64 and mask ``inside`` (h, w) bool (updated in place by the kernel).

    In order: phi (h, w) float64, the truncated signed distance of ``inside`` (updated in
    place); ``inside``; the first and last columns near the front per row, ``lo`` and ``hi``
    (h,) int64; ``feat``; the scratch arrays (integral images, force, curvature, band columns,
    re-initialisation buffers); the settings (radius, band, alpha, Chan-Vese or not, the
    ``active`` box (4,) int64, ``far`` and the re-initialisation window).
    """
    phi = np.empty(feat.shape)
    redistance = _k.Redistance(feat.shape, far)
    redistance(np.where(inside, -0.5, 0.5), phi)
    h_roi, w_roi = feat.shape
    lo = np.empty(h_roi, dtype=np.int64)
    hi = np.empty(h_roi, dtype=np.int64)
    redistance.near_columns(lo, hi)
    scratch = (
        cv2.integral(feat, sdepth=cv2.CV_64F),  # sum_all
        np.empty((h_roi + 1, w_roi + 1)),  # sum_in
        np.empty((h_roi + 1, w_roi + 1)),  # count_in
        np.empty(feat.shape),  # force
        np.empty(feat.shape),  # curv
        np.empty((h_roi, w_roi + 1), dtype=np.int32),  # band_cols
        np.empty(feat.shape),  # stepped
        redistance.foot,
        redistance.is_front,
        redistance.front_cols,
        redistance.front_count,
    )
    return (phi, inside, lo, hi, feat, *scratch, *_settings(config, active, far, redistance.window))


def _sparse_arguments(
    feat: np.ndarray, inside: np.ndarray, config: LevelSetConfig, active: np.ndarray, far: float
) -> tuple:
    """The arguments of ``_sparse._sparse_iterate`` before its iteration count (see
    :func:`_kernel_arguments`): phi, stepped, inside, the feature, the state's arrays
    (:class:`~humantrack.silhouette._levelset_sparse_state.SparseState`) and the settings."""
    state = _sparse_state.SparseState(inside, feat, config.radius, config.band, active, far)
    settings = (*_settings(config, active, far, state.window), state.incremental)
    return (state.phi, state.stepped, inside, feat, *state.arrays(), *settings)


def _settings(config: LevelSetConfig, active: np.ndarray, far: float, window: int) -> tuple:
    """The settings both kernels take last, in order: radius, band, alpha, Chan-Vese or not,
    the ``active`` box, ``far`` and the re-initialisation window."""
    return (
        int(config.radius),
        float(config.band),
        float(config.alpha),
        config.energy == "chan_vese",
        active,
        float(far),
        window,
    )


def _iterate_reporting(
    step: Callable[..., tuple[int, int]],
    args: tuple,
    inside: np.ndarray,
    initial: np.ndarray,
    row0: int,
    col0: int,
    iterations: int,
    callback: Callable[[int, np.ndarray], None],
) -> int:
    """Run the kernel ``step`` one iteration per call, calling ``callback(i, mask)`` after each
    with the full (H, W) mask (``initial`` with the ROI's mask ``inside`` at (row0, col0));
    stops after :data:`PATIENCE` iterations without change. Returns the iterations run."""
    done = still = 0
    for it in range(1, iterations + 1):
        _, still = step(*args, 1, PATIENCE, still)
        done = it
        callback(it, _paste(initial, inside, row0, col0))
        if still >= PATIENCE:
            break
    return done


def _paste(initial: np.ndarray, inside: np.ndarray, row0: int, col0: int) -> np.ndarray:
    """A copy of the (H, W) mask ``initial`` with the ROI's mask ``inside`` at (row0, col0)."""
    mask = initial.copy()
    mask[row0 : row0 + inside.shape[0], col0 : col0 + inside.shape[1]] = inside
    return mask


def refine(
    feature: np.ndarray,
    initial: np.ndarray,
    config: LevelSetConfig | None = None,
    callback: Callable[[int, np.ndarray], None] | None = None,
    method: str = "lists",
) -> LevelSetResult:
    """Refine a silhouette with the localized region-based active contour.

    Liu et al., section 2.2: the shadow-free foreground mask initialises the level set of
    Lankton and Tannenbaum (mean separation or localized Chan-Vese energy, see the module
    docstring for the equations and the sign convention).

    Parameters
    ----------
    feature : (H, W) ndarray, float32 or float64 (integer images are accepted)
        The image the contour separates, e.g. grey levels or a background-difference image.
        One quantity on one scale over the image: the force is normalised by its maximum over
        the band, so a global scale factor does not matter, but a few extreme values (a
        saturated spot) dominate that maximum and slow the rest of the contour. Must be finite
        in the region of interest.
    initial : (H, W) bool ndarray
        Initial silhouette. Non-bool masks are refused (convert with ``mask > 0``).
    config : LevelSetConfig, optional
        ``iterations``, ``radius`` (window half side), ``alpha`` (curvature weight),
        ``energy``, ``band`` (narrow-band half width, >= 1) and ``margin``; defaults to
        ``LevelSetConfig()``.
    callback : callable, optional
        Called after every iteration as ``callback(i, mask)`` with ``i`` = 1, 2, ... and the
        current (H, W) bool mask (a fresh array the callee may keep).
    method : {"lists", "spans"}
        Implementation (:data:`METHODS`); both give the same result bit for bit. ``"spans"``,
        the earlier row-span kernels, is kept as the reference.

    Returns
    -------
    LevelSetResult
        Refined mask, truncated signed distance phi (float32, negative inside), iterations run
        and the final contour as (x, y) polylines.

    Raises
    ------
    InputError
        If feature is not 2-D or not real, initial is not bool or not of feature's shape, the
        feature is not finite in the region of interest, or a setting is impossible.

    Notes
    -----
    Only the region of interest changes: the bounding box of ``initial`` grown by
    ``config.margin`` pixels (clipped to the image). Local statistics read ``config.radius``
    pixels further. Everything outside stays as in ``initial``. An empty initial mask is
    returned unchanged (zero iterations, no contours). The level set stops early after
    :data:`PATIENCE` consecutive iterations in which no pixel changed side; near convergence the
    normalised step keeps the front jittering by a fraction of a pixel, so on noisy images it
    often runs all iterations.

    The step is normalised so that the fastest band pixel moves 0.45 px per iteration: the
    contour travels at most 4.5 px in the default 10 iterations, less where the force is below
    its band maximum. On the tests' noisy ellipse 10 iterations bring a 2 px error below 1 px;
    a 4 px error needs about 30.
    """
    config = LevelSetConfig() if config is None else config
    _check_config(config)
    if method not in METHODS:
        raise InputError(f"expected one of {METHODS}, got {method!r}", field="method")
    feature, initial = _check_inputs(feature, initial)
    far = reach(config.band)
    h, w = initial.shape
    if h == 0 or w == 0 or not initial.any():
        return LevelSetResult(
            mask=initial.copy(), phi=np.full((h, w), far, dtype=np.float32), iterations=0
        )

    (r0, r1, c0, c1), active = _window(initial, config.margin, config.radius)
    feat = np.ascontiguousarray(feature[r0:r1, c0:c1], dtype=np.float64)
    if not np.isfinite(feat).all():
        raise InputError(
            f"expected finite values, found {int((~np.isfinite(feat)).sum())} NaN or infinite "
            f"in the region of interest rows {r0}:{r1}, columns {c0}:{c1}",
            field="feature",
        )
    inside = np.array(initial[r0:r1, c0:c1], dtype=np.bool_, order="C")
    if method == "lists":
        step, args = _sparse._sparse_iterate, _sparse_arguments(feat, inside, config, active, far)
    else:
        step, args = _k._iterate, _kernel_arguments(feat, inside, config, active, far)
    phi = args[0]
    if callback is None:
        done, _ = step(*args, config.iterations, PATIENCE, 0)
    else:
        done = _iterate_reporting(step, args, inside, initial, r0, c0, config.iterations, callback)

    mask = _paste(initial, inside, r0, c0)
    phi_full = np.full((h, w), far, dtype=np.float32)
    phi_full[r0:r1, c0:c1] = phi
    return LevelSetResult(
        mask=mask, phi=phi_full, iterations=done, contours=_contours(phi, inside, r0, c0)
    )
