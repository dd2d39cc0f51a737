"""The working size of a camera: frames reduced once, at read time, and the intrinsics to match.

A real capture's frames (e.g. 1080 x 1920 portrait video) are far larger than the tracker needs
(the paper's HumanEva-II views are 656 x 490). Every frame is reduced once, when it is read, to
at most a configured longest side; the camera that goes with the reduced frames has its focal
lengths and principal point scaled, and its distortion (which acts on normalised coordinates)
and pose unchanged.

Pixel convention (the project's): pixel centres at integer ``(u, v) = (col, row)``. Resizing
``W`` columns to ``W'`` maps the edge of the image to the edge, so a point at full-size ``u``
lands at ``u' = (u + 1/2) s_x - 1/2`` with ``s_x = W' / W``; rows likewise. This is the mapping
of ``cv2.resize`` (``INTER_AREA`` and ``INTER_LINEAR``).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from humantrack.camera.model import Camera
from humantrack.errors import InputError

__all__ = ["working_size", "camera_at_size", "resize_frame"]


def working_size(size: tuple[int, int], longest_side: int) -> tuple[int, int]:
    """The (width, height) frames of ``size`` are reduced to.

    Parameters
    ----------
    size : (int, int)
        Full (width, height), pixels.
    longest_side : int
        The largest allowed longest side, pixels; 0 keeps every size. Frames already within it
        are kept as they are (never enlarged).

    Returns
    -------
    (int, int)
        ``size`` itself, or both sides multiplied by ``longest_side / max(size)`` and rounded
        (each at least 1 pixel).
    """
    w, h = int(size[0]), int(size[1])
    if w < 1 or h < 1:
        raise InputError(f"image size: expected positive width and height, found {w}x{h}")
    if isinstance(longest_side, bool) or int(longest_side) < 0:
        raise InputError(f"working size: expected 0 or a positive length, found {longest_side!r}")
    limit = int(longest_side)
    if limit == 0 or max(w, h) <= limit:
        return w, h
    s = limit / max(w, h)
    return max(int(math.floor(w * s + 0.5)), 1), max(int(math.floor(h * s + 0.5)), 1)


def camera_at_size(cam: Camera, size: tuple[int, int]) -> Camera:
    """The camera of ``cam``'s frames resized to ``size``.

    Parameters
    ----------
    cam : Camera
        The calibrated, full-size camera.
    size : (int, int)
        New (width, height), pixels.

    Returns
    -------
    Camera
        Same name, pose and distortion; with ``s_x = W'/W`` and ``s_y = H'/H``:
        ``fx' = s_x fx``, ``skew' = s_x skew``, ``fy' = s_y fy``,
        ``cx' = (cx + 1/2) s_x - 1/2`` and ``cy' = (cy + 1/2) s_y - 1/2``, so that projecting
        with it equals mapping the full-size projection (module notes).
    """
    w, h = int(size[0]), int(size[1])
    if w < 1 or h < 1:
        raise InputError(f"camera {cam.name}: expected a positive size, found {w}x{h}")
    if (w, h) == tuple(cam.size):
        return cam
    sx, sy = w / cam.width, h / cam.height
    K = np.array(cam.K, dtype=np.float64)
    K[0, 0] *= sx
    K[0, 1] *= sx
    K[1, 1] *= sy
    K[0, 2] = (cam.K[0, 2] + 0.5) * sx - 0.5
    K[1, 2] = (cam.K[1, 2] + 0.5) * sy - 0.5
    return Camera(cam.name, (w, h), K, cam.dist, cam.R, cam.t)


def resize_frame(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``image`` (H, W[, C]) resized to ``size`` (width, height) by area averaging; the
    image itself when it already has that size."""
    w, h = int(size[0]), int(size[1])
    if (image.shape[1], image.shape[0]) == (w, h):
        return image
    return cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)
