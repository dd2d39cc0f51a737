"""The Qualisys .qca.txt reader against Pose2Sim's own conversion of the same file (the demo
session's TOML), its options, and bad files."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from humantrack.camera import read_calibration_toml, read_qca
from humantrack.errors import CalibrationError

CALIB = Path(__file__).resolve().parents[1] / "data" / "pose2sim-demo" / "calibration"
QCA = CALIB / "Calib.qca.txt"
TOML = CALIB / "Calib_qualisys.toml"


def test_qca_gives_the_cameras_of_pose2sims_toml():
    toml = read_calibration_toml(TOML, length_unit_mm=1000.0)
    qca = read_qca(QCA)
    assert (
        [c.name for c in qca] == [c.name for c in toml] == ["cam_01", "cam_02", "cam_03", "cam_04"]
    )
    for a, b in zip(qca, toml, strict=True):
        assert a.size == b.size == (1088, 1920)
        # The TOML's values are printed to about 13 significant digits.
        np.testing.assert_allclose(a.K, b.K, atol=1e-6)
        np.testing.assert_allclose(a.dist, b.dist, atol=1e-12)
        np.testing.assert_allclose(a.R, b.R, atol=1e-9)
        np.testing.assert_allclose(a.t, b.t, atol=1e-6)  # mm
        np.testing.assert_allclose(a.center, b.center, atol=1e-6)
    # The rig stands around the origin, 2-4 m out, cameras above the floor (z up).
    for cam in qca:
        assert 2000 < np.linalg.norm(cam.center[:2]) < 4500 and 1500 < cam.center[2] < 2200


def test_distortion_divisor_keeps_the_coefficients_as_written():
    raw = read_qca(QCA, distortion_divisor=1.0)
    default = read_qca(QCA)
    np.testing.assert_allclose(raw[0].dist, [-0.046183, 0.139983, 0.000608, 0.00069, 0.0])
    np.testing.assert_allclose(raw[0].dist, 64 * default[0].dist)
    np.testing.assert_array_equal(raw[0].K, default[0].K)


def _edit(tmp_path, old: str, new: str, count: int = 1) -> Path:
    text = QCA.read_text()
    assert old in text
    out = tmp_path / "edited.qca.txt"
    out.write_text(text.replace(old, new, count))
    return out


def test_video_resolution_scales_the_image(tmp_path):
    path = _edit(tmp_path, 'serial="cam_01"', 'serial="cam_01" video_resolution="540p"')
    half, full = read_qca(path)[0], read_qca(QCA)[0]
    assert half.size == (544, 960)
    np.testing.assert_allclose(half.K[:2], full.K[:2] / 2)
    assert read_qca(path)[1].size == (1088, 1920)


def test_bad_files_name_the_camera_and_attribute(tmp_path):
    path = _edit(tmp_path, 'focalLengthU="107118.695313"', 'focalLengthU="abc"')
    with pytest.raises(CalibrationError, match="focalLengthU of <intrinsic>, found 'abc'") as e:
        read_qca(path)
    assert e.value.camera == "cam_02" and e.value.field == "intrinsic.focalLengthU"
    text = QCA.read_text()
    no_transform = re.sub(r"<transform [^>]*/>", "", text, count=1)
    (tmp_path / "b.qca.txt").write_text(no_transform)
    with pytest.raises(CalibrationError, match="missing the <transform> element") as e:
        read_qca(tmp_path / "b.qca.txt")
    assert e.value.camera == "cam_01"
    rotated = _edit(
        tmp_path, 'serial="cam_03" viewrotation="0"', 'serial="cam_03" viewrotation="90"'
    )
    with pytest.raises(CalibrationError, match="viewrotation '90'"):
        read_qca(rotated)
    (tmp_path / "c.qca.txt").write_text(text.replace('r11="0.5536380477336265"', 'r11="5.5"'))
    with pytest.raises(CalibrationError) as e:
        read_qca(tmp_path / "c.qca.txt")
    assert e.value.field == "transform" and e.value.camera == "cam_01"
    (tmp_path / "d.qca.txt").write_text(text[:200])
    with pytest.raises(CalibrationError, match="cannot be parsed as XML"):
        read_qca(tmp_path / "d.qca.txt")
    (tmp_path / "e.qca.txt").write_text("<calibration><cameras/></calibration>")
    with pytest.raises(CalibrationError, match="no camera"):
        read_qca(tmp_path / "e.qca.txt")
