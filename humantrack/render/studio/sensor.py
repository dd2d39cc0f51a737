"""The studio camera's sensor and encoder: gain flicker, response, blur, noise, lossy video.

Turns linear radiance into the 8-bit frames a real single-chip colour camera would deliver: a
per-frame gain (flicker), an optional optical blur, a Bayer mosaic, the response curve
``255 * x ** (1 / gamma)``, Gaussian read noise plus signal-dependent (shot) noise,
quantisation, demosaicing, and then lossy compression by OpenCV's video writer. All randomness
comes from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from humantrack.errors import InputError
from humantrack.render.studio import _sensor_kernels
from humantrack.render.studio.config import SensorConfig

__all__ = ["flicker_gains", "expose", "response_lut", "VideoWriter", "RESPONSE_LUT_SIZE"]


def flicker_gains(n_frames: int, config: SensorConfig, rng: np.random.Generator) -> np.ndarray:
    """Per-frame gain factors around 1, shape (n_frames,)."""
    return 1.0 + config.flicker_sigma * rng.standard_normal(n_frames)


#: Samples of the response curve's lookup table.
RESPONSE_LUT_SIZE = 4096


def response_lut(gamma: float, size: int = RESPONSE_LUT_SIZE) -> np.ndarray:
    """The response ``255 x^(1/gamma)`` sampled at ``x = i / size``, shape (size + 1,)."""
    return 255.0 * np.power(np.linspace(0.0, 1.0, size + 1), 1.0 / gamma)


def expose(
    radiance: np.ndarray, gain: float, config: SensorConfig, rng: np.random.Generator
) -> np.ndarray:
    """The 8-bit RGB frame a single-chip colour camera records of ``radiance``.

    The sensor sees an RGGB Bayer mosaic: each pixel keeps one channel of
    ``exposure * gain * radiance`` (optionally blurred first by the optics), maps it through
    the response curve (a 4096-entry lookup table, interpolated), adds Gaussian read noise and
    signal-dependent noise (``sigma^2 = noise_sigma^2 + shot_noise^2 * level``) and rounds to
    8 bits; OpenCV's bilinear demosaicing then rebuilds RGB, so noise and edges are correlated
    between neighbouring pixels and channels as in real single-chip cameras.

    Parameters
    ----------
    radiance : (H, W, 3) ndarray
        Linear RGB (1 is the sensor's white point at exposure 1). H and W must be even.
    gain : float
        This frame's gain factor (from :func:`flicker_gains`).
    config : SensorConfig
    rng : numpy.random.Generator
        Source of the noise.

    Returns
    -------
    (H, W, 3) uint8 ndarray
    """
    h, w = radiance.shape[:2]
    if radiance.ndim != 3 or radiance.shape[2] != 3 or h % 2 or w % 2:
        raise InputError(f"radiance: expected (H, W, 3) with even H and W, got {radiance.shape}")
    rad = np.ascontiguousarray(radiance, dtype=np.float64)
    if config.optics_blur_sigma > 0:
        rad = cv2.GaussianBlur(rad, (0, 0), config.optics_blur_sigma)
    noise = rng.standard_normal((h, w), dtype=np.float32)
    mosaic = np.empty((h, w), dtype=np.uint8)
    _sensor_kernels._mosaic_expose(
        rad,
        float(config.exposure * gain),
        response_lut(config.gamma),
        float(config.noise_sigma**2),
        float(config.shot_noise**2),
        noise,
        mosaic,
    )
    # OpenCV names Bayer patterns by the second row: an RGGB mosaic is its "BayerBG".
    return cv2.cvtColor(mosaic, cv2.COLOR_BayerBG2RGB)


class VideoWriter:
    """Write RGB frames to a video file with OpenCV's writer (lossy for ``MJPG``).

    Parameters
    ----------
    path : Path
        Output file (``.avi`` for ``MJPG``).
    fps : float
    size : (int, int)
        (width, height).
    codec : str
        FourCC, e.g. ``"MJPG"``.
    quality : int
        Encoder quality 0-100 where the codec takes one.
    """

    def __init__(self, path: Path, fps: float, size: tuple[int, int], codec: str, quality: int):
        self.path = Path(path)
        self.size = (int(size[0]), int(size[1]))
        if self.size[0] % 2 or self.size[1] % 2:
            raise InputError(
                f"video frames must have even width and height for {codec}, got "
                f"{self.size[0]}x{self.size[1]}",
                path=self.path,
            )
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.frames = 0
        self._writer = cv2.VideoWriter(
            str(self.path), cv2.VideoWriter_fourcc(*codec), float(fps), self.size
        )
        if not self._writer.isOpened():
            raise InputError(
                f"OpenCV cannot write video with codec {codec!r} here; try MJPG in an .avi",
                path=self.path,
            )
        self._writer.set(cv2.VIDEOWRITER_PROP_QUALITY, float(quality))

    def write(self, rgb: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 RGB frame."""
        if rgb.shape != (self.size[1], self.size[0], 3) or rgb.dtype != np.uint8:
            raise InputError(
                f"{self.path}: expected a ({self.size[1]}, {self.size[0]}, 3) uint8 frame, got "
                f"{rgb.shape} {rgb.dtype}"
            )
        self._writer.write(np.ascontiguousarray(rgb[:, :, ::-1]))
        self.frames += 1

    def close(self) -> None:
        self._writer.release()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
