"""Numba kernels of the camera model and the projection of a cone's end rings (shared by the
rasteriser and the likelihoods through :mod:`humantrack.cones`).

Camera parameters arrive packed in one float64 array of 22 values
(:func:`~humantrack.cones.inputs.camera_parameters`): ``fx, fy, cx, cy, skew, k1, k2, p1, p2, k3,
R (9, row-major), t (3)``. The kernels trust their inputs: the wrappers check shapes and dtypes.
"""

from __future__ import annotations

import numpy as np

from humantrack._jit import kernel

#: Points closer to the camera than this (mm) make a part invisible (see the rasteriser's notes,
#: :mod:`humantrack.render.rasterize`).
NEAR_MM = 10.0


@kernel(inline="always")
def _distort(
    a: float, b: float, k1: float, k2: float, k3: float, p1: float, p2: float
) -> tuple[float, float]:
    """Brown-Conrady lens distortion of normalised image coordinates (a, b) = (x/z, y/z):
    radial k1, k2, k3 and tangential p1, p2 (the camera module's model)."""
    r2 = a * a + b * b
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    ad = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a)
    bd = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b
    return ad, bd


@kernel(inline="always")
def _intrinsics(
    ad: float, bd: float, fx: float, fy: float, cx: float, cy: float, skew: float, f: float
) -> tuple[float, float]:
    """Pixel (u, v) of the image scaled by 1/f from distorted normalised coordinates (ad, bd)."""
    half = 0.5 * (f - 1.0)
    inv = 1.0 / f  # exact for the scales 1, 2 and 4, so the same as dividing by f
    return (fx * ad + skew * bd + cx - half) * inv, (fy * bd + cy - half) * inv


@kernel(inline="always")
def _pixel(cam: np.ndarray, xc: float, yc: float, zc: float, f: float) -> tuple[float, float]:
    """Lens distortion and intrinsics of a camera-frame point (zc > 0): pixel (u, v) of the image
    scaled by 1/f."""
    ad, bd = _distort(xc / zc, yc / zc, cam[5], cam[6], cam[9], cam[7], cam[8])
    return _intrinsics(ad, bd, cam[0], cam[1], cam[2], cam[3], cam[4], f)


@kernel(inline="always")
def _project(cam: np.ndarray, x: float, y: float, z: float, f: float) -> tuple[float, float, float]:
    """Project a world point; returns (u, v, depth) in pixels of the image scaled by 1/f."""
    xc = cam[10] * x + cam[11] * y + cam[12] * z + cam[19]
    yc = cam[13] * x + cam[14] * y + cam[15] * z + cam[20]
    zc = cam[16] * x + cam[17] * y + cam[18] * z + cam[21]
    if zc < NEAR_MM:
        return 0.0, 0.0, zc
    u, v = _pixel(cam, xc, yc, zc, f)
    return u, v, zc


#: The public name of :func:`_project` for the other packages' kernels.
project_world = _project


@kernel(inline="always")
def compose(rot: np.ndarray, org: np.ndarray, cam: np.ndarray, out: np.ndarray) -> None:
    """Camera-from-part transform of one part pose: ``out[:9]`` the rotation ``R_cam @ rot``
    (row-major), ``out[9:]`` the translation ``R_cam @ org + t_cam`` (out (12,) float64).

    Composing once per part and view, then mapping each ring point with it
    (:func:`project_rings`), takes half the multiplications of taking every point to the world
    first.
    """
    for i in range(3):
        r0 = cam[10 + 3 * i]
        r1 = cam[11 + 3 * i]
        r2 = cam[12 + 3 * i]
        for j in range(3):
            out[3 * i + j] = r0 * rot[0, j] + r1 * rot[1, j] + r2 * rot[2, j]
        out[9 + i] = r0 * org[0] + r1 * org[1] + r2 * org[2] + cam[19 + i]


@kernel(inline="always")
def project_local(
    rot: np.ndarray, org: np.ndarray, cam: np.ndarray, lx: float, ly: float, lz: float, f: float
) -> tuple[float, float, float]:
    """Project a point given in a part's frame (rot (3, 3), org (3,)); as :func:`_project`."""
    wx = org[0] + rot[0, 0] * lx + rot[0, 1] * ly + rot[0, 2] * lz
    wy = org[1] + rot[1, 0] * lx + rot[1, 1] * ly + rot[1, 2] * lz
    wz = org[2] + rot[2, 0] * lx + rot[2, 1] * ly + rot[2, 2] * lz
    return _project(cam, wx, wy, wz, f)


@kernel(inline="always")
def _ring_point(
    ends: np.ndarray, axes: np.ndarray, radii: np.ndarray, ring: np.ndarray, e: int, k: int
) -> tuple[float, float, float]:
    """Point k of end ring e of a cone, in part coordinates (see :func:`local_rings`)."""
    lx = ends[e, 0] + radii[e, 0] * ring[k, 0] * axes[0, 0] + radii[e, 1] * ring[k, 1] * axes[1, 0]
    ly = ends[e, 1] + radii[e, 0] * ring[k, 0] * axes[0, 1] + radii[e, 1] * ring[k, 1] * axes[1, 1]
    lz = ends[e, 2] + radii[e, 0] * ring[k, 0] * axes[0, 2] + radii[e, 1] * ring[k, 1] * axes[1, 2]
    return lx, ly, lz


@kernel
def local_rings(
    ends: np.ndarray, axes: np.ndarray, radii: np.ndarray, ring: np.ndarray
) -> np.ndarray:
    """Part-frame ring points of every cone, (P, 3, 2K) (coordinates first, so the projection
    loop reads them contiguously): point ``e * K + k`` is sample k of end ring e (ends
    (P, 2, 3), axes (P, 2, 3), radii (P, 2, 2), ring (K, 2))."""
    n_parts, k_ring = ends.shape[0], ring.shape[0]
    out = np.empty((n_parts, 3, 2 * k_ring))
    for p in range(n_parts):
        for e in range(2):
            for k in range(k_ring):
                i = e * k_ring + k
                out[p, 0, i], out[p, 1, i], out[p, 2, i] = _ring_point(
                    ends[p], axes[p], radii[p], ring, e, k
                )
    return out


@kernel(error_model="numpy", inline="always")
def project_rings(
    mt: np.ndarray, local: np.ndarray, cam: np.ndarray, f: float, pts: np.ndarray
) -> tuple[float, float, float]:
    """Project one cone's ring points (local (3, 2K), part frame) by the camera-from-part
    transform mt (:func:`compose`) into pts (3, 2K): pixel u and v at 1/f, and the depth.

    Returns ``(nearest depth, v_min, v_max)``; when the nearest is below NEAR_MM, u and v are
    not meaningful (and v_min > v_max is returned). The transform and the camera's parameters
    are read into locals first and the points go through one branch-free loop (:func:`_pixel`'s
    :func:`_distort` and :func:`_intrinsics`, so the same pixels to the bit): with nothing to reload
    after each store, the compiler vectorises it (0.3 us less per view-evaluation at 1/2 than
    reading the camera's array in the loop).
    """
    m = local.shape[1]
    m0, m1, m2, m3, m4, m5 = mt[0], mt[1], mt[2], mt[3], mt[4], mt[5]
    m6, m7, m8, m9, m10, m11 = mt[6], mt[7], mt[8], mt[9], mt[10], mt[11]
    fx, fy, cx, cy, skew = cam[0], cam[1], cam[2], cam[3], cam[4]
    k1, k2, p1, p2, k3 = cam[5], cam[6], cam[7], cam[8], cam[9]
    for i in range(m):
        lx, ly, lz = local[0, i], local[1, i], local[2, i]
        zc = m6 * lx + m7 * ly + m8 * lz + m11
        ad, bd = _distort(
            (m0 * lx + m1 * ly + m2 * lz + m9) / zc,
            (m3 * lx + m4 * ly + m5 * lz + m10) / zc,
            k1,
            k2,
            k3,
            p1,
            p2,
        )
        pts[0, i], pts[1, i] = _intrinsics(ad, bd, fx, fy, cx, cy, skew, f)
        pts[2, i] = zc
    near = np.inf
    vmin = np.inf
    vmax = -np.inf
    for i in range(m):
        near = min(near, pts[2, i])
        vmin = min(vmin, pts[1, i])
        vmax = max(vmax, pts[1, i])
    if near < NEAR_MM:
        return near, np.inf, -np.inf
    return near, vmin, vmax
