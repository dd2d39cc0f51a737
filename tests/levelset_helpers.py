"""Shared by the level-set tests (and test_silhouette_chain): the noisy ellipse scene, integral
images as refine builds them, a wrapper that runs the narrow-band update kernel over every
pixel, and the whole-image computation that refine must equal bit for bit."""

from __future__ import annotations

import cv2
import numpy as np

from humantrack.silhouette import _levelset_kernels as _k
from humantrack.silhouette.config import LevelSetConfig
from humantrack.silhouette.levelset import PATIENCE, reach, refine

N = 80
ELLIPSE = (40.3, 39.6, 22.0, 15.0)  # centre x, centre y, semi-axis x, semi-axis y (pixels)
#: Enough iterations to travel 4 px at the speeds seen on the noisy blob (28-47 used).
LONG = LevelSetConfig(iterations=60, energy="mean_separation")


def ellipse_scene(noise: float = 0.05, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """80 x 80 image: an ellipse of level 0.7 on 0.3 (8 x 8 supersampled edges) plus noise.

    Returns the image and the true mask (pixel centres inside the ellipse).
    """
    cx, cy, ax, ay = ELLIPSE
    yy, xx = np.mgrid[0:N, 0:N].astype(np.float64)
    sub = (np.arange(8) + 0.5) / 8 - 0.5
    cover = np.zeros((N, N))
    for dy in sub:
        for dx in sub:
            cover += ((xx + dx - cx) / ax) ** 2 + ((yy + dy - cy) / ay) ** 2 <= 1.0
    cover /= 64.0
    rng = np.random.default_rng(seed)
    image = 0.3 + 0.4 * cover + noise * rng.standard_normal((N, N))
    truth = ((xx - cx) / ax) ** 2 + ((yy - cy) / ay) ** 2 <= 1.0
    return image, truth


def integrals(image, phi):
    """Integral images of I H(-phi), H(-phi) and I, as the wrapper builds them."""
    inside = phi <= 0
    return (
        cv2.integral(np.where(inside, image, 0.0), sdepth=cv2.CV_64F),
        cv2.integral(inside.astype(np.uint8), sdepth=cv2.CV_64F),
        cv2.integral(image, sdepth=cv2.CV_64F),
    )


def all_columns(shape):
    """Column bounds ``lo, hi`` (h,) that make a kernel visit every pixel."""
    return np.zeros(shape[0], dtype=np.int64), np.full(shape[0], shape[1], dtype=np.int64)


def run_band_update(fn, phi, image, sums, rad, chan_vese, active, alpha=0.2):
    force, curv, out = (np.empty_like(phi) for _ in range(3))
    cols = np.empty((phi.shape[0], phi.shape[1] + 1), dtype=np.int32)
    lo, hi = all_columns(phi.shape)
    dt = fn(phi, image, *sums, rad, 1.2, alpha, chan_vese, active, lo, hi, force, curv, cols, out)
    return force, curv, out, dt


def reference_refine(feature, initial, config):
    """The whole-image computation: every kernel visits every pixel of the image (no region of
    interest, no narrow band), integral images from ``cv2.integral``, one Python iteration at
    a time. Only the initial mask's bounding box grown by the margin may move, as in refine.

    Returns the mask, phi (float32) and the iterations run.
    """
    feat = np.asarray(feature, dtype=np.float64)
    h, w = feat.shape
    x, y, bw, bh = cv2.boundingRect(initial.astype(np.uint8))
    m = config.margin
    active = np.array(
        [max(y - m, 0), min(y + bh + m, h), max(x - m, 0), min(x + bw + m, w)], dtype=np.int64
    )
    rd = _k.Redistance((h, w), reach(config.band))
    phi = np.empty((h, w))
    rd(np.where(initial, -0.5, 0.5), phi)
    sum_all = cv2.integral(feat, sdepth=cv2.CV_64F)
    force, curv, stepped = (np.empty((h, w)) for _ in range(3))
    cols = np.empty((h, w + 1), dtype=np.int32)
    lo, hi = all_columns((h, w))
    inside, still, done = initial.copy(), 0, 0
    for it in range(1, config.iterations + 1):
        sum_in = cv2.integral(np.where(inside, feat, 0.0), sdepth=cv2.CV_64F)
        count_in = cv2.integral(inside.astype(np.uint8), sdepth=cv2.CV_64F)
        _k._band_update(
            phi, feat, sum_in, count_in, sum_all, config.radius, config.band, config.alpha,
            config.energy == "chan_vese", active, lo, hi, force, curv, cols, stepped,
        )  # fmt: skip
        rd(stepped, phi)
        now = phi <= 0
        still = still + 1 if np.array_equal(now, inside) else 0
        inside, done = now, it
        if still >= PATIENCE:
            break
    return inside, phi.astype(np.float32), done


def assert_same_as_whole_image(feature, initial, config):
    """refine (box and narrow band) equals reference_refine bit for bit."""
    result = refine(feature, initial, config)
    mask, phi, done = reference_refine(feature, initial, config)
    np.testing.assert_array_equal(result.mask, mask)
    np.testing.assert_array_equal(result.phi, phi)
    assert result.iterations == done
    return result
