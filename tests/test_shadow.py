"""Shadow test of eq. 6: kernel vs py_func and a NumPy reference; every threshold; errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from humantrack.errors import InputError
from humantrack.silhouette import _shadow_kernels
from humantrack.silhouette.config import ShadowConfig
from humantrack.silhouette.shadow import hsv_of, shadow_mask, shadow_mask_hsv

CFG = ShadowConfig(omega=0.3, epsilon=0.95, tau_s=40.0, tau_h=48.0)

# ---------------------------------------------------------------------------------------------
# _reference: whole-array NumPy on OpenCV's HSV conversion
# ---------------------------------------------------------------------------------------------


def shadow_reference(image_rgb, background_rgb, fg, cfg):
    """Eq. 6 on cv2.COLOR_RGB2HSV with NumPy array operations (float64 ratio, NaN where V_B = 0)."""
    hi = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV).astype(np.float64)
    hb = cv2.cvtColor(background_rgb, cv2.COLOR_RGB2HSV).astype(np.float64)
    return hsv_shadow_reference(hi, hb, fg, cfg)


def hsv_shadow_reference(hi, hb, fg, cfg):
    hi = np.asarray(hi, np.float64)
    hb = np.asarray(hb, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(hb[..., 2] > 0, hi[..., 2] / hb[..., 2], np.nan)
    hue = np.abs(hi[..., 0] - hb[..., 0])
    hue = np.minimum(hue, 180.0 - hue)
    return (
        fg
        & (ratio >= cfg.omega)  # NaN compares False
        & (ratio <= cfg.epsilon)
        & (hi[..., 1] - hb[..., 1] <= cfg.tau_s)
        & (hue <= cfg.tau_h)
    )


def shadowy_pair(rng, h, w):
    """Background, and a frame that darkens about half of it by 0.2-1.1 with colour noise."""
    background = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    gain = rng.uniform(0.2, 1.1, (h, w, 1))
    noise = rng.normal(0.0, 6.0, (h, w, 3))
    dark = np.clip(np.rint(background * gain + noise), 0, 255).astype(np.uint8)
    other = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    image = np.where(rng.random((h, w, 1)) < 0.5, dark, other)
    return image, background


# ---------------------------------------------------------------------------------------------
# Kernel
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cfg", [CFG, ShadowConfig(0.5, 1.0, 10.0, 5.0), ShadowConfig(0.0, 0.8, -5.0, 90.0)]
)
def test_kernel_matches_py_func_and_reference(rng, cfg):
    image, background = shadowy_pair(rng, 9, 11)
    hi, hb = hsv_of(image), hsv_of(background)
    hb[0, :3, 2] = 0  # V_B = 0 pixels
    fg = rng.random((9, 11)) < 0.8
    args = (hi, hb, fg, cfg.omega, cfg.epsilon, cfg.tau_s, cfg.tau_h)
    fast = np.empty((9, 11), np.bool_)
    slow = np.empty((9, 11), np.bool_)
    _shadow_kernels._shadow_test(*args, fast)
    _shadow_kernels._shadow_test.py_func(*args, slow)
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, hsv_shadow_reference(hi, hb, fg, cfg))


def test_shadow_mask_matches_reference_on_rgb(rng):
    image, background = shadowy_pair(rng, 60, 70)
    fg = rng.random((60, 70)) < 0.9
    got = shadow_mask(image, background, fg, CFG)
    want = shadow_reference(image, background, fg, CFG)
    assert got.dtype == np.bool_ and got.shape == (60, 70)
    np.testing.assert_array_equal(got, want)
    assert 0.1 < got.mean() < 0.6  # the test data has both classes in number


def test_rgb_examples():
    background = np.array(
        [[[200, 120, 60], [200, 120, 60], [90, 90, 90], [200, 120, 60]]], np.uint8
    )
    image = np.array(
        [[[120, 72, 36], [60, 120, 200], [54, 54, 54], [198, 119, 59]]], np.uint8
    )  # 0.6 x orange, blue, 0.6 x grey, orange x 0.99 (noise, not shadow)
    fg = np.ones((1, 4), bool)
    assert shadow_mask(image, background, fg, CFG).tolist() == [[True, False, True, False]]


# ---------------------------------------------------------------------------------------------
# Hand-made HSV pixels on both sides of every threshold
# ---------------------------------------------------------------------------------------------

# (H, S, V) of frame and background, expected decision under CFG
CASES = [
    # brightness ratio V_I / V_B, bounds inclusive: omega = 0.3, epsilon = 0.95
    ((90, 100, 30), (90, 100, 100), True),  # ratio 0.30 = omega
    ((90, 100, 29), (90, 100, 100), False),  # 0.29 < omega
    ((90, 100, 95), (90, 100, 100), True),  # 0.95 = epsilon
    ((90, 100, 96), (90, 100, 100), False),  # 0.96 > epsilon
    ((90, 100, 19), (90, 100, 20), True),  # 0.95 again, other operands
    ((90, 100, 200), (90, 100, 100), False),  # brighter than the background
    # saturation increase S_I - S_B <= tau_s = 40
    ((90, 140, 60), (90, 100, 100), True),  # +40
    ((90, 141, 60), (90, 100, 100), False),  # +41
    ((90, 0, 60), (90, 255, 100), True),  # a large decrease is fine
    # circular hue difference <= tau_h = 48
    ((138, 100, 60), (90, 100, 100), True),  # 48
    ((139, 100, 60), (90, 100, 100), False),  # 49
    ((42, 100, 60), (90, 100, 100), True),  # -48
    ((41, 100, 60), (90, 100, 100), False),  # -49
    ((178, 100, 60), (2, 100, 100), True),  # |dH| = 176 -> 4 around the circle
    ((2, 100, 60), (178, 100, 100), True),
    ((142, 100, 60), (10, 100, 100), True),  # 132 -> 48
    ((141, 100, 60), (10, 100, 100), False),  # 131 -> 49
    ((0, 100, 60), (90, 100, 100), False),  # 90, the far side of the circle
    # no brightness in the background: no ratio, no shadow
    ((90, 100, 0), (90, 100, 0), False),
    ((90, 100, 10), (90, 100, 0), False),
]


@pytest.mark.parametrize(("frame", "back", "expected"), CASES)
def test_thresholds(frame, back, expected):
    hi = np.array([[frame]], np.uint8)
    hb = np.array([[back]], np.uint8)
    assert shadow_mask_hsv(hi, hb, np.ones((1, 1), bool), CFG)[0, 0] == expected
    assert not shadow_mask_hsv(hi, hb, np.zeros((1, 1), bool), CFG)[0, 0]  # background pixel
    assert hsv_shadow_reference(hi, hb, np.ones((1, 1), bool), CFG)[0, 0] == expected


def test_hsv_of_is_opencv_8bit():
    rgb = np.array([[[255, 0, 0], [0, 0, 255], [255, 0, 10], [128, 128, 128]]], np.uint8)
    hsv = hsv_of(rgb)
    # OpenCV: red H 0, blue 240 deg -> 120, a red a little towards blue wraps to 179, grey S 0
    assert hsv[0, :, 0].tolist() == [0, 120, 179, 0]
    assert hsv[0, 3, 1] == 0 and hsv[0, 3, 2] == 128


# ---------------------------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------------------------


def test_errors():
    img = np.zeros((4, 5, 3), np.uint8)
    fg = np.ones((4, 5), bool)
    with pytest.raises(InputError, match=r"'image': expected an RGB image of shape \(H, W, 3\)"):
        shadow_mask(img[..., 0], img, fg, CFG)
    with pytest.raises(InputError, match="'image': expected dtype uint8, got float64"):
        shadow_mask(img.astype(float), img, fg, CFG)
    with pytest.raises(InputError, match=r"'background_rgb': expected size \(H, W\) = \(4, 5\)"):
        shadow_mask(img, img[:3], fg, CFG)
    with pytest.raises(InputError, match="'foreground': expected dtype bool, got uint8"):
        shadow_mask(img, img, fg.astype(np.uint8), CFG)
    with pytest.raises(InputError, match=r"'foreground': expected shape \(4, 5\).*\(4, 4\)"):
        shadow_mask(img, img, fg[:, :4], CFG)
    bad_hue = img.copy()
    bad_hue[0, 0, 0] = 200
    with pytest.raises(InputError, match="'hsv_background': expected hue 0-179.*found 200"):
        shadow_mask_hsv(img, bad_hue, fg, CFG)
    with pytest.raises(InputError, match="'shadow.omega': expected a value <= epsilon = 0.5"):
        shadow_mask(img, img, fg, ShadowConfig(omega=0.9, epsilon=0.5))
    with pytest.raises(InputError, match="'shadow.tau_h': expected a value in"):
        shadow_mask(img, img, fg, ShadowConfig(tau_h=float("nan")))
