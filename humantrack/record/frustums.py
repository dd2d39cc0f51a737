"""Log a rig's cameras to Rerun as frustums in 3-D (``humantrack check --rrd``).

Entity paths follow the rig, one entity per camera: ``<root>/<camera>`` holds the camera's pose
(``rr.Transform3D``, camera to world: translation = centre, rotation = ``R.T``) and
``<root>/<camera>/image`` its ``rr.Pinhole`` (intrinsics, resolution, OpenCV's RDF axes), which
the viewer draws as a frustum. Rerun's pinhole has no lens distortion: overlays are drawn with
our own camera model elsewhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from humantrack.camera import Camera, floor_grid

__all__ = ["log_camera", "log_camera_frustums", "record_check"]


def log_camera(
    rec: rr.RecordingStream,
    entity: str,
    cam: Camera,
    frustum_mm: float,
    image: str | None = None,
) -> None:
    """Log one camera, static: its pose at ``entity`` (world from camera) and its pinhole
    (our K, image size, OpenCV's right-down-forward axes) at ``image`` (default
    ``<entity>/image``), with the image plane drawn ``frustum_mm`` in front of the centre."""
    rec.log(entity, rr.Transform3D(translation=cam.center, mat3x3=cam.R.T), static=True)
    rec.log(
        f"{entity}/image" if image is None else image,
        rr.Pinhole(
            image_from_camera=cam.K,
            resolution=[cam.width, cam.height],
            camera_xyz=rr.ViewCoordinates.RDF,
            image_plane_distance=frustum_mm,
        ),
        static=True,
    )


def log_camera_frustums(
    rec: rr.RecordingStream,
    cameras: Sequence[Camera],
    *,
    root: str = "world",
    frustum_mm: float = 300.0,
    images: dict[str, np.ndarray] | None = None,
) -> list[str]:
    """Log every camera's pose and pinhole (static), and optionally one image per camera.

    Parameters
    ----------
    rec : rerun.RecordingStream
    cameras : sequence of Camera
    root : str, default "world"
        Parent entity (world coordinates in mm, z up).
    frustum_mm : float, default 300
        Depth at which the viewer draws the image plane.
    images : dict of str to (H, W, 3) uint8 ndarray, optional
        An RGB image per camera name, logged under the pinhole (JPEG-compressed).

    Returns
    -------
    list of str
        The camera entity paths.
    """
    paths = []
    for cam in cameras:
        entity = f"{root}/{cam.name}"
        log_camera(rec, entity, cam, frustum_mm)
        if images and cam.name in images:
            rec.log(
                f"{entity}/image", rr.Image(images[cam.name]).compress(jpeg_quality=75), static=True
            )
        paths.append(entity)
    return paths


def record_check(report: Any, path: str | Path) -> Path:
    """Write a ``humantrack check`` report as a recording: frustums with the overlay images,
    the capture-volume centre and the floor grid, all static.

    Parameters
    ----------
    report : humantrack.jobs.check.CheckReport
    path : str or Path
        The ``.rrd`` file to write.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("humantrack_check")
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    images = {c.name: c.overlay for c in report.cameras if c.overlay is not None}
    log_camera_frustums(rec, report.calibration, images=images)
    rec.log(
        "world/centre", rr.Points3D([report.centre], radii=30.0, colors=[(255, 0, 0)]), static=True
    )
    rec.log(
        "world/floor",
        rr.LineStrips3D(list(floor_grid(report.centre)), colors=[(0, 180, 255)]),
        static=True,
    )
    rec.flush()
    return path
