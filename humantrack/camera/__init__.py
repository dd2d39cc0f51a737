"""Cameras: the calibrated camera model, calibration file formats and the default rig.

Conventions: world in millimetres with z up; camera frame x right, y down, z forward with
``X_cam = R @ X_world + t``; pixel centres at integer ``(u, v) = (col, row)``.
"""

from humantrack.camera.calibration_io import (
    HUMANEVA_II_SIZE,
    read_calibration_toml,
    read_humaneva_cal,
    write_calibration_toml,
    write_humaneva_cal,
)
from humantrack.camera.model import (
    ROTATION_TOLERANCE,
    Camera,
    matrix_to_rodrigues,
    rodrigues_to_matrix,
    validate_camera,
)
from humantrack.camera.qualisys import read_qca
from humantrack.camera.resizing import camera_at_size, resize_frame, working_size
from humantrack.camera.rig import (
    CAPTURE_AREA_MM,
    DESIGN_VOLUME_MM,
    RIG_IMAGE_SIZE,
    capture_centre,
    floor_grid,
    humaneva_like_rig,
    look_at,
)

__all__ = [
    "CAPTURE_AREA_MM",
    "Camera",
    "DESIGN_VOLUME_MM",
    "HUMANEVA_II_SIZE",
    "RIG_IMAGE_SIZE",
    "ROTATION_TOLERANCE",
    "camera_at_size",
    "capture_centre",
    "floor_grid",
    "humaneva_like_rig",
    "look_at",
    "matrix_to_rodrigues",
    "read_calibration_toml",
    "read_humaneva_cal",
    "read_qca",
    "write_calibration_toml",
    "write_humaneva_cal",
    "resize_frame",
    "rodrigues_to_matrix",
    "validate_camera",
    "working_size",
]
