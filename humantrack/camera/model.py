"""Calibrated pinhole camera with Bouguet/OpenCV lens distortion.

The camera model every other component projects through: the likelihood renders the body model
into each view with :meth:`Camera.project`, and the 3D overlays and initialisation cast rays with
:meth:`Camera.backproject`. The model is the one of Bouguet's Camera Calibration Toolbox, which
is also OpenCV's 5-coefficient model and the HumanEva toolbox's:

.. math::

    X_c = R X_w + t, \\quad x' = X_c / Z_c, \\quad y' = Y_c / Z_c, \\quad r^2 = x'^2 + y'^2

    x'' = x' (1 + k_1 r^2 + k_2 r^4 + k_3 r^6) + 2 p_1 x' y' + p_2 (r^2 + 2 x'^2)

    y'' = y' (1 + k_1 r^2 + k_2 r^4 + k_3 r^6) + p_1 (r^2 + 2 y'^2) + 2 p_2 x' y'

    u = f_x (x'' + \\alpha y'') + c_x, \\quad v = f_y y'' + c_y

with ``alpha = K[0, 1] / fx`` (Bouguet's ``alpha_c``). Conventions: world in millimetres with z
up, camera frame x right, y down, z forward, pixel centres at integer ``(u, v) = (col, row)``.

References
----------
.. [1] J.-Y. Bouguet, "Camera Calibration Toolbox for Matlab", page "Description of the
   calibration parameters" (``calib_doc/htmls/parameters.html``), Caltech.
.. [2] OpenCV, "Camera Calibration and 3D Reconstruction" (``cv::projectPoints``,
   ``cv::undistortPoints``, ``cv::Rodrigues``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humantrack.errors import CalibrationError, InputError

__all__ = [
    "Camera",
    "ROTATION_TOLERANCE",
    "matrix_to_rodrigues",
    "rodrigues_to_matrix",
    "validate_camera",
]

#: Largest accepted ``max |R R^T - I|`` for a rotation matrix.
ROTATION_TOLERANCE = 1e-6

# Newton iterations of the distortion inverse: quadratic convergence reaches the residual
# tolerance in 3-5 steps for mild distortion; points still above _UNDISTORT_FAIL afterwards lie
# where the lens polynomial folds over and are returned as NaN.
_UNDISTORT_MAX_ITER = 20
_UNDISTORT_TOL = 1e-14
_UNDISTORT_FAIL = 1e-9

Float64Array = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# Rotations
# --------------------------------------------------------------------------------------------


def rodrigues_to_matrix(rvec: ArrayLike) -> Float64Array:
    """Rotation matrix of a Rodrigues (axis times angle) vector.

    Parameters
    ----------
    rvec : (3,) array_like
        Rotation axis times angle in radians.

    Returns
    -------
    R : (3, 3) ndarray
        ``I + sin(th)/th [r]x + (1 - cos(th))/th^2 [r]x^2``, as ``cv2.Rodrigues``.
    """
    r = np.asarray(rvec, dtype=np.float64).reshape(3)
    theta2 = float(r @ r)
    theta = np.sqrt(theta2)
    if theta < 1e-4:  # series; truncation error below theta^4 / 120 < 1e-18
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        a = np.sin(theta) / theta
        b = (1.0 - np.cos(theta)) / theta2
    h = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return np.eye(3) + a * h + b * (h @ h)


def matrix_to_rodrigues(R: ArrayLike) -> Float64Array:
    """Rodrigues vector of a rotation matrix (inverse of :func:`rodrigues_to_matrix`).

    Accurate at every angle: near pi the axis comes from the symmetric part of ``R``.

    Parameters
    ----------
    R : (3, 3) array_like
        A rotation matrix (orthonormal, determinant +1; not checked here).

    Returns
    -------
    rvec : (3,) ndarray
        Axis times angle, angle in [0, pi].
    """
    R = np.asarray(R, dtype=np.float64).reshape(3, 3)
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin(th) axis
    s = float(np.linalg.norm(v))
    theta = float(np.arctan2(s, c))
    if theta < 1e-4:
        return v * (1.0 + theta * theta / 6.0)  # theta / sin(theta), series
    if c > -0.5:  # theta < 2 pi / 3: sin(theta) is large enough to divide by
        return v * (theta / s)
    B = 0.5 * (R + R.T) - c * np.eye(3)  # = (1 - cos(theta)) axis axis^T
    j = int(np.argmax(np.diag(B)))
    axis = B[:, j] / np.sqrt(B[j, j] * (1.0 - c))
    if axis @ v < 0.0:
        axis = -axis
    return theta * axis


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _float_array(value: Any, shape: tuple[int, ...], err: Callable[..., Exception]) -> Float64Array:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise err(f"expected numbers of shape {shape}, found {value!r}") from None
    if a.shape != shape:
        raise err(f"expected shape {shape}, found shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise err(f"holds non-finite values: {a.tolist()}")
    return a


def _image_size(value: Any, err: Callable[..., Exception]) -> tuple[int, int]:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.array([])
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
        raise err(f"expected (width, height) as 2 whole numbers of pixels, found {value!r}")
    if np.any(a <= 0):
        raise err(f"width and height must be positive, found {value!r}")
    return int(a[0]), int(a[1])


def _check_intrinsics(K: Float64Array, err: Callable[..., Exception]) -> None:
    if K[0, 0] <= 0.0 or K[1, 1] <= 0.0:
        fx, fy = float(K[0, 0]), float(K[1, 1])
        raise err(f"focal lengths must be positive, found fx = {fx!r}, fy = {fy!r}")
    if np.any(np.abs([K[1, 0], K[2, 0], K[2, 1], K[2, 2] - 1.0]) > 1e-9):
        raise err(
            "expected an intrinsic matrix [[fx, skew, cx], [0, fy, cy], [0, 0, 1]], "
            f"found {K.tolist()}"
        )


def _check_rotation(R: Float64Array, err: Callable[..., Exception]) -> None:
    off = float(np.max(np.abs(R @ R.T - np.eye(3))))
    if off > ROTATION_TOLERANCE:
        raise err(
            f"rotation matrix is not orthonormal: max |R R^T - I| = {off:.3g} "
            f"(tolerance {ROTATION_TOLERANCE:g}); found {R.tolist()}"
        )
    det = float(np.linalg.det(R))
    if det < 0.0:
        raise err(
            f"rotation matrix has determinant {det:.6f}, expected +1 (a reflection: is one axis "
            "flipped, or is the matrix of a left-handed frame?)"
        )


def _checked_fields(
    name: Any, size: Any, K: Any, dist: Any, R: Any, t: Any, path: Path | None
) -> tuple[str, tuple[int, int], Float64Array, Float64Array, Float64Array, Float64Array]:
    def err(field: str) -> Callable[[str], CalibrationError]:
        return partial(CalibrationError, path=path, camera=str(name), field=field)

    if not isinstance(name, str) or not name:
        raise err("name")(f"camera name must be a non-empty string, found {name!r}")
    size = _image_size(size, err("size"))
    K = _float_array(K, (3, 3), err("K"))
    _check_intrinsics(K, err("K"))
    dist = _float_array(dist, (5,), err("dist"))
    R = _float_array(R, (3, 3), err("R"))
    _check_rotation(R, err("R"))
    t = _float_array(t, (3,), err("t"))
    return name, size, K, dist, R, t


def validate_camera(cam: Any, path: str | Path | None = None) -> None:
    """Check a camera's fields and raise an error naming the camera and field that is wrong.

    :class:`Camera` runs these checks on construction; call this to check any object with
    ``name, size, K, dist, R, t`` attributes before building one, or to attach a file name.

    Parameters
    ----------
    cam : Camera or object with attributes ``name, size, K, dist, R, t``
        ``size`` (width, height) positive whole pixels; ``K`` (3, 3) upper triangular with
        ``K[2, 2] = 1`` and positive focal lengths; ``dist`` (5,); ``R`` (3, 3) orthonormal with
        determinant +1 (tolerance :data:`ROTATION_TOLERANCE`); ``t`` (3,); all finite.
    path : str or Path, optional
        File the camera was read from, named in the error.

    Raises
    ------
    CalibrationError
        With ``path``, ``camera`` and ``field`` set.
    """
    _checked_fields(
        cam.name, cam.size, cam.K, cam.dist, cam.R, cam.t, None if path is None else Path(path)
    )


def _last_dim(x: ArrayLike, n: int, what: str) -> Float64Array:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != n:
        raise InputError(f"{what} must have shape (..., {n}), found shape {a.shape}")
    return a


# --------------------------------------------------------------------------------------------
# Camera
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: pinhole intrinsics, Bouguet/OpenCV distortion and a world pose.

    Parameters
    ----------
    name : str
        Camera name, e.g. ``"C1"``.
    size : tuple of int
        Image (width, height) in pixels.
    K : (3, 3) array_like
        ``[[fx, skew, cx], [0, fy, cy], [0, 0, 1]]`` in pixels; ``skew = alpha_c * fx``.
    dist : (5,) array_like
        Distortion ``k1, k2, p1, p2, k3`` (Bouguet's ``kc``, OpenCV's order).
    R : (3, 3) array_like
        World-to-camera rotation, ``X_cam = R @ X_world + t``.
    t : (3,) array_like
        World-to-camera translation in mm.

    Notes
    -----
    Arrays are copied to read-only float64 and every field is checked as in
    :func:`validate_camera`, so a ``Camera`` always holds a usable calibration. Cameras compare
    by identity; use :func:`dataclasses.replace` to derive a changed copy.
    """

    name: str
    size: tuple[int, int]
    K: Float64Array
    dist: Float64Array
    R: Float64Array
    t: Float64Array

    def __post_init__(self) -> None:
        fields = _checked_fields(self.name, self.size, self.K, self.dist, self.R, self.t, None)
        for key, value in zip(("name", "size", "K", "dist", "R", "t"), fields, strict=True):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, key, value)

    @classmethod
    def from_rodrigues(
        cls,
        name: str,
        size: tuple[int, int],
        K: ArrayLike,
        dist: ArrayLike,
        rvec: ArrayLike,
        t: ArrayLike,
    ) -> Camera:
        """Build a camera whose rotation is given as a Rodrigues vector ``rvec`` (3,), radians."""
        r = np.asarray(rvec, dtype=np.float64)
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise CalibrationError(
                f"expected a finite Rodrigues vector of 3 numbers, found {rvec!r}",
                camera=name,
                field="rvec",
            )
        return cls(name, size, K, dist, rodrigues_to_matrix(r), t)

    # ---------------------------------------------------------------- properties

    @property
    def width(self) -> int:
        """Image width in pixels."""
        return self.size[0]

    @property
    def height(self) -> int:
        """Image height in pixels."""
        return self.size[1]

    @property
    def fx(self) -> float:
        """Horizontal focal length in pixels."""
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        """Vertical focal length in pixels."""
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        """Principal point column in pixels."""
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        """Principal point row in pixels."""
        return float(self.K[1, 2])

    @property
    def skew(self) -> float:
        """``K[0, 1]`` in pixels (Bouguet's ``alpha_c * fx``)."""
        return float(self.K[0, 1])

    @property
    def center(self) -> Float64Array:
        """(3,) camera centre in world coordinates, mm: ``-R.T @ t``."""
        return -self.R.T @ self.t

    @property
    def optical_axis(self) -> Float64Array:
        """(3,) unit viewing direction (camera +z) in world coordinates."""
        return self.R[2].copy()

    @property
    def rvec(self) -> Float64Array:
        """(3,) Rodrigues vector of ``R``."""
        return matrix_to_rodrigues(self.R)

    @property
    def P(self) -> Float64Array:
        """(3, 4) linear projection ``K [R | t]`` (ignores distortion)."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    # ---------------------------------------------------------------- geometry

    def world_to_camera(self, X: ArrayLike) -> Float64Array:
        """Transform world points to the camera frame.

        Parameters
        ----------
        X : (..., 3) array_like
            World points, mm.

        Returns
        -------
        X_cam : (..., 3) ndarray
            ``R @ X + t`` (x right, y down, z forward), mm.
        """
        X = _last_dim(X, 3, "X")
        return X @ self.R.T + self.t

    def _distort(self, x: Float64Array, y: Float64Array) -> tuple[Float64Array, Float64Array]:
        k1, k2, p1, p2, k3 = self.dist
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xy2 = 2.0 * x * y
        xd = x * radial + p1 * xy2 + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + p2 * xy2
        return xd, yd

    def project(
        self, X: ArrayLike, return_depth: bool = False
    ) -> Float64Array | tuple[Float64Array, Float64Array]:
        """Project world points to pixels, with lens distortion.

        Agrees with ``cv2.projectPoints`` (which ignores ``K[0, 1]``) when ``skew == 0``.

        Parameters
        ----------
        X : (..., 3) array_like
            World points, mm.
        return_depth : bool, default False
            Also return each point's depth ``Z_cam``.

        Returns
        -------
        uv : (..., 2) ndarray
            Pixel coordinates ``(u, v) = (col, row)``. Meaningless where ``depth <= 0`` (behind
            the camera; infinite or NaN at depth 0): check the depth before using them.
        depth : (...,) ndarray
            Only if ``return_depth``: ``Z_cam`` in mm, positive in front of the camera.
        """
        Xc = self.world_to_camera(X)
        z = Xc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xd, yd = self._distort(Xc[..., 0] / z, Xc[..., 1] / z)
        K = self.K
        uv = np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=-1)
        return (uv, z) if return_depth else uv

    def undistort_normalized(self, uv: ArrayLike) -> Float64Array:
        """Pixels to undistorted normalised coordinates (inverse of the lens model).

        Like ``cv2.undistortPoints`` without ``R`` and ``P``, but solved by Newton's method to
        machine precision (residual below 1e-14) instead of OpenCV's default 5 fixed-point steps.

        Parameters
        ----------
        uv : (..., 2) array_like
            Pixel coordinates ``(u, v) = (col, row)``.

        Returns
        -------
        xy : (..., 2) ndarray
            ``(X/Z, Y/Z)`` of the rays through the pixels. NaN where the distortion cannot be
            inverted (Newton does not converge: beyond the radius where the lens polynomial
            folds over, far outside the calibrated image).
        """
        uv = _last_dim(uv, 2, "uv")
        K = self.K
        yd = (uv[..., 1] - K[1, 2]) / K[1, 1]
        xd = (uv[..., 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        if not np.any(self.dist):
            return np.stack([xd, yd], axis=-1)
        k1, k2, p1, p2, k3 = self.dist
        x, y = xd.copy(), yd.copy()
        for _ in range(_UNDISTORT_MAX_ITER):
            fx_, fy_ = self._distort(x, y)
            rx, ry = fx_ - xd, fy_ - yd
            res = np.maximum(np.abs(rx), np.abs(ry))
            if np.all((res < _UNDISTORT_TOL) | ~np.isfinite(res)):
                break
            # Jacobian of the distortion map at (x, y).
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            g = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
            a = radial + 2.0 * x * x * g + 2.0 * p1 * y + 6.0 * p2 * x
            b = 2.0 * x * y * g + 2.0 * p1 * x + 2.0 * p2 * y
            d = radial + 2.0 * y * y * g + 6.0 * p1 * y + 2.0 * p2 * x
            with np.errstate(divide="ignore", invalid="ignore"):
                det = a * d - b * b
                x = x - (d * rx - b * ry) / det
                y = y - (a * ry - b * rx) / det
        fx_, fy_ = self._distort(x, y)
        res = np.maximum(np.abs(fx_ - xd), np.abs(fy_ - yd))
        bad = ~(res < _UNDISTORT_FAIL)
        out = np.stack([x, y], axis=-1)
        out[bad] = np.nan
        return out

    def backproject(self, uv: ArrayLike) -> tuple[Float64Array, Float64Array]:
        """Rays in the world through pixels.

        Parameters
        ----------
        uv : (..., 2) array_like
            Pixel coordinates ``(u, v) = (col, row)``.

        Returns
        -------
        origins : (..., 3) ndarray
            The camera centre, mm, repeated.
        directions : (..., 3) ndarray
            Unit direction of each ray in world coordinates (towards the scene).
        """
        xy = self.undistort_normalized(uv)
        d_cam = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        d = d_cam @ self.R  # R.T @ d_cam for every point
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        origins = np.broadcast_to(self.center, d.shape).copy()
        return origins, d

    def in_image(self, uv: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """Whether pixels fall in the image, ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.

        Parameters
        ----------
        uv : (..., 2) array_like
            Pixel coordinates ``(u, v)``.
        margin : float, default 0
            Required distance from the border in pixels.

        Returns
        -------
        inside : (...,) ndarray of bool
            False for NaN coordinates.
        """
        uv = _last_dim(uv, 2, "uv")
        lo = -0.5 + margin
        return (
            (uv[..., 0] >= lo)
            & (uv[..., 0] <= self.width - 0.5 - margin)
            & (uv[..., 1] >= lo)
            & (uv[..., 1] <= self.height - 0.5 - margin)
        )

    def scaled(self, factor: int) -> Camera:
        """The camera of the image downscaled by an integer factor (block averaging).

        Pixel ``(r, c)`` of the downscaled image covers full-resolution columns
        ``[f c, f c + f)`` (rows likewise), so its centre is at full-resolution
        ``u = f c + (f - 1) / 2``, i.e. ``u_s = (u - (f - 1) / 2) / f``; this matches
        ``cv2.resize(img, (W // f, H // f), interpolation=cv2.INTER_AREA)``. Distortion, which
        acts on normalised coordinates, is unchanged.

        Parameters
        ----------
        factor : int
            Downscale factor f >= 1 (1, 2 and 4 are used by the pyramid).

        Returns
        -------
        Camera
            Same name and pose; size ``(W // f, H // f)``; ``fx, fy, skew`` divided by f;
            ``c_s = (c - (f - 1) / 2) / f``.
        """
        if isinstance(factor, bool) or not isinstance(factor, int | np.integer) or factor < 1:
            raise InputError(f"scale factor must be a positive integer, found {factor!r}")
        f = int(factor)
        if f == 1:
            return self
        off = (f - 1) / 2.0
        K = self.K / f
        K[0, 2] = (self.K[0, 2] - off) / f
        K[1, 2] = (self.K[1, 2] - off) / f
        K[2, 2] = 1.0
        return Camera(self.name, (self.width // f, self.height // f), K, self.dist, self.R, self.t)
