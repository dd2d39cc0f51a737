"""Read a Qualisys Track Manager calibration export (``.qca.txt``, XML) as cameras.

The file holds one ``<camera>`` element per camera under ``<cameras>``, named by its ``serial``
attribute, with

* ``<fov_video left top right bottom>``: the image window, inclusive sensor pixel bounds, so the
  image is ``right - left + 1`` by ``bottom - top + 1`` pixels;
* ``<transform x y z r11 ... r33>``: the camera centre in world millimetres (world z up) and the
  rotation ``M = [[r11, r12, r13], [r21, r22, r23], [r31, r32, r33]]`` from the world to a camera
  frame whose y and z axes are opposite to OpenCV's (x right, y up, looking along -z), so
  ``R = diag(1, -1, -1) @ M`` and ``t = -R @ centre``;
* ``<intrinsic>``: ``focalLengthU/V`` and ``centerPointU/V`` in 1/64 sensor pixels, the principal
  point counted from the sensor corner (``fov_video``'s ``left``/``top`` are subtracted), and
  ``radialDistortion1..3``, ``tangentalDistortion1..2`` (k1 k2 k3 p1 p2).

Lens coefficients: Pose2Sim's conversion to its TOML divides them by 64 as well as the pixel
values, and Pose2Sim triangulates with that TOML, so the default here does the same
(``distortion_divisor=64``): the cameras then equal those of Pose2Sim's TOML. Whether the
coefficients are meant to be divided was not established; ``distortion_divisor=1`` keeps them as
written. An optional ``video_resolution`` attribute of a camera (e.g. ``"720p"``) scales the
image window and intrinsics from the 1080-row sensor mode, as Pose2Sim reads it.

References
----------
.. [1] Qualisys AB, "Qualisys Track Manager user manual" (calibration export).
.. [2] D. Pagnon, M. Domalain and L. Reveret, "Pose2Sim: An open-source Python package for
   multiview markerless kinematics", JOSS 7(77), 2022 (its Qualisys calibration conversion).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from humantrack.camera.model import Camera
from humantrack.errors import CalibrationError

__all__ = ["QCA_UNITS", "read_qca"]

#: Qualisys stores sensor coordinates in 1/64 pixel.
QCA_UNITS = 64.0
_FLIP_YZ = np.diag([1.0, -1.0, -1.0])
_ROTATION_KEYS = tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_SENSOR_ROWS = 1080  # the sensor mode video_resolution is relative to


def _numbers(
    element: ET.Element | None, keys: tuple[str, ...], *, path: Path, camera: str, tag: str
) -> dict[str, float]:
    if element is None:
        raise CalibrationError(f"missing the <{tag}> element", path=path, camera=camera, field=tag)
    out = {}
    for key in keys:
        raw = element.get(key)
        try:
            value = float(raw) if raw is not None else None
        except ValueError:
            value = None
        if value is None or not np.isfinite(value):
            found = "nothing" if raw is None else repr(raw)
            raise CalibrationError(
                f"expected a finite number in attribute {key} of <{tag}>, found {found}",
                path=path,
                camera=camera,
                field=f"{tag}.{key}",
            )
        out[key] = value
    return out


def _resolution_scale(element: ET.Element, path: Path, camera: str) -> float:
    raw = element.get("video_resolution")
    if raw in (None, "", "N/A"):
        return 1.0
    m = re.fullmatch(r"\s*(\d+)\s*p?\s*", raw)
    if m is None or int(m.group(1)) == 0:
        raise CalibrationError(
            f"expected video_resolution like '1080p' or '720p', found {raw!r}",
            path=path,
            camera=camera,
            field="video_resolution",
        )
    return int(m.group(1)) / _SENSOR_ROWS


def _camera(element: ET.Element, path: Path, index: int, divisor: float) -> Camera:
    name = element.get("serial") or f"camera_{index + 1}"
    where = {"path": path, "camera": name}
    rotation = element.get("viewrotation", "0")
    if rotation.strip() not in ("0", ""):
        raise CalibrationError(
            f"viewrotation {rotation!r}: only cameras recorded without image rotation (0) are "
            "supported",
            field="viewrotation",
            **where,
        )
    scale = _resolution_scale(element, path, name)
    fov = _numbers(
        element.find("fov_video"), ("left", "top", "right", "bottom"), tag="fov_video", **where
    )
    width = (fov["right"] - fov["left"] + 1.0) * scale
    height = (fov["bottom"] - fov["top"] + 1.0) * scale
    if width < 1 or height < 1 or width != round(width) or height != round(height):
        raise CalibrationError(
            f"the image window is {width:g} x {height:g} pixels; expected whole positive sizes "
            "(right - left + 1, bottom - top + 1)",
            field="fov_video",
            **where,
        )
    keys = ("focalLengthU", "focalLengthV", "centerPointU", "centerPointV")
    lens = ("radialDistortion1", "radialDistortion2", "radialDistortion3")
    lens += ("tangentalDistortion1", "tangentalDistortion2")
    intr = _numbers(element.find("intrinsic"), keys + lens, tag="intrinsic", **where)
    fu = intr["focalLengthU"] / QCA_UNITS * scale
    fv = intr["focalLengthV"] / QCA_UNITS * scale
    cu = (intr["centerPointU"] / QCA_UNITS - fov["left"]) * scale
    cv = (intr["centerPointV"] / QCA_UNITS - fov["top"]) * scale
    K = np.array([[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]])
    k1, k2, k3, p1, p2 = (intr[k] / divisor for k in lens)
    dist = np.array([k1, k2, p1, p2, k3])
    pose = _numbers(
        element.find("transform"), ("x", "y", "z") + _ROTATION_KEYS, tag="transform", **where
    )
    M = np.array([pose[k] for k in _ROTATION_KEYS]).reshape(3, 3)
    R = _FLIP_YZ @ M
    centre = np.array([pose["x"], pose["y"], pose["z"]])
    try:
        return Camera(name, (int(round(width)), int(round(height))), K, dist, R, -R @ centre)
    except CalibrationError as e:  # not a rotation, a non-positive focal length
        field = {"R": "transform", "K": "intrinsic", "dist": "intrinsic"}.get(e.field, e.field)
        raise CalibrationError(e.message, field=field, **where) from None


def read_qca(path: str | Path, *, distortion_divisor: float = QCA_UNITS) -> list[Camera]:
    """Read a Qualisys calibration export (``.qca.txt``) as cameras in world millimetres.

    Parameters
    ----------
    path : str or Path
    distortion_divisor : float, default 64
        The lens coefficients are divided by this (Pose2Sim's convention, see the module
        notes); 1 keeps them as written.

    Returns
    -------
    list of Camera
        In the file's order, named by each camera's ``serial``; ``t`` in mm.

    Raises
    ------
    CalibrationError
        The file is not XML, holds no camera, a camera lacks an element or attribute or holds a
        value that is not a finite number, its rotation is not one, it was recorded rotated, or
        two cameras share a serial; naming the file, camera and attribute.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError("file not found", path=path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise CalibrationError(f"cannot be parsed as XML: {exc}", path=path) from None
    elements = root.findall("./cameras/camera")
    if not elements:
        raise CalibrationError(
            f"no camera: expected <cameras><camera ...> elements under <{root.tag}>", path=path
        )
    cams = [_camera(e, path, i, float(distortion_divisor)) for i, e in enumerate(elements)]
    names = [c.name for c in cams]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise CalibrationError("two cameras have this serial", path=path, camera=n)
    return cams
