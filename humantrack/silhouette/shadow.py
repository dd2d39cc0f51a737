"""HSV shadow test of eq. 6 (Liu et al., section 2.2; Cucchiara et al. 2003).

A cast shadow darkens the background it falls on without changing its colour much. A foreground
pixel (eq. 5) of frame I over background B is shadow when, in HSV::

    omega <= V_I / V_B <= epsilon   and   S_I - S_B <= tau_s   and   |H_I - H_B| <= tau_h

with the hue difference taken around the colour circle. ``epsilon`` just below 1 keeps pixels
where the background only changed by noise from being called shadow; ``omega`` bounds how dark
a shadow may be.

Conventions
-----------
- HSV is OpenCV's 8-bit conversion ``cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)``: H in 0-179
  (2 degrees per unit), S and V in 0-255. The circular hue difference is
  ``min(|dH|, 180 - |dH|)``, so H_B = 2 and H_I = 178 differ by 4.
- The brightness ratio is the float64 quotient ``V_I / V_B``; a ratio whose exact value equals a
  threshold's decimal value (95 / 100 against 0.95) compares equal, and all bounds are
  inclusive. Where ``V_B = 0`` the ratio is undefined and the pixel is not shadow.
- OpenCV sets H = 0 for grey pixels (S = 0), so on a grey background the hue term compares
  against 0.

References
----------
.. [1] Z. Liu et al., "A new multi-view articulated human motion tracking algorithm with
   improved silhouette extraction and view adaptive fusion", section 2.2, eq. 6.
.. [2] R. Cucchiara, C. Grana, M. Piccardi and A. Prati, "Detecting moving objects, ghosts and
   shadows in video streams", IEEE TPAMI 25(10), 2003.
.. [3] A. Prati, I. Mikic, M. M. Trivedi and R. Cucchiara, "Detecting moving shadows:
   algorithms and evaluation", IEEE TPAMI 25(7), 2003.
"""

from __future__ import annotations

import cv2
import numpy as np

from humantrack import checks
from humantrack.errors import InputError
from humantrack.settings import check as check_settings
from humantrack.silhouette import _shadow_kernels
from humantrack.silhouette.config import ShadowConfig

__all__ = ["HUE_PERIOD", "hsv_of", "shadow_mask_hsv", "shadow_mask"]

#: Hue period of OpenCV's 8-bit HSV.
HUE_PERIOD = _shadow_kernels.HUE_PERIOD


def _check_hue(name: str, hsv: np.ndarray) -> None:
    """Raise if the hue channel leaves OpenCV's 8-bit range 0-179."""
    top = int(hsv[..., 0].max()) if hsv.size else 0
    if top >= HUE_PERIOD:
        raise InputError(
            f"expected hue 0-{HUE_PERIOD - 1} (cv2.COLOR_RGB2HSV), found {top}; "
            "was it converted with COLOR_RGB2HSV_FULL?",
            field=name,
        )


def _thresholds(config: ShadowConfig) -> tuple[float, float, float, float]:
    """(omega, epsilon, tau_s, tau_h) of ``config``, checked (:func:`humantrack.settings.check`)."""
    check_settings(config, prefix="shadow")
    return float(config.omega), float(config.epsilon), float(config.tau_s), float(config.tau_h)


def _run(
    hsv_i: np.ndarray,
    hsv_b: np.ndarray,
    fg: np.ndarray,
    thresholds: tuple[float, float, float, float],
) -> np.ndarray:
    """Allocate the output and call the kernel on checked inputs."""
    out = np.empty(fg.shape, dtype=np.bool_)
    _shadow_kernels._shadow_test(hsv_i, hsv_b, fg, *thresholds, out)
    return out


def hsv_of(image: np.ndarray) -> np.ndarray:
    """OpenCV 8-bit HSV of an RGB image.

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
        RGB.

    Returns
    -------
    (H, W, 3) ndarray of uint8
        H in 0-179, S and V in 0-255 (``cv2.COLOR_RGB2HSV``).
    """
    return cv2.cvtColor(checks.rgb_image(image, "image"), cv2.COLOR_RGB2HSV)


def shadow_mask_hsv(
    hsv_image: np.ndarray,
    hsv_background: np.ndarray,
    foreground: np.ndarray,
    config: ShadowConfig,
) -> np.ndarray:
    """Shadow pixels (eq. 6) from HSV images; convert the background once per camera.

    Parameters
    ----------
    hsv_image : (H, W, 3) ndarray of uint8
        Frame in OpenCV 8-bit HSV (:func:`hsv_of`).
    hsv_background : (H, W, 3) ndarray of uint8
        Background B in OpenCV 8-bit HSV.
    foreground : (H, W) ndarray of bool
        Foreground of eq. 5; only these pixels can be shadow.
    config : ShadowConfig
        ``omega``, ``epsilon``, ``tau_s``, ``tau_h``.

    Returns
    -------
    (H, W) ndarray of bool
        True where the pixel is foreground and satisfies every condition of eq. 6.

    Raises
    ------
    InputError
        On a wrong shape or dtype, a hue above 179, or thresholds that are not finite numbers
        with ``0 <= omega <= epsilon``.

    References
    ----------
    Liu et al., section 2.2, eq. 6; Cucchiara et al., TPAMI 25(10), 2003.
    """
    omega, epsilon, tau_s, tau_h = _thresholds(config)
    hsv_i = checks.rgb_image(hsv_image, "hsv_image")
    size = hsv_i.shape[:2]
    hsv_b = checks.rgb_image(hsv_background, "hsv_background", size, like="hsv_image")
    fg = checks.bool_mask(foreground, "foreground", size, like="the image")
    _check_hue("hsv_image", hsv_i)
    _check_hue("hsv_background", hsv_b)
    return _run(hsv_i, hsv_b, fg, (omega, epsilon, tau_s, tau_h))


def shadow_mask(
    image: np.ndarray,
    background_rgb: np.ndarray,
    foreground: np.ndarray,
    config: ShadowConfig,
) -> np.ndarray:
    """Shadow pixels (eq. 6) of an RGB frame over an RGB background.

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
        RGB frame I.
    background_rgb : (H, W, 3) ndarray of uint8
        RGB background B, e.g. :func:`~humantrack.silhouette.background.background_mean_image`.
    foreground : (H, W) ndarray of bool
        Foreground of eq. 5; only these pixels can be shadow.
    config : ShadowConfig
        ``omega``, ``epsilon``, ``tau_s``, ``tau_h``.

    Returns
    -------
    (H, W) ndarray of bool
        True where the pixel is foreground and satisfies every condition of eq. 6.

    Raises
    ------
    InputError
        On a wrong shape or dtype, or invalid thresholds.

    See Also
    --------
    shadow_mask_hsv : the same test on HSV inputs (saves converting B every frame).

    References
    ----------
    Liu et al., section 2.2, eq. 6; Cucchiara et al., TPAMI 25(10), 2003.
    """
    thresholds = _thresholds(config)
    img = checks.rgb_image(image, "image")
    bg = checks.rgb_image(background_rgb, "background_rgb", img.shape[:2], like="the image")
    fg = checks.bool_mask(foreground, "foreground", img.shape[:2], like="the image")
    hsv_i = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)
    hsv_b = cv2.cvtColor(bg, cv2.COLOR_RGB2HSV)
    return _run(hsv_i, hsv_b, fg, thresholds)
