"""The shared kernels' inputs, made from the package's objects: the packed camera, the ring
samples and the cone arrays of a body shape (NumPy; see :mod:`humantrack.cones`)."""

from __future__ import annotations

import functools

import numpy as np

from humantrack.body.shape import BodyShape, cached_cone_table
from humantrack.camera import Camera

__all__ = ["RING_POINTS", "camera_parameters", "cone_arrays", "ring_samples", "ring_table"]

#: Samples on each end ring of a cone.
RING_POINTS = 16


def ring_samples(k: int = RING_POINTS) -> np.ndarray:
    """Unit-circle samples scaled so the inscribed k-gon has the circle's area, shape (k, 2)."""
    phi = 2.0 * np.pi * np.arange(k) / k
    gain = np.sqrt(2.0 * np.pi / (k * np.sin(2.0 * np.pi / k)))
    return np.ascontiguousarray(np.stack([np.cos(phi), np.sin(phi)], axis=1) * gain)


@functools.lru_cache(maxsize=8)
def ring_table(ring_points: int) -> np.ndarray:
    """:func:`ring_samples`, made once per ring size for the kernels' wrappers (building it took
    9 us of every call). Shared by every call: the kernels only read it; do not modify it (a
    read-only array would make Numba compile the kernels once more for that type)."""
    return ring_samples(ring_points)


def camera_parameters(camera: Camera) -> np.ndarray:
    """Pack a camera for the kernels: fx, fy, cx, cy, skew, k1 k2 p1 p2 k3, R (9), t (3)."""
    k = camera.K
    out = np.concatenate(
        [[k[0, 0], k[1, 1], k[0, 2], k[1, 2], k[0, 1]], camera.dist, camera.R.ravel(), camera.t]
    )
    return np.ascontiguousarray(out, dtype=np.float64)


def cone_arrays(shape: BodyShape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ends, axes, radii)`` of the shape's cones for the kernels (from the shape's cached
    cone table, :func:`~humantrack.body.shape.cached_cone_table`; shared, read only)."""
    table = cached_cone_table(shape)
    cached = table.__dict__.get("_kernel_arrays")
    if cached is not None:
        return cached
    ends = np.ascontiguousarray(np.stack([table.proximal, table.distal], axis=1))
    axes = np.ascontiguousarray(np.stack([table.u, table.v], axis=1))
    arrays = (ends, axes, np.ascontiguousarray(table.radii))
    object.__setattr__(table, "_kernel_arrays", arrays)
    return arrays
