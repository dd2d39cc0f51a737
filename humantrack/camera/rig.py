"""The default camera rig, modelled on HumanEva-II's studio, and a look-at camera helper.

HumanEva-II has 4 hardware-synchronised colour cameras of 656 x 490 pixels around a capture area
of about 3 m x 2 m. Its calibration files are not redistributed here, so
:func:`humaneva_like_rig` builds a rig of the same kind from stated numbers: every camera sees a
1.8 m person anywhere on the area, which is what the tracker's tests and synthetic sequences
need.

References
----------
.. [1] L. Sigal, A. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from humantrack.camera.model import Camera
from humantrack.errors import CalibrationError

__all__ = [
    "BENCHMARK_RIGS",
    "CAPTURE_AREA_MM",
    "DESIGN_VOLUME_MM",
    "RIG_IMAGE_SIZE",
    "benchmark_rig",
    "capture_centre",
    "floor_grid",
    "humaneva_like_rig",
    "look_at",
]

#: HumanEva-II image (width, height) in pixels.
RIG_IMAGE_SIZE = (656, 490)

#: Capture area on the floor, centred at the world origin: x in [-1500, 1500], y in
#: [-1000, 1000] (mm).
CAPTURE_AREA_MM = ((-1500.0, 1500.0), (-1000.0, 1000.0))

#: Volume every camera of :func:`humaneva_like_rig` sees with at least 5 px to spare (mm): the
#: capture area grown by 250 mm on every side (half a shoulder width plus arm swing of a person
#: whose feet are on the area's edge) and from the floor to 1900 mm (a 1.8 m person plus 100 mm
#: for hair and the flight phase of a jog).
DESIGN_VOLUME_MM = ((-1750.0, 1750.0), (-1250.0, 1250.0), (0.0, 1900.0))

# Every camera aims at the middle of a standing person's height above the area's centre.
_TARGET_MM = (0.0, 0.0, 900.0)

# One row per camera: name, centre (mm), focal length fx (px), fy / fx, principal point offset
# from the image centre (px), distortion k1 k2 p1 p2 k3.
#
# * Centres: one camera beyond each corner of the area, 4.31-4.39 m from the centre horizontally
#   (cameras around the walls of a studio room), 2.45-2.60 m high (wall mounts),
#   azimuths 38, 136, 217 and 313 degrees, so no two cameras are exactly opposite (opposite
#   cameras see mirrored silhouettes and add little).
# * Focal lengths: for each camera the largest fx for which every point of DESIGN_VOLUME_MM
#   (its surface sampled every 50 mm) projects, with this row's distortion, at least 5 px
#   inside the image, found by bisection, then rounded down to a multiple of 5 px; the
#   bisection gave 458.4, 451.0, 452.4 and 473.9 px. The binding point is the floor corner
#   nearest the camera (bottom of the image); the top and sides keep 85-145 px to spare, as the
#   cameras aim at 900 mm. A 1.8 m person at the centre is then about 165 px tall; horizontal
#   field of view 70-72 degrees.
# * fy / fx: pixel aspect a few parts in a thousand from 1, as calibrated real cameras show.
# * Principal points: within 4 px of the image centre ((W - 1) / 2, (H - 1) / 2) =
#   (327.5, 244.5).
# * Distortion: mild barrel (k1 -0.08 to -0.12 with a small positive k2), as for a short
#   focal-length C-mount lens; tangential terms of 1e-4 (a slightly decentred lens); k3 = 0.
#   At the image corner (undistorted normalised radius about 1) the radial term moves a point
#   inwards by 7-9 %; the lens map stays one-to-one there (its radial derivative is >= 0.78).
# fmt: off
_CAMERAS = (
    ("C1", (3400, 2700, 2500), 455.0, 1.0015, (3.1, -2.4), (-0.10, 0.020, 2e-4, -1e-4, 0.0)),
    ("C2", (-3100, 3000, 2550), 450.0, 0.9985, (-2.2, 1.8), (-0.08, 0.010, -1.5e-4, 1e-4, 0.0)),
    ("C3", (-3500, -2600, 2450), 450.0, 1.0020, (1.4, 3.0), (-0.12, 0.030, 1e-4, 2e-4, 0.0)),
    ("C4", (3000, -3200, 2600), 470.0, 0.9990, (-3.6, -1.2), (-0.09, 0.015, -2e-4, -1.5e-4, 0.0)),
)
# fmt: on


def look_at(
    name: str,
    position: ArrayLike,
    target: ArrayLike,
    up: ArrayLike = (0.0, 0.0, 1.0),
    *,
    size: tuple[int, int] = RIG_IMAGE_SIZE,
    focal: float | tuple[float, float] = 500.0,
    principal_point: tuple[float, float] | None = None,
    skew: float = 0.0,
    dist: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0),
) -> Camera:
    """A camera at ``position`` whose optical axis passes through ``target``, without roll.

    Parameters
    ----------
    name : str
        Camera name.
    position : (3,) array_like
        Camera centre in the world, mm.
    target : (3,) array_like
        World point on the optical axis, mm.
    up : (3,) array_like, default (0, 0, 1)
        World direction that appears upwards in the image (camera -y lies in the plane of the
        optical axis and ``up``).
    size : tuple of int, default (656, 490)
        Image (width, height), px.
    focal : float or (float, float), default 500
        ``fx`` (and ``fy``, the same if one number), px.
    principal_point : (float, float), optional
        ``(cx, cy)``; default the image centre ``((W - 1) / 2, (H - 1) / 2)``.
    skew : float, default 0
        ``K[0, 1]``, px.
    dist : (5,) array_like, default no distortion
        ``k1 k2 p1 p2 k3``.

    Returns
    -------
    Camera
        Rows of ``R``: camera x (right) ``= forward x up``, y (down) ``= forward x right``,
        z (forward); ``t = -R @ position``.

    Raises
    ------
    CalibrationError
        ``target`` equals ``position``, or the viewing direction is parallel to ``up``.
    """
    c = np.asarray(position, dtype=np.float64).reshape(3)
    z = np.asarray(target, dtype=np.float64).reshape(3) - c
    n = np.linalg.norm(z)
    if not n > 0.0:
        raise CalibrationError("target equals the camera position", camera=name, field="target")
    z /= n
    x = np.cross(z, np.asarray(up, dtype=np.float64).reshape(3))
    n = np.linalg.norm(x)
    if not n > 1e-9:
        raise CalibrationError(
            "the viewing direction is parallel to 'up': choose another up vector",
            camera=name,
            field="up",
        )
    x /= n
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    fx, fy = (focal, focal) if np.ndim(focal) == 0 else focal
    w, h = size
    cx, cy = ((w - 1) / 2.0, (h - 1) / 2.0) if principal_point is None else principal_point
    K = np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    return Camera(name, (int(w), int(h)), K, np.asarray(dist, dtype=np.float64), R, -R @ c)


def humaneva_like_rig() -> list[Camera]:
    """The default 4-camera studio rig, like HumanEva-II's.

    Cameras ``"C1"``-``"C4"``, 656 x 490 px, one beyond each corner of the 3 m x 2 m capture
    area :data:`CAPTURE_AREA_MM` (floor z = 0, centred at the origin), 2.45-2.60 m high, each
    aimed at (0, 0, 900) mm, focal lengths 450-470 px, mild barrel distortion. Every point of
    :data:`DESIGN_VOLUME_MM` (the area grown by 250 mm, floor to 1.9 m) is at least 5 px inside
    every image, so a 1.8 m person anywhere on the area is fully in view of all 4 cameras. The
    numbers and how they were chosen are listed beside ``_CAMERAS`` in this module.

    Returns
    -------
    cameras : list of Camera
        ``[C1, C2, C3, C4]``; the same every call.
    """
    w, h = RIG_IMAGE_SIZE
    cams = []
    for name, centre, fx, aspect, (dx, dy), dist in _CAMERAS:
        cams.append(
            look_at(
                name,
                centre,
                _TARGET_MM,
                focal=(fx, fx * aspect),
                principal_point=((w - 1) / 2.0 + dx, (h - 1) / 2.0 + dy),
                dist=dist,
            )
        )
    return cams


def capture_centre(cameras: list[Camera]) -> np.ndarray:
    """(3,) point nearest (least squares) to every camera's optical axis, mm.

    With one camera (or parallel axes) the point 3 m along the first camera's axis.
    """
    A, b = np.zeros((3, 3)), np.zeros(3)
    for cam in cameras:
        d = cam.optical_axis
        P = np.eye(3) - np.outer(d, d)
        A += P
        b += P @ cam.center
    if len(cameras) < 2 or np.linalg.cond(A) > 1e8:
        return cameras[0].center + 3000.0 * cameras[0].optical_axis
    return np.linalg.solve(A, b)


def floor_grid(centre: np.ndarray, half_mm: float = 2000.0, step_mm: float = 500.0) -> np.ndarray:
    """(L, S, 3) polylines of a floor grid (z = 0) around ``centre``'s foot point, S samples
    per line (so that lens distortion bends them as it should)."""
    cx, cy = float(centre[0]), float(centre[1])
    ticks = np.arange(-half_mm, half_mm + 1e-9, step_mm)
    s = np.linspace(-half_mm, half_mm, 24)
    lines = []
    for t in ticks:
        lines.append(np.stack([cx + np.full_like(s, t), cy + s, np.zeros_like(s)], axis=1))
        lines.append(np.stack([cx + s, cy + np.full_like(s, t), np.zeros_like(s)], axis=1))
    return np.array(lines)


# Rigs that are not the default ring, for the automatic start's benchmark. Every camera is
# 4.3 m from the area's centre horizontally unless said otherwise; its focal length is the
# largest (in whole pixels, found by bisection with its own lens) that keeps a probe volume at
# least 5 px inside the image: DESIGN_VOLUME_MM, or for the narrow cameras of "three_cameras"
# the walk's path (x -900..900 mm grown by 250 mm, y -400..400 mm, floor to 1.9 m).
_PATH_VOLUME_MM = ((-1150.0, 1150.0), (-650.0, 650.0), (0.0, 1900.0))

#: Names of :func:`benchmark_rig`, with what each one tests.
BENCHMARK_RIGS: dict[str, str] = {
    "three_cameras": "3 cameras of 640 x 480 px, in front of, behind and beside the walk "
    "(front and back see mirrored silhouettes: a loose 3-view hull)",
    "uneven_heights": "4 cameras at 0.9, 1.6, 2.6 and 3.4 m, azimuths of the default ring",
    "distorted_lens": "the default ring with C2's lens strongly barrel-distorted "
    "(k1 = -0.32, k2 = 0.06: a point of the image corner is moved 39 % of its radius inwards)",
    "off_centre": "the default ring with C3 aimed 2.3 m to the side of the centre: the person "
    "walks along the edge of its view",
}


def _volume_surface(volume: tuple[tuple[float, float], ...], step: float = 100.0) -> np.ndarray:
    """(N, 3) points on the surface of an axis-aligned box, about ``step`` mm apart."""
    axes = [np.linspace(lo, hi, max(int(np.ceil((hi - lo) / step)), 1) + 1) for lo, hi in volume]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    lows = np.array([lo for lo, _ in volume])
    highs = np.array([hi for _, hi in volume])
    on_face = np.any(np.isclose(grid, lows) | np.isclose(grid, highs), axis=1)
    return grid[on_face]


def _fitted_camera(
    name: str,
    position: ArrayLike,
    target: ArrayLike,
    size: tuple[int, int],
    dist: ArrayLike,
    volume: tuple[tuple[float, float], ...],
) -> Camera:
    """:func:`look_at` with the largest whole-pixel focal length that keeps ``volume`` 5 px
    inside the image (bisection; the lens map must stay one-to-one over the image)."""
    points = _volume_surface(volume)

    def fits(fx: float) -> bool:
        cam = look_at(name, position, target, size=size, focal=fx, dist=dist)
        uv, depth = cam.project(points, return_depth=True)
        return bool(np.all(depth > 0) and np.all(cam.in_image(uv, margin=5.0)))

    lo, hi = 50.0, 3000.0
    if not fits(lo):
        raise CalibrationError("no focal length shows the probe volume", camera=name)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return look_at(name, position, target, size=size, focal=float(np.floor(lo)), dist=dist)


def _ring_position(azimuth_deg: float, height: float, radius: float = 4300.0) -> np.ndarray:
    a = np.deg2rad(azimuth_deg)
    return np.array([radius * np.cos(a), radius * np.sin(a), height])


def benchmark_rig(name: str) -> list[Camera]:
    """One of the named rigs of :data:`BENCHMARK_RIGS` (the same every call).

    Parameters
    ----------
    name : str
        ``"three_cameras"``, ``"uneven_heights"``, ``"distorted_lens"`` or ``"off_centre"``.

    Returns
    -------
    cameras : list of Camera
        Even image sizes (the studio's video needs them), floor z = 0, the default
        :data:`CAPTURE_AREA_MM` in front of them.

    Raises
    ------
    CalibrationError
        An unknown name.
    """
    if name == "three_cameras":
        mild = (-0.08, 0.01, 0.0, 0.0, 0.0)
        rows = (("C1", 0.0, 2500.0), ("C2", 180.0, 2500.0), ("C3", 90.0, 2500.0))
        return [
            _fitted_camera(
                cam, _ring_position(az, h), _TARGET_MM, (640, 480), mild, _PATH_VOLUME_MM
            )
            for cam, az, h in rows
        ]
    ring = humaneva_like_rig()
    if name == "uneven_heights":
        heights = (900.0, 1600.0, 2600.0, 3400.0)
        return [
            _fitted_camera(
                cam.name,
                np.array([cam.center[0], cam.center[1], h]),
                _TARGET_MM,
                RIG_IMAGE_SIZE,
                cam.dist,
                DESIGN_VOLUME_MM,
            )
            for cam, h in zip(ring, heights, strict=True)
        ]
    if name == "distorted_lens":
        c2 = ring[1]
        strong = (-0.32, 0.06, 0.0, 0.0, 0.0)
        ring[1] = _fitted_camera(
            "C2", c2.center, _TARGET_MM, RIG_IMAGE_SIZE, strong, DESIGN_VOLUME_MM
        )
        return ring
    if name == "off_centre":
        c3 = ring[2]
        side = np.cross(c3.optical_axis, (0.0, 0.0, 1.0))
        side /= np.linalg.norm(side)
        target = np.asarray(_TARGET_MM) + 2300.0 * side
        ring[2] = look_at("C3", c3.center, target, focal=(c3.fx, c3.fy), dist=c3.dist)
        return ring
    raise CalibrationError(
        f"unknown rig {name!r}; expected one of {', '.join(BENCHMARK_RIGS)}", field="rig"
    )
