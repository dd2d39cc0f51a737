"""A frame's global exposure against the background, and the frame brought back to it.

A camera's automatic exposure, a lamp's flicker or a cloud multiplies every pixel of a frame by
about the same factor per channel. Eq. 5 (Liu et al., 2.2) compares each pixel with a background
whose spread is a few levels, so a gain of a few percent puts specks all over the frame. The gain
is estimated per channel as the median ratio ``I / B`` of frame to background mean, robust while
the foreground covers less than half of the pixels used: first over every pixel with a usable
background level, then again over the pixels that the first estimate explains as background
(within ``CONFIDENT_SIGMAS`` of its standard deviation). The frame is then divided by the gain.

A gain in the sensor's radiance is a gain in 8-bit levels too when the response is a power law
(``255 x^(1/gamma)``): the levels scale by ``gain^(1/gamma)``.

References
----------
.. [1] Z. Liu et al., "A new multi-view articulated human motion tracking algorithm with
   improved silhouette extraction and view adaptive fusion", ISCAS 2013, section 2.2, eq. 5.
"""

from __future__ import annotations

import numpy as np

from humantrack.errors import InputError

__all__ = [
    "CONFIDENT_SIGMAS",
    "exposure_gains",
    "frame_gains",
    "measuring_grid",
    "apply_gains",
    "gain_table",
]

#: A pixel within this many standard deviations (every channel) of the gained background is
#: confidently background in the second pass.
CONFIDENT_SIGMAS = 3.0
#: Background levels used: darker pixels give noisy ratios, brighter ones may clip.
_LEVELS = (16.0, 240.0)
#: Rows and columns of the grid of pixels the gain is measured on (every ``_STRIDE``-th).
_STRIDE = 3
#: Fewer usable pixels than this and the gain is 1 (nothing to measure it on).
_MIN_PIXELS = 64


def _check(name: str, arr: np.ndarray, shape: tuple[int, ...] | None, ndim: int) -> np.ndarray:
    arr = np.asarray(arr)
    if arr.ndim != ndim or (ndim == 3 and arr.shape[2] != 3):
        want = "(H, W, 3)" if ndim == 3 else "(H, W)"
        raise InputError(f"{name}: expected an array of shape {want}, got shape {arr.shape}")
    if shape is not None and arr.shape[:2] != shape:
        raise InputError(f"{name}: expected size (H, W) = {shape}, got {arr.shape[:2]}")
    return arr


def exposure_gains(
    image: np.ndarray,
    mean: np.ndarray,
    sigma: np.ndarray | None = None,
    valid: np.ndarray | None = None,
) -> np.ndarray:
    """Per-channel gain of ``image`` against the background mean (robust median ratio).

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
        RGB frame.
    mean : (H, W, 3) ndarray
        Background mean, 8-bit levels.
    sigma : (H, W, 3) ndarray, optional
        Background standard deviation, levels; without it the second pass uses 2 levels.
    valid : (H, W) ndarray of bool, optional
        Pixels the background is known at (False: never used).

    Returns
    -------
    (3,) ndarray of float64
        ``g`` with ``image ~ g * mean`` on the background; 1 for a channel with fewer than 64
        usable pixels.

    Raises
    ------
    InputError
        If the arrays do not have the shapes above or differ in size.
    """
    image = _check("image", image, None, 3)
    size = image.shape[:2]
    mean = _check("mean", mean, size, 3)
    if sigma is not None:
        sigma = measuring_grid(_check("sigma", sigma, size, 3))
    if valid is not None:
        valid = measuring_grid(_check("valid", valid, size, 2))
    ref, dev, known = _reference_grid(measuring_grid(mean), sigma, valid)
    return _grid_gains(measuring_grid(image), ref, dev, known)


def measuring_grid(arr: np.ndarray) -> np.ndarray:
    """The pixels the gains are measured on: every ``_STRIDE``-th row and column of ``arr``.

    Parameters
    ----------
    arr : (H, W, ...) ndarray

    Returns
    -------
    (ceil(H / 3), ceil(W / 3), ...) ndarray
        A view.
    """
    return np.asarray(arr)[::_STRIDE, ::_STRIDE]


def frame_gains(
    frames: np.ndarray, mean_grid: np.ndarray, sigma_grid: np.ndarray | None = None
) -> np.ndarray:
    """:func:`exposure_gains` of every frame of a stack against one background, the
    background's part of the work done once.

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
    mean_grid, sigma_grid : (h, w, 3) ndarray
        The background mean and (optionally) standard deviation on the
        :func:`measuring_grid` of the frames (only those pixels are ever read, so a caller
        may compute them there alone).

    Returns
    -------
    (S, 3) ndarray of float64
        Row t equals ``exposure_gains(frames[t], mean, sigma)`` for any full-size ``mean`` and
        ``sigma`` whose measuring grids are ``mean_grid`` and ``sigma_grid``.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[3] != 3:
        raise InputError(f"frames: expected an array (S, H, W, 3), got shape {frames.shape}")
    grid = measuring_grid(frames[0]).shape[:2]
    mean_grid = _check("mean_grid", mean_grid, grid, 3)
    if sigma_grid is not None:
        sigma_grid = _check("sigma_grid", sigma_grid, grid, 3)
    ref, dev, known = _reference_grid(mean_grid, sigma_grid, None)
    return np.array([_grid_gains(measuring_grid(f), ref, dev, known) for f in frames])


def _reference_grid(
    mean: np.ndarray, sigma: np.ndarray | None, valid: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ref, dev, known), all given and returned on the measuring grid: float64 mean,
    deviation (sigma clipped at 1, or 2 levels), the usable background levels (and
    ``valid``)."""
    ref = np.asarray(mean, dtype=np.float64)
    dev = np.full_like(ref, 2.0)
    if sigma is not None:
        dev = np.maximum(np.asarray(sigma, np.float64), 1.0)
    known = (ref >= _LEVELS[0]) & (ref <= _LEVELS[1])
    if valid is not None:
        known &= np.asarray(valid, bool)[..., None]
    return ref, dev, known


def _grid_gains(image: np.ndarray, ref: np.ndarray, dev: np.ndarray, known: np.ndarray):
    """The two passes of :func:`exposure_gains` on the measuring grid (image uint8)."""
    img = image.astype(np.float64)
    usable = known & (img > 0) & (img < 255)
    gains = np.ones(3)
    for ch in range(3):
        use = usable[..., ch]
        if np.count_nonzero(use) >= _MIN_PIXELS:
            gains[ch] = np.median(img[..., ch][use] / ref[..., ch][use])
    explained = np.all(np.abs(img - gains * ref) <= CONFIDENT_SIGMAS * gains * dev, axis=2)
    for ch in range(3):
        use = usable[..., ch] & explained
        if np.count_nonzero(use) >= _MIN_PIXELS:
            gains[ch] = np.median(img[..., ch][use] / ref[..., ch][use])
    return gains


def apply_gains(image: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """``image / gains`` per channel, rounded and clipped to 8 bits.

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
    gains : (3,) array_like of float, all > 0

    Returns
    -------
    (H, W, 3) ndarray of uint8
        A new array, or ``image`` itself when no level would change: when every gain is
        within ``|1 - 1 / g| < 1 / 510`` of 1, ``v / g`` rounds to ``v`` for every 8-bit level.
    """
    image = _check("image", image, None, 3)
    gains = np.asarray(gains, dtype=np.float64)
    if gains.shape != (3,) or not np.all(np.isfinite(gains)) or not np.all(gains > 0):
        raise InputError(f"gains: expected 3 finite numbers > 0, got {gains!r}")
    if np.all(np.abs(1.0 - 1.0 / gains) < 1.0 / 510.0):
        return image
    lut = gain_table(gains)
    out = np.empty_like(image)
    for ch in range(3):
        out[..., ch] = lut[image[..., ch], ch]
    return out


def gain_table(gains: np.ndarray) -> np.ndarray:
    """The lookup table of :func:`apply_gains`: ``table[v, ch]`` is level v of channel ch
    divided by ``gains[ch]``, rounded and clipped to 8 bits.

    Parameters
    ----------
    gains : (3,) array_like of float, all > 0 (not checked)

    Returns
    -------
    (256, 3) ndarray of uint8
        The identity where a gain is within ``|1 - 1 / g| < 1 / 510`` of 1.
    """
    gains = np.asarray(gains, dtype=np.float64)
    return np.clip(np.rint(np.arange(256)[:, None] / gains[None, :]), 0, 255).astype(np.uint8)
